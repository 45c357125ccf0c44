"""Speed of every normal method relative to the classic lerp + normalize ("linear").

Stand-alone kernels, each section one paired run (`_timing.time_paired`: every kernel timed
between two samples of its baseline in every round; a speed-up is the median over the rounds of
the per-round ratio, as in `speed_claims.py`):

1. pointwise: each interpolator's `__call__` on N random (na, nb, t), component-first (3, N);
2. spans: each interpolator's `along_span` filling S spans of m pixels (S m = N), the way the
   renderer fills a scanline (the recurrence, eq. 13, steps pixel to pixel here);
3. memory layout: component-first (3, N) against rows (N, 3) (the method `jax.vmap`-ed over rows),
   and the public `jaxnorm.interpolate` on (N, 3) (one transpose in, one out);
4. inside the renderer, when `jaxnorm.render` exists: a whole frame per method, relative to linear.

Writes `speed.json` (with the operation counts of every method, claim C2's evidence),
`speed.csv`, `speed.md`, `speed.png`. The speed claims C7-C10 are judged from
`speed_claims.py`'s evidence (`speed_c7.json` ... `speed_c10.json`), not from these files.

    python experiments/speed.py            # full size (~1.3M normals), a few minutes on 2 cores
    python experiments/speed.py --smoke    # seconds
"""

import dataclasses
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
from _speed_inputs import average_triangle, pairs_with_angles, random_pairs
from _timing import machine_info, peak_rss_mb, time_paired
from _variants import SMOKE_LABELS, interpolator_variants, normalizers, select

import jaxnorm
import jaxnorm.paper


@dataclasses.dataclass(frozen=True)
class Rounds:
    """How every section is timed: `rounds` paired rounds, each sample at least `min_sample_s`
    long (the kernel repeated back to back)."""

    rounds: int
    min_sample_s: float


def time_against(fns: dict, baseline_of, *args, timing: Rounds):
    """`fns` timed in one paired run (`_timing.time_paired`), each kernel `k` against
    `baseline_of(k)` where that is another kernel of `fns`."""
    baselines = {k: baseline_of(k) for k in fns}
    baselines = {k: b for k, b in baselines.items() if b != k and b in fns}
    return time_paired(
        fns, baselines, *args, rounds=timing.rounds, min_sample_s=timing.min_sample_s
    )


def speedup(paired, baseline: str, name: str) -> float:
    """`t(baseline) / t(name)`, the median of the per-round ratios (1 for the baseline)."""
    return 1.0 if name == baseline else paired.ratio(baseline, name).median


def against_linear(name: str) -> str:
    # each output layout of a kernel against linear's in the same layout
    return "linear" + ROWS_OUT if name.endswith(ROWS_OUT) else "linear"


ROWS_OUT = "|rows out"


def with_rows_out(fns):
    """Each kernel twice: as written (component-first (3, ...) output) and with its output
    moved to rows (..., 3) inside the same jit. XLA CPU can run the second several times
    faster (a (3, ...) output built by stacking three components can make XLA's fusion
    recompute the shared work per component), so both are timed and the faster counts."""
    out = dict(fns)
    for label, fn in fns.items():
        out[label + ROWS_OUT] = lambda *args, fn=fn: jnp.moveaxis(fn(*args), 0, -1)
    return out


def section_rows(section, paired, normals, m=""):
    """Rows of one paired run of `with_rows_out` kernels: per method the median of each output
    layout, the best of the two, and speed-ups against linear (best layout vs best layout, and
    component-first vs component-first; medians of the per-round ratios)."""
    timings = {k: paired.timing(k) for k in paired.samples}
    labels = [k for k in timings if not k.endswith(ROWS_OUT)]
    best = {k: min(timings[k].median_s, timings[k + ROWS_OUT].median_s) for k in labels}
    layout = {k: k if best[k] == timings[k].median_s else k + ROWS_OUT for k in labels}
    rows = []
    for k in labels:
        cf, ro = timings[k], timings[k + ROWS_OUT]
        rows.append(
            {
                "section": section,
                "method": k,
                "m": m,
                "normals": normals,
                "median_ms": 1e3 * best[k],
                "median_ms_component_first_out": 1e3 * cf.median_s,
                "median_ms_rows_out": 1e3 * ro.median_s,
                "min_ms": 1e3 * min(cf.min_s, ro.min_s),
                "compile_s": cf.compile_s,
                "mnormals_per_s": normals / best[k] / 1e6,
                "speedup_vs_linear": speedup(paired, layout["linear"], layout[k]),
                "speedup_vs_linear_component_first_out": speedup(paired, "linear", k),
            }
        )
    return rows


def pointwise_section(variants, na, nb, t, timing):
    fns = with_rows_out({v.label: (lambda a, b, s, f=v.interpolator: f(a, b, s)) for v in variants})
    paired = time_against(fns, against_linear, na, nb, t, timing=timing)
    return section_rows("pointwise", paired, t.size)


def normalizer_section(na, nb, t, timing):
    """Each registered normalizer applied to lerped normals `na + t (nb - na)` (the classic
    Phong pipeline with its normalization swapped), side by side."""
    fns = {name: (lambda a, b, s, f=f: f(a + s[None] * (b - a))) for name, f, _ in normalizers()}
    if not fns:
        return []
    paired = time_against(fns, lambda name: "exact", na, nb, t, timing=timing)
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
            # against lerp + exact normalize, i.e. linear
            "speedup_vs_linear": speedup(paired, "exact", name) if "exact" in fns else math.nan,
        }
        for name, tm in ((k, paired.timing(k)) for k in fns)
    ]


def midpoint_section(variants, na, nb, timing):
    """The midpoint normal alone (claim C8's first figure): every non-recurrent method at
    t = 1/2, where linear is `normalize(Nl + Nr)` and quadratic evaluates eq. 11's bisector
    (exact or by the eq. 8/9 polynomial) then its eq. 10 curve at 1/2."""
    half = jnp.full(na.shape[1:], 0.5, na.dtype)
    fns = {
        v.label: (lambda a, b, s, f=v.interpolator: f(a, b, s)) for v in variants if not v.recurrent
    }
    # Eq. 11 alone: one bisection step, (Nl + Nr) / sqrt(2 + z) with z = 2 Nl.Nr, exactly or
    # by the eq. 9 polynomial (the dichotomy at depth 1 evaluated at t = 1/2 is that bisector).
    for label, factor in (
        ("eq. 11 midpoint", jaxnorm.ExactFactor()),
        ("eq. 11 midpoint[eq9]", jaxnorm.EQ9),
    ):
        f = jaxnorm.Dichotomy(factor, depth=1)
        fns[label] = lambda a, b, s, f=f: f(a, b, s)
    paired = time_against(with_rows_out(fns), against_linear, na, nb, half, timing=timing)
    return section_rows("midpoint (t = 1/2)", paired, half.size)


def span_section(variants, na_spans, nb_spans, m, timing):
    """S spans of m pixels, pixel centres t = (k + 1/2) / m."""
    s = na_spans.shape[1]
    dtype = na_spans.dtype
    t0 = jnp.full((s,), 0.5 / m, dtype)
    dt = jnp.full((s,), 1.0 / m, dtype)
    fns = {
        v.label: (lambda a, b, a0, d, f=v.interpolator: f.along_span(a, b, a0, d, m))
        for v in variants
    }
    paired = time_against(
        with_rows_out(fns), against_linear, na_spans, nb_spans, t0, dt, timing=timing
    )
    return section_rows("spans", paired, s * m, m)


def layout_section(variants, na, nb, t, timing):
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
    def component_first(key):
        return key.split("|")[0] + "|component-first (3,N)"

    paired = time_against(fns, component_first, na, nb, t, na_rows, nb_rows, timing=timing)
    n = t.size
    rows = []
    for key in fns:
        tm = paired.timing(key)
        label, layout = key.split("|")
        rows.append(
            {
                "section": "layout",
                "method": label,
                "layout": layout,
                "normals": n,
                "median_ms": 1e3 * tm.median_s,
                "mnormals_per_s": n / tm.median_s / 1e6,
                "time_vs_component_first": 1 / speedup(paired, component_first(key), key),
            }
        )
    return rows


def operation_counts(variants, dtype):
    """Arithmetic operations of one pixel (per-span set-up included) from each method's jaxpr
    (`jaxnorm.paper.method_op_counts`), beside the pointwise time per normal."""
    out = {}
    for v in variants:
        counts = jaxnorm.paper.method_op_counts(v.interpolator, dtype=dtype)
        out[v.label] = {
            k: getattr(counts, k)
            for k in (
                "div",
                "mul",
                "add",
                "sqrt",
                "rsqrt",
                "transcendental",
                "compare",
                "select",
                "other",
            )
        }
    return out


def renderer_section(variants, sizes, mesh_spec, timing):
    """Whole frames, one per method, in one paired run against linear (forward, float32)."""
    from _scenes import standard_scene

    rows = []
    for size in sizes:
        scene = standard_scene(size, mesh_spec, eye=(0.4, 0.6, 3.2), fov_y=45.0)
        fns = {
            v.label: (
                lambda light, material, f=v.interpolator, scene=scene: (
                    jaxnorm.render(
                        scene.mesh,
                        scene.camera,
                        light,
                        material,
                        method=f,
                        capacities=scene.capacities,
                    ).image
                )
            )
            for v in variants
        }
        paired = time_against(
            fns, lambda name: "linear", scene.light, scene.material, timing=timing
        )
        for name in fns:
            tm = paired.timing(name)
            rows.append(
                {
                    "section": "renderer",
                    "method": name,
                    "m": "",
                    "size": size,
                    "mesh": mesh_spec,
                    "fragments_capacity": scene.capacities.fragments,
                    "span_length_capacity": scene.capacities.span_length,
                    "median_ms": 1e3 * tm.median_s,
                    "min_ms": 1e3 * tm.min_s,
                    "compile_s": tm.compile_s,
                    "speedup_vs_linear": speedup(paired, "linear", name),
                }
            )
    return rows


def _ns(rows, method):
    for r in rows:
        if r["section"] == "pointwise" and r["method"] == method:
            return 1e6 * r["median_ms"] / r["normals"]
    return ""


def main(argv=None) -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--normals", type=int, default=1280 * 1024, help="normals per kernel call")
    p.add_argument("--repeats", type=int, default=25, help="rounds of the paired timing")
    p.add_argument(
        "--min-sample-ms",
        type=float,
        default=20.0,
        help="each sample repeats a kernel back to back until it lasts this long",
    )
    p.add_argument("--psi-max", type=float, default=60.0, help="largest angle between end normals")
    p.add_argument("--span-lengths", default="4,16,64,256")
    p.add_argument(
        "--spans-json",
        default=os.path.join("experiments", "results", "spans.json"),
        help="average triangle measured by spans.py (used when present)",
    )
    p.add_argument(
        "--average-size", type=int, default=512, help="resolution whose average triangle is timed"
    )
    p.add_argument("--render-sizes", default="256,512,1024")
    p.add_argument("--render-mesh", default="icosphere:4")
    p.add_argument("--methods", default="", help="comma-separated labels (default: all)")
    args = p.parse_args(argv)
    if args.smoke:
        args.normals, args.repeats, args.span_lengths = 4096, 3, "8"
        args.min_sample_ms = 0.0
        args.render_sizes = "32"
        args.methods = args.methods or ",".join(SMOKE_LABELS)
    if args.repeats < 1 or args.min_sample_ms < 0:
        raise SystemExit("speed.py: error: --repeats must be >= 1, --min-sample-ms >= 0")
    timing = Rounds(args.repeats, 1e-3 * args.min_sample_ms)
    out = prepare_out(args.out)
    rng = np.random.default_rng(args.seed)
    variants = interpolator_variants()
    variants = select(variants, args.methods)
    span_lengths = [int(x) for x in args.span_lengths.split(",")]

    na, nb, _ = random_pairs(rng, args.normals, args.psi_max)
    t = rng.uniform(0, 1, size=args.normals).astype(np.float32)
    na, nb, t = jnp.asarray(na), jnp.asarray(nb), jnp.asarray(t)

    # Recurrent methods (eq. 13) only make sense stepping along a span: spans section only.
    pointwise = [v for v in variants if not v.recurrent]
    rows = pointwise_section(pointwise, na, nb, t, timing)
    rows += normalizer_section(na, nb, t, timing)
    rows += midpoint_section(variants, na, nb, timing)
    layout_rows = layout_section(pointwise, na, nb, t, timing)
    for m in span_lengths:
        s = max(1, args.normals // m)
        a, b, _ = random_pairs(rng, s, args.psi_max)
        rows += span_section(variants, jnp.asarray(a), jnp.asarray(b), m, timing)

    average = average_triangle(args.spans_json, args.average_size)
    if average is None:  # no measurement: say so, time nothing under that name
        average_rows = []
    else:
        m = average["m"]
        a, b = pairs_with_angles(rng, average["psi_samples_degrees"], max(1, args.normals // m))
        average_rows = span_section(variants, jnp.asarray(a), jnp.asarray(b), m, timing)
        for r in average_rows:
            r["section"] = "average triangle"
    rows += average_rows
    render_variants = variants
    if args.smoke:
        render_variants = [v for v in variants if v.label in ("linear", "quadratic[eq9]")]
    rows += renderer_section(
        render_variants,
        [int(x) for x in args.render_sizes.split(",")],
        args.render_mesh,
        Rounds(max(3, args.repeats // 3), timing.min_sample_s),
    )

    ops = operation_counts(variants, jnp.float32)
    payload = {
        "experiment": "speed",
        "hardware_note": SHARED_MACHINE_NOTE,
        "gpu_available": any(d.platform == "gpu" for d in jax.devices()),
        "machine": machine_info(),
        "peak_rss_mb": peak_rss_mb(),
        "config": {
            "normals": args.normals,
            "rounds": args.repeats,
            "min_sample_s": timing.min_sample_s,
            "timing": "paired: every kernel sandwiched between two samples of its baseline "
            "(linear; exact for the normalizers; component-first for the layouts) in every "
            "round; speed-ups are medians over rounds of the per-round ratios",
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
        "kernel": rows,
        "layout": layout_rows,
        "operation_counts": ops,
        "average_triangle": None
        if average is None
        else {
            "source": args.spans_json,
            "size": average["size"],
            "m": average["m"],
            "pixel_weighted_mean_psi_degrees": average["row"]["pixel_weighted_mean_psi_degrees"],
        },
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
                "Kernels (float32, medians; speed-up = t_linear / t_method, the median of the "
                "per-round ratios of a paired run; each timed with "
                "its output component-first (3, ...) and moved to rows (..., 3) in the same "
                "jit; median_ms is the faster of the two, and speed-ups compare best with best)",
                markdown_table(
                    [r for r in rows if r["section"] != "renderer"],
                    [
                        "section",
                        "method",
                        "m",
                        "normals",
                        "median_ms",
                        "median_ms_component_first_out",
                        "median_ms_rows_out",
                        "mnormals_per_s",
                        "speedup_vs_linear",
                        "speedup_vs_linear_component_first_out",
                    ],
                ),
            ),
            (
                "Inside the renderer (whole frame, forward, float32)",
                markdown_table(
                    [r for r in rows if r["section"] == "renderer"],
                    [
                        "method",
                        "mesh",
                        "size",
                        "fragments_capacity",
                        "span_length_capacity",
                        "median_ms",
                        "compile_s",
                        "speedup_vs_linear",
                    ],
                ),
            ),
            (
                "Operations per pixel from the jaxprs (per-span set-up included)",
                markdown_table(
                    [
                        {"method": k, **v, "pointwise_ns_per_normal": _ns(rows, k)}
                        for k, v in ops.items()
                    ]
                ),
            ),
            (
                "Claims C7-C10",
                "Judged from `speed_claims.py`'s evidence (`speed_c7.json` ... `speed_c10.json`, "
                "`speed_claims.md`), not from these figures.",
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
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.6), gridspec_kw={"width_ratios": [3, 2]})
    groups = [("pointwise", None, "pointwise")]
    groups += [
        ("spans", m, f"span m={m}")
        for m in sorted({r["m"] for r in rows if r["section"] == "spans"})
    ]
    groups += [
        ("average triangle", m, f"average triangle m={m}")
        for m in sorted({r["m"] for r in rows if r["section"] == "average triangle"})
    ]
    groups += [
        ("renderer", size, f"renderer {size}px")
        for size in sorted({r["size"] for r in rows if r["section"] == "renderer"})
    ]
    methods = list(
        dict.fromkeys(r["method"] for r in rows if r["section"] in ("pointwise", "spans"))
    )
    width = 0.85 / max(1, len(groups))
    for i, (section, key, label) in enumerate(groups):
        values = {}
        for r in rows:
            if r["section"] != section:
                continue
            if section == "renderer" and r["size"] != key:
                continue
            if section in ("spans", "average triangle") and r["m"] != key:
                continue
            values[r["method"]] = r["speedup_vs_linear"]
        x = np.arange(len(methods)) + i * width
        axes[0].bar(
            x, [values.get(k, math.nan) for k in methods], width, label=label, color=f"C{i % 10}"
        )
    axes[0].axhline(1, color="k", lw=0.8)
    axes[0].set_xticks(
        np.arange(len(methods)) + 0.425 - width / 2, methods, rotation=30, ha="right"
    )
    axes[0].set_ylabel("speed-up vs linear (higher is faster)")
    axes[0].set_title("float32 on CPU: kernels and whole frames, t_linear / t_method")
    axes[0].legend(fontsize=7, ncol=2)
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
