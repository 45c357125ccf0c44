"""`jaxnorm fit`, `jaxnorm bounds`, `jaxnorm claims` (the aggregator) from the command line."""

import json
import math

import numpy as np
import pytest
from cli_contract import run

import fitting
import jaxnorm.paper._claims as claims


def test_fit_json(capsys):
    code, out, _ = run(
        capsys,
        "fit",
        "--function",
        "1/sqrt(2+z)",
        "--domain",
        "sqrt(2),2",
        "--degree",
        "2",
        "--json",
    )
    assert code == 0
    data = json.loads(out)
    assert {"coefficients", "max_abs_error", "max_rel_error", "extrema", "iterations"} <= set(data)
    reference = fitting.remez(fitting.Expr("1/sqrt(2+z)"), math.sqrt(2), 2.0, 2)
    np.testing.assert_allclose(data["coefficients"], reference.coefficients, rtol=1e-14)
    assert data["max_abs_error"] == pytest.approx(float(reference.max_error), rel=1e-12)
    assert len(data["extrema"]) == 4 and data["iterations"] >= 1


def test_fit_table_and_relative(capsys):
    code, out, _ = run(
        capsys,
        "fit",
        "--function",
        "1/sqrt(2+z)",
        "--domain",
        "sqrt(2),2",
        "--degree",
        "1",
        "--relative",
    )
    assert code == 0 and "relative error" in out and "c1" in out


def test_bounds_json(capsys):
    code, out, _ = run(
        capsys,
        "bounds",
        "--function",
        "1/sqrt(2+z)",
        "--domain",
        "sqrt(2),2",
        "--coeffs",
        "0.64,-0.07",
        "--json",
    )
    assert code == 0
    data = json.loads(out)
    for key in ("max_abs_error", "max_rel_error", "certified_abs_upper", "float32_max_abs_error"):
        assert math.isfinite(data[key])
    assert data["max_abs_error"] <= data["certified_abs_upper"]
    # Independent check: a dense numpy sample of the same error.
    z = np.linspace(math.sqrt(2), 2, 100001)
    dense = np.max(np.abs(1 / np.sqrt(2 + z) - (0.64 - 0.07 * z)))
    assert data["max_abs_error"] == pytest.approx(dense, rel=1e-8)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["fit", "--function", "1/sqrt(2+z)", "--domain=-3,0", "--degree", "2"], "not finite"),
        (["fit", "--function", "1/sqrt(2+z)", "--domain", "2,1", "--degree", "2"], "A < B"),
        (["fit", "--function", "open('x')", "--domain", "0,1", "--degree", "2"], "not allowed"),
        (["fit", "--function", "z", "--domain", "0,1,2", "--degree", "2"], "A,B"),
        (["fit", "--function", "sqr(z)", "--domain", "0,1", "--degree", "2"], "mean 'sqrt'"),
        (["fit", "--function", "log(z)", "--domain", "-1,1", "--degree", "2"], "z in [-1.0, 0.0]"),
        (["fit", "--function", "z", "--domain", "(0,1)", "--degree", "2"], "closed interval"),
        (["bounds", "--function", "z", "--domain", "0,1", "--coeffs", "1,,2"], "--coeffs"),
    ],
)
def test_cli_errors(capsys, argv, message):
    code, _, err = run(capsys, *argv)
    assert code == 2 and message in err


def test_claims_aggregator_validates_sorts_and_selects(monkeypatch):
    from jaxnorm.paper import ClaimRow, Verdict

    def row(id):
        return ClaimRow(id, "s", {}, {}, Verdict.HOLDS, "e", "m")

    def rows(*, speed_evidence, fine):
        del speed_evidence, fine
        return [row("C10"), row("C2"), row("C9 (speed)")], {"extra": 1}

    def never(*, speed_evidence, fine):
        raise AssertionError("a producer of unselected claims ran")

    monkeypatch.setattr(claims, "_PRODUCERS", [(("C2", "C9", "C10"), rows), (("C5",), never)])
    table = claims.claims_table(claims=["C9", "C10"])
    assert [r.id for r in table.rows] == ["C9 (speed)", "C10"]
    assert table.recovered_domain == {"extra": 1}
    with pytest.raises(ValueError, match="C11"):
        claims.claims_table(claims=["C11"])

    def bad(*, speed_evidence, fine):
        del speed_evidence, fine
        return [dict(id="C1", verdict="holds")], None

    monkeypatch.setattr(claims, "_PRODUCERS", [(("C1",), bad)])
    with pytest.raises(ValueError, match="ClaimRow"):
        claims.claims_table()


def test_claims_judges_a_users_own_speed_evidence(capsys, tmp_path):
    # `--speed-evidence DIR`: the rows read DIR, not the shipped evidence
    (tmp_path / "speed_c9.json").write_text('{"config": {}, "figures": []}')
    code, out, _ = run(capsys, "claims", "C10", "--json", "--speed-evidence", str(tmp_path))
    assert code == 0
    (row,) = json.loads(out)["rows"]
    assert row["id"] == "C10" and row["verdict"] == "cannot be decided"
    assert "--speed-evidence" in row["measured"]
    code, _, err = run(capsys, "claims", "C11")
    assert code == 2 and "jaxnorm claims: error: Unknown claims ['C11']" in err


def test_judge_uses_printed_precision():
    from jaxnorm.paper import judge

    assert judge(2.016e-5, 2e-5, "2e-5")["at_printed_precision"] == "holds"
    assert judge(2.016e-5, 2e-5, "2e-5")["strict"] == "fails"
    assert judge(6.1e-4, 5e-4, "0.0005")["at_printed_precision"] == "fails"
    assert judge(1.175e-3, 1.2e-3, "0.12 %")["at_printed_precision"] == "holds"
    assert judge(1.26e-3, 1.2e-3, "0.12 %")["at_printed_precision"] == "fails"


def test_fit_formula_language_and_removable_singularity(capsys):
    # Another variable name, an alias and `^`: the same fit as the Python API's.
    code, out, _ = run(
        capsys, "fit", "--function", "arcsin(x)^2", "--domain=-1/2,1/2", "--degree", "6", "--json"
    )
    assert code == 0
    data = json.loads(out)
    reference = fitting.remez("asin(z)**2", -0.5, 0.5, 6)
    np.testing.assert_allclose(data["coefficients"], reference.coefficients, rtol=1e-12)
    assert data["notes"] == []
    # sin(z)/z on [0, 1]: 0/0 at 0, evaluated by its limit, with a note (JSON and text).
    code, out, _ = run(capsys, "fit", "--function", "sin(z)/z", "--domain", "0,1", "--degree", "6")
    assert code == 0 and "removable singularity" in out and "by its limit 1\n" in out
    code, out, _ = run(
        capsys, "bounds", "--function", "sin(z)/z", "--domain", "0,1", "--coeffs", "1,0,-0.1666"
    )
    assert code == 0 and "removable singularity" in out


# Odd coefficients for sin on [0, 1]: the relative error's limit at 0 is |1 - c1| = 1e-6.
ODD = [0.0, 1 + 1e-6, 0.0, -1 / 6 - 1e-6, 0.0, 1 / 120, 0.0, -1 / 5040, 0.0, 1 / 362880]


def test_bounds_command_reports_the_limit(capsys):
    coeffs = ",".join(repr(c) for c in ODD)
    code, out, _ = run(
        capsys, "bounds", "--function", "sin(z)", "--domain", "0,1", "--coeffs", coeffs, "--json"
    )
    assert code == 0
    data = json.loads(out)
    limit = abs(1 - ODD[1])
    assert data["max_rel_error"] == pytest.approx(limit, rel=1e-6)
    assert limit <= data["certified_rel_upper"] <= 1.001 * limit


def test_fit_beyond_float64_is_a_one_line_refusal(capsys):
    code, _, err = run(
        capsys, "fit", "--function", "exp(z)", "--domain", "0,100", "--degree", "8", "--relative"
    )
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "worse_than_zero" in err and "error of p = 0" in err and "shorter --domain" in err


def test_fit_rational_json_and_refusal(capsys):
    code, out, _ = run(
        capsys, "fit", "--function", "exp(z)", "--domain=-1,1", "--rational", "2,2", "--json"
    )
    assert code == 0
    data = json.loads(out)
    reference = fitting.rational_minimax("exp(z)", -1.0, 1.0, 2, 2)
    np.testing.assert_allclose(data["numerator"], reference.numerator, rtol=1e-12)
    np.testing.assert_allclose(data["denominator"], reference.denominator, rtol=1e-12)
    assert data["status"] == "successful" and len(data["extrema"]) == 6
    plain, fused = data["shader"]["plain"], data["shader"]["fma"]
    assert plain["glsl"].count("/") == 1 and plain["operations"]["divisions"] == 1
    assert "fma(" in fused["glsl"] and fused["operations"]["fmas"] == 4
    assert plain["max_abs_error"] >= data["max_error"]
    code, _, err = run(
        capsys, "fit", "--function", "abs(z)", "--domain=-1,1", "--rational", "8,8"
    )
    assert code == 2 and "try another type" in err and len(err.strip().splitlines()) == 1
    code, _, err = run(
        capsys, "fit", "--function", "exp(z)", "--domain=-1,1", "--rational", "2"
    )
    assert code == 2 and "'M,N'" in err
