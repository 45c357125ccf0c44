"""The best polynomial whose coefficients lie in given number formats (float32, float16,
bfloat16, fixed point, decimal; one format per coefficient allowed), under constraints (a set
of monomials, fixed coefficients, absolute / relative / weighted error, monomial or Chebyshev
basis): what Sollya's `fpminimax` computes, by the same method.

Rounding each minimax coefficient to its format ("naive") is generally far from the best: the
rounding errors add up where the basis functions are large. The search here:

1. the minimax polynomial `p*` of the constrained problem (`fitting.linear_minimax`) and its
   equioscillation points;
2. for each free coefficient, its format's spacing `s_j` near the minimax coefficient (for a
   floating format: one unit in the last place at the minimax coefficient's exponent), so the
   candidates are `c_j = m_j s_j` with integers `m_j`;
3. lattice reduction (`fitting._lattice`, Brisebarre & Chevillard 2007): the integer vectors
   whose polynomial is closest to `p*` at the equioscillation points (and, as a second
   opinion, at Chebyshev nodes), by LLL, Babai's nearest plane and a bounded enumeration;
4. every candidate is scored by its true maximum error over `[a, b]` (dense Chebyshev-spaced
   sample, then refinement of the best); then a local exhaustive polish: every change of one
   or two coefficients by one step of its format, and along one or two of the reduced lattice
   vectors, repeated while it improves (first the full `{-1, 0, 1}^k` box when `3^k <= 6561`);
5. if a best coefficient left the binade its spacing assumed, the lattice step runs again with
   the new exponents.

The result reports the naive rounding and the float64 minimax beside the best coefficients.

`fitting.best_quantized` solves the decimal and fixed-point special case by a different
algorithm (an exhaustive search of a box around given coefficients); it is kept as the
independent check of this heuristic search, not as a second implementation of it.
"""

import dataclasses
import itertools
import warnings
from collections.abc import Callable, Mapping, Sequence

import equinox as eqx
import numpy as np

from ._degree_search import search_degree
from ._formats import (
    AbstractFloatingFormat,
    AbstractFormat,
    evaluation_format,
    horner_source,
)
from ._lattice import close_vectors, lll_reduce
from ._linear_minimax import (
    AbstractBasis,
    MonomialBasis,
    WeightedError,
    check_problem,
    dense_coefficients,
    dense_points,
    solve,
)
from ._result import AbstractResult


class FormatFit(AbstractResult):
    """Result of `fitting.fpminimax` (Python numbers and tuples).

    - `coefficients`: the best coefficients found, values of their formats, in `fitting`'s one
      coefficient layout: `c_0 .. c_top` indexed by basis index (monomial exponent), zeros
      where a monomial is absent (an even-only fit of degree 6 has 7, of which `c_1, c_3, c_5`
      are 0), so they go to `fitting.format_error`, `horner` and `error_bounds` as they are.
      The same layout for `naive_coefficients` and `minimax_coefficients`.
    - `indices`: the basis indices allowed (free and fixed), increasing.
    - `formats`: the format of each coefficient `c_0 .. c_top` (an absent one, an exact 0,
      takes the format of the first allowed).
    - `max_error`: their maximum weighted error over `[a, b]` (found: dense sampling plus
      refinement; the name `MinimaxResult` and `LinearMinimax` use); `argmax`: where.
    - `naive_coefficients`, `naive_error`: each minimax coefficient rounded to its format.
    - `minimax_coefficients`, `minimax_error`: the float64 minimax of the same problem;
      `lower_bound`: a lower bound on the error of *any* polynomial of the space (the linear
      program's optimum), so no format can beat it.
    - `fixed`: the indices held fixed; `basis`: `"monomial"` or `"chebyshev"`;
      `weight`: `"absolute"`, `"relative"` or `"weighted"`; `domain`: `(a, b)`.
    - `candidates`: how many coefficient vectors were scored.
    - `search`: with `fpminimax(..., max_error=)`, the `(degree, error)` rows of the degree
      search as it went; empty otherwise.
    """

    indices: tuple[int, ...] = eqx.field(static=True)
    formats: tuple[AbstractFormat, ...] = eqx.field(static=True)
    coefficients: tuple[float, ...] = eqx.field(static=True)
    max_error: float = eqx.field(static=True)
    argmax: float = eqx.field(static=True)
    naive_coefficients: tuple[float, ...] = eqx.field(static=True)
    naive_error: float = eqx.field(static=True)
    minimax_coefficients: tuple[float, ...] = eqx.field(static=True)
    minimax_error: float = eqx.field(static=True)
    lower_bound: float = eqx.field(static=True)
    fixed: tuple[int, ...] = eqx.field(static=True)
    basis: str = eqx.field(static=True)
    weight: str = eqx.field(static=True)
    domain: tuple[float, float] = eqx.field(static=True)
    candidates: int = eqx.field(static=True)
    search: tuple[tuple[int, float], ...] = eqx.field(static=True, default=())

    @property
    def error(self) -> float:
        """Deprecated name of `max_error`."""
        warnings.warn("`FormatFit.error` is now `max_error`", DeprecationWarning, stacklevel=2)
        return self.max_error

    def dense(self, which: str = "best") -> np.ndarray:
        """`coefficients` (`which="best"`), `naive_coefficients` or `minimax_coefficients` as
        a numpy array (they are already dense, `c_0 .. c_top`)."""
        values = {
            "best": self.coefficients,
            "naive": self.naive_coefficients,
            "minimax": self.minimax_coefficients,
        }
        if which not in values:
            raise ValueError(f"`which` must be 'best', 'naive' or 'minimax'; got {which!r}.")
        return np.asarray(values[which], np.float64)

    def source(self, language: str = "glsl", variable: str = "z") -> str:
        """A ready line of shader code evaluating the best coefficients by Horner's rule in
        the evaluation format (the widest floating format among the coefficients', float32
        if none is floating): `language` `"glsl"` (`float p = ...;`) or `"c"`, the literals
        written exactly as the format stores them (`fitting.horner_source`)."""
        if self.basis != "monomial":
            raise ValueError("source() writes Horner's rule: monomial basis only.")
        return horner_source(self.coefficients, evaluation_format(self.formats), language, variable)


def _neighbours(fmt: AbstractFormat, value: float, steps: np.ndarray) -> np.ndarray:
    """The values `steps` (integer array) positions away from `value` in the format."""
    if isinstance(fmt, AbstractFloatingFormat):
        keys = int(fmt.key(value)) + steps
        out = fmt.from_key(keys)
        return np.where(np.abs(out) <= fmt.max_value, out, np.inf)
    return fmt.round(value + steps * float(fmt.spacing(value)))


class _Scorer:
    """Maximum weighted error of many candidate coefficient vectors: on a fixed dense sample
    (matrix product), then refined for the best few."""

    def __init__(self, problem: WeightedError, extra_points: np.ndarray):
        self.problem = problem
        x = np.union1d(dense_points(problem.a, problem.b, 1025), extra_points)
        self.target, self.design, _ = problem.parts(x)
        self.count = 0
        self.cache: dict[tuple[float, ...], float] = {}

    def sampled(self, candidates: np.ndarray) -> np.ndarray:
        self.count += candidates.shape[0]
        out = np.empty(candidates.shape[0])
        for start in range(0, candidates.shape[0], 2048):
            block = candidates[start : start + 2048]
            out[start : start + 2048] = np.max(
                np.abs(self.target[None, :] - block @ self.design.T), axis=1
            )
        return out

    def exact(self, candidates: np.ndarray) -> np.ndarray:
        """Refined maxima of each row (cached)."""
        candidates = np.atleast_2d(candidates)
        keys = [tuple(float(v) for v in c) for c in candidates]
        todo = [i for i, key in enumerate(keys) if key not in self.cache]
        if todo:
            errors, _ = self.problem.maximum(candidates[todo])
            for i, e in zip(todo, errors):
                self.cache[keys[i]] = float(e)
        return np.array([self.cache[key] for key in keys])

    def best(self, candidates: np.ndarray, keep: int = 8) -> tuple[np.ndarray, float]:
        candidates = np.unique(candidates, axis=0)
        scores = self.sampled(candidates)
        order = np.argsort(scores, kind="stable")[:keep]
        refined = self.exact(candidates[order])
        i = int(np.argmin(refined))
        return candidates[order[i]], float(refined[i])


def _lattice_candidates(
    problem: WeightedError,
    formats: Sequence[AbstractFormat],
    centre: np.ndarray,
    minimax: np.ndarray,
    point_sets: Sequence[np.ndarray],
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Candidate coefficient vectors from the lattice at each point set, and the reduced
    lattice directions (integer vectors in steps of each coefficient's spacing)."""
    spacing = np.array([float(f.spacing(c)) for f, c in zip(formats, centre)])
    out, directions = [], []
    for points in point_sets:
        _, design, _ = problem.parts(points)
        basis = (design * spacing[None, :]).T
        target = design @ minimax
        try:
            reduced, transform = lll_reduce(basis)
        except (ValueError, np.linalg.LinAlgError):
            continue
        integers = close_vectors(reduced, target, count=64) @ transform
        out.append(integers * spacing[None, :])
        directions.extend(list(transform))
    if not out:
        raise ValueError("The lattice is degenerate at every point set (too few points).")
    return np.concatenate(out), directions


def _snap(formats: Sequence[AbstractFormat], candidates: np.ndarray) -> np.ndarray:
    return np.stack([f.round(candidates[:, j]) for j, f in enumerate(formats)], axis=1)


def _polish(
    scorer: _Scorer,
    formats: Sequence[AbstractFormat],
    best: np.ndarray,
    error: float,
    directions: Sequence[np.ndarray],
    rounds: int = 12,
) -> tuple[np.ndarray, float]:
    k = best.shape[0]
    units = [np.eye(k, dtype=np.int64)[j] for j in range(k)]
    moves = units + [d for d in directions if np.any(d)]
    for round_ in range(rounds):
        steps = set()
        for i, d in enumerate(moves):
            for s in (-1, 1):
                steps.add(tuple(s * d))
            for e in moves[i + 1 :]:
                for s, t in itertools.product((-1, 1), repeat=2):
                    steps.add(tuple(s * d + t * e))
        if round_ == 0 and 3**k <= 6561:
            steps.update(itertools.product((-1, 0, 1), repeat=k))
        steps.discard((0,) * k)
        steps = np.array(sorted(steps), np.int64)
        candidates = np.stack(
            [_neighbours(f, best[j], steps[:, j]) for j, f in enumerate(formats)], axis=1
        )
        candidates = candidates[np.all(np.isfinite(candidates), axis=1)]
        candidate, candidate_error = scorer.best(np.vstack([best[None, :], candidates]))
        if candidate_error >= error:
            break
        best, error = candidate, candidate_error
    return best, error


def _check_formats(formats, count: int) -> tuple[AbstractFormat, ...]:
    if isinstance(formats, AbstractFormat):
        return (formats,) * count
    formats = tuple(formats)
    if len(formats) != count or not all(isinstance(f, AbstractFormat) for f in formats):
        raise ValueError(
            f"Give one format for all coefficients or one per coefficient ({count}: one per "
            f"monomial, fixed ones included); got {formats!r}."
        )
    return formats


def fpminimax(
    fn: Callable,
    a: float,
    b: float,
    monomials: int | Sequence[int],
    formats: AbstractFormat | Sequence[AbstractFormat],
    *,
    fixed: Mapping[int, float] | None = None,
    weight="absolute",
    basis: AbstractBasis = MonomialBasis(),
    max_error: float | None = None,
    progress: Callable[[int, float], None] | None = None,
) -> FormatFit:
    """The polynomial with coefficients in `formats` that minimises the maximum (weighted)
    error against `fn` on `[a, b]`, found by lattice reduction and a local exhaustive polish
    (module docstring); the naive rounding and the float64 minimax are reported beside it.

    **Arguments:**

    - `fn`: scalar JAX (or numpy) function, elementwise, finite on `[a, b]`, e.g.
      `fitting.Expr("exp(z)")`.
    - `a`, `b`: the interval, `a < b`.
    - `monomials`: a degree `n` (all of `0 .. n`) or the basis indices allowed, e.g.
      `(1, 3, 5, 7)` for odd-only.
    - `formats`: one format for every coefficient (`fitting.Float32()`, `Float16()`,
      `BFloat16()`, `Fixed(k)`, `Decimal(d)`), or one per index (fixed ones included,
      in increasing index order), as Sollya's list of formats.
    - `fixed`: `{index: value}` coefficients held at given values (each must be a value of
      its format), e.g. `{0: 1.0}` so that `p(0) = f(0)` for `exp`.
    - `weight`: `"absolute"`, `"relative"` or a positive function `w(x)`.
    - `basis`: `fitting.MonomialBasis()` or `fitting.ChebyshevBasis()` (coefficients of
      `T_j((2x - a - b) / (b - a))`).
    - `max_error`: search the degree: fit with the first 1, 2, ... of the allowed indices
      (one `formats` for all) until `result.max_error` (the coefficients in their format,
      over the reals, in the chosen weight) is at most `max_error`; `result.search` is the
      table.
      A `max_error` that no prefix reaches (the format's rounding of the coefficients limits
      every degree) raises a `ValueError` with the best error found.
    - `progress`: called with `(degree, error)` for each row of the search as it goes.

    **Returns:**

    A `FormatFit`.

    **Example:**

    ```python
    fit = fitting.fpminimax(fitting.Expr("1/sqrt(2+z)"), math.sqrt(2), 2.0, 2, fitting.Float16())
    fit.coefficients, fit.max_error, fit.naive_error, fit.minimax_error
    ```
    """
    if isinstance(monomials, int | np.integer) and not isinstance(monomials, bool):
        if monomials < 0:
            raise ValueError(f"The degree must be >= 0; got {monomials}.")
        monomials = range(int(monomials) + 1)
    if max_error is not None:
        return _degree_search(
            fn, a, b, monomials, formats, fixed, weight, basis, max_error, progress
        )
    problem = check_problem(fn, a, b, monomials, fixed, weight, basis)
    fixed_values = dict(problem.fixed)
    indices = tuple(sorted(set(problem.indices) | set(fixed_values)))
    formats = _check_formats(formats, len(indices))
    by_index = dict(zip(indices, formats))
    for j, v in fixed_values.items():
        if not bool(by_index[j].contains(v)):
            raise ValueError(
                f"The fixed coefficient c{j} = {v!r} is not a value of {by_index[j].label}; "
                f"the nearest is {float(by_index[j].round(v))!r}."
            )
    free_formats = [by_index[j] for j in problem.indices]
    minimax = solve(problem, rtol=1e-7, max_steps=30)
    c_star = np.asarray(minimax.coefficients)[list(problem.indices)]
    naive = np.array([float(f.round(c)) for f, c in zip(free_formats, c_star)])
    if not np.all(np.isfinite(naive)):
        raise ValueError("A minimax coefficient overflows its format; use a wider format.")
    scorer = _Scorer(problem, minimax.extrema)
    k = len(problem.indices)
    nodes = np.sort(dense_points(problem.a, problem.b, k + 1))
    chebyshev_nodes = 0.5 * (problem.a + problem.b) - 0.5 * (problem.b - problem.a) * np.cos(
        np.pi * (2 * np.arange(k + 1) + 1) / (2 * (k + 1))
    )
    point_sets = [p for p in (minimax.extrema, chebyshev_nodes, nodes) if p.shape[0] >= k]
    centre = naive
    best, error = naive, float(scorer.exact(naive)[0])
    for _ in range(3):
        lattice, directions = _lattice_candidates(problem, free_formats, centre, c_star, point_sets)
        lattice = _snap(free_formats, lattice)
        lattice = lattice[np.all(np.isfinite(lattice), axis=1)]
        if lattice.shape[0]:
            candidate, candidate_error = scorer.best(np.vstack([best[None, :], lattice]))
            if candidate_error < error:
                best, error = candidate, candidate_error
        best, error = _polish(scorer, free_formats, best, error, directions)
        spacing_now = [float(f.spacing(c)) for f, c in zip(free_formats, best)]
        spacing_before = [float(f.spacing(c)) for f, c in zip(free_formats, centre)]
        if spacing_now == spacing_before:
            break
        centre = best
    found, argmax = problem.maximum(best)

    def with_fixed(free: np.ndarray) -> tuple[float, ...]:
        values = dict(zip(problem.indices, (float(v) for v in free)))
        values.update(fixed_values)
        return tuple(dense_coefficients(values).tolist())

    weight_label = weight if isinstance(weight, str) else "weighted"
    return FormatFit(
        indices=indices,
        formats=tuple(by_index.get(j, formats[0]) for j in range(max(indices) + 1)),
        coefficients=with_fixed(best),
        max_error=float(found),
        argmax=float(argmax),
        naive_coefficients=with_fixed(naive),
        naive_error=float(scorer.exact(naive)[0]),
        minimax_coefficients=with_fixed(c_star),
        minimax_error=float(minimax.max_error),
        lower_bound=float(minimax.lower_bound),
        fixed=tuple(sorted(fixed_values)),
        basis=basis.label,
        weight=weight_label,
        domain=(problem.a, problem.b),
        candidates=int(scorer.count),
    )


def _degree_search(fn, a, b, monomials, formats, fixed, weight, basis, max_error, progress):
    """`fpminimax(..., max_error=)`: the shortest prefix of the allowed indices meeting it."""
    max_error = float(max_error)
    if not (np.isfinite(max_error) and max_error > 0):
        raise ValueError(f"`max_error` must be a positive finite number; got {max_error!r}.")
    if not isinstance(formats, AbstractFormat):
        raise ValueError("The degree search needs one format for every coefficient.")
    free = sorted(j for j in monomials if j not in (fixed or {}))
    search = search_degree(
        [free[:count] for count in range(1, len(free) + 1)],
        lambda allowed: fpminimax(
            fn, a, b, allowed, formats, fixed=fixed, weight=weight, basis=basis
        ),
        error=lambda fit: fit.max_error,
        degree=lambda _, fit: max(fit.indices),
        max_error=max_error,
        progress=None if progress is None else lambda d, e, how, _: progress(d, e),
    )
    if search.met is not None:
        rows = tuple((d, e) for d, e, _ in search.rows)
        return dataclasses.replace(search.met, search=rows)
    best = search.best
    raise ValueError(
        f"No degree up to {max(free)} meets max_error = {max_error:.3g} with coefficients in "
        f"{formats.label}: the best is {best.max_error:.3g} at degree {max(best.indices)} (the "
        "format's rounding of the coefficients limits every degree); use a wider format or a "
        "larger max_error."
    )
