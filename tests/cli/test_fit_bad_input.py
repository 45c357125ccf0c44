"""Bad input at the `jaxnorm fit` front door: every failure is one line on stderr, exit 2, no
traceback; what is printed is what is measured.

Remez fits compile once per formula and degree, so the cases that reach the exchange share one
formula (`exp(z)-1`, degree 6) on different domains (domains are traced: no recompilation).
"""

import json

import numpy as np
import pytest

from jaxnorm._cli import main

SHARED = ["--function", "exp(z)-1", "--degree", "6"]


def _run(capsys, *argv):
    code = main(["fit", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def _error(capsys, *argv) -> str:
    code, out, err = _run(capsys, *argv)
    lines = err.strip().splitlines()
    assert code == 2, (out, err)
    assert len(lines) == 1 and lines[0].startswith("jaxnorm fit: error: "), err
    assert "Traceback" not in err and out == ""
    return lines[0]


def _strict_json(text: str) -> dict:
    def reject(name):
        raise AssertionError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=reject)


# Class 1: formulas nested deeper than Python's recursion limit allows a recursive parser.
@pytest.mark.parametrize(
    "function, fragment",
    [
        ("-" * 996 + "1/z", "unbounded near z"),  # the 999 signs, here with a pole
        ("1/(" + "+".join(["z"] * 330) + ")", "unbounded near z"),  # a deep left-leaning sum
        ("(" * 201 + "z" + ")" * 201, "too many nested parentheses"),
        ("sqrt(" * 130 + "z" + ")" * 130 + "+", "not valid syntax"),
        ("-" * 1001 + "z", "limit is 1000"),
    ],
)
def test_deeply_nested_formulas(capsys, function, fragment):
    message = _error(capsys, f"--function={function}", "--domain=-1,2", "--degree", "2")
    assert fragment in message


# Class 3: poles and undefined points between the samples are refused before fitting.
@pytest.mark.parametrize(
    "function, domain, where",
    [
        ("1/z", "-1,2", "near z = -"),  # the pole at 0 falls between grid points
        ("1/(z-0.3)", "0,1", "near z = 0.3 "),
        ("tan(z)", "0,2", "near z = 1.5707963"),
        ("log(abs(z-0.3))", "0,1", "near z = 0.3 "),  # a logarithmic singularity
        ("1/(z*z-2*z+1)", "0,2.1", "undefined at z = 1.0"),  # exactly infinite at a float
        ("1/(z-1)", "0,2", "not finite at z = 1.0"),  # on a sample point
        ("1/sin(3*z)", "0.5,1.5", "near z = 1.047197"),
    ],
)
def test_poles_inside_the_domain_are_refused(capsys, function, domain, where):
    message = _error(capsys, f"--function={function}", f"--domain={domain}", "--degree", "2")
    assert where in message and "choose a domain" in message


# Class 2: a Remez status other than success is one line naming the status and a way out.
def test_unconverged_remez_names_the_status_and_a_way_forward(capsys):
    message = _error(capsys, *SHARED, "--domain=0,1", "--max-steps", "1")
    assert "'nonlinear_max_steps_reached'" in message and "--max-steps 2" in message
    assert "--relative" not in message
    message = _error(capsys, *SHARED, "--domain=0,1", "--max-steps", "0")
    assert "--max-steps must be >= 1" in message


# Class 4: high degrees and ill-conditioned monomial coefficients.
def test_ill_conditioned_monomials_report_their_own_error_and_offer_chebyshev(capsys):
    code, out, _ = _run(capsys, *SHARED, "--domain=30,31", "--json")
    assert code == 0
    data = _strict_json(out)
    # The reported error is that of the printed coefficients, checked independently here by
    # evaluating them (float64 Horner, numpy) on a dense grid.
    z = np.linspace(30, 31, 400_001)
    p = np.polynomial.polynomial.polyval(z, np.array(data["coefficients"]))
    dense = np.max(np.abs(np.expm1(z) - p))
    assert data["max_abs_error"] >= 0.97 * dense
    assert data["max_abs_error"] > 1.05 * data["fit_max_error"]
    assert "ill-conditioned" in data["note"] and "--basis chebyshev" in data["note"]


def test_unrepresentable_monomials_are_refused_with_the_limit(capsys):
    message = _error(capsys, *SHARED, "--domain=40,41")
    assert "cannot represent the fit" in message and "beyond 2x" in message
    assert "--basis chebyshev" in message and "lower --degree" in message


def test_chebyshev_basis_prints_an_accurate_form(capsys):
    code, out, _ = _run(capsys, *SHARED, "--domain=40,41", "--basis", "chebyshev", "--json")
    assert code == 0
    data = _strict_json(out)
    assert data["basis"] == "chebyshev" and data["note"] is None
    z = np.linspace(40, 41, 200_001)
    q = np.polynomial.chebyshev.Chebyshev(data["chebyshev_coefficients"], domain=[40, 41])
    dense = np.max(np.abs(np.expm1(z) - q(z)))
    assert data["max_abs_error"] == pytest.approx(dense, rel=1e-6)
    # The printed form's error and the fit's own agree to the rounding of `f - p`, where f
    # reaches expm1(41) ~ 6.4e17 (an ulp of 128): XLA's compile options move them by ~10 ulps.
    noise = 32 * np.spacing(np.expm1(41.0))
    assert data["max_abs_error"] == pytest.approx(data["fit_max_error"], rel=0, abs=noise)


# Class 14: --json is strict JSON: null plus a reason instead of Infinity / NaN.
def test_json_has_no_infinity(capsys):
    code, out, _ = _run(capsys, *SHARED, "--domain=-1,1", "--json")
    assert code == 0 and "Infinity" not in out and "NaN" not in out
    data = _strict_json(out)
    assert data["max_rel_error"] is None
    assert "f vanishes" in data["null_reasons"]["max_rel_error"]
    assert data["max_abs_error"] > 0 and data["status"] == "successful"


# A negative domain in either spelling, or as a closed interval "[A,B]", is the same fit; the
# domain is echoed as the shortest decimal that is the float, and an infinite relative error
# comes with its reason.
def test_domain_spellings_echo_and_the_reason_for_inf(capsys):
    outputs = [
        _run(capsys, *SHARED, *domain, "--json")
        for domain in (["--domain", "-pi/4,0"], ["--domain=-pi/4,0"], ["--domain", "[-pi/4, 0]"])
    ]
    assert all(code == 0 for code, _, _ in outputs)
    assert outputs[0][1] == outputs[1][1] == outputs[2][1]
    code, out, _ = _run(capsys, *SHARED, "--domain", "-pi/4,0")
    assert "on [-0.7853981633974483, 0.0]" in out
    assert "max rel error    inf" in out
    assert "relative error is infinite because f vanishes at z = 0.0" in out
    code, out, _ = _run(capsys, *SHARED, "--domain", "0.1,0.7")
    assert "on [0.1, 0.7]" in out and "0.69999999999999996" not in out


def test_rounding_level_is_said_plainly_with_the_level(capsys):
    # exp(z) - 1 on [0, 1e-3] at degree 6: the minimax error (~1e-27) is far below float64's
    # rounding noise (8 eps max |f| = 1.8e-18): the polynomial is printed all the same.
    code, out, _ = _run(capsys, *SHARED, "--domain=0,1e-3", "--json")
    data = _strict_json(out)
    assert code == 0 and data["status"] == "successful" and data["at_rounding_level"]
    # 8 (eps (max |f| + sum |q_k|) + noise): exp(z) - 1 rounds to ulps of exp(z) ~ 1, not of
    # f ~ 1e-3, and the measured noise says so.
    eps = np.finfo(float).eps
    level = data["rounding_level"]
    assert 8 * eps * 0.5 <= level <= 8 * eps * 2 and data["fit_max_error"] <= level
    np.testing.assert_allclose(data["coefficients"][:3], [0.0, 1.0, 0.5], atol=1e-12)
    code, out, _ = _run(capsys, *SHARED, "--domain=0,1e-3")
    assert "note: the error" in out and "rounding level" in out and f"{level:.3g}" in out


def test_max_error_searches_the_degree_and_shows_the_table(capsys):
    code, out, err = _run(capsys, *SHARED, "--domain=0,1", "--max-error", "1e-6", "--json")
    assert code == 0, err
    data = _strict_json(out)
    # exp(z) - 1 on [0, 1]: degree 5 has 1.1e-6 (above), degree 6 has 5e-8.
    assert data["degree"] == 6 and data["fit_max_error"] <= 1e-6
    search = data["degree_search"]
    assert [row["degree"] for row in search] == list(range(7))
    assert all(row["error"] > 1e-6 for row in search[:-1])
    assert "degree search for max error 1e-06" in err and "meets" in err.splitlines()[-1]
    assert len(err.strip().splitlines()) == 2 + 7  # title, header, one row per degree
    message = _error(capsys, *SHARED, "--domain=0,1", "--max-error", "1e-30")
    assert "below what float64 can reach" in message


# Argument errors, the same convention.
@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["--function=z", "--domain", "--degree", "1"], "--domain=-1"),
        (["--function=z", "--domain=0,1", "--degree", "1.5"], "invalid int value"),
        (["--function=z", "--domain=0,1", "--degree", "2", "--basis", "hermite"], "--basis"),
        (["--function=z", "--domain=0,nan", "--degree", "2"], "name 'nan'"),
        (["--function=z", "--domain=0,1e999", "--degree", "2"], "non-finite"),
        (["--function=z", "--domain=1,1", "--degree", "2"], "a < b"),
        (["--function=z", "--domain=0,1", "--degree=-1"], "non-negative integer"),
    ],
)
def test_argument_errors(capsys, argv, fragment):
    try:
        message = _error(capsys, *argv)
    except SystemExit as exit_info:  # argparse's own errors exit from inside main
        err = capsys.readouterr().err
        assert exit_info.code == 2 and len(err.strip().splitlines()) == 1, err
        message = err
    assert fragment in message
