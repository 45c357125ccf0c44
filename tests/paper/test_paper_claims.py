"""Claim rows C1-C4: shape of every row and the live verdicts (C7-C10: test_speed_claims)."""

import pytest

import jaxnorm.paper
from jaxnorm.paper import ClaimRow, Verdict


def _table(monkeypatch, producer_names, speed_evidence):
    """The claims table restricted to some producers (C5-C6 take seconds; tested apart)."""
    from jaxnorm.paper import _claims

    kept = [(c, p) for c, p in _claims._PRODUCERS if p.__name__ in producer_names]
    monkeypatch.setattr(_claims, "_PRODUCERS", kept)
    return jaxnorm.paper.claims_table(speed_evidence=speed_evidence)


def _speed_rows(monkeypatch, path):
    return {r.id: r for r in _table(monkeypatch, {"_speed_rows"}, path).rows}


def test_live_rows_have_the_expected_verdicts(monkeypatch):
    table = _table(monkeypatch, {"_method_rows"}, None)
    rows = {r.id: r for r in table.rows}
    for row in rows.values():
        assert isinstance(row, ClaimRow) and isinstance(row.verdict, Verdict)
        assert "cores" in row.machine  # the machine computing them, described here
        assert set(row.to_dict()) == {
            "id", "statement", "paper", "measured", "verdict", "evidence", "machine"
        }
    # C1: the printed unit normal is the normal over the rounded length 9.8
    c1 = rows["C1"].measured
    assert rows["C1"].verdict is Verdict.FAILS
    assert c1["length"] == pytest.approx(96**0.5, rel=1e-12)
    assert c1["unit_normal_max_abs_error"] == pytest.approx(8 / 96**0.5 - 0.816326, rel=1e-9)
    assert rows["C2"].verdict is Verdict.HOLDS
    assert rows["C3"].verdict is Verdict.HOLDS
    assert rows["C4"].verdict is Verdict.HOLDS
    assert table.row("C9 (identity)").verdict is Verdict.HOLDS
    assert table.row("C1").to_dict()["verdict"] == "fails"
    with pytest.raises(ValueError, match="No claim"):
        table.row("C11")


def test_missing_evidence_cannot_be_decided(tmp_path, monkeypatch):
    # nothing is read from the working directory, even where a results folder lies there
    (tmp_path / "experiments" / "results").mkdir(parents=True)
    monkeypatch.chdir(tmp_path)
    rows = _speed_rows(monkeypatch, tmp_path / "empty")
    assert rows and {r.split(" ")[0] for r in rows} == {"C7", "C8", "C9", "C10"}
    for row in rows.values():
        assert row.verdict is Verdict.UNDECIDED and row.machine == "not measured"


def test_rows_are_typed():
    with pytest.raises(ValueError, match="Verdict"):
        ClaimRow("C1", "s", {}, {}, "holds", "e", "m")
    assert jaxnorm.paper.DEFAULT_SPEED_EVIDENCE.parts[-2:] == ("experiments", "results")
