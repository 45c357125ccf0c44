"""Minimax (best uniform) polynomial approximation by the Remez exchange algorithm.

For a continuous `f` on `[a, b]`, a degree `n` and a positive weight `w`, the polynomial `p*`
minimising `max |w (f - p)|` is unique and is characterised by equioscillation (Chebyshev's
theorem): the weighted error attains its maximum modulus with alternating signs at `n + 2`
points. The Remez exchange algorithm finds it:

1. start from `n + 2` reference points (Chebyshev extrema mapped to `[a, b]`);
2. solve the *levelled* linear system `p(x_i) + (-1)^i E / w(x_i) = f(x_i)` for the
   coefficients of `p` (Chebyshev basis on `[a, b]`, well conditioned) and the levelled error
   `E` (`lineax.linear_solve` with LU);
3. sample the weighted error on a fixed Chebyshev grid, cut it into runs of one sign, and
   choose `n + 2` alternating runs including the largest error; refine each run's maximum
   (equispaced samples and a parabola's vertex, round by round, `fitting._refine`); those
   extrema are the new references;
4. stop when the extrema are level: `max |e| - min |e_i| <= rtol max |e| + floor`, where
   `floor = 8 eps max |w f|` is the rounding noise of evaluating `w (f - p)`; the largest
   runs outside the references are refined too, so that a peak the grid under-samples cannot
   pass for level.

By de la Vallee Poussin's theorem `|E| <= E* <= max |e|` at every step, so the gap
`max |e| - |E|` bounds the distance to the optimal error `E*`.

**What compiles.** The steps (`fitting._exchange`) take sampled values of `f` and `w`, never
`f`: they compile once per reference capacity (degrees up to 14, 62, 254, 1022) for every
function, domain, weight and tolerance, with XLA's quick CPU options. `remez` drives them
from Python and evaluates `f` at the points they ask for in a small program of `f`'s own
(`fitting._compile.evaluate`), so a first fit of a new function costs that program and the
run. `remez_batch` runs the same steps in one traced `lax.while_loop`, `f` traced into it
(vmapped over intervals).
"""

import dataclasses
import math
from collections.abc import Callable
from typing import Literal

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float, Int

from ._chebyshev import from_unit, to_monomial
from ._checks import check_degree_and_domain, check_domain, float64_dtype
from ._compile import (
    evaluate,
    fast_compiling,
    function_values,
    per_function,
    read_only,
    state_jit,
)
from ._degree_search import search_degree
from ._exchange import (
    ROUNDING_ULPS,
    SampledGrid,
    capacity,
    grid_size,
    initial,
    initial_references,
    rounding_level,
    step,
    unit_grid,
)
from ._expr import Expr
from ._polynomial import horner
from ._refine import SAMPLES_PER_BRACKET
from ._result import AbstractResult
from ._singularity import as_callable, finite_values, on_domain
from ._status import RESULTS, status_name

Weight = Literal["absolute", "relative"] | Callable


class MinimaxResult(AbstractResult):
    """The result of `fitting.remez`.

    - `coefficients`: ascending monomial coefficients in `x` (`c0` first), shape `(n + 1,)`;
      evaluate with `fitting.horner` (or call the result). The monomial form is what shading
      code uses; it is ill-conditioned for high degrees and on intervals far from 0 (abs(z) on
      [-1, 1] at degree 60: |c_k| ~ 4e19, float64 rounding of them alone gives errors ~1e4),
      where the Chebyshev form below is the accurate one; where they exceed the float64 range
      they are inf or NaN, never a finite wrong number. `max_error` is that of the Chebyshev
      form; check the monomial form with `fitting.error_bounds`.
    - `chebyshev_coefficients`: coefficients of `T_k(t)`, `t = (2x - a - b) / (b - a)`.
    - `domain`: `(a, b)`, shape `(2,)`.
    - `levelled_error`: `|E|` of the last levelled system (a lower bound on the optimal error).
    - `max_error`: `max |w (f - p)|` over `[a, b]` of the returned polynomial, whatever the
      status (an upper bound on the optimal error): the larger of the exchange's extrema and a
      dense check (at least 4097 samples, the 32 largest peaks refined); for
      `weight="absolute"` the absolute error, for `"relative"` the relative error.
    - `rounding_level`: the float64 rounding noise of evaluating `w (f - p)`,
      `8 eps max |w| (|f| + sum_k |q_k|)` (`eps = 2^-52`, `q_k` the Chebyshev coefficients);
      where `max_error` is below it (`at_rounding_level`), float64 cannot tell the minimax
      error from rounding: the polynomial is returned all the same, and `rounding_message`
      says so with the level.
    - `extrema`: the `n + 2` equioscillation points, increasing, shape `(n + 2,)`.
    - `extrema_errors`: the signed weighted error `w (f - p)` there (alternating signs).
    - `iterations`: Remez iterations used.
    - `result`: a `fitting.RESULTS` status (an `optimistix.RESULTS` subclass, each status
      carrying its message): `successful`, `nonlinear_max_steps_reached` (not converged),
      `nonfinite` (f, w or the solve produced inf / nan), `unbounded_between_samples` (the
      levelled error exceeds every sampled `|w f|`), `worse_than_zero` (the polynomial's
      error is above `max |w f|`, that of `p = 0`: float64 cannot resolve the weighted
      problem, as for a relative fit of `exp(z)` on `[0, 100]`) or a lineax code.
    - `search`: with `remez(..., max_error=)`, the degree search as it went: one
      `(degree, error, how)` row per degree considered, `how` being `"fit"` (the minimax
      error of that degree's fit) or `"lower bound"` (a lower bound on it from the Chebyshev
      interpolant, which ruled the degree out without a fit); empty otherwise.
    """

    coefficients: Float[Array, " n"]
    chebyshev_coefficients: Float[Array, " n"]
    domain: Float[Array, " 2"]
    levelled_error: Float[Array, ""]
    max_error: Float[Array, ""]
    rounding_level: Float[Array, ""]
    extrema: Float[Array, " m"]
    extrema_errors: Float[Array, " m"]
    iterations: Int[Array, ""]
    result: RESULTS
    search: tuple[tuple[int, float, str], ...] = eqx.field(static=True, default=())
    notes: tuple[str, ...] = eqx.field(static=True, default=())

    @property
    def degree(self) -> int:
        """The polynomial's degree."""
        return int(self.chebyshev_coefficients.shape[-1]) - 1

    @property
    def at_rounding_level(self) -> bool:
        """Whether the whole error is below float64's rounding noise (unbatched; never for a
        polynomial worse than `p = 0`, status `worse_than_zero`)."""
        if self.status == "worse_than_zero":
            return False
        return bool(self.max_error <= self.rounding_level)

    @property
    def rounding_message(self) -> str:
        """One sentence when `at_rounding_level` (else empty): the error is at rounding level,
        and that level."""
        if not self.at_rounding_level:
            return ""
        return (
            f"the error {float(self.max_error):.3g} is at float64 rounding level (evaluating "
            f"w (f - p) in float64 has noise up to {float(self.rounding_level):.3g}): float64 "
            f"cannot tell degree {self.degree}'s minimax error from rounding, and a lower "
            "degree may do as well"
        )

    def __call__(self, x: Float[ArrayLike, "..."]) -> Float[Array, "..."]:
        """Evaluate the polynomial at `x` (any shape) with `fitting.horner`."""
        return horner(self.coefficients, x)

    @property
    def status(self) -> str:
        """The name of `result` (`"successful"`, `"nonlinear_max_steps_reached"`,
        `"nonfinite"`, `"unbounded_between_samples"`, ...), for an unbatched result."""
        return status_name(self.result)

    @property
    def status_message(self) -> str:
        """What `status` means for this fit and what to try, with its numbers (empty if
        successful)."""
        status = self.status
        if status == "successful":
            return ""
        return (
            f"Remez exchange stopped with status '{status}' after {int(self.iterations)} "
            f"iterations (max error of the returned polynomial {float(self.max_error):.6g}, "
            f"levelled lower bound {float(self.levelled_error):.6g}): {RESULTS[self.result]}"
        )


@dataclasses.dataclass(frozen=True)
class _AbsoluteWeight:
    def __call__(self, x):
        return jnp.ones_like(x)


@dataclasses.dataclass(frozen=True)
class _RelativeWeight:
    fn: Callable

    def __call__(self, x):
        return 1 / jnp.abs(self.fn(x))


def _weight_function(fn: Callable, weight: Weight) -> Callable:
    # Hashable weight objects, so that the compiled exchange is reused across calls.
    if isinstance(weight, str) and weight == "absolute":
        return _AbsoluteWeight()
    if isinstance(weight, str) and weight == "relative":
        return _RelativeWeight(fn)
    if callable(weight) and not isinstance(weight, str):
        return weight
    raise ValueError(
        f"`weight` must be 'absolute', 'relative' or a positive function; got {weight!r}."
    )


class _HostSampler:
    """`f` and `w` at unit points `t` (numpy, float64), evaluated by `evaluate` (each function
    in a small program of its own); the absolute and relative weights follow from `f`."""

    def __init__(self, fn: Callable, weight_fn: Callable, a: float, b: float):
        self.fn, self.weight_fn, self.a, self.b = fn, weight_fn, a, b

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = from_unit(np.asarray(t, np.float64), self.a, self.b)
        f = evaluate(self.fn, x)
        return f, self.weight(x, f)

    def weight(self, x: np.ndarray, f: np.ndarray) -> np.ndarray:
        """`w` at the points `x` of `[a, b]`, given `f` there."""
        if isinstance(self.weight_fn, _AbsoluteWeight):
            return np.ones_like(f)
        if isinstance(self.weight_fn, _RelativeWeight):
            with np.errstate(divide="ignore"):
                return 1 / np.abs(f)
        return evaluate(self.weight_fn, x)


def _result(selection, brackets, level, result, iterations, degree, a, b) -> MinimaxResult:
    """The fit from the last iteration's arrays: numpy ones (the host driver: assembled with
    numpy, no compiled program for a new degree) or traced ones (`_exchange_traced`)."""
    xp = np if isinstance(selection.q, np.ndarray) else jnp
    n, m = degree + 1, degree + 2
    q = selection.q[:n]
    fields = dict(
        coefficients=to_monomial(q, a, b),
        chebyshev_coefficients=q,
        domain=xp.stack([xp.asarray(a, q.dtype), xp.asarray(b, q.dtype)]),
        levelled_error=selection.levelled,
        max_error=level.max_error,
        rounding_level=rounding_level(selection),
        extrema=from_unit(brackets.x[:m], a, b),
        extrema_errors=(brackets.sign * brackets.v)[:m],
        iterations=xp.asarray(iterations),
    )
    # `device_put`, not `jnp.asarray`, which compiles a small program per shape.
    fields = {k: jax.device_put(v) if xp is np else v for k, v in fields.items()}
    return MinimaxResult(**fields, result=result)


def _exchange_on_host(fn, weight_fn, a, b, degree, rtol, max_steps, samples, f_noise):
    """The Remez exchange driven from Python: its steps (`fitting._exchange`) are compiled
    once per capacity, whatever `fn`, and `fn` is evaluated on the host at the points they
    ask for (one call of a compiled step per evaluation)."""
    m = degree + 2
    size = capacity(m)
    sample = _HostSampler(fn, weight_fn, a, b)
    t_grid = unit_grid(grid_size(size))
    f_grid = _grid_values(fn, a, b, t_grid.shape[0])
    w_grid = sample.weight(from_unit(t_grid, a, b), f_grid)
    grid = jax.device_put(SampledGrid(t_grid, f_grid, w_grid))
    dtype = jnp.float64
    scalars = jax.device_put(
        (np.asarray(m, np.int32), np.asarray(f_noise, dtype), np.asarray(rtol, dtype))
    )
    limit = jax.device_put(np.asarray(max_steps, np.int32))
    state = initial(initial_references(m, size), samples)
    while True:
        t = np.asarray(state.points)
        f, w = sample(t.ravel())
        f, w = f.reshape(t.shape), w.reshape(t.shape)
        state = _step_jit(state, f, w, scalars[0], grid, *scalars[1:], limit)
        if bool(state.stop):
            break
    host = jax.device_get(state)
    return _result(
        host.selection, host.brackets, host.level, state.result, host.iterations, degree, a, b
    )


_step_jit = state_jit(step)


def _exchange_traced(fn, weight_fn, a, b, degree, rtol, max_steps, samples, f_noise=0.0):
    """The same exchange as `_exchange_on_host` as one traced loop, `fn` traced into it
    (jit-able, vmap-able; what `remez_batch` runs)."""
    m = degree + 2
    size = capacity(m)
    dtype = jnp.result_type(a, b)

    def sample(t):
        x = from_unit(t, a, b)
        return fn(x), weight_fn(x)

    t_grid = jnp.asarray(unit_grid(grid_size(size)), dtype)
    grid = SampledGrid(t_grid, *sample(t_grid))
    scalars = (jnp.asarray(m, jnp.int32), jnp.asarray(f_noise, dtype), jnp.asarray(rtol, dtype))
    limit = jnp.asarray(max_steps, jnp.int32)
    state = jax.tree.map(jnp.asarray, initial(initial_references(m, size), samples))

    def body(state):
        f, w = sample(state.points)
        return step(state, f, w, scalars[0], grid, *scalars[1:], limit)

    state = jax.lax.while_loop(lambda state: ~state.stop, body, state)
    return _result(
        state.selection, state.brackets, state.level, state.result, state.iterations, degree, a, b
    )


def _thrown(fit: MinimaxResult, throw: bool) -> MinimaxResult:
    # Inside the compiled program: raises the status's message at run time (batched: if any
    # fit failed), as optimistix's `throw=True` does.
    if not throw:
        return fit
    return fit.result.error_if(fit, fit.result != RESULTS.successful)


# Each exchange step refines O(degree) extrema of O(degree) work each, on a grid of 64 points
# per reference; beyond this a fit takes minutes, and Chebyshev interpolation (near-minimax,
# within a factor 2 + (2 / pi) log(n + 1) of the best error) is the practical tool.
MAX_DEGREE = 512


def default_rtol(dtype) -> float:
    """Default levelling tolerance: `1e-13` in float64, `1e-5` in float32."""
    return 1e-13 if jnp.finfo(dtype).bits >= 64 else 1e-5


def _search_lower_bound(
    fn: Callable, weight_fn: Callable, a: float, b: float, degree: int
) -> float:
    """A lower bound on the weighted minimax error of `degree`, from the Chebyshev
    interpolant `I_n f` (first-kind points, computed on the host): `E*_n >= |w (f - I_n f)| /
    (1 + Lambda_n max w / min w)`, since `f - I_n f = (f - p*) - I_n (f - p*)` and Chebyshev
    interpolation has Lebesgue constant `Lambda_n <= 1 + (2 / pi) log(n + 1)`. The maximum is
    found on 2049 samples (so the bound is itself found, not certified)."""
    n = degree + 1
    nodes = np.cos(np.pi * (np.arange(n) + 0.5) / n)
    values = np.asarray(evaluate(fn, from_unit(nodes, a, b)), np.float64)
    q = np.polynomial.chebyshev.chebfit(nodes, values, degree)
    t = np.linspace(-1.0, 1.0, 2049)
    x = from_unit(t, a, b)
    w = np.asarray(evaluate(weight_fn, x), np.float64)
    f = np.asarray(evaluate(fn, x), np.float64)
    error = float(np.max(np.abs(w * (f - np.polynomial.chebyshev.chebval(t, q)))))
    lebesgue = 1 + 2 / np.pi * math.log(n)
    return error / (1 + lebesgue * float(np.max(w) / np.min(w)))


# The highest degree `remez(..., max_error=)` tries unless `degree` says otherwise.
SEARCH_MAX_DEGREE = 64


def remez(
    fn: Callable,
    a: float,
    b: float,
    degree: int | None = None,
    *,
    weight: Weight = "absolute",
    max_error: float | None = None,
    progress: Callable[[int, float, str], None] | None = None,
    rtol: float | None = None,
    max_steps: int = 64,
    num_samples: int = SAMPLES_PER_BRACKET,
    throw: bool = True,
) -> MinimaxResult:
    """Minimax polynomial of degree `degree` for `fn` on `[a, b]` by the Remez exchange; with
    `max_error`, the one of the smallest degree whose error meets it.

    **Arguments:**

    - `fn`: scalar JAX-traceable function of one variable, elementwise on arrays (for
      example `fitting.Expr("1/sqrt(2+z)")` or `jnp.exp`), or a formula string
      (`"exp(z)"`); a numpy ufunc or `math` function of a formula function (`np.exp`) is
      taken as that formula, another is refused (`fitting.on_domain`). It must be finite on
      `[a, b]` (a formula's removable singularity, `sin(z)/z` at 0, is evaluated by its
      limit, said in `result.notes`) and, for the extrema search, differentiable almost
      everywhere.
    - `a`, `b`: the interval, floats, `a < b`.
    - `degree`: `0 <= n <= 512`; with `max_error`, the highest degree tried (default 64).
    - `weight`: `"absolute"` (minimise `max |f - p|`), `"relative"` (minimise
      `max |f - p| / |f|`, needs `f != 0` on `[a, b]`), or a positive function `w(x)`
      (minimise `max |w (f - p)|`).
    - `max_error`: search the degree: fit degrees upward from the lowest one that a lower
      bound (from the Chebyshev interpolant) does not rule out, until `max_error` (of the
      chosen weight) is met; `result.search` holds the table of degree against error.
    - `progress`: called with `(degree, error, how)` for each row of the search as it goes
      (`how`: `"fit"` or `"lower bound"`), e.g. to print the table.
    - `rtol`: levelling tolerance (default `1e-13`).
    - `max_steps`: Remez iterations allowed.
    - `num_samples`: samples per bracket and refinement round of each extremum (a new
      value compiles the steps anew).
    - `throw`: raise unless successful: an `equinox.EquinoxRuntimeError` with the status's
      message, as optimistix's `throw=True` raises; with `False`, inspect `result.status` /
      `result.result` and `result.status_message`.

    **Returns:**

    A `MinimaxResult`. At high degree, where float64 cannot tell the minimax error from
    rounding (`exp` on `[-1, 1]` beyond degree 14), the polynomial is returned all the same,
    with `result.at_rounding_level` true and `result.rounding_message` giving the level.

    **Cost.** The exchange's steps are compiled once per process for every function (per
    reference capacity: degrees up to 14, 62, 254, 1022); a new `fn` costs the compilation of
    its own evaluation program and the run. The checks of `fn` on `[a, b]` and its samples are
    memoised per `(fn, a, b)` while `fn` is hashable, the way `jax.jit` caches a function's
    traces: a function that reads mutable state must be a new object when that state changes.

    **Raises:**

    `ValueError` before tracing when float64 is off (`fitting` computes in float64), `a >= b`,
    `degree` is not a non-negative integer, `fn` is not finite or not real somewhere on a
    dense grid of `[a, b]` (the message names the stretch where, e.g. `z <= 0` for `log`),
    `fn` is a `fitting.Expr` with a pole or singularity anywhere in `[a, b]`, between the
    samples included (interval arithmetic, `1/z` on `[-1, 2]`), `weight="relative"` and `f`
    vanishes, or, with `max_error`, no degree up to the highest meets it (below the rounding
    level, or beyond the degree limit: the message gives the best error found). With
    `throw=True` (the default) an `equinox.EquinoxRuntimeError` after the exchange unless it
    was successful. A levelled error above every sampled `|w f|` proves that `f` is larger
    between the samples than on them (a singularity the samples missed, for callables without
    an interval form): the status is then `unbounded_between_samples`, never `successful`.

    **Example:**

    ```python
    fit = fitting.remez(fitting.Expr("1/sqrt(2+z)"), math.sqrt(2), 2.0, 2)
    fit.coefficients, fit.max_error
    rel = fitting.remez(fitting.Expr("exp(z)"), -1.0, 1.0, max_error=1e-9, weight="relative")
    rel.degree, rel.search
    ```
    """
    dtype = float64_dtype()
    if max_error is not None:
        fn = on_domain(fn, *check_domain(a, b))
        return _degree_search(
            fn, a, b, degree, weight, max_error, progress, rtol, max_steps, num_samples, throw
        )
    if degree is None:
        raise ValueError("Give `degree`, or `max_error` to search for the smallest degree.")
    a, b = check_degree_and_domain(a, b, degree)
    fn = on_domain(fn, a, b)
    if degree > MAX_DEGREE:
        raise ValueError(
            f"Degree {degree} is above fitting.remez's limit of {MAX_DEGREE} (each exchange step "
            "costs O(degree^2) evaluations); use fitting.chebyshev_interpolant, which is within "
            "a factor 2 + (2/pi) log(n + 1) of the minimax error, or a lower degree."
        )
    if isinstance(max_steps, bool) or not isinstance(max_steps, int | np.integer):
        raise ValueError(f"`max_steps` must be a positive integer; got {max_steps!r}.")
    if max_steps < 1 or num_samples < 3:
        raise ValueError("`max_steps` must be >= 1 and `num_samples` >= 3.")
    weight_fn = _checked_weight(fn, weight, a, b)
    if rtol is None:
        rtol = default_rtol(dtype)
    if not (0 < rtol < 1 and math.isfinite(rtol)):
        raise ValueError(f"`rtol` must lie in (0, 1); got {rtol}.")
    fit = _exchange_on_host(
        fn,
        weight_fn,
        a,
        b,
        int(degree),
        float(rtol),
        int(max_steps),
        int(num_samples),
        _f_noise(fn, a, b),
    )
    fit = _no_worse_than_zero(fit, fn, weight_fn, a, b)
    if throw and fit.status != "successful":
        raise eqx.EquinoxRuntimeError(fit.status_message)
    if isinstance(fn, Expr) and fn.notes:
        fit = dataclasses.replace(fit, notes=fn.notes)
    return fit


def _zero_error(fn: Callable, weight_fn: Callable, a: float, b: float) -> float:
    """`max |w f|` on the dense grid: the weighted error of `p = 0` (1 for the relative
    error)."""
    f = _checked_function(fn, a, b)
    if isinstance(weight_fn, _RelativeWeight):
        return 1.0
    if isinstance(weight_fn, _AbsoluteWeight):
        return float(np.max(np.abs(f)))
    w = evaluate(weight_fn, np.linspace(a, b, f.shape[0]))
    return float(np.max(np.abs(w * f)))


def _no_worse_than_zero(fit: MinimaxResult, fn, weight_fn, a: float, b: float) -> MinimaxResult:
    """The fit, with status `worse_than_zero` if its error is above that of `p = 0` (then
    the polynomial is rounding noise, whatever its rounding level says: exp(z) on [0, 100],
    relative, degree 8, gave 1e26)."""
    if fit.status != "successful":
        return fit
    zero = _zero_error(fn, weight_fn, a, b)
    if not float(fit.max_error) > zero * (1 + 1e-9):
        return fit
    return dataclasses.replace(fit, result=RESULTS.worse_than_zero)


@per_function
def _checked_function(fn: Callable, a: float, b: float) -> np.ndarray:
    """`fn` on 4097 equispaced points of `[a, b]`, after checking that it is real and finite
    there and, for a `fitting.Expr`, bounded in between (interval arithmetic)."""
    f = finite_values(fn, np.linspace(a, b, 4097), "on a dense grid", a, b)
    return read_only(f)


@per_function
def _grid_values(fn: Callable, a: float, b: float, size: int) -> np.ndarray:
    """`fn` on the exchange's grid of `size` points (`fitting._exchange.unit_grid`)."""
    return read_only(evaluate(fn, from_unit(unit_grid(size), a, b)))


@per_function
def _f_noise(fn: Callable, a: float, b: float) -> float:
    """How much the evaluation of `f` is off beyond an ulp of `|f|`, measured: half the
    largest second difference `|f(x - u) - 2 f(x) + f(x + u)|` over 4097 points at a spacing
    `u` of 4 ulps of `x`, which is `f'' u^2` (nothing) for a smooth `f` computed to an ulp and
    the size of the rounding for one that is not (`exp(z) - 1` near 0 rounds to ulps of
    `exp(z)`, not of `f`). Kinks (`|z|`) give `u |f'|` jumps, an ulp or so."""
    x = np.linspace(a, b, 4097)
    u = 4 * np.spacing(np.maximum(np.abs(x), np.finfo(np.float64).tiny))
    lo, hi = np.maximum(x - u, a), np.minimum(x + u, b)
    values = evaluate(fn, np.concatenate([lo, x, hi]))
    f_lo, f_x, f_hi = np.split(values, 3)
    second = np.abs(f_lo - 2 * f_x + f_hi) / 2
    excess = second - 2 * np.finfo(np.float64).eps * np.abs(f_x)
    return float(max(0.0, np.max(excess)))


def _checked_weight(fn: Callable, weight: Weight, a: float, b: float) -> Callable:
    """The weight function, after checking `fn` and the weight on a dense grid of `[a, b]`."""
    weight_fn = _weight_function(fn, weight)
    f = _checked_function(fn, a, b)
    if isinstance(weight, str) and weight == "relative":
        if np.any(f == 0) or np.any(np.sign(f) != np.sign(f[0])):
            raise ValueError(
                "weight='relative' needs f != 0 on the whole domain, but f vanishes on "
                f"[{a!r}, {b!r}]; use weight='absolute', a domain without zeros, or, for a "
                "zero at z = 0 of an odd f (sin, tan), odd monomials only: "
                "fitting.linear_minimax(fn, a, b, [1, 3, 5, ...], weight='relative') (jaxnorm "
                "fit --monomials odd --format float64), whose relative error has a finite "
                "limit there."
            )
    if isinstance(weight_fn, _AbsoluteWeight | _RelativeWeight):
        return weight_fn
    w = function_values(weight_fn, np.linspace(a, b, f.shape[0]))
    if np.iscomplexobj(w) or not bool(np.all(np.isfinite(w) & (w > 0))):
        raise ValueError("The weight must be finite and positive on the whole domain.")
    return weight_fn


def _degree_search(fn, a, b, top, weight, max_error, progress, rtol, max_steps, samples, throw):
    """`remez(..., max_error=)`: the smallest degree up to `top` meeting `max_error`."""
    top = SEARCH_MAX_DEGREE if top is None else top
    a, b = check_degree_and_domain(a, b, top)
    max_error = float(max_error)
    if not (math.isfinite(max_error) and max_error > 0):
        raise ValueError(f"`max_error` must be a positive finite number; got {max_error!r}.")
    weight_fn = _checked_weight(fn, weight, a, b)
    x = np.linspace(a, b, 4097)
    scale = float(np.max(np.abs(evaluate(weight_fn, x) * evaluate(fn, x))))
    level = ROUNDING_ULPS * float(jnp.finfo(jnp.float64).eps) * scale
    if max_error < level:
        raise ValueError(
            f"max_error = {max_error:.3g} is below what float64 can reach for this function: "
            f"evaluating w (f - p) in float64 has rounding noise up to {level:.3g} "
            f"({ROUNDING_ULPS} eps max |w f|); ask for at least that."
        )

    def fit_at(degree):
        return remez(
            fn,
            a,
            b,
            degree,
            weight=weight,
            rtol=rtol,
            max_steps=max_steps,
            num_samples=samples,
            throw=throw,
        )

    search = search_degree(
        range(top + 1),
        fit_at,
        error=lambda fit: fit.max_error,
        degree=lambda degree, _: degree,
        max_error=max_error,
        lower_bound=lambda degree: _search_lower_bound(fn, weight_fn, a, b, degree),
        stop=lambda fit: fit.at_rounding_level,
        progress=None if progress is None else lambda d, e, how, _: progress(d, e, how),
    )
    if search.met is not None:
        return dataclasses.replace(search.met, search=search.rows)
    best, rows = search.best, search.rows
    found = (
        f"the best is {float(best.max_error):.3g} at degree {best.degree}"
        if best is not None
        else f"every degree's lower bound is above it (degree {top}: {rows[-1][1]:.3g})"
    )
    raise ValueError(
        f"No degree up to {top} meets max_error = {max_error:.3g} for this function on "
        f"[{a!r}, {b!r}]: {found}; allow a higher degree (degree=...) or a larger max_error."
    )


def remez_batch(
    fn: Callable,
    a: Float[ArrayLike, " k"],
    b: Float[ArrayLike, " k"],
    degree: int,
    *,
    weight: Literal["absolute", "relative"] = "absolute",
    rtol: float | None = None,
    max_steps: int = 64,
    num_samples: int = SAMPLES_PER_BRACKET,
    throw: bool = True,
) -> MinimaxResult:
    """`remez` for many intervals at once (vmapped, one compilation), without the Python-level
    checks: every `[a_i, b_i]` must satisfy `a_i < b_i` and keep `fn` finite. Fields gain a
    leading axis `k`; `result.result` has shape `(k,)` (`fitting.status_names` names each).
    For speed (coefficients of thousands of intervals) `max_error` is the exchange's own
    maximum, without `remez`'s dense check: exact for a converged fit, possibly low for an
    unconverged one.

    `throw=True` raises from inside the compiled program (an `equinox.EquinoxRuntimeError`
    whose text holds the status's message, after equinox's own lines on where it was raised,
    as `eqx.filter_jit` reports any `error_if`) if any interval's fit is not successful; with
    `False`, inspect
    `result.result`.
    """
    dtype = float64_dtype()
    a = jnp.asarray(a, dtype)
    b = jnp.asarray(b, dtype)
    if a.ndim != 1 or a.shape != b.shape:
        raise ValueError(f"`a` and `b` must be 1-D of equal length; got {a.shape}, {b.shape}.")
    if rtol is None:
        rtol = default_rtol(dtype)
    fn = as_callable(fn)
    return _remez_batch_jit(
        fn,
        _weight_function(fn, weight),
        a,
        b,
        int(degree),
        float(rtol),
        max_steps,
        num_samples,
        bool(throw),
    )


def _remez_batch_body(fn, weight_fn, a, b, degree, rtol, max_steps, num_samples, throw):
    def one(lo, hi):
        return _exchange_traced(fn, weight_fn, lo, hi, degree, rtol, max_steps, num_samples)

    return _thrown(jax.vmap(one)(a, b), throw)


_remez_batch_jit = fast_compiling(_remez_batch_body)
