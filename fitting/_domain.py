"""Recover the interval a printed polynomial was fitted on, from its printed digits alone.

The paper prints `1/sqrt(2+z) ~ 0.64 - 0.07 z` (eq. 8) and `0.681 - 0.119 z + 0.014 z^2`
(eq. 9) and never says on which interval of `z`. A fitting method (minimax for absolute or
relative error, Chebyshev interpolation, truncated Chebyshev series) maps an interval `[a, b]`
to coefficients; an interval is *consistent* with the print when every coefficient of every
printed degree, computed on `[a, b]`, rounds to the printed digits
(`|c_k(a, b) - printed_k| <= 0.5 10^-d`). This module scans `[a, b]` and reports the
consistent set: on a 2-D grid in (centre, half-width) and, more finely, on the line of
intervals with a fixed right end (for the paper, `b = 2`: `z = 2 cos(theta)` with `theta` the
angle between the two unit normals being averaged, `theta = 0` gives `z = 2`, so an interval
`[2 cos(theta_max), 2]` covers every pair of normals at most `theta_max` apart).
"""

import math
from collections.abc import Callable, Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._chebyshev import first_kind_points, from_unit, to_monomial, vandermonde
from ._checks import float64_dtype
from ._remez import remez_batch
from ._result import AbstractResult
from ._singularity import as_callable
from ._status import status_names

RECOVERY_METHODS = ("minimax", "minimax_relative", "interpolant", "series")


@eqx.filter_jit
def _chebyshev_batch(fn, a, b, degree, num_points):
    t = jnp.asarray(first_kind_points(num_points), a.dtype)
    basis = vandermonde(t, degree + 1)

    def one(lo, hi):
        q = (2.0 / num_points) * (basis.T @ fn(from_unit(t, lo, hi)))
        q = q.at[0].multiply(0.5)
        return to_monomial(q, lo, hi)

    return jax.vmap(one)(a, b)


def batch_coefficients(
    fn: Callable, a: np.ndarray, b: np.ndarray, degree: int, method: str
) -> np.ndarray:
    """Ascending monomial coefficients, shape `(k, degree + 1)`, of the degree-`degree` fit by
    `method` (one of `RECOVERY_METHODS`) on each interval `[a_i, b_i]`; NaN rows where the fit
    failed."""
    dtype = float64_dtype()
    fn = as_callable(fn)
    a = jnp.asarray(a, dtype)
    b = jnp.asarray(b, dtype)
    if method in ("minimax", "minimax_relative"):
        weight = "absolute" if method == "minimax" else "relative"
        # An interval whose exchange fails is no candidate (NaN), not an error.
        fit = remez_batch(fn, a, b, degree, weight=weight, throw=False)
        c = np.asarray(fit.coefficients)
        ok = status_names(fit.result) == "successful"
        return np.where(ok[:, None], c, np.nan)
    if method == "interpolant":
        return np.asarray(_chebyshev_batch(fn, a, b, degree, degree + 1))
    if method == "series":
        return np.asarray(_chebyshev_batch(fn, a, b, degree, 256))
    raise ValueError(f"Unknown fitting method {method!r}; choose one of {RECOVERY_METHODS}.")


def consistent(
    fn: Callable,
    printed: Sequence[Sequence[float]],
    decimals: Sequence[int],
    a: np.ndarray,
    b: np.ndarray,
    method: str = "minimax",
) -> np.ndarray:
    """Boolean mask, shape of `a`: True where the fit by `method` on `[a_i, b_i]` reproduces
    every printed polynomial (ascending coefficients `printed[j]`, degree `len - 1`) to its
    `decimals[j]` digits."""
    if len(printed) != len(decimals) or not printed:
        raise ValueError("Give one number of decimals per printed polynomial.")
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    if np.any(a >= b):
        raise ValueError("Every interval needs a < b.")
    mask = np.ones(a.shape, bool)
    for coefficients, d in zip(printed, decimals):
        target = np.asarray(coefficients, np.float64)
        c = batch_coefficients(fn, a.ravel(), b.ravel(), target.shape[0] - 1, method)
        half_unit = 0.5 * 10.0 ** (-d) * (1 + 1e-9)
        ok = np.all(np.abs(c - target) <= half_unit, axis=1)
        mask &= ok.reshape(a.shape)
    return mask


class DomainRecovery(AbstractResult):
    """Consistent intervals for one fitting method (see `recover_domain`).

    - `method`: the fitting method.
    - `grid_count`, `grid_total`: consistent / scanned intervals on the 2-D grid.
    - `a_range`, `b_range`, `centre_range`, `halfwidth_range`: bounding ranges of the
      consistent intervals on the 2-D grid (None if none).
    - `right_end`: the fixed right end `b` of the 1-D scan.
    - `left_range`: consistent `a` on that line (min, max), at `left_step` resolution;
      `left_contiguous`: whether every scanned `a` between them is consistent too.
    - `theta_max_deg`: `arccos(a / 2)` for `left_range`, in degrees (the largest angle between
      normals that the interval `[a, 2]` covers), when `right_end == 2`.
    - `contains`: for each named test interval, whether it is consistent.
    """

    method: str
    grid_count: int
    grid_total: int
    a_range: tuple[float, float] | None
    b_range: tuple[float, float] | None
    centre_range: tuple[float, float] | None
    halfwidth_range: tuple[float, float] | None
    right_end: float
    left_range: tuple[float, float] | None
    left_contiguous: bool
    left_step: float
    theta_max_deg: tuple[float, float] | None
    contains: dict


def _span(values: np.ndarray) -> tuple[float, float] | None:
    return (float(values.min()), float(values.max())) if values.size else None


def recover_domain(
    fn: Callable,
    printed: Sequence[Sequence[float]],
    decimals: Sequence[int],
    *,
    method: str = "minimax",
    centre: tuple[float, float] = (1.0, 2.2),
    halfwidth: tuple[float, float] = (0.01, 1.0),
    grid: tuple[int, int] = (49, 34),
    right_end: float = 2.0,
    left: tuple[float, float] = (1.0, 1.9),
    left_step: float = 0.001,
    test_intervals: dict | None = None,
) -> DomainRecovery:
    """Scan intervals `[a, b]` for those on which `method` reproduces the printed digits.

    **Arguments:**

    - `fn`: the approximated function (for the paper, `Expr("1/sqrt(2+z)")`).
    - `printed`: printed polynomials, ascending coefficients, one per degree.
    - `decimals`: digits after the decimal point each was printed with.
    - `method`: one of `RECOVERY_METHODS`.
    - `centre`, `halfwidth`, `grid`: the 2-D scan over `(a + b) / 2` and `(b - a) / 2`, with
      `grid = (num_centres, num_halfwidths)` points (intervals leaving `fn`'s domain must not
      be included: keep `a` above any singularity).
    - `right_end`, `left`, `left_step`: the 1-D scan of `[a, right_end]`, `a` from `left[0]` to
      `left[1]` in steps of `left_step`.
    - `test_intervals`: name -> `(a, b)` to test individually.

    **Returns:**

    A `DomainRecovery`.
    """
    if method not in RECOVERY_METHODS:
        raise ValueError(f"Unknown fitting method {method!r}; choose one of {RECOVERY_METHODS}.")
    cs, hs = np.meshgrid(
        np.linspace(*centre, grid[0]), np.linspace(*halfwidth, grid[1]), indexing="ij"
    )
    a2, b2 = (cs - hs).ravel(), (cs + hs).ravel()
    count = max(1, int(round((left[1] - left[0]) / left_step)) + 1)
    a1 = np.linspace(left[0], left[1], count)
    names = list(test_intervals or {})
    at = np.array([float(test_intervals[k][0]) for k in names])
    bt = np.array([float(test_intervals[k][1]) for k in names])
    # One batch, so each degree compiles once.
    everything = consistent(
        fn,
        printed,
        decimals,
        np.concatenate([a2, a1, at]),
        np.concatenate([b2, np.full_like(a1, right_end), bt]),
        method,
    )
    mask = everything[: a2.size]
    line = everything[a2.size : a2.size + a1.size]
    tests = dict(zip(names, (bool(x) for x in everything[a2.size + a1.size :])))
    left_range = _span(a1[line])
    contiguous = bool(line.any()) and bool(np.all(np.diff(np.flatnonzero(line)) == 1))
    theta = None
    if left_range is not None and right_end == 2.0:
        theta = tuple(math.degrees(math.acos(min(1.0, max(-1.0, x / 2)))) for x in left_range[::-1])
    return DomainRecovery(
        method=method,
        grid_count=int(mask.sum()),
        grid_total=int(mask.size),
        a_range=_span(a2[mask]),
        b_range=_span(b2[mask]),
        centre_range=_span(cs.ravel()[mask]),
        halfwidth_range=_span(hs.ravel()[mask]),
        right_end=float(right_end),
        left_range=left_range,
        left_contiguous=contiguous,
        left_step=float(left_step),
        theta_max_deg=theta,
        contains=tests,
    )
