"""Best rational approximation `p / q` of type `(m, n)` by the rational Remez exchange.

For continuous `f` on `[a, b]` and a positive weight `w`, the best approximation `r* = p / q`
(`deg p <= m`, `deg q <= n`) minimising `max |w (f - r)|` is characterised by equioscillation
(Achieser; Trefethen, *Approximation Theory and Approximation Practice*, ch. 24): if `r*` is
non-degenerate (its defect is 0), the weighted error attains its maximum modulus with
alternating signs at `m + n + 2` points. The exchange:

1. `N = m + n + 2` reference points (Chebyshev extrema on `[a, b]`);
2. the *levelled* equations `p(x_i) - (f(x_i) - (-1)^i E / w(x_i)) q(x_i) = 0`, `i < N`, with
   `p`, `q` in the Chebyshev basis of `[a, b]` and `q`'s first coefficient 1: `N` equations,
   nonlinear (bilinear in `E` and `q`) in the `N` unknowns `(p, q_1.., E)`, solved by
   `optimistix.root_find` with `optimistix.Newton`, warm-started from the previous step (the
   first from the linear interpolation problem with `E = 0`, so Newton finds the level of
   smallest modulus), and where Newton fails by `optimistix.LevenbergMarquardt` on the same
   equations (accepted only if their residual vanishes), and then as the generalized
   eigenvalue problem they are for a fixed reference (the pole-free level of smallest
   modulus); one compiled program per `(m, n)`
   for every function. The first reference is the equioscillation points of the degree
   `m + n` polynomial minimax (`fitting.remez`);
3. the weighted error on a dense grid (`q` must keep one sign: a pole of `r` in `[a, b]`
   makes the reference defective, and the fit is refused), `N` alternating extrema including
   the largest, each refined; they are the next reference;
4. stop when the extrema are level (`max |e| - min |e_i| <= rtol max |e|`).

The result is verified by the theorem it rests on: `N` alternating extrema of equal modulus.
A type for which `f` has no non-degenerate best approximation (an even `f` and odd `m`, `f`
rational of a lower type) shows as a singular or non-converging solve or too few
alternations, and is refused with that reason.
"""

from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jaxtyping import Array, Float

from ._chebyshev import from_unit, to_monomial
from ._checks import check_domain, float64_dtype
from ._compile import evaluate
from ._format_error import format_error
from ._polynomial import clenshaw
from ._remez import remez
from ._result import AbstractResult
from ._schemes import Horner, Quotient, ShaderCode, shader_code
from ._singularity import finite_values, on_domain

# Dense grid of the error (Chebyshev-spaced, both ends), and the refinement of each extremum.
_GRID = 8193
_REFINE_ROUNDS = 6
_REFINE_SAMPLES = 33


class RationalMinimax(AbstractResult):
    """The result of `fitting.rational_minimax`.

    - `numerator`, `denominator`: ascending monomial coefficients of `p` (`m + 1`) and `q`
      (`n + 1`), `q` scaled so that its largest coefficient has modulus 1.
    - `chebyshev_numerator`, `chebyshev_denominator`: the same in the Chebyshev basis of
      `[a, b]` (`q`'s first coefficient 1): the well-conditioned form.
    - `domain`: `(a, b)`; `type`: `(m, n)`.
    - `levelled_error`: `|E|` of the last levelled equations.
    - `max_error`: `max |w (f - p/q)|` over `[a, b]` (dense grid, extrema refined).
    - `extrema`, `extrema_errors`: the `m + n + 2` reference points and the signed weighted
      error there.
    - `iterations`: exchange steps.
    - `at_rounding_level`: the error is float64 rounding (`f` is a rational function of this
      type or lower); then `status` is `"successful"` without an equioscillation to verify.
    - `status`: `"successful"` (levelled: the equioscillation is verified), `"max_steps"`
      (not levelled within `max_steps`), `"pole"` (`q` vanishes in `[a, b]`), `"defective"`
      (the levelled equations are singular or have no solution there, or the error has fewer
      than `m + n + 2` alternations: the type is degenerate for `f`); `message` says which and
      what to try.
    """

    numerator: Float[Array, " m"]
    denominator: Float[Array, " n"]
    chebyshev_numerator: Float[Array, " m"]
    chebyshev_denominator: Float[Array, " n"]
    domain: Float[Array, " 2"]
    levelled_error: float = eqx.field(static=True)
    max_error: float = eqx.field(static=True)
    extrema: Float[Array, " k"]
    extrema_errors: Float[Array, " k"]
    iterations: int = eqx.field(static=True)
    status: str = eqx.field(static=True)
    message: str = eqx.field(static=True)
    type: tuple[int, int] = eqx.field(static=True)
    at_rounding_level: bool = eqx.field(static=True, default=False)

    def shader_code(self, format, *, scheme=None, fma: bool = False) -> ShaderCode:
        """The code of `p(z) / q(z)` (one division) in `format`, numerator and denominator
        each in `scheme` (default `fitting.Horner()`), and its operation count."""
        return shader_code(self.numerator, format, scheme=self.quotient(scheme), fma=fma)

    def format_error(self, fn, format, *, scheme=None, fma: bool = False, **options):
        """`fitting.format_error` of the emitted `p / q` (`shader_code`) against `fn`: every
        value of the format in `[a, b]` where there are few enough, else sampled per
        binade."""
        a, b = (float(v) for v in self.domain)
        return format_error(
            fn, self.numerator, a, b, format, scheme=self.quotient(scheme), fma=fma, **options
        )

    def quotient(self, scheme=None) -> Quotient:
        """The evaluation scheme of `p / q` (`fitting.Quotient`), numerator and denominator
        in `scheme` (default `fitting.Horner()`); its `program(self.numerator, fma)` is what
        `shader_code` emits and `format_error` measures."""
        return Quotient(
            denominator=tuple(float(v) for v in np.asarray(self.denominator)),
            scheme=Horner() if scheme is None else scheme,
        )

    def __call__(self, x):
        """`p(x) / q(x)` (float64, the Chebyshev form)."""
        a, b = (float(v) for v in self.domain)
        t = (2 * jnp.asarray(x, jnp.float64) - a - b) / (b - a)
        return clenshaw(self.chebyshev_numerator, t) / clenshaw(self.chebyshev_denominator, t)


def _basis(t, count):
    """`T_0 .. T_{count-1}` at `t`: shape `(len(t), count)`."""
    columns = [jnp.ones_like(t), t]
    for _ in range(2, count):
        columns.append(2 * t * columns[-1] - columns[-2])
    return jnp.stack(columns[:count], axis=-1)


def _residual(y, args):
    """The levelled equations at the reference (see the module docstring)."""
    tp, tq, f, w, sign = args
    m1 = tp.shape[1]
    p = tp @ y[:m1]
    q = tq[:, 0] + tq[:, 1:] @ y[m1:-1]
    return p - (f - sign * y[-1] / w) * q


@eqx.filter_jit
def _level(y0, t, f, w, m: int, n: int, rtol: float, atol: float, max_steps: int):
    """Newton on the levelled equations from `y0`: `(solution, successful)`."""
    tp = _basis(t, m + 1)
    tq = _basis(t, n + 1)
    sign = jnp.where(jnp.arange(t.shape[0]) % 2 == 0, 1.0, -1.0)
    solution = optx.root_find(
        _residual,
        optx.Newton(rtol=rtol, atol=atol),
        y0,
        args=(tp, tq, f, w, sign),
        max_steps=max_steps,
        throw=False,
    )
    ok = (solution.result == optx.RESULTS.successful) & jnp.all(jnp.isfinite(solution.value))
    return solution.value, ok


@eqx.filter_jit
def _level_damped(y0, t, f, w, m: int, n: int, rtol: float, atol: float, max_steps: int):
    """Levenberg-Marquardt on the same equations (a least-squares solve, damped where Newton's
    full steps diverge); successful only where the residual vanishes."""
    tp = _basis(t, m + 1)
    tq = _basis(t, n + 1)
    sign = jnp.where(jnp.arange(t.shape[0]) % 2 == 0, 1.0, -1.0)
    args = (tp, tq, f, w, sign)
    solution = optx.least_squares(
        _residual,
        optx.LevenbergMarquardt(rtol=rtol, atol=atol),
        y0,
        args=args,
        max_steps=max_steps,
        throw=False,
    )
    residual = jnp.max(jnp.abs(_residual(solution.value, args)))
    scale = jnp.max(jnp.abs(f)) * (1 + jnp.max(jnp.abs(solution.value)))
    ok = jnp.all(jnp.isfinite(solution.value)) & (residual <= 1e-10 * scale)
    return solution.value, ok


def _first_guess(t, f, m, n):
    """`(p, q_1.., 0)`: the linear problem `p(x_i) - f(x_i) q(x_i) = 0` in least squares."""
    tp = np.asarray(_basis(jnp.asarray(t), m + 1))
    tq = np.asarray(_basis(jnp.asarray(t), n + 1))
    matrix = np.concatenate([tp, -f[:, None] * tq[:, 1:]], axis=1)
    solution, *_ = np.linalg.lstsq(matrix, f * tq[:, 0], rcond=None)
    return np.concatenate([solution, [0.0]])


def _level_by_eigenvalues(t, f, w, m, n, t_grid) -> np.ndarray | None:
    """The levelled equations as a generalized eigenvalue problem, for a reference where
    Newton fails: with `D = diag((-1)^i / w_i)`, `[T_p, -F T_q] v = E [0, -D T_q] v` for
    `v = (p, q)`; of the finite real levels `E` whose `q` keeps one sign on `[a, b]` (no
    pole), the smallest in modulus. `(p, q_1.., E)` with `q`'s first Chebyshev coefficient
    1, or None."""
    import scipy.linalg  # on first use, as elsewhere in fitting

    tp = np.asarray(_basis(jnp.asarray(t), m + 1))
    tq = np.asarray(_basis(jnp.asarray(t), n + 1))
    sign = np.where(np.arange(t.shape[0]) % 2 == 0, 1.0, -1.0)
    left = np.concatenate([tp, -f[:, None] * tq], axis=1)
    right = np.concatenate([np.zeros_like(tp), -(sign / w)[:, None] * tq], axis=1)
    with np.errstate(all="ignore"):
        levels, vectors = scipy.linalg.eig(left, right)
    grid = np.asarray(_basis(jnp.asarray(t_grid), n + 1))
    best = None
    for level, vector in zip(levels, vectors.T):
        if not np.isfinite(level) or abs(level.imag) > 1e-9 * (1 + abs(level.real)):
            continue
        vector = vector.real / np.max(np.abs(vector.real))
        q = vector[m + 1 :]
        if abs(q[0]) < 1e-12 * np.max(np.abs(q)):
            continue
        values = grid @ q
        if not (np.all(values > 0) or np.all(values < 0)):
            continue
        if best is None or abs(level.real) < abs(best[0]):
            best = (level.real, vector / q[0])
    if best is None:
        return None
    level, vector = best
    return np.concatenate([vector[: m + 1], vector[m + 2 :], [level]])


def _alternating_extrema(e: np.ndarray, count: int) -> np.ndarray | None:
    """Indices of `count` alternating extrema of the sampled error `e` (one per run of one
    sign, the largest of each), the largest included; None if there are fewer runs."""
    sign = np.sign(e)
    for k in range(1, sign.shape[0]):  # a zero sample joins the run before it
        if sign[k] == 0:
            sign[k] = sign[k - 1]
    edges = np.flatnonzero(np.diff(sign) != 0) + 1
    runs = np.split(np.arange(e.shape[0]), edges)
    peaks = [int(r[np.argmax(np.abs(e[r]))]) for r in runs if r.size]
    if len(peaks) < count:
        return None
    while len(peaks) > count:  # drop the smaller end: alternation and the largest stay
        if abs(e[peaks[0]]) < abs(e[peaks[-1]]):
            peaks.pop(0)
        else:
            peaks.pop()
    return np.asarray(peaks)


def rational_minimax(
    fn: Callable,
    a: float,
    b: float,
    m: int,
    n: int,
    *,
    weight: str = "absolute",
    rtol: float = 1e-8,
    max_steps: int = 40,
) -> RationalMinimax:
    """Best rational approximation `p / q`, `deg p <= m`, `deg q <= n`, of `fn` on `[a, b]`
    (the rational Remez exchange, Newton on the levelled equations with `optimistix`; see the
    module docstring).

    **Arguments:**

    - `fn`: a formula string, `fitting.Expr` or scalar JAX function, finite on `[a, b]`.
    - `a`, `b`: the interval, `a < b`.
    - `m`, `n`: the type, `m >= 0`, `n >= 1` (`n = 0` is `fitting.remez`).
    - `weight`: `"absolute"` or `"relative"` (`f != 0` on `[a, b]`).
    - `rtol`: levelling tolerance of the extrema, `1e-8` (beyond float64's rounding noise of the
      weighted error, `16 eps max |w f|`).
    - `max_steps`: exchange steps.

    **Returns:**

    A `RationalMinimax`; read `status` and `message` (nothing is raised for a fit that does
    not level: the status says why).

    **Example:**

    ```python
    r = fitting.rational_minimax("exp(z)", -1.0, 1.0, 2, 2)
    r.max_error, r.numerator, r.denominator, r.status
    ```
    """
    float64_dtype()
    a, b = check_domain(a, b)
    for name, value, low in (("m", m, 0), ("n", n, 1)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
            raise ValueError(f"`{name}` must be an integer >= {low}; got {value!r}.")
    if m + n > 40:
        raise ValueError(f"Type ({m}, {n}) is above this fitter's limit m + n <= 40.")
    if weight not in ("absolute", "relative"):
        raise ValueError(f"`weight` must be 'absolute' or 'relative'; got {weight!r}.")
    fn = on_domain(fn, a, b)
    count = m + n + 2
    t_grid = -np.cos(np.pi * np.arange(_GRID) / (_GRID - 1))
    x_grid = from_unit(t_grid, a, b)
    x_grid[0], x_grid[-1] = a, b
    f_grid = finite_values(fn, x_grid, "on a dense grid", a, b)
    if weight == "relative":
        if np.any(f_grid == 0) or np.any(np.sign(f_grid) != np.sign(f_grid[0])):
            raise ValueError(
                f"weight='relative' needs f != 0 on [{a!r}, {b!r}]; use weight='absolute'."
            )

    def weight_of(f):
        return 1 / np.abs(f) if weight == "relative" else np.ones_like(f)

    # The rounding noise of evaluating w (f - p/q) in float64, below which extrema cannot be
    # told apart (as `fitting.remez`'s levelling floor).
    floor = 16 * float(np.finfo(np.float64).eps) * float(np.max(np.abs(weight_of(f_grid) * f_grid)))

    def errors(y, t, f):
        tj = jnp.asarray(t)
        p = np.asarray(_basis(tj, m + 1) @ jnp.asarray(y[: m + 1]))
        q = np.asarray(
            _basis(tj, n + 1) @ jnp.concatenate([jnp.ones(1), jnp.asarray(y[m + 1 : -1])])
        )
        return weight_of(f) * (f - p / q), q

    # The first reference: the m + n + 2 equioscillation points of the polynomial minimax of
    # degree m + n (a standard start, much closer to the rational ones than Chebyshev
    # points for |x| or atan), or Chebyshev extrema where that fit fails.
    t_ref = -np.cos(np.pi * np.arange(count) / (count - 1))
    start = remez(fn, a, b, m + n, weight=weight, throw=False)
    if start.status == "successful" and not start.at_rounding_level:
        t_ref = (2 * np.asarray(start.extrema) - a - b) / (b - a)
    f_ref = evaluate(fn, from_unit(t_ref, a, b))
    y = _first_guess(t_ref, f_ref, m, n)
    status, iterations = "max_steps", 0
    e_ref = np.zeros(count)
    for iterations in range(1, max_steps + 1):
        arrays = (
            jnp.asarray(y),
            jnp.asarray(t_ref),
            jnp.asarray(f_ref),
            jnp.asarray(weight_of(f_ref)),
        )
        solved, ok = _level(*arrays, m, n, 1e-13, 1e-15, 64)
        if not bool(ok):
            solved, ok = _level_damped(*arrays, m, n, 1e-13, 1e-15, 256)
        if not bool(ok):
            solved = _level_by_eigenvalues(t_ref, f_ref, weight_of(f_ref), m, n, t_grid)
            ok = solved is not None
        if not bool(ok):
            status = "defective"
            break
        y = np.asarray(solved)
        e_grid, q_grid = errors(y, t_grid, f_grid)
        if np.any(np.sign(q_grid) != np.sign(q_grid[0])) or np.any(q_grid == 0):
            status = "pole"
            break
        peaks = _alternating_extrema(e_grid, count)
        if peaks is None:
            status = "defective"
            break
        t_ref, e_ref = _refined(fn, errors, y, t_grid, peaks, a, b)
        f_ref = evaluate(fn, from_unit(t_ref, a, b))
        largest = float(np.max(np.abs(e_ref)))
        if largest - float(np.min(np.abs(e_ref))) <= rtol * largest + floor:
            status = "successful"
            break
    # The verification: alternating signs, equal levels, none larger on the grid.
    e_grid, q_grid = errors(y, t_grid, f_grid)
    max_error = float(max(np.max(np.abs(e_grid)), np.max(np.abs(e_ref))))
    at_rounding_level = bool(max_error <= floor) and status != "pole"
    if at_rounding_level:
        # f is (to float64) a rational function of this type or lower: no equioscillation
        # is left to verify, the error is rounding.
        status = "successful"
    if status == "successful" and not at_rounding_level:
        alternating = np.all(np.sign(e_ref[1:]) == -np.sign(e_ref[:-1]))
        level = float(np.max(np.abs(e_ref)))
        if not (alternating and max_error <= level * (1 + 10 * rtol) + floor):
            status = "max_steps"
    p_cheb = y[: m + 1]
    q_cheb = np.concatenate([[1.0], y[m + 1 : -1]])
    numerator = np.asarray(to_monomial(jnp.asarray(p_cheb), a, b))
    denominator = np.asarray(to_monomial(jnp.asarray(q_cheb), a, b))
    scale = float(np.max(np.abs(denominator)))
    return RationalMinimax(
        numerator=jax.device_put(numerator / scale),
        denominator=jax.device_put(denominator / scale),
        chebyshev_numerator=jax.device_put(p_cheb),
        chebyshev_denominator=jax.device_put(q_cheb),
        domain=jax.device_put(np.asarray([a, b])),
        levelled_error=abs(float(y[-1])),
        max_error=max_error,
        extrema=jax.device_put(from_unit(t_ref, a, b)),
        extrema_errors=jax.device_put(e_ref),
        iterations=int(iterations),
        status=status,
        message=_message(status, m, n, iterations, max_error),
        type=(int(m), int(n)),
        at_rounding_level=at_rounding_level,
    )


def _refined(fn, errors, y, t_grid, peaks, a, b):
    """Each extremum of the error refined within its grid neighbours (equispaced samples,
    round by round): unit points and signed errors."""
    t_out, e_out = [], []
    for k in peaks:
        lo = t_grid[max(k - 1, 0)]
        hi = t_grid[min(k + 1, t_grid.shape[0] - 1)]
        best_t = t_grid[k]
        for _ in range(_REFINE_ROUNDS):
            t = np.unique(np.concatenate([np.linspace(lo, hi, _REFINE_SAMPLES), [best_t]]))
            e, _ = errors(y, t, evaluate(fn, from_unit(t, a, b)))
            j = int(np.argmax(np.abs(e)))
            best_t = t[j]
            step = (hi - lo) / (_REFINE_SAMPLES - 1)
            lo, hi = max(lo, best_t - step), min(hi, best_t + step)
        e, _ = errors(y, np.asarray([best_t]), evaluate(fn, from_unit(np.asarray([best_t]), a, b)))
        t_out.append(best_t)
        e_out.append(float(e[0]))
    return np.asarray(t_out), np.asarray(e_out)


def _message(status: str, m: int, n: int, iterations: int, error: float) -> str:
    if status == "successful":
        return ""
    what = {
        "max_steps": f"the extrema did not level within {iterations} steps",
        "pole": "the denominator q vanishes in [a, b] (p/q has a pole there): the reference is "
        "defective",
        "defective": "the levelled equations are singular or unsolvable, or the error has fewer "
        f"than {m + n + 2} alternations: type ({m}, {n}) is degenerate for this f (for an even "
        "or odd f, keep m and n of its parity; for a rational f of lower type, lower the type)",
    }[status]
    return (
        f"Rational Remez of type ({m}, {n}) stopped with status '{status}' (max error of the "
        f"last p/q {error:.6g}): {what}; try another type (m - 1 or n - 1), a shorter domain or "
        "more steps."
    )
