"""Speed of every normal method relative to the classic lerp + normalize ("linear").

Stand-alone kernels, measured side by side in one interleaved run (`jaxnorm.time_side_by_side`):

1. pointwise: each interpolator's `__call__` on N random (na, nb, t), component-first (3, N);
2. spans: each interpolator's `along_span` filling S spans of m pixels (S m = N), the way the
   renderer fills a scanline (the recurrence, eq. 13, steps pixel to pixel here);
3. memory layout: component-first (3, N) against rows (N, 3) (the method `jax.vmap`-ed over rows),
   and the public `jaxnorm.interpolate` on (N, 3) (one transpose in, one out);
4. inside the renderer, when `jaxnorm.render` exists: a whole frame per method, relative to linear.

Writes `speed.json` (the evidence for claims C7-C10), `speed.csv`, `speed.md`, `speed.png`.

    python experiments/speed.py            # full size (~1.3M normals), a few minutes on 2 cores
    python experiments/speed.py --smoke    # seconds
"""

import math
import os

import jax
import jax.numpy as jnp
import numpy as np
from _common import (
    SHARED_MACHINE_NOTE,
    markdown_table,
    parser,
    prepare_out,
    pyplot,
    save_figure,
    write_csv,
    write_json,
    write_markdown,
)
from _variants import interpolator_variants, normalizers

import jaxnorm


def random_pairs(rng: np.random.Generator, n: int, psi_max_degrees: float, dtype=np.float32):
    """Unit end normals (3, n) with angle psi uniform in [0, psi_max] between them."""
    na = rng.normal(size=(3, n))
    na /= np.linalg.norm(na, axis=0)
    helper = rng.normal(size=(3, n))
    axis = np.cross(na.T, helper.T).T
    axis /= np.linalg.norm(axis, axis=0)
    tangent = np.cross(axis.T, na.T).T
    psi = np.radians(rng.uniform(0, psi_max_degrees, size=n))
    nb = na * np.cos(psi) + tangent * np.sin(psi)
    return na.astype(dtype), nb.astype(dtype), psi


def ratios(timings: dict, baseline: str) -> dict[str, float]:
    base = timings[baseline].median_s
    return {name: base / t.median_s for name, t in timings.items()}


def pointwise_section(variants, na, nb, t, repeats):
    fns = {v.label: (lambda a, b, s, f=v.interpolator: f(a, b, s)) for v in variants}
    timings = jaxnorm.time_side_by_side(fns, na, nb, t, repeats=repeats)
    n = t.size
    speedup = ratios(timings, "linear")
    rows = [
        {
            "section": "pointwise",
            "method": name,
            "m": "",
            "normals": n,
            "median_ms": 1e3 * tm.median_s,
            "min_ms": 1e3 * tm.min_s,
            "compile_s": tm.compile_s,
            "mnormals_per_s": n / tm.median_s / 1e6,
            "speedup_vs_linear": speedup[name],
        }
        for name, tm in timings.items()
    ]
    return rows


def normalizer_section(na, nb, t, repeats):
    """Each registered normalizer applied to lerped normals `na + t (nb - na)` (the classic
    Phong pipeline with its normalization swapped), side by side."""
    fns = {name: (lambda a, b, s, f=f: f(a + s[None] * (b - a))) for name, f, _ in normalizers()}
    if not fns:
        return []
    timings = jaxnorm.time_side_by_side(fns, na, nb, t, repeats=repeats)
    base = timings["exact"].median_s if "exact" in timings else None
    n = t.size
    return [
        {
            "section": "normalizers (lerp + ...)",
            "method": name,
            "m": "",
            "normals": n,
            "median_ms": 1e3 * tm.median_s,
            "min_ms": 1e3 * tm.min_s,
            "compile_s": tm.compile_s,
            "mnormals_per_s": n / tm.median_s / 1e6,
            "speedup_vs_linear": (base / tm.median_s) if base else float("nan"),
        }
        for name, tm in timings.items()
    ]


def midpoint_section(variants, na, nb, repeats):
    """The midpoint normal alone (claim C8's first figure): every non-recurrent method at
    t = 1/2, where linear is `normalize(Nl + Nr)` and quadratic evaluates eq. 11's bisector
    (exact or by the eq. 8/9 polynomial) then its eq. 10 curve at 1/2."""
    half = jnp.full(na.shape[1:], 0.5, na.dtype)
    fns = {
        v.label: (lambda a, b, s, f=v.interpolator: f(a, b, s)) for v in variants if not v.recurrent
    }
    timings = jaxnorm.time_side_by_side(fns, na, nb, half, repeats=repeats)
    speedup = ratios(timings, "linear")
    n = half.size
    return [
        {
            "section": "midpoint (t = 1/2)",
            "method": name,
            "m": "",
            "normals": n,
            "median_ms": 1e3 * tm.median_s,
            "min_ms": 1e3 * tm.min_s,
            "compile_s": tm.compile_s,
            "mnormals_per_s": n / tm.median_s / 1e6,
            "speedup_vs_linear": speedup[name],
        }
        for name, tm in timings.items()
    ]


def span_section(variants, na_spans, nb_spans, m, repeats):
    """S spans of m pixels, pixel centres t = (k + 1/2) / m."""
    s = na_spans.shape[1]
    dtype = na_spans.dtype
    t0 = jnp.full((s,), 0.5 / m, dtype)
    dt = jnp.full((s,), 1.0 / m, dtype)
    fns = {
        v.label: (lambda a, b, a0, d, f=v.interpolator: f.along_span(a, b, a0, d, m))
        for v in variants
    }
    timings = jaxnorm.time_side_by_side(fns, na_spans, nb_spans, t0, dt, repeats=repeats)
    speedup = ratios(timings, "linear")
    n = s * m
    return [
        {
            "section": "spans",
            "method": name,
            "m": m,
            "normals": n,
            "median_ms": 1e3 * tm.median_s,
            "min_ms": 1e3 * tm.min_s,
            "compile_s": tm.compile_s,
            "mnormals_per_s": n / tm.median_s / 1e6,
            "speedup_vs_linear": speedup[name],
        }
        for name, tm in timings.items()
    ]


def layout_section(variants, na, nb, t, repeats):
    """Component-first (3, N) vs rows (N, 3): the same method object, vmapped over rows."""
    na_rows, nb_rows = jnp.asarray(na.T), jnp.asarray(nb.T)
    fns = {}
    for v in variants:
        f = v.interpolator
        fns[f"{v.label}|component-first (3,N)"] = lambda a, b, s, ar, br, f=f: f(a, b, s)
        fns[f"{v.label}|rows (N,3) vmap"] = lambda a, b, s, ar, br, f=f: jax.vmap(f)(ar, br, s)
        fns[f"{v.label}|rows (N,3) jaxnorm.interpolate"] = lambda a, b, s, ar, br, f=f: (
            jaxnorm.interpolate(ar, br, s, method=f)
        )
    timings = jaxnorm.time_side_by_side(fns, na, nb, t, na_rows, nb_rows, repeats=repeats)
    n = t.size
    base = {}
    for key, tm in timings.items():
        label, layout = key.split("|")
        if layout.startswith("component-first"):
            base[label] = tm.median_s
    rows = []
    for key, tm in timings.items():
        label, layout = key.split("|")
        rows.append(
            {
                "section": "layout",
                "method": label,
                "layout": layout,
                "normals": n,
                "median_ms": 1e3 * tm.median_s,
                "mnormals_per_s": n / tm.median_s / 1e6,
                "time_vs_component_first": tm.median_s / base[label],
            }
        )
    return rows


def operation_counts(variants, dtype):
    """Arithmetic operations per normal from each method's jaxpr, where jaxnorm can count them."""
    counter = getattr(jaxnorm, "count_operations", None)
    if counter is None:
        return None
    out = {}
    for v in variants:
        try:
            out[v.label] = counter(v.interpolator, dtype=dtype)
        except Exception as error:  # report, never guess, when a method cannot be counted
            out[v.label] = {"error": f"{type(error).__name__}: {error}"}
    return out


def main(argv=None) -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--normals", type=int, default=1280 * 1024, help="normals per kernel call")
    p.add_argument("--repeats", type=int, default=25)
    p.add_argument("--psi-max", type=float, default=60.0, help="largest angle between end normals")
    p.add_argument("--span-lengths", default="4,16,64,256")
    args = p.parse_args(argv)
    if args.smoke:
        args.normals, args.repeats, args.span_lengths = 4096, 3, "8"
    out = prepare_out(args.out)
    rng = np.random.default_rng(args.seed)
    variants, skipped = interpolator_variants()
    span_lengths = [int(x) for x in args.span_lengths.split(",")]

    na, nb, _ = random_pairs(rng, args.normals, args.psi_max)
    t = rng.uniform(0, 1, size=args.normals).astype(np.float32)
    na, nb, t = jnp.asarray(na), jnp.asarray(nb), jnp.asarray(t)

    # Recurrent methods (eq. 13) only make sense stepping along a span: spans section only.
    pointwise = [v for v in variants if not v.recurrent]
    rows = pointwise_section(pointwise, na, nb, t, args.repeats)
    rows += normalizer_section(na, nb, t, args.repeats)
    rows += midpoint_section(variants, na, nb, args.repeats)
    layout_rows = layout_section(pointwise, na, nb, t, args.repeats)
    for m in span_lengths:
        s = max(1, args.normals // m)
        a, b, _ = random_pairs(rng, s, args.psi_max)
        rows += span_section(variants, jnp.asarray(a), jnp.asarray(b), m, args.repeats)

    ops = operation_counts(variants, jnp.float32)
    payload = {
        "experiment": "speed",
        "hardware_note": SHARED_MACHINE_NOTE,
        "gpu_available": any(d.platform == "gpu" for d in jax.devices()),
        "machine": jaxnorm.machine_info(),
        "peak_rss_mb": jaxnorm.peak_rss_mb(),
        "config": {
            "normals": args.normals,
            "repeats": args.repeats,
            "psi_max_degrees": args.psi_max,
            "span_lengths": span_lengths,
            "dtype": "float32",
            "seed": args.seed,
            "smoke": args.smoke,
        },
        "variants": [
            {"label": v.label, "method": v.method, "options": v.options, "equation": v.equation}
            for v in variants
        ],
        "skipped_variants": skipped,
        "kernel": rows,
        "layout": layout_rows,
        "operation_counts": ops,
    }
    write_json(os.path.join(out, "speed.json"), payload)
    write_csv(os.path.join(out, "speed.csv"), rows + layout_rows)
    write_markdown(
        os.path.join(out, "speed.md"),
        "Speed of the normal methods relative to linear (lerp + exact normalize)",
        [
            (
                "Hardware",
                f"{payload['machine']['cpu']}, {payload['machine']['cores']} cores, "
                f"backend {payload['machine']['backend']}, jax {payload['machine']['jax']}. "
                f"{SHARED_MACHINE_NOTE}",
            ),
            (
                "Kernels (float32, medians; speed-up = t_linear / t_method)",
                markdown_table(
                    rows,
                    [
                        "section",
                        "method",
                        "m",
                        "normals",
                        "median_ms",
                        "mnormals_per_s",
                        "speedup_vs_linear",
                    ],
                ),
            ),
            (
                "Memory layout",
                markdown_table(
                    layout_rows,
                    ["method", "layout", "median_ms", "mnormals_per_s", "time_vs_component_first"],
                ),
            ),
        ],
    )
    plot(rows, layout_rows, os.path.join(out, "speed.png"))
    print(markdown_table(rows, ["section", "method", "m", "median_ms", "speedup_vs_linear"]))
    return 0


def plot(rows, layout_rows, path):
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    sections = [("pointwise", "")] + sorted(
        {(r["section"], r["m"]) for r in rows if r["section"] == "spans"}, key=lambda x: x[1]
    )
    methods = list(dict.fromkeys(r["method"] for r in rows))
    width = 0.8 / max(1, len(sections))
    for i, (section, m) in enumerate(sections):
        values = {
            r["method"]: r["speedup_vs_linear"]
            for r in rows
            if r["section"] == section and r["m"] == m
        }
        x = np.arange(len(methods)) + i * width
        label = "pointwise" if section == "pointwise" else f"span m={m}"
        axes[0].bar(x, [values.get(k, math.nan) for k in methods], width, label=label)
    axes[0].axhline(1, color="k", lw=0.8)
    axes[0].set_xticks(np.arange(len(methods)) + 0.4 - width / 2, methods, rotation=30, ha="right")
    axes[0].set_ylabel("speed-up vs linear (higher is faster)")
    axes[0].set_title("stand-alone kernels, float32, CPU")
    axes[0].legend(fontsize=8)
    layouts = list(dict.fromkeys(r["layout"] for r in layout_rows))
    lm = list(dict.fromkeys(r["method"] for r in layout_rows))
    width = 0.8 / len(layouts)
    for i, layout in enumerate(layouts):
        values = {r["method"]: r["mnormals_per_s"] for r in layout_rows if r["layout"] == layout}
        axes[1].bar(np.arange(len(lm)) + i * width, [values[k] for k in lm], width, label=layout)
    axes[1].set_xticks(np.arange(len(lm)) + 0.4 - width / 2, lm, rotation=30, ha="right")
    axes[1].set_ylabel("million normals / s")
    axes[1].set_title("memory layout")
    axes[1].legend(fontsize=8)
    save_figure(fig, path)


if __name__ == "__main__":
    raise SystemExit(main())
