"""Chebyshev basis on an interval `[a, b]`, Chebyshev interpolation and truncated Chebyshev
series.

Throughout, `t = (2 x - a - b) / (b - a)` maps `[a, b]` onto `[-1, 1]`, and a polynomial is
held as Chebyshev coefficients `q` with `p(x) = sum_k q_k T_k(t)`. `to_monomial` converts to
ascending powers of `x`, the form `fitting.horner` evaluates and shading code uses.

The paper calls eqs. 8-9 "Chebyshev approximations"; that name covers three different
polynomials of the same degree, which this package computes side by side:

- the **minimax** (best uniform) polynomial, `fitting.remez`;
- the **Chebyshev interpolant**, through the `n + 1` Chebyshev points of the first kind
  (roots of `T_{n+1}`), `chebyshev_interpolant`;
- the **truncated Chebyshev series** `sum_{k<=n} c_k T_k`, `chebyshev_series`.
"""

import math
from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from ._checks import check_degree_and_domain, float64_dtype
from ._polynomial import horner
from ._result import AbstractResult
from ._singularity import finite_values, on_domain

# Up to this many coefficients the recurrences are unrolled (fastest for the low degrees of
# shading polynomials); above it they run as `lax.scan` loops.
_UNROLL = 16


def to_unit(x: Float[ArrayLike, "..."], a, b) -> Float[Array, "..."]:
    """`t = (2 x - a - b) / (b - a)`: `[a, b] -> [-1, 1]`."""
    return (2 * x - a - b) / (b - a)


def from_unit(t: Float[ArrayLike, "..."], a, b) -> Float[Array, "..."]:
    """`x = (a + b) / 2 + (b - a) / 2 t`: `[-1, 1] -> [a, b]`, computed from the nearer end
    (`a + (b - a) (t + 1) / 2` for `t < 0`, `t + 1` being exact there), so that `x` is within
    about an ulp of `x` itself, not of `|a| + |b|`: next to an end far from 0 (`x = 0.001` on
    `[0.001, pi/4]`) the midpoint form is off by `eps (|a| + |b|)`, which a relative fit
    near a zero of `f` would see as error."""
    xp = np if isinstance(t, np.ndarray | float) and not isinstance(a, jax.Array) else jnp
    t = xp.asarray(t)
    half = 0.5 * (b - a)
    return xp.where(t < 0, a + half * (t + 1), b - half * (1 - t))


def _two_sum(a, b):
    """`a + b = s + e` exactly (Knuth's TwoSum)."""
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


def _split(a):
    """`a = high + low` with 26-bit halves (Dekker's split, float64)."""
    c = 134217729.0 * a  # 2^27 + 1
    high = c - (c - a)
    return high, a - high


def _two_product(a, b):
    """`a b = p + e` exactly (Dekker's TwoProduct, float64, no FMA needed)."""
    p = a * b
    a_high, a_low = _split(a)
    b_high, b_low = _split(b)
    e = a_low * b_low - (((p - a_high * b_high) - a_low * b_high) - a_high * b_low)
    return p, e


def clenshaw_compensated(
    q: Float[ArrayLike, " n"], t: Float[ArrayLike, "..."]
) -> Float[Array, "..."]:
    """`clenshaw(q, t)` with the rounding errors of every step carried in a second
    recurrence (compensated Clenshaw, after Graillat et al.): as accurate as Clenshaw in twice
    the precision, then rounded, for about four times the work. The exchange evaluates its
    error `w (f - p)` this way: where `|p|` is far below `sum |q_k|` (next to a zero of `f` in
    a relative fit) plain Clenshaw's absolute rounding, `eps sum |q_k|`, would be a large
    part of the error, and a search for its maximum would find the largest rounding spike.
    Float64 only (Dekker's split)."""
    q = jnp.asarray(q)
    t = jnp.asarray(t)
    zero = jnp.zeros_like(t * q[0])
    two_t = 2 * t  # exact

    def step(carry, qk):
        b1, b2, c1, c2 = carry
        s1, e1 = _two_product(two_t, b1)
        s2, e2 = _two_sum(s1, -b2)
        bk, e3 = _two_sum(s2, qk)
        ck = two_t * c1 - c2 + (e1 + e2 + e3)
        return (bk, b1, ck, c1), None

    carry = (zero, zero, zero, zero)
    if q.shape[0] <= _UNROLL:
        for k in range(q.shape[0] - 1, 0, -1):
            carry, _ = step(carry, q[k])
    else:
        carry, _ = jax.lax.scan(step, carry, q[:0:-1])
    b1, b2, c1, c2 = carry
    s1, e1 = _two_product(t, b1)
    s2, e2 = _two_sum(s1, -b2)
    p, e3 = _two_sum(s2, q[0])
    return p + (t * c1 - c2 + (e1 + e2 + e3))


def vandermonde(t: Float[ArrayLike, " m"], n: int) -> Float[Array, "m n"]:
    """`V[i, k] = T_k(t_i)` for `k = 0 .. n - 1`, by the three-term recurrence."""
    t = jnp.asarray(t)
    if n > _UNROLL:

        def step(carry, _):
            previous, current = carry  # T_{k-1}, T_k (T_{-1} = t gives T_1 = t)
            return (current, 2 * t * current - previous), current

        _, columns = jax.lax.scan(step, (t, jnp.ones_like(t)), None, length=n)
        return jnp.moveaxis(columns, 0, -1)
    columns = [jnp.ones_like(t)]
    if n > 1:
        columns.append(t)
    for _ in range(2, n):
        columns.append(2 * t * columns[-1] - columns[-2])
    return jnp.stack(columns[:n], axis=-1)


def _chebyshev_to_power_matrix(n: int) -> np.ndarray:
    """Integer matrix `M` with `T_k(t) = sum_j M[j, k] t^j`, `k, j < n`."""
    m = np.zeros((n, n))
    m[0, 0] = 1.0
    if n > 1:
        m[1, 1] = 1.0
    for k in range(2, n):
        m[1:, k] = 2 * m[:-1, k - 1]
        m[:, k] -= m[:, k - 2]
    return m


def _binomial_matrix(n: int) -> np.ndarray:
    """`B[j, k] = C(k, j)` correctly rounded to float64 (exact integers by Pascal's rule);
    inf beyond the float64 range (degree ~1030), never an integer overflow."""
    binomial = np.zeros((n, n))
    row = [1]
    limit = 2**1023
    for k in range(n):
        binomial[: k + 1, k] = [float(c) if c < limit else math.inf for c in row]
        row = [1, *(x + y for x, y in zip(row[:-1], row[1:])), 1]
    return binomial


def to_monomial(q: Float[ArrayLike, " n"], a, b) -> Float[Array, " n"]:
    """Chebyshev coefficients on `[a, b]` -> ascending monomial coefficients in `x`.

    `p(x) = sum_k q_k T_k(alpha x + beta)` with `alpha = 2 / (b - a)`,
    `beta = -(a + b) / (b - a)`; expanded exactly (binomial theorem), rounded once per term.
    A numpy `q` is converted with numpy (no compiled program: a first fit of a new degree
    pays nothing for it), a JAX one with `jax.numpy` (traceable).
    """
    xp = np if isinstance(q, np.ndarray) else jnp
    q = xp.asarray(q)
    n = q.shape[0]
    power_t = xp.asarray(_chebyshev_to_power_matrix(n), dtype=q.dtype) @ q
    alpha = 2 / (b - a)
    beta = -(a + b) / (b - a)
    # c_j = sum_{k >= j} power_t[k] C(k, j) alpha^j beta^(k - j), as one matrix product (a
    # Python double loop would build O(n^2) operations: minutes of compilation at degree 60).
    # Binomials as floats (`math.comb` integers overflow JAX's int64: an `OverflowError` at
    # degree 68).
    j = np.arange(n)[:, None]
    k = np.arange(n)[None, :]
    upper = k >= j
    binomial = _binomial_matrix(n)
    dtype = power_t.dtype
    with np.errstate(over="ignore", invalid="ignore"):
        alpha_j = xp.asarray(alpha, dtype) ** xp.asarray(np.arange(n), dtype)
        beta_kj = xp.asarray(beta, dtype) ** xp.asarray(np.where(upper, k - j, 0), dtype)
        matrix = xp.where(upper, xp.asarray(binomial, dtype) * alpha_j[:, None] * beta_kj, 0.0)
        return matrix @ power_t


def from_monomial(c: Float[ArrayLike, " n"], a, b) -> Float[Array, " n"]:
    """Ascending monomial coefficients in `x` -> Chebyshev coefficients on `[a, b]` (exact
    inverse of `to_monomial`, via interpolation at `n` Chebyshev points)."""
    c = jnp.asarray(c)
    n = c.shape[0]
    t = jnp.asarray(first_kind_points(n), dtype=c.dtype)
    values = horner(c, from_unit(t, a, b))
    return jnp.linalg.solve(vandermonde(t, n), values)


def first_kind_points(count: int) -> np.ndarray:
    """Chebyshev points of the first kind on `[-1, 1]`, increasing: roots of `T_count`."""
    k = np.arange(count)
    return -np.cos((2 * k + 1) * np.pi / (2 * count))


class ChebyshevFit(AbstractResult):
    """A polynomial of degree `n` from Chebyshev interpolation or a truncated Chebyshev series.

    - `coefficients`: ascending monomial coefficients in `x`, shape `(n + 1,)`.
    - `chebyshev_coefficients`: coefficients of `T_k(t)`, `t` on `[a, b]` as above.
    - `domain`: `(a, b)`, shape `(2,)`.
    - `kind`: `"interpolant"` or `"series"`.
    """

    coefficients: Float[Array, " n"]
    chebyshev_coefficients: Float[Array, " n"]
    domain: Float[Array, " 2"]
    kind: str = eqx.field(static=True)

    def __call__(self, x: Float[ArrayLike, "..."]) -> Float[Array, "..."]:
        """Evaluate at `x` (any shape) by `fitting.horner` on the monomial coefficients."""
        return horner(self.coefficients, x)


def chebyshev_interpolant(fn: Callable, a, b, degree: int) -> ChebyshevFit:
    """The polynomial of degree `degree` interpolating `fn` at the `degree + 1` Chebyshev points
    of the first kind on `[a, b]`.

    **Arguments:**

    - `fn`: scalar JAX function, elementwise on arrays.
    - `a`, `b`: the interval, `a < b`, floats.
    - `degree`: `n >= 0`.

    **Returns:**

    A `ChebyshevFit` with `kind="interpolant"`.

    **Example:**

    ```python
    fit = fitting.chebyshev_interpolant(jnp.exp, -1.0, 1.0, 3)
    ```
    """
    a, b = check_degree_and_domain(a, b, degree)
    n = degree + 1
    dtype = float64_dtype()
    fn = on_domain(fn, a, b)
    t = jnp.asarray(first_kind_points(n), dtype=dtype)
    values = finite_values(fn, from_unit(t, a, b), "at a Chebyshev point", a, b)
    # Discrete orthogonality of T_k at the roots of T_n: q_k = (2 - [k=0]) / n sum f T_k.
    q = (2.0 / n) * (vandermonde(t, n).T @ values)
    q = q.at[0].multiply(0.5)
    return ChebyshevFit(to_monomial(q, a, b), q, jnp.asarray([a, b], dtype=dtype), "interpolant")


def chebyshev_series(fn: Callable, a, b, degree: int, *, num_points: int = 512) -> ChebyshevFit:
    """The truncated Chebyshev series `sum_{k <= n} c_k T_k(t)` of `fn` on `[a, b]`,
    `c_k = (2 - [k=0]) / pi  int_0^pi f(cos theta) cos(k theta) d theta`.

    The integrals are computed by Gauss-Chebyshev quadrature with `num_points` nodes, exact for
    polynomials of degree `< 2 num_points - n` and so accurate to rounding for smooth `fn`
    (the aliasing error is the sum of `|c_j|` for `j >= 2 num_points - n`).

    **Arguments:**

    - `fn`, `a`, `b`, `degree`: as `chebyshev_interpolant`.
    - `num_points`: quadrature nodes, `> degree`.

    **Returns:**

    A `ChebyshevFit` with `kind="series"`.
    """
    a, b = check_degree_and_domain(a, b, degree)
    if num_points <= degree:
        raise ValueError(f"`num_points` ({num_points}) must exceed the degree ({degree}).")
    dtype = float64_dtype()
    fn = on_domain(fn, a, b)
    t = jnp.asarray(first_kind_points(num_points), dtype=dtype)
    values = finite_values(fn, from_unit(t, a, b), "at a quadrature node", a, b)
    q = (2.0 / num_points) * (vandermonde(t, degree + 1).T @ values)
    q = q.at[0].multiply(0.5)
    return ChebyshevFit(to_monomial(q, a, b), q, jnp.asarray([a, b], dtype=dtype), "series")
