"""Speed claim rows C7-C10 on synthetic evidence (no timing in tests): the verdict rule, the
three readings and the cost model in every row, missing, smoke, malformed and non-finite
evidence, and the contract between the writer and the reader (`jaxnorm.paper`'s registry of
comparisons and `SpeedFigure`)."""

import dataclasses
import json

import pytest

import fitting
import jaxnorm.paper
from jaxnorm.paper import (
    SPEED_COMPARISONS,
    SPEED_ROWS,
    SpeedComparison,
    SpeedFigure,
    speed_comparisons,
    speed_methods,
)
from jaxnorm.paper._speed_claims import speed_claim_rows

ERAS = {"Intel Pentium 4": "then", "Intel Core 2": "then", "Skylake": "now", "Skylake-X": "now"}


def _figure(comparison, compute, *, then=(2.0, 2.2), now=(1.1, 1.2), renderer=True):
    model = {cpu: {"era": era, "speedup": v} for (cpu, era), v in zip(ERAS.items(), then + now)}
    frames = {"frame_speedup": 0.95, "normal_stage_speedup": 1.3,
              "normal_stage_share_of_frame": 0.2}
    return SpeedFigure(comparison, 10, compute, (0.9 * compute, 1.1 * compute), 0.8, (0.7, 0.9),
                       model, frames if renderer else None, {"rounds": 31})


def _write(tmp_path, claim, figures, *, smoke=False):
    data = {
        "claim": claim,
        "config": {"smoke": smoke},
        "machine": {"cpu": "Test CPU 9000", "cores": 2, "backend": "cpu", "jax": "0.0",
                    "load_average_1min": [3.0, 4.0]},
        "gpu_available": False,
        "figures": [f.to_dict() for f in figures],
    }
    # written as the experiments write it: strict JSON, non-finite numbers as null
    (tmp_path / f"speed_{claim.lower()}.json").write_text(fitting.to_json(data))


def _all_claims(tmp_path, compute):
    for claim in ("C7", "C8", "C9", "C10"):
        figures = [_figure(c, compute.get((claim, c.key), 3.0)) for c in speed_comparisons(claim)]
        _write(tmp_path, claim, figures)


def _rows(tmp_path):
    return {r["id"]: r for r in speed_claim_rows(tmp_path)}


def test_verdicts_follow_the_compute_bound_reading(tmp_path):
    _all_claims(tmp_path, {("C7", "chain_exact_vs_eq9"): 2.3,
                           ("C8", "midpoint_classic_vs_eq11_eq9"): 2.2,
                           ("C10", "average_linear_vs_dichotomy_eq9"): 1.4})
    rows = _rows(tmp_path)
    assert set(rows) == {r.id for r in SPEED_ROWS} | {"C10"}
    assert rows["C7"]["verdict"] == "holds"  # 2.3 >= 0.9 x 2.5
    assert rows["C8 (midpoint)"]["verdict"] == "fails"  # 2.2 < 0.9 x 2.5
    assert rows["C7 (vs classic normalization)"]["verdict"] == "holds"  # C7's own figure: 3.0
    assert rows["C10"]["verdict"] == "fails"  # C10's dichotomy[eq9] 1.4 < 0.9 x 1.7
    measured = rows["C7"]["measured"]
    assert measured["compute_bound_speedup"] == 2.3 and measured["memory_bound_speedup"] == 0.8
    assert measured["normal_stage_speedup"] == 1.3 and measured["frame_speedup"] == 0.95
    assert measured["model_then"] == {"Intel Pentium 4": 2.0, "Intel Core 2": 2.2}
    assert measured["model_now"] == {"Skylake": 1.1, "Skylake-X": 1.2}
    assert measured["would_hold_on_the_papers_hardware"] == "fails"  # 2.0 < 0.9 x 2.5
    for row in rows.values():
        assert "Test CPU 9000" in row["measured"]["summary"]
        assert "no GPU" in row["measured"]["hardware"]


def test_missing_comparisons_and_files_cannot_be_decided(tmp_path):
    other = dataclasses.replace(speed_comparisons("C9")[0], key="something else")
    _write(tmp_path, "C9", [_figure(other, 5.0)])
    rows = _rows(tmp_path)
    assert rows["C9 (speed)"]["verdict"] == "cannot be decided"
    assert "missing" in rows["C9 (speed)"]["measured"]
    for id in ("C7", "C8 (midpoint)", "C10"):
        assert rows[id]["verdict"] == "cannot be decided"
        assert "speed_claims.py" in rows[id]["measured"]
        assert "--speed-evidence" in rows[id]["measured"]


def test_smoke_evidence_is_not_evidence(tmp_path):
    _write(tmp_path, "C9", [_figure(speed_comparisons("C9")[0], 9.0)], smoke=True)
    assert _rows(tmp_path)["C9 (speed)"]["verdict"] == "cannot be decided"


def test_a_figure_of_another_comparison_is_not_evidence(tmp_path):
    # the same key, but other methods or another paper figure than the registry's
    c9 = speed_comparisons("C9")[0]
    _write(tmp_path, "C9", [_figure(dataclasses.replace(c9, fast="spherical"), 9.0)])
    row = _rows(tmp_path)["C9 (speed)"]
    assert row["verdict"] == "cannot be decided"
    assert "'spherical_recurrence'" in row["measured"] and "re-run" in row["measured"]
    _write(tmp_path, "C9", [_figure(dataclasses.replace(c9, paper=1.1), 9.0)])
    assert _rows(tmp_path)["C9 (speed)"]["verdict"] == "cannot be decided"


def test_non_finite_speedups_are_null_and_cannot_be_decided(tmp_path):
    c9 = speed_comparisons("C9")[0]
    _write(tmp_path, "C9", [_figure(c9, float("inf"))])
    text = (tmp_path / "speed_c9.json").read_text()
    data = json.loads(text, parse_constant=lambda name: pytest.fail(f"non-strict {name}"))
    assert data["figures"][0]["compute_bound_speedup"] is None
    assert data["null_reasons"]["figures[0].compute_bound_speedup"] == "+infinity"
    row = _rows(tmp_path)["C9 (speed)"]
    assert row["verdict"] == "cannot be decided"
    assert row["measured"]["compute_bound_speedup"] is None
    assert "compute-bound no finite value" in row["measured"]["summary"]


@pytest.mark.parametrize(
    "text, fragment",
    [
        ('{"figures": [{"key": "x"', "not strict JSON"),
        ('{"config": {}, "figures": [], "x": Infinity}', "not strict JSON"),
        ("[1, 2]", "not an evidence object"),
    ],
)
def test_unreadable_files_cannot_be_decided(tmp_path, text, fragment):
    (tmp_path / "speed_c9.json").write_text(text)
    row = _rows(tmp_path)["C9 (speed)"]
    assert row["verdict"] == "cannot be decided" and fragment in row["measured"]


def test_malformed_figures_name_their_field(tmp_path):
    figure = _figure(speed_comparisons("C9")[0], 2.0).to_dict()
    figure["compute_bound_speedup"] = "inf"  # a string, as an older writer spelled it
    (tmp_path / "speed_c9.json").write_text(json.dumps({"config": {}, "figures": [figure]}))
    row = _rows(tmp_path)["C9 (speed)"]
    assert row["verdict"] == "cannot be decided"
    assert "compute_bound_speedup" in row["measured"] and "'inf'" in row["measured"]


def test_figures_round_trip_through_their_dicts():
    for c in SPEED_COMPARISONS:
        figure = _figure(c, 1.5)
        assert SpeedFigure.from_dict(figure.to_dict()) == figure
        assert SpeedComparison.from_dict(c.to_dict()) == c
    with pytest.raises(ValueError, match="geometry"):
        dataclasses.replace(SPEED_COMPARISONS[0], geometry="line")
    with pytest.raises(ValueError, match="no `model`"):
        d = _figure(SPEED_COMPARISONS[0], 1.5).to_dict()
        del d["model"]
        SpeedFigure.from_dict(d)


def test_registry_names_real_methods_once_per_claim():
    # every label the registry compares is a method the writer times, the spans' baseline
    # under its own label; keys are unique within a claim; every row names a comparison
    for c in SPEED_COMPARISONS:
        methods = speed_methods(c.geometry)
        assert c.slow in methods and c.fast in methods, c
    spans = speed_methods("span")
    assert spans[jaxnorm.paper.SPAN_BASELINE].label == jaxnorm.paper.SPAN_BASELINE
    assert all(label == m.label for label, m in spans.items())
    for claim in ("C7", "C8", "C9", "C10"):
        keys = [c.key for c in speed_comparisons(claim)]
        assert len(keys) == len(set(keys)) and keys
    assert all(row.comparison.claim == row.claim for row in SPEED_ROWS)


def test_the_cost_model_reading_of_a_comparison():
    # eq. 11's midpoint with eq. 9 costs fewer cycles than normalize(Nl + Nr) on every table,
    # and a comparison of a method with itself predicts exactly 1
    midpoint = next(c for c in SPEED_COMPARISONS if c.key == "midpoint_classic_vs_eq11_eq9")
    predicted = midpoint.predicted(1)
    assert {v["era"] for v in predicted.values()} == {"then", "now"}
    assert all(v["speedup"] > 1 for v in predicted.values())
    same = dataclasses.replace(speed_comparisons("C9")[0], slow="spherical", fast="spherical")
    assert all(v["speedup"] == 1 for v in same.predicted(10).values())


def test_the_shipped_evidence_judges_every_speed_claim():
    # the default evidence (a checkout's experiments/results, or the wheel's copy of it) is
    # full evidence of the registry's comparisons: no speed row is left undecided
    rows = speed_claim_rows()
    assert len(rows) == len(SPEED_ROWS) + 1
    for row in rows:
        assert row["verdict"] in ("holds", "fails"), (row["id"], row["measured"])
