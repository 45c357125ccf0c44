"""`format_error(..., compiled=True)`: the XLA-compiled `fitting.horner` measured beside the
strict evaluation, and `float32_error` as its float32 shorthand (one implementation)."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import fitting

EXPR = fitting.Expr("1/sqrt(2+z)")
EQ9 = [0.681, -0.119, 0.014]


@pytest.mark.parametrize("fmt", [fitting.Float16(), fitting.BFloat16()], ids=lambda f: f.label)
def test_compiled_horner_is_measured_in_the_format_dtype(fmt):
    a, b = math.sqrt(2), 2.0
    strict = fitting.format_error(EXPR, EQ9, a, b, fmt)
    both = fitting.format_error(EXPR, EQ9, a, b, fmt, compiled=True)
    assert strict.compiled_max_abs_error is None and strict.compiled_max_rel_error is None
    assert (both.max_abs_error, both.argmax_abs, both.count) == (
        strict.max_abs_error,
        strict.argmax_abs,
        strict.count,
    )
    # Reference: fitting.horner compiled in the format's JAX dtype, at every value of the format.
    x = fmt.values(a, b)
    dtype = jnp.dtype(fmt.label)
    compiled = jax.jit(fitting.horner)
    p = np.asarray(compiled(jnp.asarray(fmt.round(EQ9), dtype), jnp.asarray(x, dtype)))
    error = np.abs(p.astype(np.float64) - 1 / np.sqrt(2 + x))
    assert both.compiled_max_abs_error == pytest.approx(error.max(), rel=0, abs=0)
    # XLA may contract or widen the arithmetic: within a few ulps of the format at 0.5
    ulp = float(fmt.spacing(0.5))
    assert abs(both.compiled_max_abs_error - both.max_abs_error) <= 4 * ulp


def test_float32_error_is_format_error_in_float32():
    a = 1.5
    b = float(np.float32(a) + np.float32(2000) * np.spacing(np.float32(a)))
    short = fitting.float32_error(EXPR, EQ9, a, b)
    full = fitting.format_error(EXPR, EQ9, a, b, fitting.Float32(), compiled=True)
    assert full.exhaustive and short.count == full.count == 2001
    assert (short.max_abs_error, short.argmax_abs) == (full.max_abs_error, full.argmax_abs)
    assert (short.max_rel_error, short.argmax_rel) == (full.max_rel_error, full.argmax_rel)
    # One type, one name for each field.
    assert type(short) is fitting.FormatEvaluation is fitting.Float32Error
    assert short.to_dict() == full.to_dict()
    with pytest.warns(DeprecationWarning, match="compiled_max_abs_error"):
        assert short.jit_max_abs_error == full.compiled_max_abs_error


def test_compiled_needs_the_monomial_basis():
    with pytest.raises(ValueError, match="monomial basis only"):
        fitting.format_error(
            EXPR, EQ9, 1.5, 1.6, fitting.Float16(), compiled=True, basis=fitting.ChebyshevBasis()
        )
