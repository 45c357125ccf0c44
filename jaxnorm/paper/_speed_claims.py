"""Claim rows C7-C10 (speed) from the evidence `experiments/speed_claims.py` writes.

Each speed claim is read three ways, all in the evidence file of that claim
(`speed_c7.json` ... `speed_c10.json`, one command each: `python experiments/speed_claims.py
C7`), each figure a `SpeedFigure` of a registered `SpeedComparison` (`_speed_registry`):

- **compute-bound** (the verdict's reading): the normals consumed in registers by the diffuse
  term and summed per span, never stored, per-span set-up included; timed in one paired run
  (every kernel sandwiched between two samples of its baseline, every round), the speed-up
  being the median of the per-round ratios, with its quartiles; the memory-bound figure (every
  normal stored) is shown beside it;
- **inside the renderer**: the normal stage alone within the deferred pipeline (when the
  renderer has stages) and the whole frame, with the share of frame time the stage takes;
- **the cost model** (`jaxnorm.paper.span_cost`): the prediction for the paper's hardware
  (Pentium 4, Core 2) and today's (AVX2, AVX-512).

Verdict: "holds" when the compute-bound speed-up measured here reaches 90 % of the paper's
figure (timing noise on a shared machine is about 10 %), else "fails"; "cannot be decided"
without evidence (a smoke run is not evidence), or where the evidence's figure measured another
comparison than the registry's (`jaxnorm.paper.SPEED_COMPARISONS`), or a number has no finite
value (written as null). The row also says, by the same rule, whether
the cost model predicts the claim held on the paper's hardware. Every figure carries the
machine it was measured on.
"""

import dataclasses
import json
import math
import os
import pathlib

from ._speed_registry import (
    C10_STATEMENT,
    SPAN_BASELINE,
    SPEED_CLAIMS,
    SPEED_ROWS,
    SpeedComparison,
    SpeedFigure,
    default_speed_evidence,
    evidence_file,
    speed_comparisons,
)

SPEED_SCRIPT = "experiments/speed_claims.py"
TOLERANCE = 0.9  # a speed claim holds when measured >= 0.9 x the paper's figure


def _row(id, statement, paper, measured, verdict, evidence):
    return {
        "id": id,
        "statement": statement,
        "paper": paper,
        "measured": measured,
        "verdict": verdict,
        "evidence": evidence,
    }


def judge(speedup: float | None, paper: float) -> str:
    """ "holds" / "fails" / "cannot be decided" for a measured or predicted speed-up."""
    if speedup is None or not math.isfinite(speedup):
        return "cannot be decided"
    return "holds" if speedup >= TOLERANCE * paper else "fails"


class Evidence:
    """One claim's evidence file: its JSON `data`, its `path`, the figures read from it by
    comparison key, and `problems` (key -> why that figure cannot be read)."""

    def __init__(self, data: dict, path: str):
        self.data, self.path = data, path
        self.figures: dict[str, SpeedFigure] = {}
        self.problems: dict[str, str] = {}
        figures = data.get("figures", [])
        if not isinstance(figures, list):
            self.problems[""] = f"`figures` of {path} is not a list"
            figures = []
        for i, raw in enumerate(figures):
            key = raw.get("key") if isinstance(raw, dict) else None
            try:
                if not isinstance(raw, dict):
                    raise ValueError(f"it is {type(raw).__name__}, not an object")
                self.figures[key] = SpeedFigure.from_dict(raw)
            except ValueError as e:
                self.problems[str(key)] = f"figure {i} ({key!r}) of {path} cannot be read: {e}"


def _reject_constant(name: str):
    raise ValueError(f"non-standard JSON constant {name}")


def load_evidence(results_dir: str | os.PathLike | None = None) -> dict[str, Evidence | str]:
    """`{claim: Evidence}` for every `speed_c*.json` in `results_dir` (default
    `default_speed_evidence()`) that is not a smoke run; a file that is not strict JSON maps
    to the sentence saying so."""
    directory = pathlib.Path(results_dir) if results_dir is not None else default_speed_evidence()
    out: dict[str, Evidence | str] = {}
    for claim in SPEED_CLAIMS:
        path = directory / evidence_file(claim)
        if not path.is_file():
            continue
        try:
            data = json.loads(path.read_text(), parse_constant=_reject_constant)
        except ValueError as e:  # json.JSONDecodeError is a ValueError
            out[claim] = f"{path} is not strict JSON ({e})"
            continue
        if not isinstance(data, dict):
            out[claim] = f"{path} holds {type(data).__name__}, not an evidence object"
            continue
        if data.get("config", {}).get("smoke"):
            continue
        out[claim] = Evidence(data, str(path))
    return out


def hardware(data: dict) -> str:
    """The machine of an evidence file, in words."""
    m = data.get("machine")
    if not isinstance(m, dict):
        return "machine not recorded"
    load = m.get("load_average_1min")
    load_text = ""
    if isinstance(load, list) and len(load) == 2 and None not in load:
        load_text = f"; 1-min load average {load[0]:.1f}-{load[1]:.1f}"
    device = "GPU" if data.get("gpu_available") else "CPU only, no GPU"
    return (
        f"{m.get('cpu')} ({m.get('cores')} cores, {device}, backend {m.get('backend')}, "
        f"jax {m.get('jax')}){load_text}"
    )


def _x(value: float | None) -> str:
    return "no finite value" if value is None else f"{value:.2f}x"


def _figure_reading(figure: SpeedFigure, paper: float, definition: str, machine: str) -> dict:
    then, now = figure.model_speedups("then"), figure.model_speedups("now")
    renderer = figure.renderer or {}
    compute = figure.compute_bound_speedup
    worst_then = None if not then or None in then.values() else min(then.values())
    quartiles = figure.compute_bound_quartiles
    spread = ""
    if quartiles and None not in quartiles:
        spread = f", quartiles {quartiles[0]:.2f}-{quartiles[1]:.2f}"
    memory = _x(figure.memory_bound_speedup)
    parts = [f"compute-bound {_x(compute)}{spread} (memory-bound {memory})"]
    if renderer.get("normal_stage_speedup") is not None:
        share = renderer.get("normal_stage_share_of_frame")
        share_text = "" if share is None else f", {100 * share:.0f} % of the frame"
        parts.append(f"renderer normal stage {_x(renderer['normal_stage_speedup'])}{share_text}")
    if "frame_speedup" in renderer:
        parts.append(f"frame {_x(renderer['frame_speedup'])}")
    if then:
        parts.append("model then " + ", ".join(map(_x, then.values())))
    if now:
        parts.append("now " + ", ".join(map(_x, now.values())))
    return {
        "summary": f"{'; '.join(parts)} vs {paper}x claimed ({definition}); {machine}",
        "compute_bound_speedup": compute,
        "compute_bound_quartiles": list(quartiles) if quartiles else None,
        "memory_bound_speedup": figure.memory_bound_speedup,
        "normal_stage_speedup": renderer.get("normal_stage_speedup"),
        "normal_stage_share_of_frame": renderer.get("normal_stage_share_of_frame"),
        "frame_speedup": renderer.get("frame_speedup"),
        "model_then": then,
        "model_now": now,
        "would_hold_on_the_papers_hardware": judge(worst_then, paper),
        "definition": definition,
        "span_length": figure.m,
        "hardware": machine,
    }


def _undecided(id: str, statement: str, paper: str, reason: str, evidence: str) -> dict:
    return _row(id, statement, paper, reason, "cannot be decided", evidence)


def _no_evidence(claim: str) -> str:
    return (
        f"no speed evidence for {claim}: run `python {SPEED_SCRIPT} {claim}` to write "
        f"{evidence_file(claim)}, and judge it with `jaxnorm claims --speed-evidence DIR`"
    )


def _figure_problem(evidence: "Evidence | str | None", comparison: SpeedComparison) -> str | None:
    """Why the figure of `comparison` cannot be judged (no evidence, unreadable, missing, or
    measuring another comparison than the registry's), or None when it can."""
    key = comparison.key
    if evidence is None:
        return _no_evidence(comparison.claim)
    if isinstance(evidence, str):
        return evidence
    if key in evidence.problems:
        return evidence.problems[key]
    if key not in evidence.figures:
        return f"comparison {key!r} missing from {evidence.path}"
    measured = evidence.figures[key].comparison
    if dataclasses.replace(measured, name=comparison.name) != comparison:
        return (
            f"{evidence.path} measured {measured.slow!r} vs {measured.fast!r} "
            f"({measured.geometry}, paper {measured.paper}x, claim {measured.claim}) for "
            f"{key!r}, but the comparison is {comparison.slow!r} vs {comparison.fast!r} "
            f"({comparison.geometry}, paper {comparison.paper}x, claim {comparison.claim}); "
            f"re-run `python {SPEED_SCRIPT} {comparison.claim}`"
        )
    return None


def speed_claim_rows(results_dir: str | os.PathLike | None = None) -> list[dict]:
    """Rows C7-C10 from the evidence in `results_dir` (see `load_evidence`)."""
    evidence = load_evidence(results_dir)
    rows = []
    for spec in SPEED_ROWS:
        comparison = spec.comparison
        paper, claim = comparison.paper, comparison.claim
        found = evidence.get(claim)
        where = getattr(found, "path", SPEED_SCRIPT)
        problem = _figure_problem(found, comparison)
        if problem is not None:
            rows.append(_undecided(spec.id, spec.statement, f"{paper}x", problem, where))
            continue
        figures = found.figures
        measured = _figure_reading(
            figures[spec.key], paper, spec.definition, hardware(found.data)
        )
        measured["other comparisons"] = {
            k: {
                "compute_bound_speedup": f.compute_bound_speedup,
                "memory_bound_speedup": f.memory_bound_speedup,
            }
            for k, f in figures.items()
            if k != spec.key
        }
        rows.append(
            _row(
                spec.id,
                spec.statement,
                f"{paper}x",
                measured,
                judge(measured["compute_bound_speedup"], paper),
                f"{found.path} ({SPEED_SCRIPT} {claim})",
            )
        )
    rows.append(_c10(evidence.get("C10")))
    return rows


def _c10(found: "Evidence | str | None") -> dict:
    comparisons = speed_comparisons("C10")
    if found is None or isinstance(found, str):
        reason = _no_evidence("C10") if found is None else found
        return _undecided("C10", C10_STATEMENT, "1.7-2.8x", reason, SPEED_SCRIPT)
    machine = hardware(found.data)
    problems = {c.key: _figure_problem(found, c) for c in comparisons}
    readings = {
        c.fast: _figure_reading(
            found.figures[c.key], c.paper, f"t({SPAN_BASELINE}) / t({c.fast}), average-triangle "
            "spans", machine
        )
        for c in comparisons
        if problems[c.key] is None
    }
    evidence = f"{found.path} ({SPEED_SCRIPT} C10)"
    if not readings:
        reason = "; ".join(problems.values())
        return _undecided("C10", C10_STATEMENT, "1.7-2.8x", reason, evidence)
    paper = min(c.paper for c in comparisons)
    compute = {k: r["compute_bound_speedup"] for k, r in readings.items()}
    then = {
        k: min(r["model_then"].values())
        for k, r in readings.items()
        if r["model_then"] and None not in r["model_then"].values()
    }
    if None in compute.values():
        verdict = "cannot be decided"
    else:
        verdict = "holds" if min(compute.values()) >= TOLERANCE * paper else "fails"
    held_then = bool(then) and min(then.values()) >= TOLERANCE * paper
    frames = {k: r["frame_speedup"] for k, r in readings.items() if r["frame_speedup"] is not None}
    summary = (
        "compute-bound "
        + ", ".join(f"{k} {_x(v)}" for k, v in compute.items())
        + "; frame "
        + ", ".join(f"{k} {_x(v)}" for k, v in frames.items())
        + "; model then "
        + ", ".join(f"{k} {_x(v)}" for k, v in then.items())
        + f" vs the claimed 1.7-2.8x; {machine}"
    )
    missing = [p for p in problems.values() if p is not None]
    if missing:
        summary += "; not judged: " + "; ".join(missing)
    return _row(
        "C10",
        C10_STATEMENT,
        "1.7-2.8x",
        {
            "summary": summary,
            "methods": readings,
            "would_hold_on_the_papers_hardware": "holds" if held_then else "fails",
            "rule": f"holds if every best method reaches {TOLERANCE} x {paper}",
            "hardware": machine,
        },
        verdict,
        evidence,
    )
