"""The argument checks every fitting function shares (one home, one message for each)."""

import math

import numpy as np


def check_domain(a, b) -> tuple[float, float]:
    """`(float(a), float(b))` after checking that `[a, b]` is finite with `a < b`."""
    a = float(a)
    b = float(b)
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"The domain [{a}, {b}] must be finite.")
    if a == b:
        raise ValueError(
            f"The domain [{a}, {b}] is a single point; give an interval with a < b."
        )
    if not a < b:
        raise ValueError(f"The domain needs a < b; got a = {a}, b = {b} (swap them).")
    return a, b


def check_degree_and_domain(a, b, degree) -> tuple[float, float]:
    """`check_domain(a, b)` after checking that `degree` is a non-negative integer."""
    if isinstance(degree, bool) or not isinstance(degree, int | np.integer) or degree < 0:
        raise ValueError(f"`degree` must be a non-negative integer; got {degree!r}.")
    return check_domain(a, b)


def check_coefficients(coefficients) -> np.ndarray:
    """Float64 numpy copy of ascending `coefficients`, checked non-empty, 1-D and finite."""
    c = np.asarray(coefficients, dtype=np.float64)
    if c.ndim != 1 or c.shape[0] == 0 or not np.all(np.isfinite(c)):
        raise ValueError(
            f"`coefficients` must be a non-empty 1-D array of finite numbers (ascending "
            f"powers); got {coefficients!r}."
        )
    return c


def float64_dtype():
    """`jnp.float64`, after checking that JAX computes in it: the one float64 rule of
    `fitting`.

    Every fit and error check of `fitting` computes in float64 (a float32 fit could not tell
    the error of a shader polynomial from its own rounding), so each entry point calls this
    first; without `jax_enable_x64` it raises instead of silently computing in float32.
    """
    import jax
    import jax.numpy as jnp

    if not jax.config.jax_enable_x64:
        raise ValueError(
            "fitting computes in float64: enable it before calling, with "
            "jax.config.update('jax_enable_x64', True) (or JAX_ENABLE_X64=1)."
        )
    return jnp.float64
