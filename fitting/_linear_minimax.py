"""Minimax approximation from any linear space of polynomials: a chosen set of monomials (odd
only for sin, even only for cos, `c0 = 1` fixed...) or Chebyshev polynomials, by linear
programming with an exchange of points.

Find `c` minimising `max_{x in [a, b]} |w(x) (f(x) - P(x) - sum_j c_j phi_j(x))|`, where `P`
is the fixed part (fixed coefficients) and `phi_j` the free basis functions. Such spaces are
often not Haar spaces (odd monomials on `[-1, 1]`, `x^j` with `j >= 1` on an interval through
0), where the Remez exchange (`fitting.remez`, which needs alternation at `n + 2` points) can
fail; the linear program needs no such assumption:

1. on a finite reference set `X` (Chebyshev-spaced points plus every extremum found so far)
   solve `min t` subject to `|w (f - P - Phi c)| <= t` on `X` (`scipy.optimize.linprog`,
   HiGHS), written for the *correction* to the current `c` and scaled to size 1, so the
   solver's absolute tolerances act on relative accuracy (iterative refinement);
2. its optimum `t_X` is a lower bound on the minimax error `E*` (a subset of the constraints);
   the maximum of the error over `[a, b]` (dense sampling plus golden-section refinement of
   each local maximum) is an upper bound;
3. add the local maxima to `X` and repeat until `upper - lower <= rtol upper`.
"""

import abc
import math
import warnings
from collections.abc import Callable, Mapping, Sequence

import equinox as eqx
import numpy as np

from ._checks import check_domain, float64_dtype
from ._compile import evaluate
from ._result import AbstractResult
from ._singularity import on_domain


class AbstractBasis(eqx.Module):
    """Basis functions `phi_j` indexed by integer `j >= 0` on an interval `[a, b]`."""

    @property
    @abc.abstractmethod
    def label(self) -> str:
        """`"monomial"` or `"chebyshev"`."""

    @abc.abstractmethod
    def matrix(self, indices: Sequence[int], x: np.ndarray, a: float, b: float) -> np.ndarray:
        """`M[i, k] = phi_{indices[k]}(x_i)`, shape `(len(x), len(indices))`, float64."""


class MonomialBasis(AbstractBasis):
    """`phi_j(x) = x^j`: the form shading code evaluates by Horner's rule."""

    @property
    def label(self) -> str:
        return "monomial"

    def matrix(self, indices, x, a, b):
        x = np.asarray(x, np.float64)
        return x[:, None] ** np.asarray(indices, np.float64)[None, :]


class ChebyshevBasis(AbstractBasis):
    """`phi_j(x) = T_j(t)`, `t = (2x - a - b) / (b - a)`: well conditioned at any degree."""

    @property
    def label(self) -> str:
        return "chebyshev"

    def matrix(self, indices, x, a, b):
        t = (2 * np.asarray(x, np.float64) - a - b) / (b - a)
        top = max(indices) if len(indices) else 0
        columns = [np.ones_like(t), t]
        for _ in range(2, top + 1):
            columns.append(2 * t * columns[-1] - columns[-2])
        return np.stack([columns[j] for j in indices], axis=-1).reshape(t.shape[0], len(indices))


class LinearMinimax(AbstractResult):
    """Result of `linear_minimax` (numpy arrays and Python numbers).

    - `coefficients`: every coefficient `c_0 .. c_top` in the basis, indexed by its basis
      index (the monomial exponent), ascending: zeros where a monomial is absent, the fixed
      values where fixed, so that they go to `fitting.horner`, `format_error` and
      `error_bounds` as they are (the one coefficient layout of `fitting`).
    - `indices`: the free basis indices `j` (increasing).
    - `fixed`: `(j, value)` pairs of the fixed coefficients.
    - `basis`: the basis label; `domain`: `(a, b)`.
    - `max_error`: the maximum weighted error found over `[a, b]` (an upper bound on `E*` up
      to sampling; the name `MinimaxResult` and `FormatFit` use); `lower_bound`: the linear
      program's optimum on the final reference set (a lower bound on `E*`).
    - `extrema`, `extrema_errors`: the equioscillation points (alternating local maxima of
      `|e|` within `1e-3` of its maximum) and the signed weighted error there.
    - `iterations`; `converged`: whether `max_error - lower_bound <= rtol max_error`.
    """

    indices: tuple[int, ...] = eqx.field(static=True)
    coefficients: np.ndarray
    fixed: tuple[tuple[int, float], ...] = eqx.field(static=True)
    basis: str = eqx.field(static=True)
    domain: tuple[float, float] = eqx.field(static=True)
    max_error: float = eqx.field(static=True)
    lower_bound: float = eqx.field(static=True)
    extrema: np.ndarray
    extrema_errors: np.ndarray
    iterations: int = eqx.field(static=True)
    converged: bool = eqx.field(static=True)

    @property
    def error(self) -> float:
        """Deprecated name of `max_error`."""
        warnings.warn("`LinearMinimax.error` is now `max_error`", DeprecationWarning, stacklevel=2)
        return self.max_error

    def full_coefficients(self) -> np.ndarray:
        """`coefficients` (kept for code written when they held the free ones only)."""
        return np.asarray(self.coefficients)


def dense_coefficients(
    values: Mapping[int, float] | Sequence[tuple[int, float]],
) -> np.ndarray:
    """`{index: value}` -> coefficients `0 .. max index`, zeros where absent."""
    values = dict(values)
    out = np.zeros(max(values) + 1)
    for j, v in values.items():
        out[j] = v
    return out


# Where a relative error at x = 0 is evaluated instead of its limit: far below any float64
# spacing of a domain, so that `x^j / |f(x)|` is the limit for zeros of order <= 3 without
# underflow (`x^3 = 1e-300`).
_LIMIT_OFFSET = 1e-100


def removable_zero(fn: Callable, a: float, b: float, lowest: int, x: np.ndarray) -> bool:
    """Whether `f` vanishes on the sample `x` of `[a, b]` only at `0`, where `f(z) / z^lowest`
    has a finite non-zero limit and keeps its sign on `[a, b]`: then the relative error of a
    polynomial whose powers are all `>= lowest` is continuous, a removable zero."""
    if lowest < 1 or not (a <= 0 <= b):
        return False
    f = evaluate(fn, x)
    zero = f == 0
    if np.any(zero & (x != 0)):
        return False
    inside = _LIMIT_OFFSET if b > 0 else -_LIMIT_OFFSET
    keep = x != 0
    z = np.concatenate([x[keep], [inside]])
    g = np.concatenate([f[keep], evaluate(fn, np.array([inside]))]) / z**lowest
    if not np.all(np.isfinite(g)):
        return False
    magnitude = np.abs(g)
    return bool(np.all(np.sign(g) == np.sign(g[0])) and magnitude.min() > 1e-8 * magnitude.max())


class WeightedError(eqx.Module):
    """`e(x) = w(x) (f(x) - P(x) - sum_j c_j phi_j(x))` for the problem of `linear_minimax`;
    also used to score candidate coefficients (`values`, `maximum`)."""

    fn: Callable
    weight: Callable | None
    a: float = eqx.field(static=True)
    b: float = eqx.field(static=True)
    basis: AbstractBasis
    indices: tuple[int, ...] = eqx.field(static=True)
    fixed: tuple[tuple[int, float], ...] = eqx.field(static=True)
    relative: bool = eqx.field(static=True)

    def parts(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`(w (f - P), w Phi, f)` at points `x`: the target, the design matrix, `f`.

        A relative error at a zero of `f` at `x = 0` is taken as its limit (a removable zero
        when every monomial vanishes there at least as fast as `f`, as odd-only fits of
        `tan` on `[0, b]`): the point is moved `_LIMIT_OFFSET` into the domain, so close that
        the rows are the limit to the last bit.
        """
        f = evaluate(self.fn, x)
        if self.relative:
            at_zero = (f == 0) & (x == 0)
            if np.any(at_zero):
                x = np.where(at_zero, _LIMIT_OFFSET if self.b > 0 else -_LIMIT_OFFSET, x)
                f = evaluate(self.fn, x)
        if self.relative:
            w = 1 / np.abs(f)
        elif self.weight is None:
            w = np.ones_like(x)
        else:
            w = evaluate(self.weight, x)
        fixed = np.zeros_like(x)
        if self.fixed:
            idx = [j for j, _ in self.fixed]
            fixed = self.basis.matrix(idx, x, self.a, self.b) @ np.array([v for _, v in self.fixed])
        target = w * (f - fixed)
        design = w[:, None] * self.basis.matrix(self.indices, x, self.a, self.b)
        return target, design, f

    def values(self, coefficients: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Signed weighted error at `x` for free coefficients `coefficients` (shape `(k,)` or
        a batch `(N, k)` giving `(N, len(x))`)."""
        target, design, _ = self.parts(x)
        return target - np.asarray(coefficients) @ design.T

    def paired(self, rows: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Signed weighted error at `x[i]` for the coefficients `rows[i]` (shapes `(P, k)`,
        `(P,)`): one evaluation of `f` for many candidates' brackets."""
        target, design, _ = self.parts(x)
        return target - np.sum(design * rows, axis=1)

    def batch_maxima(
        self, coefficients: np.ndarray, num_samples: int = 4097, peaks: int | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Local maxima of `|e|` on `[a, b]` for each row of `coefficients` (shape `(N, k)`),
        refined on the brackets of a dense Chebyshev-spaced sample (end points included) by
        sampling each bracket densely, round by round. `peaks`: refine only that many
        largest sampled peaks per row (default: all).

        **Returns:** `(row, points, signed errors)`, flat arrays, one entry per peak.
        """
        c = np.atleast_2d(np.asarray(coefficients, np.float64))
        x = dense_points(self.a, self.b, num_samples)
        e = np.abs(self.values(c, x))
        is_peak = np.zeros(e.shape, bool)
        is_peak[:, 1:-1] = (e[:, 1:-1] >= e[:, :-2]) & (e[:, 1:-1] >= e[:, 2:])
        is_peak[:, 0] = e[:, 0] >= e[:, 1]
        is_peak[:, -1] = e[:, -1] >= e[:, -2]
        if peaks is not None:
            ranked = np.where(is_peak, e, -1.0)
            order = np.argsort(-ranked, axis=1, kind="stable")[:, :peaks]
            keep = np.zeros_like(is_peak)
            np.put_along_axis(keep, order, True, axis=1)
            is_peak &= keep
        row, k = np.nonzero(is_peak)
        rows = c[row]
        lo = x[np.maximum(k - 1, 0)]
        hi = x[np.minimum(k + 1, x.shape[0] - 1)]
        # Each round samples 17 points across every bracket (ends included) in one
        # evaluation of f and keeps the best one's neighbours: the bracket shrinks 8 times,
        # so 7 rounds shrink it by 8^-7 ~ 5e-7, where the error is flat to ~1e-13 (relative)
        # next to a smooth maximum, with 7 evaluations of f where golden section needs 30.
        s = np.linspace(0.0, 1.0, 17)
        span = np.arange(k.shape[0])
        best = 0.5 * (lo + hi)
        for _ in range(7):
            points = lo[:, None] + (hi - lo)[:, None] * s[None, :]
            sampled = self.paired(np.repeat(rows, s.shape[0], axis=0), points.ravel())
            j = np.argmax(np.abs(sampled).reshape(points.shape), axis=1)
            best = points[span, j]
            lo = points[span, np.maximum(j - 1, 0)]
            hi = points[span, np.minimum(j + 1, s.shape[0] - 1)]
        refined = best
        values = self.paired(np.vstack([rows, rows]), np.concatenate([refined, x[k]]))
        n = k.shape[0]
        # Per peak keep whichever of the refined point and the sample is larger.
        take = np.abs(values[:n]) >= np.abs(values[n:])
        return row, np.where(take, refined, x[k]), np.where(take, values[:n], values[n:])

    def maxima(self, coefficients: np.ndarray, num_samples: int = 4097) -> tuple:
        """Every local maximum of `|e|` for one coefficient vector: `(points, signed)`."""
        _, points, signed = self.batch_maxima(coefficients, num_samples)
        return points, signed

    def maximum(self, coefficients: np.ndarray, num_samples: int = 4097) -> tuple:
        """`(max |e|, where)` over `[a, b]` for each row of `coefficients` (`(N, k)`; arrays
        of shape `(N,)`) or for one vector (`(k,)`; Python floats). Found: dense sampling,
        then refinement of the 6 largest sampled peaks."""
        c = np.asarray(coefficients, np.float64)
        row, points, signed = self.batch_maxima(c, num_samples, peaks=6)
        n = 1 if c.ndim == 1 else c.shape[0]
        best = np.full(n, -1.0)
        where = np.zeros(n)
        for r, x, e in zip(row, points, np.abs(signed)):
            if e > best[r]:
                best[r], where[r] = e, x
        if c.ndim == 1:
            return float(best[0]), float(where[0])
        return best, where


def found_error(
    fn: Callable,
    coefficients,
    a: float,
    b: float,
    *,
    weight="absolute",
    basis: AbstractBasis = MonomialBasis(),
) -> tuple[float, float]:
    """`(max |w (f - p)|, where)` over `[a, b]` for `p = sum_j c_j phi_j` with all
    coefficients `c_0 .. c_n` given (ascending): dense Chebyshev-spaced sampling (4097 points)
    and golden-section refinement of the largest peaks, in numpy with `fn` compiled once.
    A found maximum (a lower bound, sharp for smooth errors), like `fitting.error_bounds`,
    without its per-function compilation of the refinement. `weight="relative"` where `f`
    vanishes on the samples gives `inf` (or `0` where `p` vanishes there too).
    """
    c = np.asarray(coefficients, np.float64)
    a, b = check_domain(a, b)
    fn = on_domain(fn, a, b)
    if c.ndim != 1 or c.shape[0] == 0 or not np.all(np.isfinite(c)):
        raise ValueError(
            f"`coefficients` must be a non-empty 1-D array of finite numbers; got {c}."
        )
    relative = isinstance(weight, str) and weight == "relative"
    if relative:
        x = dense_points(a, b, 4097)
        f = evaluate(fn, x)
        p = basis.matrix(range(c.shape[0]), x, a, b) @ c
        if np.any(f == 0):
            zero = f == 0
            if np.any(p[zero] != 0):
                return math.inf, float(x[zero][np.argmax(np.abs(p[zero]))])
    problem = WeightedError(
        fn,
        None if isinstance(weight, str) else weight,
        a,
        b,
        basis,
        tuple(range(c.shape[0])),
        (),
        relative,
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        value, where = problem.maximum(c)
    return (value if math.isfinite(value) else math.inf), where


def dense_points(a: float, b: float, count: int) -> np.ndarray:
    """`count` Chebyshev-spaced points of `[a, b]`, both ends included, increasing."""
    t = -np.cos(np.pi * np.arange(count) / (count - 1))
    x = 0.5 * (a + b) + 0.5 * (b - a) * t
    x[0], x[-1] = a, b
    return x


def check_problem(
    fn: Callable,
    a: float,
    b: float,
    indices: Sequence[int],
    fixed: Mapping[int, float] | None,
    weight,
    basis: AbstractBasis,
) -> WeightedError:
    """Validate a linear minimax problem and build its weighted error (`ValueError`s name the
    problem)."""
    float64_dtype()
    a, b = check_domain(a, b)
    if not isinstance(basis, AbstractBasis):
        raise ValueError(
            f"`basis` must be fitting.MonomialBasis() or fitting.ChebyshevBasis(); got {basis!r}."
        )
    fixed = dict(fixed or {})
    for j, v in fixed.items():
        if not isinstance(j, int | np.integer) or isinstance(j, bool) or j < 0:
            raise ValueError(f"Fixed coefficient indices must be integers >= 0; got {j!r}.")
        if not math.isfinite(float(v)):
            raise ValueError(f"Fixed coefficient c{j} must be finite; got {v!r}.")
    try:
        free = [int(j) for j in indices]
    except (TypeError, ValueError):
        raise ValueError(f"The monomials must be integers >= 0; got {indices!r}.") from None
    if any(j < 0 for j in free) or len(set(free)) != len(free):
        raise ValueError(f"The monomials must be distinct integers >= 0; got {list(indices)}.")
    if any(j > 64 for j in free + list(fixed)):
        raise ValueError("Exponents above 64 are not supported (use degree <= 64).")
    free = tuple(sorted(j for j in free if j not in fixed))
    if not free:
        raise ValueError("Nothing to fit: every coefficient is fixed.")
    if isinstance(weight, str):
        if weight not in ("absolute", "relative"):
            raise ValueError(
                f"`weight` must be 'absolute', 'relative' or a positive function; got {weight!r}."
            )
        relative, weight_fn = weight == "relative", None
    elif callable(weight):
        relative, weight_fn = False, weight
    else:
        raise ValueError(
            f"`weight` must be 'absolute', 'relative' or a positive function; got {weight!r}."
        )
    # Strings and numpy functions become formulas; removable singularities their limits;
    # poles between the samples (formulas only: interval arithmetic) are refused.
    fn = on_domain(fn, a, b)
    problem = WeightedError(
        fn,
        weight_fn,
        a,
        b,
        basis,
        free,
        tuple(sorted((int(j), float(v)) for j, v in fixed.items())),
        relative,
    )
    x = dense_points(a, b, 4097)
    f = evaluate(fn, x)
    if not np.all(np.isfinite(f)):
        bad = float(x[np.flatnonzero(~np.isfinite(f))[0]])
        raise ValueError(f"f is not finite at {bad!r} in [{a}, {b}]; choose a domain where it is.")
    if relative and (np.any(f == 0) or np.any(np.sign(f) != np.sign(f[0]))):
        powers = [*free, *(j for j, v in fixed.items() if v != 0)]
        lowest = min(powers)
        if not (basis.label == "monomial" and removable_zero(fn, a, b, lowest, x)):
            raise ValueError(
                f"weight='relative' needs f != 0 on [{a!r}, {b!r}], but f vanishes there; use "
                "'absolute', a domain without zeros, or, for a zero of order k at z = 0, "
                "monomials z^j with j >= k only (odd-only for tan or sin), whose relative "
                "error has a finite limit there."
            )
    if weight_fn is not None:
        w = evaluate(weight_fn, x)
        if not np.all(np.isfinite(w) & (w > 0)):
            raise ValueError("The weight must be finite and positive on the whole domain.")
    return problem


def alternating_extrema(
    points: np.ndarray, signed: np.ndarray, tolerance: float
) -> tuple[np.ndarray, np.ndarray]:
    """The equioscillation points among local maxima `points` (increasing) of a signed error:
    runs of equal sign are merged into their largest member (a flat error near a point shows
    as many sampled peaks), then those within `tolerance` (relative) of the maximum are kept."""
    keep_points, keep_values = [], []
    for x, e in zip(points, signed):
        if keep_values and np.sign(e) == np.sign(keep_values[-1]):
            if abs(e) > abs(keep_values[-1]):
                keep_points[-1], keep_values[-1] = x, e
            continue
        keep_points.append(x)
        keep_values.append(e)
    x, e = np.asarray(keep_points), np.asarray(keep_values)
    level = np.max(np.abs(e))
    keep = np.abs(e) >= level * (1 - tolerance)
    return x[keep], e[keep]


def _lp_correction(residual: np.ndarray, design: np.ndarray) -> tuple[np.ndarray, float]:
    """`d` minimising `max_i |residual_i - (design d)_i|` and that minimum."""
    from scipy.optimize import linprog  # imported when first needed: keeps `import fitting` light

    scale = float(np.max(np.abs(residual)))
    if scale == 0:
        return np.zeros(design.shape[1]), 0.0
    columns = np.max(np.abs(design), axis=0)
    columns = np.where(columns > 0, columns, 1.0)
    m = design / columns
    r = residual / scale
    k = m.shape[1]
    ones = np.ones((m.shape[0], 1))
    a_ub = np.block([[-m, -ones], [m, -ones]])
    b_ub = np.concatenate([-r, r])
    cost = np.zeros(k + 1)
    cost[-1] = 1.0
    message = ""
    # HiGHS's dual simplex first; its interior-point method when the simplex gives up on a
    # badly scaled program.
    for method in ("highs-ds", "highs-ipm"):
        out = linprog(
            cost,
            A_ub=a_ub,
            b_ub=b_ub,
            bounds=[(None, None)] * k + [(0, None)],
            method=method,
            options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10},
        )
        if out.status == 0:
            break
        message = out.message
    else:
        raise ValueError(f"The minimax linear program failed: {message}")
    return out.x[:k] * scale / columns, float(out.x[-1]) * scale


def solve(problem: WeightedError, *, rtol: float, max_steps: int) -> LinearMinimax:
    """Run the exchange for a checked problem (see `linear_minimax`)."""
    k = len(problem.indices)
    reference = dense_points(problem.a, problem.b, max(256, 32 * k))
    target, design, _ = problem.parts(reference)
    coefficients = np.linalg.lstsq(design, target, rcond=None)[0]
    lower, upper, converged, step = 0.0, math.inf, False, 0
    dense = dense_points(problem.a, problem.b, 4097)
    target, design, _ = problem.parts(dense)
    for step in range(1, max_steps + 1):
        on_reference, design_reference, _ = problem.parts(reference)
        correction, level = _lp_correction(
            on_reference - design_reference @ coefficients, design_reference
        )
        coefficients = coefficients + correction
        lower = max(lower, level)
        points, signed = problem.maxima(coefficients)
        upper = float(np.max(np.abs(signed)))
        # Rounding noise of evaluating the weighted error (f - P - Phi c in float64).
        noise = (
            4
            * np.finfo(np.float64).eps
            * float(np.max(np.abs(target) + np.abs(design) @ np.abs(coefficients)))
        )
        if upper - lower <= rtol * upper + noise:
            converged = True
            break
        reference = np.union1d(reference, points)
        # Points closer than rounding level duplicate a constraint (and upset the solver).
        reference = reference[
            np.concatenate([[True], np.diff(reference) > 1e-13 * (problem.b - problem.a)])
        ]
    points, signed = problem.maxima(coefficients)
    max_error = float(np.max(np.abs(signed)))
    points, signed = alternating_extrema(points, signed, 1e-3)
    return LinearMinimax(
        indices=problem.indices,
        coefficients=dense_coefficients(
            [*zip(problem.indices, coefficients.tolist()), *problem.fixed]
        ),
        fixed=problem.fixed,
        basis=problem.basis.label,
        domain=(problem.a, problem.b),
        max_error=max_error,
        lower_bound=min(lower, max_error),
        extrema=points,
        extrema_errors=signed,
        iterations=step,
        converged=converged,
    )


def linear_minimax(
    fn: Callable,
    a: float,
    b: float,
    indices: Sequence[int],
    *,
    fixed: Mapping[int, float] | None = None,
    weight="absolute",
    basis: AbstractBasis = MonomialBasis(),
    rtol: float = 1e-7,
    max_steps: int = 30,
) -> LinearMinimax:
    """Minimax approximation of `fn` on `[a, b]` by `P + sum_{j in indices} c_j phi_j`.

    **Arguments:**

    - `fn`: scalar JAX (or numpy) function, elementwise, finite on `[a, b]`.
    - `a`, `b`: the interval, `a < b`.
    - `indices`: the basis indices (monomial exponents) allowed, e.g. `range(n + 1)` for
      degree `n`, `(1, 3, 5, 7)` for odd-only.
    - `fixed`: `{j: value}` coefficients held fixed (e.g. `{0: 1.0}`); they are removed from
      `indices` if present.
    - `weight`: `"absolute"`, `"relative"` (`w = 1/|f|`, needs `f != 0`) or a positive
      function `w(x)`.
    - `basis`: `fitting.MonomialBasis()` (default) or `fitting.ChebyshevBasis()`.
    - `rtol`: stop when the found maximum and the lower bound agree to `rtol`.
    - `max_steps`: exchange steps allowed (`converged=False` when they run out).

    **Returns:**

    A `LinearMinimax`.
    """
    if not (0 < rtol < 1):
        raise ValueError(f"`rtol` must lie in (0, 1); got {rtol}.")
    if max_steps < 1:
        raise ValueError(f"`max_steps` must be >= 1; got {max_steps}.")
    problem = check_problem(fn, a, b, indices, fixed, weight, basis)
    return solve(problem, rtol=rtol, max_steps=max_steps)
