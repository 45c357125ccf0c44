"""Bad input at the command line's fitting front doors, `jaxnorm fit` and `jaxnorm bounds`:
every failure is one line `jaxnorm <command>: error: ...` on stderr, exit status 2, no
traceback, nothing printed (`cli_contract.error`); what is printed is what is measured, as
strict JSON. The render front door is test_cli_render_bad_input.py's; the usage errors of every
command, and internal errors, are test_cli_convention.py's.

- `jaxnorm fit`: Remez fits compile once per formula and degree, so the cases that reach the
  exchange share one formula (`exp(z)-1`, degree 6) on different domains (domains are traced:
  no recompilation).
- `jaxnorm bounds`: large float32 ranges (class 5 of the bad-input review) are tested with the
  formats (test_cli_formats.py).
"""


import numpy as np
import pytest
from cli_contract import error, run, strict_json

# ============================================================================ jaxnorm fit
SHARED = ["--function", "exp(z)-1", "--degree", "6"]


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
def test_fit_deeply_nested_formulas(capsys, function, fragment):
    message = error(capsys, "fit", f"--function={function}", "--domain=-1,2", "--degree", "2")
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
def test_fit_poles_inside_the_domain_are_refused(capsys, function, domain, where):
    message = error(capsys, "fit", f"--function={function}", f"--domain={domain}", "--degree", "2")
    assert where in message and "choose a domain" in message


# Class 2: a Remez status other than success is one line naming the status and a way out.
def test_unconverged_remez_names_the_status_and_a_way_forward(capsys):
    message = error(capsys, "fit", *SHARED, "--domain=0,1", "--max-steps", "1")
    assert "'nonlinear_max_steps_reached'" in message and "--max-steps 2" in message
    assert "--relative" not in message
    message = error(capsys, "fit", *SHARED, "--domain=0,1", "--max-steps", "0")
    assert "--max-steps must be >= 1" in message


# Class 4: high degrees and ill-conditioned monomial coefficients.
def test_ill_conditioned_monomials_report_their_own_error_and_offer_chebyshev(capsys):
    code, out, _ = run(capsys, "fit", *SHARED, "--domain=30,31", "--json")
    assert code == 0
    data = strict_json(out)
    # The reported error is that of the printed coefficients, checked independently here by
    # evaluating them (float64 Horner, numpy) on a dense grid.
    z = np.linspace(30, 31, 400_001)
    p = np.polynomial.polynomial.polyval(z, np.array(data["coefficients"]))
    dense = np.max(np.abs(np.expm1(z) - p))
    assert data["max_abs_error"] >= 0.97 * dense
    assert data["max_abs_error"] > 1.05 * data["fit_max_error"]
    assert "ill-conditioned" in data["note"] and "--basis chebyshev" in data["note"]


def test_unrepresentable_monomials_are_refused_with_the_limit(capsys):
    # On [50, 51] the rounded coefficients are about 4.6x worse than the fit, far beyond the
    # 2x limit whatever the last bits of their rounding (on [40, 41] they are 1.8-2.4x).
    message = error(capsys, "fit", *SHARED, "--domain=50,51")
    assert "cannot represent the fit" in message and "beyond 2x" in message
    assert "--basis chebyshev" in message and "lower --degree" in message


def test_chebyshev_basis_prints_an_accurate_form(capsys):
    code, out, _ = run(capsys, "fit", *SHARED, "--domain=40,41", "--basis", "chebyshev", "--json")
    assert code == 0
    data = strict_json(out)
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
def test_fit_json_has_no_infinity(capsys):
    code, out, _ = run(capsys, "fit", *SHARED, "--domain=-1,1", "--json")
    assert code == 0 and "Infinity" not in out and "NaN" not in out
    data = strict_json(out)
    assert data["max_rel_error"] is None
    assert "f vanishes" in data["null_reasons"]["max_rel_error"]
    assert data["max_abs_error"] > 0 and data["status"] == "successful"


# A negative domain in either spelling, or as a closed interval "[A,B]", is the same fit; the
# domain is echoed as the shortest decimal that is the float, and an infinite relative error
# comes with its reason.
def test_domain_spellings_echo_and_the_reason_for_inf(capsys):
    outputs = [
        run(capsys, "fit", *SHARED, *domain, "--json")
        for domain in (["--domain", "-pi/4,0"], ["--domain=-pi/4,0"], ["--domain", "[-pi/4, 0]"])
    ]
    assert all(code == 0 for code, _, _ in outputs)
    assert outputs[0][1] == outputs[1][1] == outputs[2][1]
    code, out, _ = run(capsys, "fit", *SHARED, "--domain", "-pi/4,0")
    assert "on [-0.7853981633974483, 0.0]" in out
    assert "max rel error    inf" in out
    assert "relative error is infinite because f vanishes at z = 0.0" in out
    code, out, _ = run(capsys, "fit", *SHARED, "--domain", "0.1,0.7")
    assert "on [0.1, 0.7]" in out and "0.69999999999999996" not in out


def test_rounding_level_is_said_plainly_with_the_level(capsys):
    # exp(z) - 1 on [0, 1e-3] at degree 6: the minimax error (~1e-27) is far below float64's
    # rounding noise (8 eps max |f| = 1.8e-18): the polynomial is printed all the same.
    code, out, _ = run(capsys, "fit", *SHARED, "--domain=0,1e-3", "--json")
    data = strict_json(out)
    assert code == 0 and data["status"] == "successful" and data["at_rounding_level"]
    # 8 (eps (max |f| + sum |q_k|) + noise): exp(z) - 1 rounds to ulps of exp(z) ~ 1, not of
    # f ~ 1e-3, and the measured noise says so.
    eps = np.finfo(float).eps
    level = data["rounding_level"]
    assert 8 * eps * 0.5 <= level <= 8 * eps * 2 and data["fit_max_error"] <= level
    np.testing.assert_allclose(data["coefficients"][:3], [0.0, 1.0, 0.5], atol=1e-12)
    code, out, _ = run(capsys, "fit", *SHARED, "--domain=0,1e-3")
    assert "note: the error" in out and "rounding level" in out and f"{level:.3g}" in out


def test_max_error_searches_the_degree_and_shows_the_table(capsys):
    code, out, err = run(capsys, "fit", *SHARED, "--domain=0,1", "--max-error", "1e-6", "--json")
    assert code == 0, err
    data = strict_json(out)
    # exp(z) - 1 on [0, 1]: degree 5 has 1.1e-6 (above), degree 6 has 5e-8.
    assert data["degree"] == 6 and data["fit_max_error"] <= 1e-6
    search = data["degree_search"]
    assert [row["degree"] for row in search] == list(range(7))
    assert all(row["error"] > 1e-6 for row in search[:-1])
    assert "degree search for max error 1e-06" in err and "meets" in err.splitlines()[-1]
    assert len(err.strip().splitlines()) == 2 + 7  # title, header, one row per degree
    message = error(capsys, "fit", *SHARED, "--domain=0,1", "--max-error", "1e-30")
    assert "below what float64 can reach" in message


# Argument errors, the same convention.
@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["--function=z", "--domain", "--degree", "1"], "--domain=-1"),
        (["--function=z", "--domain=0,1", "--degree", "1.5"], "invalid int value"),
        (["--function=z", "--domain=0,1", "--degree", "2", "--basis", "hermite"], "--basis"),
        (["--function=z", "--domain=0,nan", "--degree", "2"], "'nan' is not finite"),
        (["--function=z", "--domain=0,1e999", "--degree", "2"], "non-finite"),
        (["--function=z", "--domain=1,1", "--degree", "2"], "is a single point"),
        (["--function=z", "--domain=0,1", "--degree=-1"], "non-negative integer"),
    ],
)
def test_argument_errors(capsys, argv, fragment):
    try:
        message = error(capsys, "fit", *argv)
    except SystemExit as exit_info:  # argparse's own errors exit from inside main
        err = capsys.readouterr().err
        assert exit_info.code == 2 and len(err.strip().splitlines()) == 1, err
        message = err
    assert fragment in message


# ========================================================================= jaxnorm bounds
# Class 1: deeply nested formulas parse (and here are then refused for their pole).
@pytest.mark.parametrize(
    "function, fragment",
    [
        ("-" * 994 + "1/z", "unbounded near z"),
        ("1/(" + "+".join(["z"] * 330) + ")", "unbounded near z"),
        ("(" * 250 + "z" + ")" * 250, "too many nested parentheses"),
        ("z" * 1001, "limit is 1000"),
    ],
)
def test_bounds_deeply_nested_formulas(capsys, function, fragment):
    message = error(
        capsys, "bounds", f"--function={function}", "--domain=-1,2", "--coeffs", "1,0.5"
    )
    assert fragment in message


# Class 3: a pole between the samples makes every error bound meaningless: refused.
@pytest.mark.parametrize(
    "function, domain, where",
    [
        ("1/z", "-1,2", "near z = -"),
        ("1/(z-0.3)", "0,1", "near z = 0.3 "),
        ("tan(z)", "1,2", "near z = 1.5707963"),
        ("1/cos(z)", "0,3", "near z = 1.5707963"),
        ("log(abs(z-0.3))", "0,1", "near z = 0.3 "),
    ],
)
def test_bounds_poles_inside_the_domain_are_refused(capsys, function, domain, where):
    message = error(
        capsys, "bounds", f"--function={function}", f"--domain={domain}", "--coeffs", "1,2"
    )
    assert where in message and "choose a domain that excludes it" in message


# Class 14: strict JSON, null plus a reason where the relative error is infinite.
def test_bounds_json_has_no_infinity(capsys):
    code, out, _ = run(
        capsys, "bounds", "--function=z-1", "--domain=0.999,1.001", "--coeffs=-1,1.0001", "--json"
    )
    assert code == 0
    data = strict_json(out)
    assert data["max_rel_error"] is None and data["certified_rel_upper"] is None
    reasons = data["null_reasons"]
    assert "f vanishes" in reasons["max_rel_error"]
    assert "f may vanish" in reasons["certified_rel_upper"]
    assert all(isinstance(v, str) and v for v in reasons.values())
    assert data["max_abs_error"] > 0 and data["certified_abs_upper"] >= data["max_abs_error"]


@pytest.mark.parametrize(
    "coeffs, fragment",
    [
        ("1,,2", "--coeffs"),
        ("1,nan", "'nan' is not finite"),
        ("1,1e999", "non-finite"),
        ("1,z", "must be a constant"),
        ("1,(2", "not valid syntax"),
    ],
)
def test_bad_coefficients(capsys, coeffs, fragment):
    message = error(capsys, "bounds", "--function=z", "--domain=1,2", "--coeffs", coeffs)
    assert fragment in message


@pytest.mark.parametrize(
    "domain, fragment",
    [
        ("2,1", "A < B"),
        ("1,1", "is a single point"),
        ("0", "'A,B'"),
        ("0,inf", "'inf' is not finite"),
        ("0,1e400", "non-finite"),
    ],
)
def test_bad_domains(capsys, domain, fragment):
    message = error(capsys, "bounds", "--function=z", f"--domain={domain}", "--coeffs", "1,2")
    assert fragment in message
    # Neither a hint that cannot help (swapping equal ends) nor a spelling suggestion for a
    # word that is spelled right ('inf' is no misspelt 'sin').
    assert "swap" not in message or domain == "2,1"
    assert "Did you mean" not in message
