"""Bad input at the `fitting` API front door: clear `ValueError`s, never a silent wrong answer.

Remez fits compile once per function and degree; the fits here share `exp(z)-1` at degree 6 with
the command-line tests, apart from a plain callable (class 3) and the oscillating function that
class 15 needs.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import fitting
from fitting._interval import Interval


# Class 1: formula nesting is limited by the formula's length only.
@pytest.mark.parametrize(
    "text, z, expected",
    [
        ("-" * 999 + "z", 2.0, -2.0),
        ("-" * 998 + "z", 2.0, 2.0),
        ("+".join(["z"] * 500), 1.5, 750.0),
        ("sqrt(" * 140 + "z" + ")" * 140, 1.0, 1.0),
        ("(" * 199 + "z+1" + ")" * 199, 1.0, 2.0),
        ("-2**" * 249 + "2", 0.0, None),
        ("z**-2", -2.0, 0.25),
    ],
)
def test_deep_formulas_evaluate_in_jax_intervals_and_gradients(text, z, expected):
    f = fitting.Expr(text)
    value = float(f(jnp.float64(z)))
    if expected is not None:
        assert value == pytest.approx(expected, rel=1e-15)
    assert np.isfinite(float(jax.grad(f)(jnp.float64(z))))
    enclosure = f.enclose(Interval(np.array([z]), np.array([z])))
    assert enclosure.lo[0] <= value <= enclosure.hi[0]
    assert fitting.parse_constant(text.replace("z", "1")) == pytest.approx(float(f(1.0)))


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("(" * 201 + "z" + ")" * 201, "too many nested parentheses"),
        ("-" * 1000 + "z", "limit is 1000"),
        ("-" * 990 + "z**-65", "power -65"),
        ("sqrt(" * 150 + "z" + ")" * 149, "not valid syntax"),
    ],
)
def test_formulas_beyond_the_limits_are_clear_errors(text, fragment):
    with pytest.raises(ValueError, match=fragment):
        fitting.Expr(text)


# Class 2: a failed exchange raises ValueError naming the status; throw=False returns it.
def test_failed_exchange_names_status_and_advice():
    f = fitting.Expr("exp(z)-1")
    with pytest.raises(eqx.EquinoxRuntimeError, match="did not level the error.*raise max_steps"):
        fitting.remez(f, 0.0, 1.0, 6, max_steps=1)
    fit = fitting.remez(f, 0.0, 1.0, 6, max_steps=1, throw=False)
    assert fit.status == "nonlinear_max_steps_reached"
    assert "after 1 iterations" in fit.status_message
    good = fitting.remez(f, 0.0, 1.0, 6, max_steps=64)
    assert good.status == "successful" and good.status_message == ""
    for bad in (0, -3, 2.5, True):
        with pytest.raises(ValueError, match="max_steps"):
            fitting.remez(f, 0.0, 1.0, 6, max_steps=bad)


# Class 3: poles and undefined points between the samples.
@pytest.mark.parametrize(
    "text, a, b, near",
    [
        ("1/z", -1.0, 2.0, 0.0),
        ("1/(z-0.3)", 0.0, 1.0, 0.3),
        ("tan(z)", 0.0, 2.0, np.pi / 2),
        ("log(abs(z-0.3))", 0.0, 1.0, 0.3),
        ("abs(z-0.3)**-0.05", 0.0, 1.0, 0.3),
        ("1/sin(z)", -1.0, 1.5, 0.0),
        ("1/(z*z-2*z+1)", 0.0, 2.1, 1.0),
    ],
)
def test_singularities_between_samples_are_found(text, a, b, near):
    found = fitting.find_singularity(fitting.Expr(text), a, b)
    assert found is not None and abs(found.z - near) < 1e-6
    with pytest.raises(ValueError, match="excludes it"):
        fitting.chebyshev_interpolant(fitting.Expr(text), a, b, 3)
    with pytest.raises(ValueError, match="excludes it|not finite"):
        fitting.error_bounds(fitting.Expr(text), [1.0, 0.5], a, b)


@pytest.mark.parametrize(
    "text, a, b",
    [
        ("sqrt(1-z**2)", -1.0, 1.0),  # rounding dips below 0 at the ends: not a singularity
        ("sqrt(z-1)", 1.0, 2.0),
        ("z**0.5", 0.0, 1.0),
        ("sin(z)/z", -1.0, 2.0),  # removable, and never evaluated at 0 exactly
        ("1/((z-0.3)**2+1e-30)", 0.0, 1.0),  # huge but finite
        ("sin(1/z)", 0.01, 1.0),
        ("1/sqrt(2+z)", -1.9, 2.0),
    ],
)
def test_no_false_singularities(text, a, b):
    assert fitting.find_singularity(fitting.Expr(text), a, b) is None


def _reciprocal(z):
    return 1 / z


def test_remez_refuses_poles_and_never_reports_success():
    with pytest.raises(ValueError, match="unbounded near z"):
        fitting.remez(fitting.Expr("1/z"), -1.0, 2.0, 2)
    # A plain callable has no interval form; the levelled error exceeding every sampled |f|
    # still proves the samples missed something (it used to be 'successful', c0 ~ 9e15).
    # That failure has its own status (it used to be reported as the generic 'nonfinite').
    fit = fitting.remez(_reciprocal, -1.0, 2.0, 2, throw=False)
    assert fit.status == "unbounded_between_samples"
    assert "above every sampled |w f|" in fit.status_message
    with pytest.raises(eqx.EquinoxRuntimeError, match="larger between the samples"):
        fitting.remez(_reciprocal, -1.0, 2.0, 2)


# Class 4: high degrees convert without OverflowError and overflow shows as non-finite.
def test_monomial_conversion_at_high_degree_matches_numpy():
    rng = np.random.default_rng(9)
    q = rng.standard_normal(70)
    c = np.asarray(fitting.to_monomial(jnp.asarray(q), -1.0, 1.0))
    np.testing.assert_allclose(c, np.polynomial.chebyshev.cheb2poly(q), rtol=1e-9, atol=1e3)
    # Far from 0 the monomial coefficients overflow float64: inf, never a wrong finite number.
    c = np.asarray(fitting.to_monomial(jnp.asarray(q[:40]), 1e8, 1e8 + 1.0))
    assert not np.all(np.isfinite(c))


# Class 15: the reported maximum is that of the returned polynomial, whatever the status.
def test_unconverged_fit_reports_the_true_maximum():
    a, b = 0.01, 1.0
    fit = fitting.remez(fitting.Expr("sin(1/z)"), a, b, 8, throw=False)
    assert fit.status == "nonlinear_max_steps_reached"
    z = np.linspace(a, b, 2_000_001)
    q = np.polynomial.chebyshev.Chebyshev(np.asarray(fit.chebyshev_coefficients), domain=[a, b])
    dense = np.max(np.abs(np.sin(1 / z) - q(z)))
    assert float(fit.max_error) == pytest.approx(dense, rel=1e-5)
    assert float(fit.max_error) >= dense * (1 - 1e-9)


def test_degree_beyond_the_remez_limit_is_refused_with_the_limit():
    with pytest.raises(ValueError, match="limit of 512.*chebyshev_interpolant"):
        fitting.remez(fitting.Expr("abs(z)"), -1.0, 1.0, 513)
