"""The evidence files of the speed claims: one payload per claim (`speed_c7.json` ...
`speed_c10.json`), each comparison a `jaxnorm.paper.SpeedFigure`, and the span-length sweep's
payload (`speed_sweep.json`)."""

import os

import jax
from _speed_inputs import average_triangle
from _speed_measure import (
    CEILING,
    Run,
    load_average,
    span_kernels,
    span_rows,
    spans_for,
    time_kernels,
)
from _speed_renderer import renderer_figure
from _timing import machine_info

import jaxnorm.paper
from jaxnorm.paper import SPAN_BASELINE, SpeedFigure, speed_comparisons, speed_methods


def require_average_triangle(args) -> dict:
    average = average_triangle(args.spans_json, args.average_size)
    if average is None:
        raise SystemExit(
            f"speed_claims.py: error: no average triangle in {args.spans_json}; run "
            "experiments/spans.py first."
        )
    return average



def _machine(loads: list[float]) -> dict:
    return {
        **machine_info(),
        "load_average_1min": [min(loads), max(loads)],
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
    }


def _config(args, timing: str, **extra) -> dict:
    return {
        "normals": args.normals,
        "rounds": args.repeats,
        "min_sample_s": args.min_sample_s,
        "forms": list(args.forms),
        "timing": timing,
        **extra,
        "dtype": "float32",
        "seed": args.seed,
        "smoke": args.smoke,
    }


def _gpu_available() -> bool:
    return any(d.platform == "gpu" for d in jax.devices())


def claim_figure(comparison, run: Run, renderer: tuple) -> SpeedFigure:
    """The evidence of one `SpeedComparison` from the paired run of its geometry, the
    renderer's `(readings, paired)` (`renderer_readings`), and the cost model."""
    slow, fast = comparison.slow, comparison.fast
    readings, renderer_paired = renderer
    compute = run.measured.ratio(slow, fast, "compute")
    memory = run.measured.ratio(slow, fast, "memory")
    t_compute = run.measured.timing(slow, "compute"), run.measured.timing(fast, "compute")
    in_renderer = None
    frames = readings["frame_ms"]
    if comparison.geometry == "span" and slow in frames and fast in frames:
        in_renderer = renderer_figure(readings, renderer_paired, slow, fast)
    return SpeedFigure(
        comparison,
        run.m,
        compute.median,
        (compute.q1, compute.q3),
        memory.median,
        (memory.q1, memory.q3),
        comparison.predicted(run.m),
        in_renderer,
        {
            "rounds": compute.rounds,
            "compute_bound_ms": [1e3 * t_compute[0].median_s, 1e3 * t_compute[1].median_s],
            "compute_bound_ratio_of_medians": t_compute[0].median_s / t_compute[1].median_s,
            "compute_forms": [
                run.measured.name(slow, "compute"),
                run.measured.name(fast, "compute"),
            ],
        },
    )


def run_claim(claim: str, args, average: dict, runs: dict, renderer: tuple) -> dict:
    """The evidence payload of `claim`: every comparison of the registry
    (`jaxnorm.paper.speed_comparisons`) as a `SpeedFigure`, from the paired runs `runs`
    (`{"span": Run, "point": Run}`) and the renderer's `(readings, paired)`."""
    comparisons = speed_comparisons(claim)
    figures = [claim_figure(c, runs[c.geometry], renderer) for c in comparisons]
    labels = {x for c in comparisons for x in (c.slow, c.fast)} | {CEILING}
    rows = [
        r for g in ("span", "point") if g in runs for r in runs[g].rows if r["method"] in labels
    ]
    used = {c.geometry for c in comparisons}
    loads = [x for g in used for x in runs[g].load]
    return {
        "experiment": "speed_claims",
        "claim": claim,
        "machine": _machine(loads),
        "gpu_available": _gpu_available(),
        "config": _config(
            args,
            "paired: every kernel sandwiched between two samples of its baseline in "
            "every round; speed-ups are medians over rounds of the per-round ratios",
            runs={g: runs[g].description for g in sorted(used)},
        ),
        "average_triangle": {
            "source": args.spans_json,
            "size": average["size"],
            "m": average["m"],
            "pixel_weighted_mean_psi_degrees": average["row"]["pixel_weighted_mean_psi_degrees"],
        },
        "figures": [f.to_dict() for f in figures],
        "renderer": renderer[0],
        "kernels": rows,
        "cost_tables": [cpu.as_dict() for cpu in jaxnorm.paper.CPU_TABLES],
    }


# -------------------------------------------------------------------------------- sweep
def run_sweep(args, rng) -> tuple[dict, "Run | None"]:
    """Every method against linear[unscaled] for every span length (and the measured average
    triangle),
    compute- and memory-bound side by side in one paired run per length. Returns the payload
    and the run at the average triangle's length (which the claims can read)."""
    methods = speed_methods("span")
    if args.methods:
        wanted = args.methods.split(",")
        unknown = [w for w in wanted if w not in methods]
        if unknown:
            raise SystemExit(
                f"speed_claims.py: error: unknown methods {unknown}; available: {sorted(methods)}"
            )
        methods = {k: methods[k] for k in wanted}
    average = average_triangle(args.spans_json, args.average_size)
    lengths = sorted(set(args.lengths) | ({average["m"]} if average else set()))
    loads = [load_average()]
    rows, at_average = [], None
    for m in lengths:
        psi = average["psi_samples_degrees"] if average else None
        batch = spans_for(rng, args.normals, m, psi)
        load = [load_average()]
        measured = time_kernels(
            span_kernels(methods, m, forms=args.forms),
            batch,
            args.repeats,
            min_sample_s=args.min_sample_s,
        )
        load.append(load_average())
        loads += load
        section = "average triangle" if average and m == average["m"] else "spans"
        these = span_rows(measured, m, batch[0].shape[1], section)
        for r in these:
            r["load_average_1min"] = load
        rows += these
        if section == "average triangle":
            at_average = Run(
                measured,
                these,
                m,
                load,
                f"the sweep's paired run at m = {m} (every method, {len(lengths)} lengths in all)",
            )
        print(f"m = {m}: done (load {load[0]:.1f}-{load[1]:.1f})", flush=True)
    linear = methods.get(SPAN_BASELINE)
    model = []
    if linear is not None:
        for cpu in jaxnorm.paper.CPU_TABLES:
            for m in lengths:
                base = jaxnorm.paper.span_cost(linear, m, cpu).cycles_per_pixel
                for label, f in methods.items():
                    c = jaxnorm.paper.span_cost(f, m, cpu)
                    model.append(
                        {
                            "cpu": cpu.name,
                            "era": cpu.era,
                            "method": label,
                            "m": m,
                            "cycles_per_pixel": c.cycles_per_pixel,
                            "speedup_vs_linear": base / c.cycles_per_pixel,
                        }
                    )
    payload = {
        "experiment": "speed_sweep",
        "machine": _machine(loads),
        "gpu_available": _gpu_available(),
        "config": _config(
            args,
            f"paired: every kernel sandwiched between two samples of {SPAN_BASELINE} in the "
            "same reading in every round; speed-ups are medians over rounds of the per-round "
            "ratios",
            lengths=lengths,
        ),
        "average_triangle_m": average["m"] if average else None,
        "kernels": rows,
        "model": model,
    }
    return payload, at_average

