"""The one home for a fitted polynomial's values and error, and the one degree search."""

import math

import jax
import numpy as np
import pytest

import fitting

jax.config.update("jax_enable_x64", True)


def test_polynomial_values_against_numpy():
    rng = np.random.default_rng(3)
    c = rng.standard_normal(6)
    a, b = -0.5, 2.0
    x = np.linspace(a, b, 101)
    # float64 (XLA's Horner / Clenshaw) against numpy's own evaluations, to rounding.
    np.testing.assert_allclose(
        fitting.polynomial_values(c, x), np.polynomial.polynomial.polyval(x, c), rtol=1e-13
    )
    t = (2 * x - a - b) / (b - a)
    np.testing.assert_allclose(
        fitting.polynomial_values(c, x, basis=fitting.ChebyshevBasis(), domain=(a, b)),
        np.polynomial.chebyshev.chebval(t, c),
        rtol=1e-12,
        atol=1e-14,
    )
    # In float32 without FMA: numpy's float32 Horner (the same IEEE operations), bit for bit.
    c32, x32 = c.astype(np.float32), x.astype(np.float32)
    p = np.full_like(x32, c32[-1])
    for coefficient in c32[-2::-1]:
        p = p * x32 + coefficient
    got = fitting.polynomial_values(c, x, format=fitting.Float32())
    np.testing.assert_array_equal(got, p.astype(np.float64))
    # A scheme's program over every power is Horner's rule over every power.
    got = fitting.polynomial_values(
        c, x, format=fitting.Float32(), scheme=fitting.Horner(square=False)
    )
    np.testing.assert_array_equal(got, p.astype(np.float64))


def test_polynomial_values_refuses_what_it_cannot_do():
    with pytest.raises(ValueError, match="domain"):
        fitting.polynomial_values([1.0, 2.0], [0.0], basis=fitting.ChebyshevBasis())
    with pytest.raises(ValueError, match="needs a `format`"):
        fitting.polynomial_values([1.0, 2.0], [0.0], fma=True)
    with pytest.raises(ValueError, match="scheme"):
        fitting.polynomial_values([1.0, 2.0], [0.0], scheme=fitting.Horner())


def test_pointwise_errors_conventions():
    f = np.array([2.0, 0.0, 0.0, 1.0])
    p = np.array([1.5, 0.0, 1e-3, np.nan])
    err, rel = fitting.pointwise_errors(f, p)
    np.testing.assert_array_equal(err, [0.5, 0.0, 1e-3, math.inf])
    np.testing.assert_array_equal(rel, [0.25, 0.0, math.inf, math.inf])


def test_search_degree_stops_at_the_first_degree_that_meets():
    # Hand-made errors per degree: the loop must fit in order, skip where the bound is above
    # the target, stop at the first fit that meets it and keep the best of the others.
    errors = {0: 1.0, 1: 0.5, 2: 0.6, 3: 0.01, 4: 0.001}
    fitted = []

    def fit(degree):
        fitted.append(degree)
        return degree

    search = fitting.search_degree(
        range(5),
        fit,
        error=errors.get,
        degree=lambda degree, _: degree,
        max_error=0.05,
        lower_bound=lambda degree: 2.0 if degree == 0 else 0.0,
    )
    assert search.met == 3 and fitted == [1, 2, 3]
    assert search.rows == (
        (0, 2.0, "lower bound"),
        (1, 0.5, "fit"),
        (2, 0.6, "fit"),
        (3, 0.01, "fit"),
    )
    none = fitting.search_degree(range(3), fit, error=errors.get, degree=lambda d, _: d)
    assert none.met is None and none.best == 1 and none.best_error == 0.5
    stopped = fitting.search_degree(
        range(5),
        fit,
        error=errors.get,
        degree=lambda d, _: d,
        max_error=1e-9,
        stop=lambda d: d == 1,
    )
    assert stopped.met is None and [row[0] for row in stopped.rows] == [0, 1]
