"""What a numerics user passes as `f`: removable singularities evaluated by their limit,
numpy and `math` functions, strings in the Python API, and the messages for bad domains.

The truth: numpy's own functions (`np.sinc`, `np.exp`) and closed-form limits."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

import fitting


@pytest.mark.parametrize(
    "text, a, b, z0, limit, reference",
    [
        ("sin(z)/z", 0.0, 1.0, 0.0, 1.0, lambda z: np.sinc(z / np.pi)),
        ("sin(z)/z", -1.0, 1.0, 0.0, 1.0, lambda z: np.sinc(z / np.pi)),
        ("tan(x)/x", -0.5, 0.5, 0.0, 1.0, lambda z: np.where(z == 0, 1.0, np.tan(z) / z)),
        ("log1p(z)/z", 0.0, 1.0, 0.0, 1.0, lambda z: np.where(z == 0, 1.0, np.log1p(z) / z)),
        (
            "sin(z - 0.5)/(z - 0.5)",
            0.0,
            1.0,
            0.5,
            1.0,
            lambda z: np.sinc((z - 0.5) / np.pi),
        ),
    ],
)
def test_removable_singularity_is_evaluated_by_its_limit(text, a, b, z0, limit, reference):
    f = fitting.on_domain(text, a, b)
    assert [z for z, _, _ in f.limits] == [z0]
    assert f.limits[0][1] == pytest.approx(limit, rel=1e-12)
    assert len(f.notes) == 1 and "removable singularity" in f.notes[0]
    assert "by its limit 1" in f.notes[0]
    x = np.linspace(a, b, 1001)
    with np.errstate(divide="ignore", invalid="ignore"):
        expected = reference(x)
    np.testing.assert_allclose(np.asarray(f(jnp.asarray(x))), expected, rtol=1e-14)
    # The fit is of the function with its limit, and says so.
    fit = fitting.remez(text, a, b, 6)
    assert fit.status == "successful" and fit.notes == f.notes
    found = fitting.error_bounds(text, fit.coefficients, a, b)
    assert float(found.max_abs_error) == pytest.approx(float(fit.max_error), rel=1e-3)


@pytest.mark.parametrize(
    "text",
    [
        "z/abs(z)",  # a jump: the one-sided limits differ
        "z/z^2",  # 0/0 at a pole
        "sin(1/z)*z/z",  # no limit
    ],
)
def test_true_singularities_at_0_over_0_are_refused(text):
    with pytest.raises(ValueError, match="not finite at z = 0.0"):
        fitting.remez(text, -1.0, 1.0, 3)


def test_pole_is_refused_as_before():
    with pytest.raises(ValueError, match="not finite at z = 0.25"):
        fitting.on_domain("1/(z-0.25)", 0.0, 1.0)
    with pytest.raises(ValueError, match="unbounded near z = 0.3.*excludes it"):
        fitting.on_domain("1/(z-0.3)", 0.0, 1.0)


@pytest.mark.parametrize("fn", [np.exp, math.exp, "exp(z)", "exp(x)", fitting.Expr("exp(t)")])
def test_numpy_math_and_strings_are_the_formula(fn):
    fit = fitting.remez(fn, -1.0, 1.0, 6)
    reference = fitting.remez(jnp.exp, -1.0, 1.0, 6)
    np.testing.assert_allclose(fit.coefficients, reference.coefficients, rtol=1e-13)
    assert float(fit.max_error) == pytest.approx(float(reference.max_error), rel=1e-9)


@pytest.mark.parametrize(
    "fn, name", [(np.sinc, "numpy.sinc"), (math.gamma, "math.gamma"), (np.hypot, "numpy.hypot")]
)
def test_untraceable_functions_are_refused_with_what_to_pass(fn, name):
    with pytest.raises(ValueError) as info:
        fitting.remez(fn, 0.5, 1.0, 3)
    message = str(info.value)
    assert "\n" not in message and name in message
    assert "JAX cannot trace" in message and "formula string" in message


def test_strings_are_accepted_across_the_api():
    c = np.asarray(fitting.remez("atan(z)", -1.0, 1.0, 5).coefficients)
    assert float(fitting.error_bounds("arctan(z)", c, -1.0, 1.0).max_abs_error) > 0
    assert fitting.chebyshev_interpolant("acos(z)", -0.5, 0.5, 4).kind == "interpolant"
    assert fitting.linear_minimax("cosh(z)", -1.0, 1.0, [0, 2, 4]).max_error > 0
    with pytest.raises(ValueError, match="must be a formula string"):
        fitting.remez(3.0, 0.0, 1.0, 2)


def test_domain_messages():
    with pytest.raises(ValueError) as info:
        fitting.remez("exp(z)", 1.0, 1.0, 2)
    assert "single point" in str(info.value) and "swap" not in str(info.value)
    with pytest.raises(ValueError, match="swap them"):
        fitting.remez("exp(z)", 2.0, 1.0, 2)
    for text in ("inf", "-inf", "nan", "Infinity"):
        with pytest.raises(ValueError) as info:
            fitting.parse_constant(text)
        assert "not finite" in str(info.value) and "Did you mean" not in str(info.value)
    with pytest.raises(ValueError, match="'sin' is a function"):
        fitting.parse_constant("sin")


def test_numpy_functions_are_formulas_in_the_assertion_helper_and_domain_recovery():
    from fitting.testing import assert_error_bound

    # np.exp is the formula exp(z): the default mode is then the certified one.
    check = assert_error_bound(np.exp, [1.0, 1.0, 0.5], (0, 0.1), abs=1e-3)
    assert check.mode == "certified" and check.max_abs_error >= 1.7e-4
    mask = fitting.recover_domain(
        "1/sqrt(2+z)", [[0.64, -0.07]], [2], grid=(3, 3), left=(1.4, 1.41), left_step=0.01
    )
    assert mask.grid_total == 9
