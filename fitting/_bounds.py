"""How large is the error of given polynomial coefficients on `[a, b]`? Three answers:

- `error_bounds`: the maximum absolute and relative error over the reals, *found* by dense
  sampling plus local refinement (a lower bound on the true maximum that is sharp to rounding
  for smooth errors);
- `certified_bound`: an *upper* bound over the reals that is rigorous (outward-rounded
  interval arithmetic in a first-order Taylor / mean-value form, see its docstring for the
  proof), for functions given as a formula (`fitting.Expr`);
- `float32_error`: the exact maximum over **every** float32 in `[a, b]` when the polynomial
  is evaluated in float32 by `fitting.horner`, as the renderer does (reference in float64);
  a float32 shorthand for `fitting.format_error(..., Float32(), compiled=True)`, which
  computes it.
"""

import math
from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Bool, Float, Int

from ._chebyshev import from_unit
from ._checks import check_coefficients, check_domain, float64_dtype
from ._compile import evaluate, per_function, read_only, state_jit
from ._exchange import capacity
from ._expr import Expr
from ._format_error import FormatEvaluation, format_error
from ._formats import Float32
from ._interval import Interval, Taylor1
from ._polynomial import horner, polynomial_values
from ._refine import (
    Brackets,
    MonomialError,
    local_maxima,
    refine,
    refined_enough,
    sample_points,
)
from ._result import AbstractResult
from ._singularity import on_domain, removable_limit


class ErrorBounds(AbstractResult):
    """Found maxima of the error of `p` against `f` on `[a, b]` (see `error_bounds`).

    - `max_abs_error`, `argmax_abs`: `max |f - p|` and where.
    - `max_rel_error`, `argmax_rel`: `max |f - p| / |f|` and where; at a zero of `f` that `p`
      shares (odd `f` with odd monomials at 0), the relative error there is its limit
      (infinite where `p` does not vanish with `f`).
    """

    max_abs_error: Float[Array, ""]
    argmax_abs: Float[Array, ""]
    max_rel_error: Float[Array, ""]
    argmax_rel: Float[Array, ""]


def _peaks(c, a, b, t, f, num_peaks: int):
    """The `num_peaks` largest local maxima of the sampled absolute and relative errors of
    `c` as brackets (absolute first), and the grid's largest values; `f` at the equispaced
    unit points `t`."""
    absolute = MonomialError(c, a, b)(t, f, jnp.ones_like(f))
    relative = absolute / jnp.abs(f)
    step = t[1] - t[0]

    def brackets_of(e):
        magnitude = jnp.where(jnp.isnan(e), jnp.inf, jnp.abs(e))
        k = local_maxima(magnitude, num_peaks)
        sign = jnp.where(e[k] < 0, -1.0, 1.0).astype(t.dtype)
        lo, hi = jnp.maximum(t[k] - step, t[0]), jnp.minimum(t[k] + step, t[-1])
        below, above = jnp.maximum(k - 1, 0), jnp.minimum(k + 1, t.shape[0] - 1)
        return Brackets(
            lo=lo,
            v_lo=sign * e[below],
            x=t[k],
            v=sign * e[k],
            f=f[k],
            w=jnp.ones_like(lo),
            hi=hi,
            v_hi=sign * e[above],
            sign=sign,
            improved=jnp.full(k.shape, jnp.inf, t.dtype),
        ), jnp.max(magnitude)

    (abs_brackets, abs_max), (rel_brackets, rel_max) = map(brackets_of, (absolute, relative))
    rel_brackets = eqx.tree_at(lambda r: r.w, rel_brackets, 1 / jnp.abs(rel_brackets.f))
    brackets = jax.tree.map(lambda u, v: jnp.concatenate([u, v]), abs_brackets, rel_brackets)
    return brackets, jnp.stack([abs_max, rel_max])


class _Search(eqx.Module):
    """`error_bounds`'s search between two evaluations of `f`: the brackets (`2 P`, the
    absolute error's peaks first), the `points` where `f` is wanted next, the grid's largest
    absolute and relative errors, the rounds done, whether to stop, and whether it has not
    started (`fresh`: the first step finds the peaks on the grid)."""

    brackets: Brackets
    points: Float[Array, "P2 L1"]
    grid_max: Float[Array, " 2"]
    rounds: Int[Array, ""]
    done: Bool[Array, ""]
    fresh: Bool[Array, ""]


def _initial_search(peaks: int, samples: int) -> _Search:
    """The search before its first step (numpy leaves: building it compiles nothing)."""
    zeros = np.zeros(2 * peaks)
    return _Search(
        brackets=Brackets(*([zeros] * 8), sign=np.ones(2 * peaks), improved=zeros),
        points=np.zeros((2 * peaks, samples + 1)),
        grid_max=np.zeros(2),
        rounds=np.zeros((), np.int32),
        done=np.asarray(False),
        fresh=np.asarray(True),
    )


def _search_step(state, c, a, b, t, f_grid, f):
    """The first step finds the peaks on the grid (`t`, `f_grid`); each later one refines
    them with `f` at `state.points`."""
    half = state.brackets.x.shape[0] // 2

    def first():
        return _peaks(c, a, b, t, f_grid, half)

    def later():
        w = jnp.concatenate([jnp.ones_like(f[:half]), 1 / jnp.abs(f[half:])])
        return refine(MonomialError(c, a, b), state.brackets, state.points, f, w), state.grid_max

    brackets, grid_max = jax.lax.cond(state.fresh, first, later)
    rounds = jnp.where(state.fresh, 0, state.rounds + 1).astype(jnp.int32)
    eps = float(jnp.finfo(c.dtype).eps)
    settled = refined_enough(brackets, jnp.ones_like(brackets.x, bool), 4 * eps, rounds)
    return _Search(
        brackets=brackets,
        points=sample_points(brackets, state.points.shape[1] - 1),
        grid_max=grid_max,
        rounds=rounds,
        done=settled & ~state.fresh,
        fresh=jnp.asarray(False),
    )


_search_jit = state_jit(_search_step)


def error_bounds(
    fn: Callable,
    coefficients: Float[ArrayLike, " n"],
    a: float,
    b: float,
    *,
    num_samples: int = 16385,
    num_peaks: int = 32,
) -> ErrorBounds:
    """Maximum absolute and relative error of `p = horner(coefficients, .)` against `fn` on
    `[a, b]`, found by sampling `num_samples` equispaced points and refining the `num_peaks`
    largest local maxima of each sampled error (`fitting._refine`: equispaced samples and the
    parabola's vertex, round by round, to a few ulps). Computed in float64. `fn` is evaluated
    in a small program of its own; the search is compiled once for every function.

    This is a found maximum (never above the true one, up to rounding); for a guarantee use
    `certified_bound`. Raises `ValueError` if `fn` is not finite on the samples, or is a
    `fitting.Expr` with a pole or singularity anywhere in `[a, b]` (interval arithmetic,
    `fitting.find_singularity`): a found maximum would then be meaningless.

    **Arguments:**

    - `fn`: scalar JAX function, finite on `[a, b]`.
    - `coefficients`: ascending powers, shape `(n,)`.
    - `a`, `b`: the interval, `a < b`.

    **Returns:**

    An `ErrorBounds`.
    """
    a, b = check_domain(a, b)
    c = check_coefficients(coefficients)
    if num_samples < 3 or num_peaks < 1:
        raise ValueError("`num_samples` must be >= 3 and `num_peaks` >= 1.")
    float64_dtype()
    fn = on_domain(fn, a, b)
    t = np.linspace(-1.0, 1.0, num_samples)
    f = _sampled(fn, a, b, num_samples)
    t, f, limits = _shared_zeros(fn, c, a, b, t, f)
    padded = np.zeros(capacity(c.shape[0]))
    padded[: c.shape[0]] = c
    peaks = min(num_peaks, num_samples)
    args = jax.device_put((padded, np.float64(a), np.float64(b), t, f))
    state = _initial_search(peaks, 16)
    values = np.zeros(state.points.shape)
    while True:
        state = _search_jit(state, *args, values)
        if bool(state.done):
            break
        u = np.asarray(state.points)
        values = evaluate(fn, from_unit(u.ravel(), a, b)).reshape(u.shape)
    brackets, grid_max = jax.device_get((state.brackets, state.grid_max))
    v, x = brackets.v, brackets.x
    answers = []
    for part, largest in zip(np.split(np.arange(2 * peaks), 2), grid_max):
        k = part[np.argmax(v[part])]
        # The grid can only be above the refined peaks where a NaN was counted as inf.
        value = max(float(v[k]), float(largest)) if np.isfinite(largest) else math.inf
        answers.append((value, float(from_unit(x[k], a, b))))
    (e_abs, x_abs), (e_rel, x_rel) = answers
    for z0, limit in limits:
        if not limit <= e_rel:
            e_rel, x_rel = limit, z0
    # `device_put`, not `jnp.float64`, which compiles a small program.
    return ErrorBounds(*jax.device_put(tuple(map(np.float64, (e_abs, x_abs, e_rel, x_rel)))))


def _relative_error(fn: Callable, c: np.ndarray) -> Callable:
    coefficients = jnp.asarray(c, jnp.float64)

    def error(z):
        f = fn(z)
        return jnp.abs(f - horner(coefficients, z)) / jnp.abs(f)

    return error


def _shared_zeros(fn, c, a, b, t, f):
    """Where a sample of `f` is exactly 0 and `p` vanishes there too (odd `f` and odd
    monomials at 0, `z g(z)`), the relative error `|f - p| / |f|` is 0/0 at that point and
    its value is its limit (`removable_limit`, extrapolated from nearby values): returns the
    grid with each such sample moved a millionth of a step inside (so the search sees the
    error's values next to the zero, never the 0/0), and the `(z0, limit)` pairs. Where `p`
    does not vanish with `f` (or the limit does not exist) the grid is returned as it is, and
    the relative error is infinite."""
    zero = f == 0
    if not np.any(zero):
        return t, f, []
    x0 = from_unit(t[zero], a, b)
    p0 = polynomial_values(c, x0)
    if np.any(p0 != 0):
        return t, f, []
    error = _relative_error(fn, c)
    limits = []
    for z0 in x0:
        limit = removable_limit(error, float(z0), a, b)
        if limit is None:
            return t, f, []
        limits.append((float(z0), abs(limit[0])))
    t = t.copy()
    f = f.copy()
    inward = np.where(t[zero] < 0, 1.0, -1.0) if t.shape[0] > 1 else np.zeros(1)
    step = (t[1] - t[0]) if t.shape[0] > 1 else 0.0
    t[zero] = t[zero] + inward * 1e-6 * step
    f[zero] = evaluate(fn, from_unit(t[zero], a, b))
    return t, f, limits


@per_function
def _sampled(fn: Callable, a: float, b: float, count: int) -> np.ndarray:
    """`fn` on `count` equispaced points of `[a, b]`, checked finite (and, for a
    `fitting.Expr`, bounded in between)."""
    x = np.linspace(a, b, count)
    f = evaluate(fn, x)
    if not np.all(np.isfinite(f)):
        raise ValueError(f"f is not finite somewhere on [{a}, {b}]; choose a domain where it is.")
    return read_only(f)


class CertifiedBound(AbstractResult):
    """Rigorous upper bounds over the reals (see `certified_bound`).

    - `abs_upper`: `>= max_{x in [a, b]} |f(x) - p(x)|`.
    - `rel_upper`: `>= max |f(x) - p(x)| / |f(x)|` (`inf` if `f` may vanish, except at a zero
      at 0 that `p` shares exactly, where the relative error's limit is bounded).
    - `libm_functions`: transcendental functions the formula used; the bound assumes their
      float64 implementations are accurate to 4 ulps (empty: the bound relies only on IEEE 754
      correctly rounded `+ - * / sqrt`).
    """

    abs_upper: float = eqx.field(static=True)
    rel_upper: float = eqx.field(static=True)
    libm_functions: tuple[str, ...] = eqx.field(static=True)


# Adaptive refinement of `certified_bound`: split cells whose bound exceeds the largest error
# found at a midpoint by this factor, for at most this many rounds and cells.
_SLACK = 1.0001
_MAX_ROUNDS = 48
_MAX_CELLS = 2**17


def certified_bound(
    expr: Expr | str,
    coefficients: Float[ArrayLike, " n"],
    a: float,
    b: float,
    *,
    num_cells: int = 8192,
) -> CertifiedBound:
    """A rigorous upper bound on `|f - p|` and `|f - p| / |f|` over the real interval
    `[a, b]`, for `f` given as a formula and `p = sum_j c_j x^j`, each `c_j` any real within
    one ulp of the given float64 (so a printed decimal such as `0.64` is covered exactly).

    **Method (interval arithmetic, mean-value form).** Split `[a', b']` into `num_cells`
    cells `X_k = [x_k, x_{k+1}]` whose union covers it, where `a' <= a` and `b' >= b` are the
    floats one ulp outside (so a formula endpoint such as `sqrt(2)` is covered too). Let
    `e = f - p` and `m_k` a float in `X_k`. By the mean value theorem, for `x in X_k` there is
    `xi in X_k` with `e(x) = e(m_k) + e'(xi) (x - m_k)`, so

        |e(x)| <= |E(m_k)| + |E'(X_k)| r_k,    r_k = max(m_k - x_k, x_{k+1} - m_k),

    where `E(m_k)` is an interval containing `e(m_k)` and `E'(X_k)` an interval containing
    `e'(X_k)`, both from forward-mode interval arithmetic (`fitting._interval.Taylor1`) on the
    formula and on Horner's form of `p`. Every interval operation rounds outward, so each
    enclosure contains the exact real value (the only assumption: libm accuracy, see
    `CertifiedBound.libm_functions`). The bound is the maximum over cells of the right-hand
    side, computed with upward rounding; cells whose bound exceeds the largest error found
    at a midpoint by more than 0.01 % are bisected (at most 48 rounds, 2^17 cells), which
    keeps the relative bound tight next to a zero of `f`. Relative: `|e(x)| / |f(x)| <=
    (that cell's bound) / min |F(X_k)|`; on the cells holding a zero at 0 that `f` and `p`
    share exactly (proved by interval arithmetic: `F([0, 0]) = P([0, 0]) = [0, 0]`, as for an
    odd `f` and odd monomials), `max |E'(X_k)| / min |F'(X_k)|` instead, by the mean value
    theorem (`e(x) = e'(xi) x`, `f(x) = f'(eta) x`), which bounds the limit there. The
    overestimate is `O(max|e''| r^2)`, negligible for thousands of cells.
    If `f` is undefined somewhere on a cell (sqrt of a negative, division by 0), the enclosure
    is `[-inf, inf]` and the bound is `inf`: never a silently finite number.

    **Arguments:**

    - `expr`: a `fitting.Expr` or formula string in `z`.
    - `coefficients`: ascending powers, shape `(n,)`.
    - `a`, `b`: the interval, `a < b`.
    - `num_cells`: number of cells.

    **Returns:**

    A `CertifiedBound` (Python floats).
    """
    if isinstance(expr, str):
        expr = Expr(expr)
    if not isinstance(expr, Expr):
        raise ValueError(
            "certified_bound needs f as a formula (fitting.Expr or a string) so it can be "
            f"evaluated in interval arithmetic; got {type(expr).__name__}."
        )
    a, b = check_domain(a, b)
    c = check_coefficients(coefficients)
    if num_cells < 1:
        raise ValueError(f"`num_cells` must be >= 1; got {num_cells}.")
    lo_end = np.nextafter(a, -np.inf)
    hi_end = np.nextafter(b, np.inf)
    edges = np.linspace(lo_end, hi_end, num_cells + 1)
    edges[0], edges[-1] = lo_end, hi_end
    edges = np.maximum.accumulate(edges)
    cell_lo, cell_hi = edges[:-1], edges[1:]

    def polynomial(x: Taylor1) -> Taylor1:
        out = Taylor1.constant(Interval.real(np.full_like(x.value.lo, c[-1])))
        for coefficient in c[-2::-1]:
            out = out * x + Taylor1.constant(Interval.real(np.full_like(x.value.lo, coefficient)))
        return out

    def cells(lo, hi):
        """Per cell: the abs bound, the rel bound, and the error and |f| at its midpoint
        (estimates of the true maxima, to decide where to split)."""
        mid = np.clip(0.5 * (lo + hi), lo, hi)
        radius = np.nextafter(np.maximum(mid - lo, hi - mid), np.inf)
        with np.errstate(all="ignore"):
            at_mid = Taylor1.variable(Interval.point(mid))
            on_cell = Taylor1.variable(Interval(lo, hi))
            f_mid = expr.taylor1(at_mid).value
            e_mid = (expr.taylor1(at_mid) - polynomial(at_mid)).value
            f_cell = expr.taylor1(on_cell).value
            e_slope = (expr.taylor1(on_cell) - polynomial(on_cell)).derivative
            bound = np.nextafter(
                e_mid.magnitude() + np.nextafter(e_slope.magnitude() * radius, np.inf), np.inf
            )
            bound = np.where(np.isnan(bound), np.inf, bound)
            f_min = f_cell.mignitude()
            rel = np.where(f_min > 0, np.nextafter(bound / f_min, np.inf), np.inf)
            if shared_zero is not None:
                # On a cell holding the shared zero z0 (e(z0) = f(z0) = 0 exactly), the mean
                # value theorem gives e(x) = e'(xi) (x - z0) and f(x) = f'(eta) (x - z0):
                # |e / f| <= max |e'| / min |f'| over the cell.
                holds = (lo <= shared_zero) & (shared_zero <= hi)
                f_slope = expr.taylor1(on_cell).derivative.mignitude()
                ratio = np.nextafter(e_slope.magnitude() / f_slope, np.inf)
                rel = np.where(holds & (f_slope > 0) & ~np.isnan(ratio), ratio, rel)
            found_rel = e_mid.mignitude() / f_mid.magnitude()
        return bound, rel, e_mid.mignitude(), np.where(np.isfinite(found_rel), found_rel, 0.0)

    # A zero that f and p share exactly (odd f and odd monomials at 0): the relative error
    # has a finite limit there, bounded on the cells holding it by the mean value theorem.
    shared_zero = None
    if a <= 0.0 <= b:
        origin = Interval.point(np.zeros(1))
        with np.errstate(all="ignore"):
            exact = (
                expr.enclose(origin).is_zero()
                & polynomial(Taylor1.variable(origin)).value.is_zero()
            )
        shared_zero = 0.0 if bool(exact[0]) else None
    bound, rel, found_abs, found_rel = cells(cell_lo, cell_hi)
    # Adaptive refinement: where a cell's bound exceeds the largest error found at a midpoint
    # by more than `_SLACK`, split it in two, until none does or the budget is spent. The
    # uniform cells are tight for the absolute error; near a zero of f (relative error on
    # [1e-6, b]) the first cell's |f| varies by orders of magnitude, and bisection towards
    # the zero brings the relative bound down to the found error.
    for _ in range(_MAX_ROUNDS):
        loose = ((bound > _SLACK * found_abs.max()) & (bound > 0)) | (
            np.isfinite(rel) & (rel > _SLACK * found_rel.max())
        )
        loose &= np.nextafter(cell_lo, np.inf) < cell_hi  # a cell of one float stays
        count = int(loose.sum())
        if count == 0 or cell_lo.shape[0] + count > _MAX_CELLS:
            break
        lo, hi = cell_lo[loose], cell_hi[loose]
        middle = np.clip(0.5 * (lo + hi), lo, hi)
        new_lo, new_hi = np.concatenate([lo, middle]), np.concatenate([middle, hi])
        parts = cells(new_lo, new_hi)
        keep = ~loose
        cell_lo = np.concatenate([cell_lo[keep], new_lo])
        cell_hi = np.concatenate([cell_hi[keep], new_hi])
        bound, rel, found_abs, found_rel = (
            np.concatenate([old[keep], new])
            for old, new in zip((bound, rel, found_abs, found_rel), parts)
        )
    return CertifiedBound(float(bound.max()), float(rel.max()), expr.uses_libm)


def float32_grid(a: float, b: float) -> tuple[int, int]:
    """Ordered integer keys `(first, last)` of the float32 numbers in `[a, b]`: key `k >= 0`
    is the float32 with bit pattern `k`, key `-k` its negative. Keys are consecutive exactly
    when the floats are, so `np.arange(first, last + 1)` enumerates every float32 in `[a, b]`.
    """
    lo = np.float32(a)
    if float(lo) < a:
        lo = np.nextafter(lo, np.float32(np.inf))
    hi = np.float32(b)
    if float(hi) > b:
        hi = np.nextafter(hi, np.float32(-np.inf))
    return _key(lo), _key(hi)


def _key(x: np.float32) -> int:
    bits = int(np.asarray(x, np.float32).view(np.uint32))
    return -(bits & 0x7FFFFFFF) if bits & 0x80000000 else bits


def keys_to_float32(keys: np.ndarray) -> np.ndarray:
    """Inverse of the key map of `float32_grid`."""
    keys = np.asarray(keys, np.int64)
    bits = np.where(keys < 0, (-keys) | 0x80000000, keys).astype(np.uint32)
    return bits.view(np.float32)


# `float32_error` computes what `format_error(..., Float32(), compiled=True)` computes and
# returns the same type, under the same field names; the old name stays for user code.
Float32Error = FormatEvaluation


def float32_error(
    fn: Callable,
    coefficients: Float[ArrayLike, " n"],
    a: float,
    b: float,
    *,
    max_count: int = 2**27,
    chunk: int = 2**22,
) -> FormatEvaluation:
    """Exact maximum absolute and relative error over every float32 `x` in `[a, b]` of
    `p32(x) = horner(float32(coefficients), x)` evaluated in float32 (one multiply and one add
    per degree, as a shader does), against `fn(x)` evaluated in float64.

    The float32 shorthand of `fitting.format_error(fn, coefficients, a, b, fitting.Float32(),
    compiled=True)`, which computes it (every float32 of `[a, b]` enumerated by its bit
    pattern; for `[sqrt(2), 2]` that is 4.9 million numbers), refusing rather than sampling
    an interval of more than `max_count` numbers. Two evaluations are checked: strict IEEE
    float32 (separately rounded multiply and add) and the XLA-compiled `fitting.horner` that
    the renderer runs (which may use fused multiply-adds). For float16, bfloat16, fused
    multiply-adds or a Chebyshev basis call `format_error` directly.

    **Arguments:**

    - `fn`: scalar JAX function (evaluated in float64).
    - `coefficients`: ascending powers; rounded to float32 as a shader would store them.
    - `a`, `b`: the interval, `a < b`.
    - `max_count`: refuse (ValueError) intervals holding more float32 numbers than this.
    - `chunk`: numbers evaluated per batch (memory).

    **Returns:**

    A `FormatEvaluation` (Python floats; `fitting.Float32Error` is the same type), with
    `compiled_max_abs_error` and `compiled_max_rel_error` set.

    **Raises:**

    `ValueError` if float64 is not enabled (the reference needs it), if the interval has no
    float32 number or more than `max_count`, or if `fn` is not finite at some float32 point.
    """
    a, b = check_domain(a, b)
    c = check_coefficients(coefficients)
    fn = on_domain(fn, a, b)
    first, last = float32_grid(a, b)
    count = last - first + 1
    if count < 1:
        raise ValueError(f"[{a}, {b}] contains no float32 number.")
    if count > max_count:
        raise ValueError(
            f"[{a}, {b}] holds {count} float32 numbers, more than max_count = {max_count}; "
            "pass a larger max_count or a shorter interval."
        )
    return format_error(fn, c, a, b, Float32(), compiled=True, max_count=max_count, chunk=chunk)
