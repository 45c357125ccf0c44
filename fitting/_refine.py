"""Maxima of a sampled error, refined from values of `f` evaluated outside the compiled code.

The one piece of search maths shared by `fitting.remez` (the extrema of its error) and
`fitting.error_bounds` (the maxima of a given polynomial's error). A bracket `lo <= x <= hi`
holds the best point found so far; each round samples `L` equispaced points inside every
bracket plus the vertex of the parabola through its three known points (which lands on a
smooth peak at once), keeps the best, and shrinks the bracket to its neighbours, about
`(L + 1) / 2` times per round. A round needs `f` and `w` at the new points, which the caller
evaluates in whatever way it likes (on the host in a small program of the function's own,
or traced), so these functions never see `f` and compile once for every function.

The error's form, `AbstractError`: `ChebyshevError` (the exchange's `w (f - p)` with `p` in
the Chebyshev basis, by compensated Clenshaw) or `MonomialError` (`w (f - p)` with float64
Horner on monomial coefficients, as a user's coefficients are evaluated).
"""

import abc

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float, Int

from ._chebyshev import clenshaw_compensated, from_unit
from ._polynomial import horner

# Samples per bracket and refinement round (the bracket shrinks about (L + 1) / 2 times).
SAMPLES_PER_BRACKET = 16

# Refinement rounds allowed per exchange iteration (a kink needs about 13 to reach eps).
MAX_ROUNDS = 24


class AbstractError(eqx.Module):
    """A weighted error `w (f - p)` at unit points `t` (any shape), given `f` and `w` there;
    and the rounding noise of computing it, below which two values cannot be told apart."""

    @abc.abstractmethod
    def __call__(self, t: Array, f: Array, w: Array) -> Array:
        raise NotImplementedError

    @abc.abstractmethod
    def noise(self, t: Array, f: Array, w: Array) -> Array:
        raise NotImplementedError


class ChebyshevError(AbstractError):
    """`w (f - sum_k q_k T_k(t))`, the polynomial by compensated Clenshaw (its rounding far
    below an ulp of `sum |q_k|`, which next to a zero of `f` in a relative fit would be much
    of the error)."""

    q: Float[Array, " n"]

    def __call__(self, t, f, w):
        return w * (f - clenshaw_compensated(self.q, t))

    def noise(self, t, f, w):
        eps = float(jnp.finfo(self.q.dtype).eps)
        return jnp.abs(w) * eps * (jnp.abs(f) + jnp.sum(jnp.abs(self.q)))


class MonomialError(AbstractError):
    """`w (f - horner(c, x))`, `x = from_unit(t, a, b)`: the error of monomial coefficients as
    float64 Horner evaluates them (leading zeros of a padded `c` change nothing)."""

    c: Float[Array, " n"]
    a: Float[Array, ""]
    b: Float[Array, ""]

    def __call__(self, t, f, w):
        return w * (f - horner(self.c, from_unit(t, self.a, self.b)))

    def noise(self, t, f, w):
        eps = float(jnp.finfo(self.c.dtype).eps)
        x = jnp.abs(from_unit(t, self.a, self.b))
        return jnp.abs(w) * eps * (jnp.abs(f) + horner(jnp.abs(self.c), x))


class Brackets(eqx.Module):
    """One bracket per slot, shape `(B,)` each: the best point `x` found so far with
    its value `v = sign * e(x)` (so that larger is better) and `f`, `w` there; the bracket ends
    `lo <= x <= hi` with their values; `sign` of the error in the bracket (+1 or -1);
    `improved`: by how much the last round raised `v`."""

    lo: Float[Array, " B"]
    v_lo: Float[Array, " B"]
    x: Float[Array, " B"]
    v: Float[Array, " B"]
    f: Float[Array, " B"]
    w: Float[Array, " B"]
    hi: Float[Array, " B"]
    v_hi: Float[Array, " B"]
    sign: Float[Array, " B"]
    improved: Float[Array, " B"]


def _parabola(brackets: Brackets) -> tuple[Float[Array, " B"], Float[Array, " B"]]:
    """The vertex of the parabola through the bracket's three points, clipped to the bracket
    (the best point where the parabola is degenerate), and the parabola's value there."""
    lo, x, hi = brackets.lo, brackets.x, brackets.hi
    v_lo, v, v_hi = brackets.v_lo, brackets.v, brackets.v_hi
    left, right = x - lo, x - hi
    numerator = left**2 * (v - v_hi) - right**2 * (v - v_lo)
    denominator = left * (v - v_hi) - right * (v - v_lo)
    safe = jnp.where(denominator != 0, denominator, 1.0)
    ok = (denominator != 0) & jnp.isfinite(numerator / safe)
    vertex = jnp.clip(x - jnp.where(ok, 0.5 * numerator / safe, 0.0), lo, hi)
    # Lagrange form of the parabola at the vertex (its value is v where degenerate).
    d = vertex
    with_lo = jnp.where((lo != x) & (lo != hi), 1.0, 0.0)
    span = jnp.where(hi != lo, hi - lo, 1.0)

    def basis(p, q, r):
        return (d - q) * (d - r) / jnp.where((p - q) * (p - r) != 0, (p - q) * (p - r), 1.0)

    value = v_lo * basis(lo, x, hi) + v * basis(x, lo, hi) + v_hi * basis(hi, lo, x)
    proper = ok & (with_lo > 0) & (hi != x) & (span > 0)
    return vertex, jnp.where(proper, value, v)


def _vertex(brackets: Brackets) -> Float[Array, " B"]:
    return _parabola(brackets)[0]


def sample_points(brackets: Brackets, samples: int) -> Float[Array, "B L1"]:
    """The points of the next refinement round: `samples` equispaced interior points of each
    bracket and the parabola's vertex, shape `(M, samples + 1)`."""
    s = jnp.arange(1, samples + 1, dtype=brackets.x.dtype) / (samples + 1)
    width = brackets.hi - brackets.lo
    interior = brackets.lo[:, None] + width[:, None] * s[None, :]
    return jnp.concatenate([interior, _vertex(brackets)[:, None]], axis=1)


def refine(
    error: AbstractError,
    brackets: Brackets,
    t: Float[Array, "B L1"],
    f: Float[Array, "B L1"],
    w: Float[Array, "B L1"],
) -> Brackets:
    """One round: the best of the bracket's known points and the new samples `t` (with `f`,
    `w` there) becomes `x`, and its neighbours among them the new ends."""
    value = brackets.sign[:, None] * error(t, f, w)
    value = jnp.where(jnp.isnan(value), -jnp.inf, value)
    known = (brackets.lo, brackets.x, brackets.hi)
    points = jnp.concatenate([*(k[:, None] for k in known), t], 1)
    values = jnp.concatenate(
        [brackets.v_lo[:, None], brackets.v[:, None], brackets.v_hi[:, None], value], 1
    )
    fs = jnp.concatenate([brackets.f[:, None], brackets.f[:, None], brackets.f[:, None], f], 1)
    ws = jnp.concatenate([brackets.w[:, None], brackets.w[:, None], brackets.w[:, None], w], 1)
    # The ends' own f and w are not kept: an end (columns 0 and 2) is never the best.
    candidate = jnp.arange(points.shape[1]) != 0
    candidate = candidate & (jnp.arange(points.shape[1]) != 2)
    best = jnp.argmax(jnp.where(candidate[None, :], values, -jnp.inf), axis=1)
    rows = jnp.arange(points.shape[0])
    # A sample replaces the best point only if it is better by more than the rounding noise
    # of evaluating the error there: otherwise the search would pick the largest noise spike
    # (a relative fit next to a zero of f evaluates `p` with an absolute rounding of
    # `eps sum |q|`, much more than an ulp of `f`).
    noise = error.noise(brackets.x, brackets.f, brackets.w)
    better = values[rows, best] > brackets.v + noise
    best = jnp.where(better, best, 1)
    x = points[rows, best]
    v = values[rows, best]
    below = points < x[:, None]
    above = points > x[:, None]
    lo_at = jnp.argmax(jnp.where(below, points, -jnp.inf), axis=1)
    hi_at = jnp.argmin(jnp.where(above, points, jnp.inf), axis=1)
    has_lo, has_hi = jnp.any(below, axis=1), jnp.any(above, axis=1)
    return Brackets(
        lo=jnp.where(has_lo, points[rows, lo_at], x),
        v_lo=jnp.where(has_lo, values[rows, lo_at], v),
        x=x,
        v=v,
        f=fs[rows, best],
        w=ws[rows, best],
        hi=jnp.where(has_hi, points[rows, hi_at], x),
        v_hi=jnp.where(has_hi, values[rows, hi_at], v),
        sign=brackets.sign,
        improved=v - brackets.v,
    )


def refined_enough(
    brackets: Brackets,
    used: Bool[Array, " B"],
    relative: Float[Array, ""],
    rounds: Int[Array, ""],
) -> Bool[Array, ""]:
    """Whether refinement can stop (module docs), to `relative` of each value, for the
    brackets where `used`."""
    eps = float(jnp.finfo(brackets.x.dtype).eps)
    tolerance = relative * jnp.abs(brackets.v)
    # Settled: the last round gained nothing, or the parabola through the best point and its
    # neighbours (a good model of a smooth peak once the bracket is this narrow) promises no
    # more than the tolerance beyond it.
    _, promised = _parabola(brackets)
    settled = (brackets.improved <= tolerance) | (promised - brackets.v <= tolerance)
    narrow = brackets.hi - brackets.lo <= 16 * eps
    return jnp.all(~used | settled | narrow) | (rounds >= MAX_ROUNDS)


def local_maxima(values: Float[Array, " m"], count: int) -> Float[Array, " count"]:
    """Indices of the `count` largest local maxima of a sampled sequence (ends count as local
    maxima when larger than their one neighbour); padded with the global argmax."""
    left = jnp.concatenate([jnp.array([-jnp.inf], values.dtype), values[:-1]])
    right = jnp.concatenate([values[1:], jnp.array([-jnp.inf], values.dtype)])
    is_peak = (values >= left) & (values >= right)
    scores = jnp.where(is_peak, values, -jnp.inf)
    count = min(count, values.shape[0])
    _, indices = jax.lax.top_k(scores, count)
    best = jnp.argmax(values)
    return jnp.where(jnp.isfinite(scores[indices]), indices, best)
