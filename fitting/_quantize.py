"""Best polynomial coefficients in a number format: `d` decimal digits (as the paper prints
them) or binary fixed point with `k` fractional bits (as hardware stores them).

Rounding each minimax coefficient to the format ("naive") is generally *not* the best choice:
the rounding errors of the coefficients add up at the interval's ends. `best_quantized`
searches every combination of `round(c_j / step) + o_j`, `|o_j| <= radius`, around the
(ascending, monomial) minimax coefficients `c`, scoring each on a dense Chebyshev-spaced grid,
then re-scores the best few with `fitting.error_bounds` (dense sampling plus refinement) and
returns the best. This is exhaustive within the searched box, not a global optimum over all
representable coefficient vectors.

**Against `fitting.fpminimax`.** The problem is a special case of fpminimax's
(`fpminimax(fn, a, b, n, fitting.Decimal(d))` or `fitting.Fixed(k)`, `weight="absolute"` or
`"relative"`), but the algorithm is different on purpose: a brute-force box around coefficients
you give (any, not only the minimax) instead of lattice reduction and a local polish from the
minimax. It is the independent check of fpminimax (exhaustive where fpminimax is heuristic, and
slower: `(2 radius + 1)^n` candidates); on the paper's eq. 8 and eq. 9 problems at 2 and 3
decimals and 16 fractional bits both return the same coefficients.
"""

import math
from collections.abc import Callable
from typing import Literal

import jax
import jax.numpy as jnp
import numpy as np

from ._bounds import error_bounds
from ._checks import check_coefficients, check_domain, float64_dtype
from ._polynomial import horner
from ._result import AbstractResult


class QuantizedFit(AbstractResult):
    """Result of `best_quantized` (plain Python numbers, JSON-friendly).

    - `step`: the format's resolution (`10^-d` or `2^-k`); `format`: e.g. `"3 decimals"`.
    - `coefficients`: the best coefficients found (ascending), multiples of `step`.
    - `max_abs_error`, `max_rel_error`: their errors on `[a, b]` (`error_bounds`).
    - `naive_coefficients`, `naive_max_abs_error`, `naive_max_rel_error`: plain rounding.
    - `objective`: `"absolute"` or `"relative"`, what was minimised.
    - `radius`, `candidates`: the search box half-width (in steps) and its size.
    """

    step: float
    format: str
    coefficients: tuple[float, ...]
    max_abs_error: float
    max_rel_error: float
    naive_coefficients: tuple[float, ...]
    naive_max_abs_error: float
    naive_max_rel_error: float
    objective: str
    radius: int
    candidates: int


@jax.jit
def _score(candidates, x, f, weight):
    # candidates: (k, n) ascending; x, f, weight: (m,)
    values = jax.vmap(lambda c: horner(c, x))(candidates)
    return jnp.max(jnp.abs(values - f[None, :]) * weight[None, :], axis=1)


def best_quantized(
    fn: Callable,
    coefficients,
    a: float,
    b: float,
    *,
    decimals: int | None = None,
    fraction_bits: int | None = None,
    objective: Literal["absolute", "relative"] = "absolute",
    radius: int | None = None,
    max_candidates: int = 20000,
    num_points: int = 2049,
) -> QuantizedFit:
    """Best coefficients on a decimal or binary fixed-point grid, near `coefficients`.

    **Arguments:**

    - `fn`: the approximated scalar JAX function, finite on `[a, b]`.
    - `coefficients`: ascending monomial coefficients to search around (e.g. minimax).
    - `a`, `b`: the interval.
    - `decimals`: digits after the decimal point (`step = 10^-decimals`), or
    - `fraction_bits`: fractional bits of a binary fixed-point format (`step = 2^-bits`);
      exactly one of the two.
    - `objective`: minimise the maximum `"absolute"` or `"relative"` error.
    - `radius`: search `|o_j| <= radius` steps around each rounded coefficient; default: the
      largest with `(2 radius + 1)^n <= max_candidates` (at least 1).
    - `num_points`: grid points for the first scoring pass.

    **Returns:**

    A `QuantizedFit`.
    """
    if (decimals is None) == (fraction_bits is None):
        raise ValueError("Give exactly one of `decimals` and `fraction_bits`.")
    if objective not in ("absolute", "relative"):
        raise ValueError(f"`objective` must be 'absolute' or 'relative'; got {objective!r}.")
    a, b = check_domain(a, b)
    c = check_coefficients(coefficients)
    n = c.shape[0]
    if decimals is not None:
        if not 0 <= decimals <= 15:
            raise ValueError(f"`decimals` must lie in 0..15; got {decimals}.")
        scale, fmt, step = 10.0**decimals, f"{decimals} decimals", 10.0**-decimals
    else:
        if not 0 <= fraction_bits <= 52:
            raise ValueError(f"`fraction_bits` must lie in 0..52; got {fraction_bits}.")
        scale, fmt, step = (
            2.0**fraction_bits,
            f"{fraction_bits} fractional bits",
            2.0**-fraction_bits,
        )
    if radius is None:
        radius = max(1, int(math.floor((max_candidates ** (1.0 / n) - 1) / 2)))
    if radius < 0:
        raise ValueError(f"`radius` must be >= 0; got {radius}.")
    base = np.round(c * scale)
    offsets = np.stack(
        np.meshgrid(*([np.arange(-radius, radius + 1)] * n), indexing="ij"), axis=-1
    ).reshape(-1, n)
    integers = base[None, :] + offsets
    # Dividing the integer by the scale gives the double nearest the decimal (or the exact
    # binary fraction), i.e. what `float("0.681")` gives.
    candidates = integers / scale

    dtype = float64_dtype()
    t = -np.cos(np.pi * np.arange(num_points) / (num_points - 1))
    x = jnp.asarray(0.5 * (a + b) + 0.5 * (b - a) * t, dtype)
    f = jnp.asarray(fn(x))
    if not bool(jnp.all(jnp.isfinite(f))):
        raise ValueError(f"f is not finite somewhere on [{a}, {b}].")
    weight = jnp.ones_like(f) if objective == "absolute" else 1 / jnp.abs(f)
    scores = []
    for start in range(0, candidates.shape[0], 4096):
        chunk = jnp.asarray(candidates[start : start + 4096], dtype)
        scores.append(np.asarray(_score(chunk, x, f, weight)))
    scores = np.concatenate(scores)
    best = np.argsort(scores)[:8]

    def exact(coeffs):
        bounds = error_bounds(fn, coeffs, a, b)
        return float(bounds.max_abs_error), float(bounds.max_rel_error)

    refined = [(exact(candidates[k]), k) for k in best]
    key = 0 if objective == "absolute" else 1
    (abs_err, rel_err), k = min(refined, key=lambda item: item[0][key])
    naive = base / scale
    naive_abs, naive_rel = exact(naive)
    return QuantizedFit(
        step=step,
        format=fmt,
        coefficients=tuple(float(v) for v in candidates[k]),
        max_abs_error=abs_err,
        max_rel_error=rel_err,
        naive_coefficients=tuple(float(v) for v in naive),
        naive_max_abs_error=naive_abs,
        naive_max_rel_error=naive_rel,
        objective=objective,
        radius=int(radius),
        candidates=int(candidates.shape[0]),
    )
