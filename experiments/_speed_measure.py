"""Timing the speed claims' kernels (`jaxnorm.paper.speed_kernels`) in one paired run
(`_timing.time_paired`): which kernels a run times, the check that every compute-bound kernel
consumes the normals it computes, and the rows of one run.

Every method is a label of `jaxnorm.paper.speed_methods(geometry)`; spans are timed against
`jaxnorm.paper.SPAN_BASELINE` (`linear[unscaled]`), single normals against the classic midpoint.
"""

import dataclasses
import os

import jax.numpy as jnp
import numpy as np
from _speed_inputs import LIGHT, pairs_with_angles, random_pairs, span_batch
from _timing import time_paired

import jaxnorm
from jaxnorm.paper import POINT_BASELINE, SPAN_BASELINE, speed_methods
from jaxnorm.paper.speed_kernels import (
    BLOCK,
    in_blocks,
    lerp_alone,
    looped_shaded_span_sum,
    point_shaded_sum,
    point_stored,
    recurrence_shaded_span_sum,
    recurrence_stored_span_normals,
    shaded_span_sum,
    stored_span_normals,
    unrolled_shaded_span_sum,
)

# ways of consuming the normals in registers; with several, each method's fastest counts
COMPUTE_FORMS = ("(S x m) sum", "pixel loop", "pixel loop in blocks", "unrolled")
CEILING = "lerp alone (ceiling)"


def is_recurrent(method) -> bool:
    return bool(getattr(method, "recurrent", False))


# ------------------------------------------------------------------------- compute-bound
def span_kernels(methods: dict, m: int, *, forms=COMPUTE_FORMS, memory=True, ceiling=True) -> dict:
    """`{(label, reading): kernel}` for spans of m pixels. Readings `compute|FORM` for each of
    `forms` (`COMPUTE_FORMS`: ways of consuming the normals in registers; `time_kernels` takes
    the fastest as `compute`) and `memory` (every normal stored). Eq. 13 has only the loops."""
    spherical = jaxnorm.Spherical()
    builders = {
        "(S x m) sum": shaded_span_sum,
        "pixel loop": looped_shaded_span_sum,
        "pixel loop in blocks": lambda f, m: in_blocks(looped_shaded_span_sum(f, m), BLOCK),
        "unrolled": unrolled_shaded_span_sum,
    }
    out = {}
    for label, method in methods.items():
        if is_recurrent(method):
            # eq. 13 is a loop: unrolled, XLA recomputes the chain (see speed_kernels)
            loop = recurrence_shaded_span_sum(spherical, m)
            for form in forms:
                if form in ("pixel loop", "unrolled"):
                    out[(label, "compute|pixel loop")] = loop
                elif form == "pixel loop in blocks":
                    out[(label, "compute|pixel loop in blocks")] = in_blocks(loop, BLOCK)
            if memory:
                out[(label, "memory")] = recurrence_stored_span_normals(method, m)
            continue
        for form in forms:
            out[(label, f"compute|{form}")] = builders[form](method, m)
        if memory:
            out[(label, "memory")] = stored_span_normals(method, m)
    if ceiling:
        for form in forms:
            out[(CEILING, f"compute|{form}")] = builders[form](lerp_alone, m)
    return out


def spans_for(rng, normals: int, m: int, psi_samples=None, psi_max: float = 45.0):
    """End normals for about `normals // m` spans (a multiple of `BLOCK`), angles from
    `psi_samples` (degrees) when given, else uniform in `[0, psi_max]`."""
    s = max(BLOCK, (normals // m) // BLOCK * BLOCK)
    if psi_samples is None:
        na, nb, _ = random_pairs(rng, s, psi_max)
    else:
        na, nb = pairs_with_angles(rng, psi_samples, s)
    return span_batch(na, nb, m)


@dataclasses.dataclass
class Measured:
    """Kernels `(label, reading)` timed in one paired run (`_timing.time_paired`): every kernel
    sandwiched between samples of its baseline (`linear[unscaled]` in the same reading for the
    spans; `baseline` for single normals). `compute` names each method's fastest compute-bound
    form."""

    paired: object  # _timing.PairedTimings
    chosen: dict

    def name(self, label: str, reading: str) -> str:
        label, reading = self.chosen.get((label, reading), (label, reading))
        return f"{label}|{reading}"

    def has(self, label: str, reading: str) -> bool:
        return self.name(label, reading) in self.paired.samples

    def timing(self, label: str, reading: str):
        return self.paired.timing(self.name(label, reading))

    def ratio(self, slow: str, fast: str, reading: str):
        """t(slow) / t(fast) in `reading`, the median over rounds (`_timing.Ratio`)."""
        return self.paired.ratio(self.name(slow, reading), self.name(fast, reading))

    def entries(self) -> list[tuple[str, str]]:
        keys = [tuple(k.split("|", 1)) for k in self.paired.samples]
        return keys + [k for k in self.chosen if k not in keys]


def time_kernels(
    kernels: dict,
    args,
    rounds: int,
    *,
    baseline: str = SPAN_BASELINE,
    min_sample_s: float = 0.01,
) -> Measured:
    """`kernels` `{(label, reading): kernel}` timed in one paired run, each against
    `(baseline, reading)`. Where a method has several compute-bound forms (`compute|...`),
    `compute` is the fastest of them by median (all kept)."""
    named = {f"{label}|{reading}": fn for (label, reading), fn in kernels.items()}
    baselines = {
        f"{label}|{reading}": f"{baseline}|{reading}"
        for (label, reading) in kernels
        if label != baseline and (baseline, reading) in kernels
    }
    paired = time_paired(
        named, baselines, *args, rounds=rounds, min_sample_s=min_sample_s, keep_outputs=True
    )
    chosen = {}
    for label, reading in kernels:
        if reading.startswith("compute|"):
            best = chosen.get((label, "compute"))
            median = paired.timing(f"{label}|{reading}").median_s
            if best is None or median < paired.timing(f"{best[0]}|{best[1]}").median_s:
                chosen[(label, "compute")] = (label, reading)
    measured = Measured(paired, chosen)
    check_consumed(measured, args)
    paired.outputs.clear()
    return measured


def check_consumed(measured: Measured, args) -> None:
    """Every compute-bound kernel must return the per-span sum of `max(N.L, 0)` over the normals
    its memory-bound twin writes out (to 1 % of the largest sum): evidence that the kernel
    computed the normals and consumed them (a loop XLA had simplified away would fail here)."""
    light = np.asarray(args[-1], np.float64)
    outputs = measured.paired.outputs
    for name, out in outputs.items():
        label, reading = name.split("|", 1)
        stored = outputs.get(f"{label}|memory")
        if not reading.startswith("compute") or stored is None:
            continue
        n = np.asarray(stored, np.float64)
        diffuse = np.maximum(np.einsum("i...,i->...", n, light), 0)
        # single normals (S,) sum to one number; spans are (S, m), or (m, S) for eq. 13's scan
        if diffuse.ndim == 1:
            expected = diffuse.sum()
        else:
            expected = diffuse.sum(axis=-1 if diffuse.shape[0] == out.shape[0] else 0)
        got = np.asarray(out, np.float64)
        scale = max(1.0, float(np.abs(expected).max()))
        # to 1 % of the largest sum: eq. 13's recurrence drifts in float32 (0.3 % over 256
        # pixels, set up as the compute-bound loop does), a skipped or folded pixel loop does not
        if got.shape != expected.shape or not np.allclose(got, expected, atol=1e-2 * scale):
            raise SystemExit(
                f"speed_claims.py: error: {name} does not return the diffuse sum of the normals "
                f"its memory-bound kernel stores (largest difference "
                f"{float(np.abs(got - expected).max()):.3g}); the kernel does not consume them."
            )


def span_rows(
    measured: Measured, m: int, spans: int, section: str, baseline: str = SPAN_BASELINE
) -> list[dict]:
    """One row per (method, reading): median ms per call, normals per second, and the paired
    speed-up against `baseline` in the same reading (median over rounds, with quartiles)."""
    normals = spans * m
    rows = []
    for label, reading in measured.entries():
        t = measured.timing(label, reading)
        ratio = None
        if label != baseline and measured.has(baseline, reading):
            ratio = measured.ratio(baseline, label, reading)
        speedup = ratio.median if ratio else (1.0 if label == baseline else None)
        rows.append(
            {
                "section": section,
                "method": label,
                "reading": reading,
                "m": m,
                "normals": normals,
                "median_ms": 1e3 * t.median_s,
                "min_ms": 1e3 * t.min_s,
                "mnormals_per_s": normals / t.median_s / 1e6,
                "baseline": baseline,
                "speedup_vs_baseline": speedup,
                # the sweep's and the claims' span rows: the speed-up against linear[unscaled]
                **({"speedup_vs_linear": speedup} if baseline == SPAN_BASELINE else {}),
                "speedup_q1": ratio.q1 if ratio else None,
                "speedup_q3": ratio.q3 if ratio else None,
                "rounds": t.repeats,
                "calls_per_sample": measured.paired.calls_per_sample[measured.name(label, reading)],
                "compile_s": t.compile_s,
            }
        )
    return rows


def point_kernels(normals: dict) -> dict:
    return {
        **{(label, "compute"): point_shaded_sum(f) for label, f in normals.items()},
        **{(label, "memory"): point_stored(f) for label, f in normals.items()},
    }



def load_average() -> float:
    try:
        return os.getloadavg()[0]
    except OSError:
        return float("nan")



@dataclasses.dataclass
class Run:
    """One paired measurement the claims read: what was timed, the rows, the load around it."""

    measured: Measured
    rows: list
    m: int
    load: list
    description: str


def measure_spans(labels, args, rng, average, description) -> Run:
    """Every method of `labels` on the average triangle's spans, compute- and memory-bound, in
    one paired run against linear[unscaled]."""
    spans = speed_methods("span")
    m = average["m"]
    load = [load_average()]
    batch = spans_for(rng, args.normals, m, average["psi_samples_degrees"])
    kernels = span_kernels({k: spans[k] for k in labels}, m, forms=args.forms)
    measured = time_kernels(kernels, batch, args.repeats, min_sample_s=args.min_sample_s)
    rows = span_rows(measured, m, batch[0].shape[1], "average triangle")
    return Run(measured, rows, m, load + [load_average()], description)


def measure_points(labels, args, rng, average, description) -> Run:
    """Single normals of `labels` (`speed_methods("point")`), compute- and memory-bound, in one
    paired run against the classic midpoint."""
    points = speed_methods("point")
    load = [load_average()]
    na, nb = pairs_with_angles(rng, average["psi_samples_degrees"], args.normals)
    batch = (jnp.asarray(na), jnp.asarray(nb), jnp.asarray(LIGHT, jnp.float32))
    measured = time_kernels(
        point_kernels({k: points[k] for k in labels}),
        batch,
        args.repeats,
        baseline=POINT_BASELINE,
        min_sample_s=args.min_sample_s,
    )
    rows = span_rows(measured, 1, args.normals, "one normal per span", POINT_BASELINE)
    return Run(measured, rows, 1, load + [load_average()], description)

