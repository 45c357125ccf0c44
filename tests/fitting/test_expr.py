"""fitting.Expr: safe parsing (whitelist, never eval), JAX evaluation against numpy, and
interval enclosures that contain the true values and derivatives."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.special
from hypothesis import given, settings
from hypothesis import strategies as st

import fitting
from fitting._interval import Interval, Taylor1

FORMULAS = {
    "1/sqrt(2+z)": lambda z: 1 / np.sqrt(2 + z),
    "exp(z)*sin(z) - 3": lambda z: np.exp(z) * np.sin(z) - 3,
    "log(z) + z**3 - z**-2": lambda z: np.log(z) + z**3 - z**-2.0,
    "atan(z)/(1+z**2)": lambda z: np.arctan(z) / (1 + z**2),
    "cos(3*z) + tan(z/4)": lambda z: np.cos(3 * z) + np.tan(z / 4),
    "abs(z-1.25)*pi + e": lambda z: np.abs(z - 1.25) * np.pi + np.e,
    "z**0.5 + (-z)**2": lambda z: z**0.5 + z**2,
    "asin(z/4) + arccos(z/4) * atan(z)": lambda z: (
        np.arcsin(z / 4) + np.arccos(z / 4) * np.arctan(z)
    ),
    "tanh(z) + sinh(z) - cosh(z/2)": lambda z: np.tanh(z) + np.sinh(z) - np.cosh(z / 2),
    "exp2(z) + log2(z) - log10(z)": lambda z: np.exp2(z) + np.log2(z) - np.log10(z),
    "log1p(z) * expm1(-z)": lambda z: np.log1p(z) * np.expm1(-z),
    "cbrt(z + 1) + erfc(z)": lambda z: np.cbrt(z + 1) + scipy.special.erfc(z),
    "min(z, 2.5 - z) + max(z^2, 1)": lambda z: np.minimum(z, 2.5 - z) + np.maximum(z**2, 1),
    "x^(1/3) + pow(x, 1.5) + ln(x)": lambda z: z ** (1 / 3) + z**1.5 + np.log(z),
    "asinh(z) + arccosh(1 + z) + atanh(z/4)": lambda z: (
        np.arcsinh(z) + np.arccosh(1 + z) + np.arctanh(z / 4)
    ),
}


@pytest.mark.parametrize("text", sorted(FORMULAS))
def test_jax_evaluation_matches_numpy(text):
    z = np.linspace(0.2, 3.0, 101)
    got = np.asarray(fitting.Expr(text)(jnp.asarray(z)))
    np.testing.assert_allclose(got, FORMULAS[text](z), rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("__import__('os').system('true')", "__import__"),
        ("z.real", "Attribute"),
        ("y + z", "2 free variables (y, z)"),
        ("np.exp(z)", "write exp(...), not np.exp(...)"),
        ("sin + 1", "call it"),
        ("acosx(z)", "Did you mean 'acos'?"),
        ("pow(z)", "2 positional"),
        ("lambda: 1", "Lambda"),
        ("'a'", "constant"),
        ("sqrt(z, 2)", "one positional"),
        ("sqrt(x=z)", "one positional"),
        ("[z]", "List"),
        ("z if z else 1", "IfExp"),
        ("z @ z", "MatMult"),
        ("z ** 1000", "power"),
        ("1e999 + z", "non-finite"),
        ("True + z", "constant"),
        ("(z", "syntax"),
        ("z" + " + z" * 400, "limit"),
    ],
)
def test_rejected_formulas_name_the_problem(text, fragment):
    with pytest.raises(ValueError) as info:
        fitting.Expr(text)
    assert fragment in str(info.value)


@pytest.mark.parametrize(
    "text, same",
    [
        ("2*z^2 + 1", "2*z**2 + 1"),
        ("-z^2", "-(z**2)"),
        ("z^2^3", "z**8"),
        ("arcsin(z) + ln(z)", "asin(z) + log(z)"),
        ("pow(z, 4/2)", "z*z"),
        ("z**(1/3)", "cbrt(z)"),
        ("fmax(z, 0.5) - fmin(z, 0.5)", "abs(z - 0.5)"),
    ],
)
def test_spellings_agree(text, same):
    z = jnp.linspace(0.1, 0.9, 17)
    np.testing.assert_allclose(fitting.Expr(text)(z), fitting.Expr(same)(z), rtol=1e-15)


def test_integer_powers_are_exact_and_the_variable_is_any_name():
    # A folded integer exponent is `ipow` (exact for a negative base); `x` is the variable.
    f = fitting.Expr("x**(6/3) + x^-1")
    assert f.variable == "x" and ("ipow", 2) in f.program and ("ipow", -1) in f.program
    assert float(f(-2.0)) == 3.5
    assert fitting.Expr("3").variable == "z"


def test_constants():
    assert fitting.parse_constant("sqrt(2)") == math.sqrt(2)
    assert fitting.parse_constant("2*cos(pi/4)") == pytest.approx(math.sqrt(2), rel=1e-15)
    assert fitting.parse_constant(" -1.5 ") == -1.5
    with pytest.raises(ValueError, match="must be a constant"):
        fitting.parse_constant("z + 1")
    with pytest.raises(ValueError, match="not finite"):
        fitting.parse_constant("log(0)")


def test_expr_is_hashable_and_differentiable():
    f = fitting.Expr("1/sqrt(2+z)")
    assert hash(f) == hash(fitting.Expr("1/sqrt(2+z)")) and f == fitting.Expr("1/sqrt(2+z)")
    df = jax.grad(lambda z: f(z))(2.0)
    assert float(df) == pytest.approx(-0.5 * 4.0**-1.5, rel=1e-14)
    assert f.uses_libm == ()
    assert fitting.Expr("exp(z) + z**2").uses_libm == ("exp", "pow")


@settings(max_examples=40, deadline=None)
@given(
    text=st.sampled_from(sorted(FORMULAS)),
    lo=st.floats(0.25, 2.9),
    width=st.floats(1e-9, 0.5),
)
def test_interval_enclosures_contain_values_and_derivatives(text, lo, width):
    hi = lo + width
    expr = fitting.Expr(text)
    enclosure = expr.taylor1(Taylor1.variable(Interval(np.array([lo]), np.array([hi]))))
    z = np.linspace(lo, hi, 33)
    values = FORMULAS[text](z)
    derivatives = np.asarray(jax.vmap(jax.grad(lambda x: expr(x)))(jnp.asarray(z)))
    assert np.all(np.isfinite(values))
    # The sampled values are float64 roundings of the truth: allow 4 ulps.
    slack = 4 * np.finfo(float).eps * (1 + np.abs(values))
    assert np.all(enclosure.value.lo[0] <= values + slack)
    assert np.all(values - slack <= enclosure.value.hi[0])
    dslack = 1e-12 * (1 + np.abs(derivatives))
    assert np.all(enclosure.derivative.lo[0] <= derivatives + dslack)
    assert np.all(derivatives - dslack <= enclosure.derivative.hi[0])


def test_interval_of_undefined_function_is_unbounded():
    expr = fitting.Expr("1/sqrt(2+z)")
    out = expr.taylor1(Taylor1.variable(Interval(np.array([-3.0]), np.array([-1.0]))))
    assert out.value.lo[0] == -np.inf and out.value.hi[0] == np.inf
