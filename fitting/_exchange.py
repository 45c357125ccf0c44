"""The steps of the Remez exchange as pure functions of sampled values of `f` and `w`.

Every step takes the values of `f` and of the weight `w` at points it asked for before, never
`f` itself, so its compiled program is the same for every function, domain and degree up to
a capacity: `fitting.remez` compiles these steps once per capacity (and loads them from JAX's
persistent cache in a new process), and only evaluates the user's function, in a small
program of its own, at the points the steps ask for. `remez_batch` runs the same steps inside
one traced loop (`trace_exchange`), with `f` traced into it.

All arrays live in the unit coordinate `t in [-1, 1]` (`x = from_unit(t, a, b)`), with the
polynomial in the Chebyshev basis, `p(t) = sum_k q_k T_k(t)`. Shapes:

- `M`: the capacity, the static number of reference slots; the first `m = degree + 2` are
  used (`m` is an array, so degrees up to `M - 2` share one program);
- `K = grid_size(M)`: the fixed Chebyshev grid `t_k = -cos(pi k / (K - 1))` (ends included;
  dense near the ends, where minimax errors oscillate fastest);
- `L`: samples per bracket and refinement round.

One exchange iteration:

1. `select`: solve the levelled system on the references for `q` and `E` (`lineax` LU on the
   system padded to `M x M` by an identity block), sample the weighted error on the grid, cut
   it into runs of one sign, keep the runs that reach `|E| / 2` (de la Vallee Poussin: a run
   holding a reference reaches `|E|`; smaller runs are rounding noise at zero crossings),
   merge neighbouring kept runs of one sign, and choose `m` consecutive alternating runs
   that include the largest error. Each chosen run's grid maximum, with its two grid
   neighbours, is a bracket; so is each of the `M` largest runs outside them, to check that
   no other peak of the error rises above the references'.
2. `refine` (repeated): sample `L` equispaced points inside each bracket plus the vertex of
   the parabola through the bracket's three known points, keep the best, and shrink the
   bracket to its neighbours, until no bracket improved by more than `rtol |e| / 4` in the
   last round or has a parabola through its three points that promises more, or the
   brackets reach `16 eps`.
3. The refined extrema are the new references; the fit has converged when they are level:
   `max |e| - min |e_i| <= rtol max |e| + floor` (`floor` the rounding noise of `w (f - p)`).
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
from jaxtyping import Array, Bool, Float, Int

from ._chebyshev import clenshaw_compensated, vandermonde
from ._refine import (
    Brackets,
    ChebyshevError,
    refine,
    refined_enough,
    sample_points,
)
from ._status import RESULTS

# The rounding noise of evaluating `w (f - p)` in a format of machine epsilon `eps` is taken
# as `ROUNDING_ULPS eps max |w| (|f| + sum_k |q_k|)` (`f` rounded to an ulp or so, Clenshaw's
# sum of the Chebyshev coefficients `q_k` to a few ulps of `sum |q_k|`, both scaled by the
# weight, which is large next to a zero of f in a relative fit): an error below it cannot be
# told from rounding (the exchange counts extrema levelled within it as level, and a fit
# whose whole error is below it reports `at_rounding_level`).
ROUNDING_ULPS = 8

# Reference capacities: degrees up to 14 share one program, as do those up to 62, 254 and 1022.
CAPACITIES = (16, 64, 256, 1024)


def capacity(m: int) -> int:
    """The smallest reference capacity holding `m` references."""
    for size in CAPACITIES:
        if m <= size:
            return size
    raise ValueError(f"{m} references exceed the largest capacity {CAPACITIES[-1]}.")


def grid_size(capacity: int) -> int:
    """Points of the sampling grid of a capacity: 64 per reference slot, plus one."""
    return 64 * capacity + 1


def unit_grid(size: int) -> np.ndarray:
    """The Chebyshev grid `-cos(pi k / (size - 1))`, `k = 0 .. size - 1`, float64, ends exactly
    -1 and 1."""
    t = -np.cos(np.pi * np.arange(size) / (size - 1))
    t[0], t[-1] = -1.0, 1.0
    return t


def initial_references(m: int, capacity: int) -> np.ndarray:
    """The Chebyshev extrema `-cos(pi i / (m - 1))`, `m >= 2`, in the first `m` of `capacity`
    slots (the unused rest hold `1`)."""
    t = np.ones(capacity)
    t[:m] = -np.cos(np.pi * np.arange(m) / (m - 1))
    t[0], t[m - 1] = -1.0, 1.0
    return t


class Selection(eqx.Module):
    """What `select` found for the polynomial levelled on the references.

    - `q`: Chebyshev coefficients, `(M - 1,)`, zero beyond degree `m - 2`.
    - `levelled`: `|E|` of the levelled system.
    - `brackets`: the chosen alternating runs (first `m` slots).
    - `alternating`: whether `m` alternating runs were found.
    - `grid_max`: `max |e|` over the grid; `scale`: `max |w f|` over it; `noise`: the rounding
      noise `max |w| (eps (|f| + sum |q|) + f_noise)` over it.
    - `result`: the linear solve's status.
    - `tolerance`: how far (relative) refinement goes in this iteration: `rtol / 4`, or a
      thousandth of the spread the grid shows if that is larger (early iterations, far from
      level, need no extrema to `rtol`: the exchange converges from rough ones).
    """

    q: Float[Array, " n"]
    levelled: Float[Array, ""]
    brackets: Brackets
    alternating: Bool[Array, ""]
    grid_max: Float[Array, ""]
    scale: Float[Array, ""]
    noise: Float[Array, ""]
    result: RESULTS
    tolerance: Float[Array, ""]


def levelled_solve(
    t: Float[Array, " M"], f: Float[Array, " M"], w: Float[Array, " M"], m: Int[Array, ""]
) -> tuple[Float[Array, " n"], Float[Array, ""], RESULTS]:
    """Solve `sum_k q_k T_k(t_i) + (-1)^i E / w_i = f_i`, `i < m`, for `q` (degree `m - 2`)
    and `E`. Padded to `M x M` with an identity block, so one program serves every `m`."""
    capacity = t.shape[0]
    i = jnp.arange(capacity)
    active = i < m
    alternation = jnp.where(i % 2 == 0, 1.0, -1.0).astype(t.dtype)
    chebyshev = vandermonde(t, capacity)  # (M, M): T_j(t_i)
    column = i[None, :]
    row = i[:, None]
    n = m - 1
    matrix = jnp.where(
        active[:, None],
        jnp.where(
            column < n,
            chebyshev,
            jnp.where(column == n, (alternation / w)[:, None], 0.0),
        ),
        (row == column).astype(t.dtype),
    )
    rhs = jnp.where(active, f, 0.0)
    solution = lx.linear_solve(lx.MatrixLinearOperator(matrix), rhs, lx.LU(), throw=False)
    q = jnp.where(i[:-1] < n, solution.value[:-1], 0.0)
    levelled = solution.value[n]
    return q, levelled, RESULTS.promote(solution.result)


_BLOCK = 64


def _prefix_sum(x: Array) -> Array:
    """Inclusive prefix sums of a 1-D array (integers exactly, up to 2^53), as two matrix
    products over blocks of 64: XLA's CPU cumsum of a few thousand elements under the quick
    compile options costs milliseconds (a reduce-window of quadratic work), this tens of
    microseconds."""
    size = x.shape[0]
    blocks = -(-size // _BLOCK)
    padded = jnp.zeros(blocks * _BLOCK, jnp.float64).at[:size].set(x.astype(jnp.float64))
    rows = padded.reshape(blocks, _BLOCK)
    upper = jnp.triu(jnp.ones((_BLOCK, _BLOCK), jnp.float64))
    within = rows @ upper
    lower = jnp.tril(jnp.ones((blocks, blocks), jnp.float64), -1)
    offsets = lower @ within[:, -1]
    out = (within + offsets[:, None]).reshape(-1)[:size]
    return out.astype(jnp.int32) if jnp.issubdtype(x.dtype, jnp.integer) or x.dtype == bool else out


def _segment_argmax(values, segments, count):
    """Per segment: the largest value and the first index reaching it (`count` segments)."""
    size = values.shape[0]
    best = jax.ops.segment_max(values, segments, num_segments=count)
    index = jnp.where(values == best[segments], jnp.arange(size), size)
    first = jax.ops.segment_min(index, segments, num_segments=count)
    return best, jnp.minimum(first, size - 1)


def _compact(keep, *arrays):
    """The entries of `arrays` where `keep`, moved to the front in order (the rest padded with
    the last kept entry's slot, filled by zeros); and how many were kept."""
    size = keep.shape[0]
    slot = jnp.where(keep, _prefix_sum(keep) - 1, size)
    out = [jnp.zeros_like(a).at[slot].set(a, mode="drop") for a in arrays]
    return out, jnp.sum(keep)


class SampledGrid(eqx.Module):
    """The exchange's grid `t` (`unit_grid`, shape `(K,)`) with `f` and `w` there."""

    t: Float[Array, " K"]
    f: Float[Array, " K"]
    w: Float[Array, " K"]


def select(
    t_ref: Float[Array, " M"],
    f_ref: Float[Array, " M"],
    w_ref: Float[Array, " M"],
    m: Int[Array, ""],
    grid: SampledGrid,
    f_noise: Float[Array, ""],
    rtol: Float[Array, ""],
) -> Selection:
    """Step 1 of an exchange iteration (module docs)."""
    t_grid, f_grid, w_grid = grid.t, grid.f, grid.w
    capacity = t_ref.shape[0]
    size = t_grid.shape[0]
    dtype = t_grid.dtype
    eps = float(jnp.finfo(dtype).eps)
    q, levelled, result = levelled_solve(t_ref, f_ref, w_ref, m)
    h = jnp.abs(levelled)
    e = w_grid * (f_grid - clenshaw_compensated(q, t_grid))
    magnitude = jnp.abs(e)
    positive = e >= 0
    # Runs of one sign of the error along the grid.
    starts = jnp.concatenate([jnp.array([True]), positive[1:] != positive[:-1]])
    run = _prefix_sum(starts) - 1
    runs = run[-1] + 1
    run_max, run_at = _segment_argmax(magnitude, run, size)
    run_sign = positive[run_at]
    keep = (jnp.arange(size) < runs) & (run_max >= 0.5 * h)
    (kept_max, kept_at, kept_sign), kept = _compact(keep, run_max, run_at, run_sign)
    # Kept runs of one sign next to each other (a dropped noise run between them) merge.
    valid = jnp.arange(size) < kept
    starts2 = jnp.concatenate([jnp.array([True]), kept_sign[1:] != kept_sign[:-1]])
    group = jnp.where(valid, _prefix_sum(starts2) - 1, size - 1)
    groups = jnp.where(kept > 0, group[jnp.maximum(kept - 1, 0)] + 1, 0)
    group_max, group_first = _segment_argmax(jnp.where(valid, kept_max, -1.0), group, size)
    group_at = kept_at[group_first]
    group_sign = kept_sign[group_first]
    # Too few runs (a levelled error of 0, as even `f` on symmetric references gives: then
    # the references are zeros of the error, not extrema): the ends of the interval join as
    # references of the sign opposite to their neighbour, so that the next solve levels.
    short = groups < m
    last = jnp.maximum(groups - 1, 0)
    add_left = short & (group_at[0] > 0)
    add_right = short & (group_at[last] < size - 1)
    padded = jnp.arange(size + 2)
    inner = (padded >= 1) & (padded <= groups)
    keep_ext = inner | ((padded == 0) & add_left) | ((padded == groups + 1) & add_right)
    shifted = jnp.clip(padded - 1, 0, size - 1)
    ext_at = jnp.where(padded == 0, 0, jnp.where(padded == groups + 1, size - 1, group_at[shifted]))
    ext_max = jnp.where(inner, group_max[shifted], magnitude[ext_at])
    ext_sign = jnp.where(
        padded == 0,
        ~group_sign[0],
        jnp.where(padded == groups + 1, ~group_sign[last], group_sign[shifted]),
    )
    (group_max, group_at, group_sign), groups = _compact(keep_ext, ext_max, ext_at, ext_sign)
    size_ext = size + 2
    in_groups = jnp.arange(size_ext) < groups
    # m consecutive groups including the largest error, of largest total error.
    g = jnp.argmax(jnp.where(in_groups, group_max, -1.0))
    totals = jnp.concatenate(
        [jnp.zeros(1, dtype), _prefix_sum(jnp.where(in_groups, group_max, 0.0))]
    )
    start = jnp.arange(size_ext)
    window = totals[jnp.minimum(start + m, size_ext)] - totals[start]
    allowed = (start <= g) & (start + m - 1 >= g) & (start + m <= groups)
    first = jnp.argmax(jnp.where(allowed, window, -1.0))
    alternating = (groups >= m) & jnp.all(jnp.isfinite(e))
    slot = jnp.arange(capacity)
    chosen = jnp.clip(first + jnp.minimum(slot, m - 1), 0, size_ext - 1)
    # The largest runs outside the window are refined as well (the second `M` slots): the
    # fit is level only if none of them rises above the references' errors, which grid
    # samples alone cannot tell to `rtol` (an error oscillating faster than the degree).
    # (The first `M` in order of those within half of the largest error: a top-k would cost
    # more than all the rest of the step under the quick compile options.)
    index = jnp.arange(size_ext)
    outside = in_groups & ((index < first) | (index >= first + m))
    outside = outside & (group_max >= 0.5 * jnp.max(jnp.where(in_groups, group_max, 0.0)))
    (others,), count = _compact(outside, index)
    others = jnp.where(jnp.arange(capacity) < count, others[:capacity], chosen[0])
    chosen = jnp.concatenate([chosen, others])
    at = group_at[chosen]
    below, above = jnp.maximum(at - 1, 0), jnp.minimum(at + 1, size - 1)
    sign = jnp.where(group_sign[chosen], 1.0, -1.0).astype(dtype)
    brackets = Brackets(
        lo=t_grid[below],
        v_lo=sign * e[below],
        x=t_grid[at],
        v=sign * e[at],
        f=f_grid[at],
        w=w_grid[at],
        hi=t_grid[above],
        v_hi=sign * e[above],
        sign=sign,
        improved=jnp.full(2 * capacity, jnp.inf, dtype),
    )
    sum_q = jnp.sum(jnp.abs(q))
    largest = jnp.max(jnp.where(slot < m, brackets.v[:capacity], 0.0))
    spread = jnp.clip((largest - h) / jnp.where(largest > 0, largest, 1.0), 0.0, 1.0)
    return Selection(
        q=q,
        levelled=h,
        brackets=brackets,
        alternating=alternating,
        grid_max=jnp.max(magnitude),
        scale=jnp.max(jnp.abs(w_grid * f_grid)),
        noise=jnp.max(jnp.abs(w_grid) * (eps * (jnp.abs(f_grid) + sum_q) + f_noise)),
        result=result,
        tolerance=jnp.maximum(0.25 * rtol, 1e-3 * spread),
    )


class Level(eqx.Module):
    """Step 3: how level the refined extrema are.

    - `max_error`: the largest `|e|` of the refined brackets (the references' and the other
      runs') and of the grid;
    - `converged`: `max_error - min_i |e_i| <= rtol max_error + floor` over the references;
    - `finite`: every number involved is finite.
    """

    max_error: Float[Array, ""]
    converged: Bool[Array, ""]
    finite: Bool[Array, ""]


def level(
    selection: Selection,
    brackets: Brackets,
    m: Int[Array, ""],
    rtol: Float[Array, ""],
    f_noise: Float[Array, ""],
) -> Level:
    """Step 3 of an exchange iteration (module docs)."""
    eps = float(jnp.finfo(brackets.x.dtype).eps)
    slot = jnp.arange(brackets.x.shape[0])
    used = slot < m
    others = slot >= brackets.x.shape[0] // 2
    top = jnp.max(jnp.where(used | others, brackets.v, -jnp.inf))
    bottom = jnp.min(jnp.where(used, brackets.v, jnp.inf))
    max_error = jnp.maximum(top, selection.grid_max)
    sum_q = jnp.sum(jnp.abs(selection.q))
    floor = ROUNDING_ULPS * jnp.max(
        jnp.where(used, jnp.abs(brackets.w) * (eps * (jnp.abs(brackets.f) + sum_q) + f_noise), 0.0)
    )
    finite = (
        jnp.all(jnp.isfinite(selection.q))
        & jnp.isfinite(selection.levelled)
        & jnp.all(jnp.where(used, jnp.isfinite(brackets.v), True))
        & jnp.isfinite(max_error)
    )
    converged = max_error - bottom <= rtol * max_error + floor
    return Level(max_error=max_error, converged=converged, finite=finite)


def status(selection: Selection, level_: Level, converged: Bool[Array, ""] | bool) -> RESULTS:
    """The fit's status from its last iteration (`converged`: whether it levelled)."""
    result = RESULTS.where(level_.finite, selection.result, RESULTS.nonfinite)
    unfinished = (result == RESULTS.successful) & ~converged
    result = RESULTS.where(
        unfinished & ~selection.alternating, RESULTS.too_few_alternations, result
    )
    result = RESULTS.where(
        unfinished & selection.alternating, RESULTS.nonlinear_max_steps_reached, result
    )
    tiny = jnp.finfo(selection.q.dtype).tiny
    unbounded = selection.levelled > selection.scale * (1 + 1e-6) + tiny
    return RESULTS.where(unbounded, RESULTS.unbounded_between_samples, result)


def rounding_level(selection: Selection) -> Float[Array, ""]:
    """`ROUNDING_ULPS` times the grid's rounding noise (see `fitting.MinimaxResult`)."""
    return ROUNDING_ULPS * selection.noise


class Exchange(eqx.Module):
    """The state of an exchange between two evaluations of `f`: the current iteration's
    `selection` and `brackets`, the `points` (`(2 M, L + 1)`) where `f` and `w` are wanted
    next, the refinement `rounds` of this iteration, the completed `iterations`, the `level`
    and `result` of the last round, whether the fit has stopped (`stop`: levelled, failed or
    out of iterations), and whether it has not started (`fresh`: `points[:M, 0]` are the
    first references)."""

    selection: Selection
    brackets: Brackets
    points: Float[Array, "M2 L1"]
    rounds: Int[Array, ""]
    iterations: Int[Array, ""]
    level: Level
    result: RESULTS
    stop: Bool[Array, ""]
    fresh: Bool[Array, ""]


def initial(t_ref: np.ndarray, samples: int) -> Exchange:
    """The state before the first iteration, references `t_ref` (`(M,)`, numpy; the state's
    leaves are numpy arrays, so building it compiles nothing), `samples` points per bracket
    and round; the first `step` needs `f` and `w` at its `points`."""
    capacity = t_ref.shape[0]
    zeros = np.zeros(2 * capacity)
    brackets = Brackets(*([zeros] * 8), sign=np.ones(2 * capacity), improved=zeros)
    scalar = np.zeros(())
    no = np.asarray(False)
    selection = Selection(
        q=np.zeros(capacity - 1),
        levelled=scalar,
        brackets=brackets,
        alternating=no,
        grid_max=scalar,
        scale=scalar,
        noise=scalar,
        result=RESULTS.successful,
        tolerance=scalar,
    )
    points = np.broadcast_to(np.concatenate([t_ref, t_ref])[:, None], (2 * capacity, samples + 1))
    count = np.zeros((), np.int32)
    return Exchange(
        selection=selection,
        brackets=brackets,
        points=np.array(points),
        rounds=count,
        iterations=count,
        level=Level(max_error=scalar, converged=no, finite=np.asarray(True)),
        result=RESULTS.successful,
        stop=no,
        fresh=np.asarray(True),
    )


def step(
    state: Exchange,
    f: Float[Array, "M2 L1"],
    w: Float[Array, "M2 L1"],
    m: Int[Array, ""],
    grid: SampledGrid,
    f_noise: Float[Array, ""],
    rtol: Float[Array, ""],
    max_steps: Int[Array, ""],
) -> Exchange:
    """One refinement round with `f`, `w` at `state.points`; when refinement is done, the
    iteration ends (step 3) and, unless the fit stops, the next one starts (step 1) within
    the same call, so that each evaluation of `f` costs one call of one program. A `fresh`
    state starts the first iteration from the references at its points."""
    selection = state.selection
    brackets = refine(ChebyshevError(selection.q), state.brackets, state.points, f, w)
    rounds = state.rounds + 1
    slot = jnp.arange(brackets.x.shape[0])
    used = (slot < m) | (slot >= brackets.x.shape[0] // 2)
    done = refined_enough(brackets, used, selection.tolerance, rounds) & ~state.fresh
    level_ = level(selection, brackets, m, rtol, f_noise)
    result = status(selection, level_, level_.converged)
    iterations = state.iterations + done.astype(jnp.int32)
    failed = ~level_.finite | ~selection.alternating
    stop = done & (level_.converged | failed | (iterations >= max_steps))
    samples = state.points.shape[1] - 1
    capacity = brackets.x.shape[0] // 2
    references = jax.tree.map(
        lambda first, refined: jnp.where(state.fresh, first, refined),
        (state.points[:capacity, 0], f[:capacity, 0], w[:capacity, 0]),
        (brackets.x[:capacity], brackets.f[:capacity], brackets.w[:capacity]),
    )

    def next_iteration():
        following = select(*references, m, grid, f_noise, rtol)
        return following, following.brackets, jnp.zeros((), jnp.int32)

    def same_iteration():
        return selection, brackets, rounds

    selection, brackets, rounds = jax.lax.cond(
        (done & ~stop) | state.fresh, next_iteration, same_iteration
    )
    return Exchange(
        selection=selection,
        brackets=brackets,
        points=sample_points(brackets, samples),
        rounds=rounds,
        iterations=iterations,
        level=jax.tree.map(lambda new, old: jnp.where(state.fresh, old, new), level_, state.level),
        result=RESULTS.where(state.fresh, state.result, result),
        stop=stop,
        fresh=jnp.asarray(False),
    )
