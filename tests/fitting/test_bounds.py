"""Error bounds: found maxima vs dense numpy sampling, certified bounds never below them, the
float32 exhaustive maximum vs a plain numpy loop."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

import fitting
from fitting._bounds import keys_to_float32

CASES = [
    ("1/sqrt(2+z)", lambda z: 1 / np.sqrt(2 + z), math.sqrt(2), 2.0, [0.64, -0.07]),
    ("1/sqrt(2+z)", lambda z: 1 / np.sqrt(2 + z), math.sqrt(2), 2.0, [0.681, -0.119, 0.014]),
    ("exp(z)", np.exp, -1.0, 1.0, [1.0, 1.0, 0.5, 0.17]),
    ("sin(3*z) + z + 2", lambda z: np.sin(3 * z) + z + 2, 0.0, 2.0, [2.1, 2.0, -1.0]),
]


@pytest.mark.parametrize("text, f, a, b, c", CASES)
def test_found_and_certified_bracket_the_dense_maximum(text, f, a, b, c):
    x = np.linspace(a, b, 400001)
    p = np.polynomial.polynomial.polyval(x, c)
    dense_abs = np.max(np.abs(f(x) - p))
    dense_rel = np.max(np.abs(f(x) - p) / np.abs(f(x)))
    found = fitting.error_bounds(fitting.Expr(text), c, a, b)
    certified = fitting.certified_bound(text, c, a, b)
    # Found maxima are refined local maxima: never below the dense sample (up to rounding),
    # and not above the certified bound.
    assert float(found.max_abs_error) >= dense_abs * (1 - 1e-12)
    assert float(found.max_rel_error) >= dense_rel * (1 - 1e-12)
    assert certified.abs_upper >= float(found.max_abs_error)
    assert certified.rel_upper >= float(found.max_rel_error)
    # ... and the certified bound is tight (mean-value form, 8192 cells).
    assert certified.abs_upper <= float(found.max_abs_error) * (1 + 1e-3)


def test_certified_bound_is_infinite_off_the_domain():
    assert fitting.certified_bound("1/sqrt(2+z)", [0.5], -3.0, 0.0).abs_upper == math.inf
    assert fitting.certified_bound("1/z", [0.5], -1.0, 1.0).abs_upper == math.inf
    with pytest.raises(ValueError, match="formula"):
        fitting.certified_bound(jnp.exp, [1.0], 0.0, 1.0)


def test_float32_grid_enumerates_every_float():
    for a, b in [(1.5, 1.5 + 1e-4), (-1e-43, 2e-43), (-2.0, -1.9999), (0.0, 1e-44)]:
        first, last = fitting.float32_grid(a, b)
        floats = keys_to_float32(np.arange(first, last + 1))
        # Reference: walk with nextafter from the first float32 >= a.
        x = np.float32(a)
        if float(x) < a:
            x = np.nextafter(x, np.float32(np.inf))
        walk = []
        while float(x) <= b:
            walk.append(x)
            x = np.nextafter(x, np.float32(np.inf))
        np.testing.assert_array_equal(floats, np.array(walk, np.float32))
    first, last = fitting.float32_grid(1.0, 2.0)
    assert last - first + 1 == 2**23 + 1


def test_float32_exhaustive_matches_numpy_loop():
    a = 1.5
    b = float(np.float32(a) + np.float32(3000) * np.spacing(np.float32(a)))
    c = [0.681, -0.119, 0.014]
    out = fitting.float32_error(fitting.Expr("1/sqrt(2+z)"), c, a, b)
    c32 = [np.float32(v) for v in c]
    worst, worst_x, count = -1.0, None, 0
    x = np.float32(a)
    while float(x) <= b:
        p = c32[2]
        p = p * x + c32[1]  # float32 scalar arithmetic, no FMA
        p = p * x + c32[0]
        err = abs(float(p) - 1 / math.sqrt(2 + float(x)))
        if err > worst:
            worst, worst_x = err, float(x)
        count += 1
        x = np.nextafter(x, np.float32(np.inf))
    assert out.count == count == 3001
    assert out.max_abs_error == worst
    assert out.argmax_abs == worst_x
    # XLA may fuse multiply-add (one rounding instead of two): within a float32 ulp of 0.5.
    assert abs(out.compiled_max_abs_error - worst) <= float(np.spacing(np.float32(0.5)))


def test_float32_error_refuses_huge_intervals():
    with pytest.raises(ValueError, match="max_count"):
        fitting.float32_error(jnp.exp, [1.0], -1.0, 1.0)


def test_bounds_errors():
    with pytest.raises(ValueError, match="a < b"):
        fitting.error_bounds(jnp.exp, [1.0], 1.0, 0.0)
    with pytest.raises(ValueError, match="coefficients"):
        fitting.error_bounds(jnp.exp, [], 0.0, 1.0)
    with pytest.raises(ValueError, match="not finite"):
        fitting.error_bounds(fitting.Expr("1/sqrt(2+z)"), [1.0], -3.0, 0.0)
