"""The relative error where f and p share a zero (odd f with odd monomials at 0, `z g(z)`):
its limit, in `error_bounds`, `certified_bound`, `assert_error_bound` and `jaxnorm bounds`
alike (`jaxnorm bounds`: tests/cli/test_cli_fit.py).

The truth: the closed-form limit (`|1 - c1|` for `sin` and `p = c1 z + c3 z^3 + ...`, since
`(sin z - p(z)) / sin z -> 1 - c1`), and a dense numpy check away from the zero."""

import math

import numpy as np
import pytest

import fitting
from fitting.testing import assert_error_bound

# Odd coefficients, not a fit: the relative error's limit at 0 is |1 - c1| = 1e-6; with
# c3 = -1/6 - 1e-6 and the Taylor coefficients beyond it, the error (1e-6 (z - z^3) + ...) / sin z
# falls from its limit towards z = 1, so the maximum over [0, 1] is the limit. (The limit is
# extrapolated from nearby values and the dense check evaluates next to 0, each to about
# 1e-10 relative: the comparisons allow 1e-8.)
ODD = [0.0, 1 + 1e-6, 0.0, -1 / 6 - 1e-6, 0.0, 1 / 120, 0.0, -1 / 5040, 0.0, 1 / 362880]


def _dense_relative(f, c, a, b):
    x = np.linspace(a, b, 400001)
    x = x[x != 0]
    return np.max(np.abs(f(x) - np.polynomial.polynomial.polyval(x, c)) / np.abs(f(x)))


@pytest.mark.parametrize("a, b", [(0.0, 1.0), (-1.0, 1.0)])
def test_found_relative_error_is_the_limit(a, b):
    found = fitting.error_bounds("sin(z)", ODD, a, b)
    limit = abs(1 - ODD[1])
    dense = _dense_relative(np.sin, ODD, a, b)
    assert dense <= limit * (1 + 1e-8)  # the coefficients are as designed
    assert float(found.max_rel_error) == pytest.approx(limit, rel=1e-6)
    assert abs(float(found.argmax_rel)) < 1e-3


def test_certified_relative_bound_holds_and_is_tight():
    certified = fitting.certified_bound("sin(z)", ODD, 0.0, 1.0)
    limit = abs(1 - ODD[1])
    assert limit <= certified.rel_upper * (1 + 1e-8) and certified.rel_upper <= 1.001 * limit


def test_z_times_g_fit():
    fit = fitting.linear_minimax("z*exp(z)", -1.0, 1.0, [1, 2, 3, 4, 5], weight="relative")
    c = np.asarray(fit.coefficients)
    found = float(fitting.error_bounds("z*exp(z)", c, -1.0, 1.0).max_rel_error)
    dense = _dense_relative(lambda x: x * np.exp(x), c, -1.0, 1.0)
    assert found == pytest.approx(max(dense, abs(1 - c[1])), rel=1e-6)
    assert found == pytest.approx(fit.max_error, rel=1e-6)
    certified = fitting.certified_bound("z*exp(z)", c, -1.0, 1.0).rel_upper
    assert found <= certified <= 1.01 * found


def test_a_zero_that_p_does_not_share_is_still_infinite():
    c = list(ODD)
    c[0] = 1e-20
    assert math.isinf(float(fitting.error_bounds("sin(z)", c, 0.0, 1.0).max_rel_error))
    assert math.isinf(fitting.certified_bound("sin(z)", c, 0.0, 1.0).rel_upper)
    # A zero of higher order in f than in p: (sin z)^2 against c1 z has no finite limit.
    assert math.isinf(float(fitting.error_bounds("sin(z)^2", [0.0, 1e-3], 0.0, 1.0).max_rel_error))


@pytest.mark.parametrize("mode", ["certified", "sampled"])
def test_assert_error_bound_at_a_shared_zero(mode):
    limit = abs(1 - ODD[1])
    check = assert_error_bound("sin(z)", ODD, (0, 1), rel=1.01 * limit, mode=mode)
    assert limit <= check.max_rel_error * (1 + 1e-8) and check.max_rel_error <= 1.001 * limit
    with pytest.raises(AssertionError, match="relative error"):
        assert_error_bound("sin(z)", ODD, (0, 1), rel=0.99 * limit, mode=mode)
