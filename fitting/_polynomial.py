"""The one home for evaluating a fitted polynomial and for its error against `f`.

- `horner` (monomial coefficients) and `clenshaw` (Chebyshev coefficients): JAX, in the dtype of
  the inputs, as XLA compiles them (the form the renderer and the fitter evaluate).
- `horner_in_format` and `clenshaw_in_format`: numpy, every operation rounded to a binary
  floating format (or fused), as a shader computing in that format does; the shader forms of
  `fitting.Horner()` / `Estrin()` / `Quotient` are programs run by `evaluate_in_format`
  (`fitting._schemes`).
- `polynomial_values`: one entry point over all of these (basis, format, scheme, FMA), and
  `pointwise_errors`: `|f - p|` and `|f - p| / |f|` with one convention at a zero of `f`.

**Exactness** of the format arithmetic: it computes in float64 and rounds each result to the
format. For formats of `p <= 25` significand bits this gives exactly the format's IEEE result:
the product of two `p`-bit numbers is exact in float64 (`2p <= 53` bits), and a float64 sum
rounded again to `p` bits is the correctly rounded sum because `53 >= 2p + 2` (double rounding
is innocuous, Figueroa 1995). A fused multiply-add `c x + y` is rounded once: the float64 sum is
rounded *to odd* (from its exact error term, TwoSum), which makes the second rounding to
`p <= 51` bits correct (Boldo & Melquiond 2008). Float32 without contraction takes a numpy
float32 fast path (the same IEEE operations).
"""

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from ._checks import check_coefficients
from ._formats import AbstractFloatingFormat, Float32
from ._schemes import AbstractScheme, check_format, evaluate_in_format, fused_round

# Up to this many coefficients Horner's rule is unrolled (fastest for shading polynomials).
_UNROLL = 16

def horner(coefficients: Float[ArrayLike, " n"], x: Float[ArrayLike, "..."]) -> Float[Array, "..."]:
    """Evaluate `c0 + c1 x + ... + c_{n-1} x^{n-1}` by Horner's rule.

    **Arguments:**

    - `coefficients`: shape `(n,)`, **ascending** powers (`c0` first), `n >= 1`, static length.
    - `x`: points, any shape.

    **Returns:**

    Values with the shape of `x`, computed in the promoted dtype of the inputs with one multiply
    and one add per degree (`((c_{n-1} x + c_{n-2}) x + ...) x + c0`), exactly the operation order
    a float32 shader uses, so float32 rounding here is the renderer's rounding.
    """
    coefficients = jnp.asarray(coefficients)
    x = jnp.asarray(x)
    if coefficients.ndim != 1 or coefficients.shape[0] == 0:
        raise ValueError(
            f"`coefficients` must be a non-empty 1-D array (ascending powers); got shape "
            f"{coefficients.shape}."
        )
    dtype = jnp.result_type(coefficients, x)
    coefficients = coefficients.astype(dtype)
    x = x.astype(dtype)
    result = jnp.broadcast_to(coefficients[-1], x.shape)
    if coefficients.shape[0] <= _UNROLL:
        for c in coefficients[-2::-1]:
            result = result * x + c
        return result

    # High degrees: a loop, so that compile time stays flat in the degree (same operations).
    def step(value, c):
        return value * x + c, None

    result, _ = jax.lax.scan(step, result, coefficients[-2::-1])
    return result


def clenshaw(q: Float[ArrayLike, " n"], t: Float[ArrayLike, "..."]) -> Float[Array, "..."]:
    """`sum_k q_k T_k(t)` by Clenshaw's recurrence (stable for `|t| <= 1`); shape of `t`."""
    q = jnp.asarray(q)
    t = jnp.asarray(t)
    b1 = jnp.zeros_like(t * q[0])
    b2 = jnp.zeros_like(b1)
    if q.shape[0] <= _UNROLL:
        for k in range(q.shape[0] - 1, 0, -1):
            b1, b2 = 2 * t * b1 - b2 + q[k], b1
    else:
        # A loop, not an unrolled trace: compile time stays flat in the degree.
        def step(carry, qk):
            c1, c2 = carry
            return (2 * t * c1 - c2 + qk, c1), None

        (b1, b2), _ = jax.lax.scan(step, (b1, b2), q[:0:-1])
    return t * b1 - b2 + q[0]


def horner_in_format(
    coefficients: ArrayLike,
    x: ArrayLike,
    format: AbstractFloatingFormat,
    *,
    fma: bool = False,
) -> np.ndarray:
    """`c0 + c1 x + ... + c_n x^n` by Horner's rule, `((c_n x + c_{n-1}) x + ...) x + c0`,
    computed in `format` as a shader does: the coefficients and `x` are first rounded to the
    format (a compiler stores a literal that way), then every multiply and every add is
    rounded to it (`fma=False`), or each `p x + c` is one fused multiply-add, rounded once
    (`fma=True`, what GPU compilers usually emit). Exact (see the module docstring).

    **Arguments:**

    - `coefficients`: ascending powers, shape `(n + 1,)`.
    - `x`: points, any shape.
    - `format`: a binary floating format (`fitting.Float32()`, `Float16()`, `BFloat16()`).
    - `fma`: contract multiply-adds.

    **Returns:**

    A float64 numpy array of the shape of `x` holding values of the format (overflow: `inf`).
    """
    format = check_format(format)
    c = format.round(check_coefficients(coefficients))
    x = format.round(np.asarray(x, np.float64))
    if fma and format.precision > 26:
        raise ValueError(f"fma=True is implemented for formats of <= 26 bits, not {format.label}.")
    with np.errstate(over="ignore", invalid="ignore"):
        if isinstance(format, Float32) and not fma:
            x32 = x.astype(np.float32)
            p = np.full_like(x32, np.float32(c[-1]))
            for coefficient in c[-2::-1]:
                p = p * x32 + np.float32(coefficient)
            return p.astype(np.float64)
        p = np.full_like(x, c[-1])
        for coefficient in c[-2::-1]:
            if fma:
                p = fused_round(format, p * x, coefficient)
            else:
                p = format.round(format.round(p * x) + coefficient)
        return p


def clenshaw_in_format(
    coefficients: ArrayLike,
    x: ArrayLike,
    a: float,
    b: float,
    format: AbstractFloatingFormat,
    *,
    fma: bool = False,
) -> np.ndarray:
    """`sum_k q_k T_k(t)` computed in `format` as a shader would: `t = alpha x + beta` with
    `alpha = 2 / (b - a)` and `beta = -(a + b) / (b - a)` rounded to the format, then
    Clenshaw's recurrence `b_k = (2t) b_{k+1} - b_{k+2} + q_k`, `p = t b_1 - b_2 + q_0`,
    every operation rounded to the format (`2t` is exact), or `alpha x + beta` and each
    `(2t) b_{k+1} - b_{k+2}` fused into one rounding (`fma=True`).

    **Arguments:** `coefficients` (`q_0 .. q_n`, rounded to the format), points `x` (any
    shape, rounded to the format), the interval `[a, b]` the Chebyshev basis lives on, the
    floating `format` and `fma`.

    **Returns:** float64 numpy array of the shape of `x` holding values of the format.
    """
    format = check_format(format)
    q = format.round(check_coefficients(coefficients))
    x = format.round(np.asarray(x, np.float64))
    if fma and format.precision > 26:
        raise ValueError(f"fma=True is implemented for formats of <= 26 bits, not {format.label}.")
    alpha = float(format.round(2.0 / (b - a)))
    beta = float(format.round(-(a + b) / (b - a)))

    def multiply_add(u, v, w):
        # u * v + w in the format: one rounding if fused, two otherwise.
        if fma:
            return fused_round(format, u * v, w)
        return format.round(format.round(u * v) + w)

    with np.errstate(over="ignore", invalid="ignore"):
        t = multiply_add(np.full_like(x, alpha), x, np.full_like(x, beta))
        two_t = 2 * t
        b1 = np.zeros_like(x)
        b2 = np.zeros_like(x)
        for coefficient in q[:0:-1]:
            b1, b2 = format.round(multiply_add(two_t, b1, -b2) + coefficient), b1
        return format.round(multiply_add(t, b1, -b2) + q[0])


def polynomial_values(
    coefficients: ArrayLike,
    x: ArrayLike,
    *,
    basis=None,
    domain: tuple[float, float] | None = None,
    format: AbstractFloatingFormat | None = None,
    fma: bool = False,
    scheme: AbstractScheme | None = None,
) -> np.ndarray:
    """A fitted polynomial's values at `x`, however it is evaluated: the one entry point
    that every error check of the package goes through.

    **Arguments:**

    - `coefficients`: ascending, shape `(n + 1,)`: of `z^k` (monomial basis) or of `T_k(t)`,
      `t = (2z - a - b) / (b - a)` on `domain = (a, b)` (Chebyshev basis).
    - `x`: points, any shape.
    - `basis`: `None` or `fitting.MonomialBasis()`, or `fitting.ChebyshevBasis()` (needs
      `domain`).
    - `format`: `None`: float64 as XLA compiles `horner` / `clenshaw`; a floating format
      (`fitting.Float64()` included): every operation rounded to it, `fma` fusing multiply-adds
      (`horner_in_format`, `clenshaw_in_format`).
    - `scheme`: with a `format`, monomial basis only: run this scheme's program (the code
      `fitting.shader_code` emits) instead of Horner's rule over every power.

    **Returns:** a float64 numpy array of the shape of `x`.
    """
    label = "monomial" if basis is None else basis.label
    if label not in ("monomial", "chebyshev"):
        raise ValueError(f"`basis` must be a monomial or Chebyshev basis; got {basis!r}.")
    if label == "chebyshev" and domain is None:
        raise ValueError("The Chebyshev basis needs the `domain` (a, b) it lives on.")
    if scheme is not None and (format is None or label != "monomial"):
        raise ValueError("`scheme` needs a `format` and the monomial basis.")
    if format is None:
        if fma:
            raise ValueError("`fma=True` needs a `format` (float64 as compiled is XLA's choice).")
        c = jnp.asarray(coefficients, jnp.float64)
        z = jnp.asarray(x, jnp.float64)
        if label == "monomial":
            return np.asarray(horner(c, z), np.float64)
        a, b = (float(v) for v in domain)
        return np.asarray(clenshaw(c, (2 * z - a - b) / (b - a)), np.float64)
    if scheme is not None:
        return evaluate_in_format(scheme.program(coefficients, fma), format, x)
    if label == "monomial":
        return horner_in_format(coefficients, x, format, fma=fma)
    return clenshaw_in_format(coefficients, x, *domain, format, fma=fma)


def pointwise_errors(f: ArrayLike, p: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """`(|f - p|, |f - p| / |f|)` elementwise (float64 numpy): a NaN difference (overflow in
    `p`) counts as `inf`; where `f = 0` the relative error is `0` if `p = 0` too and `inf`
    otherwise (a zero shared to the last bit; the limit at a shared zero is
    `fitting.error_bounds`'s business)."""
    f = np.asarray(f, np.float64)
    p = np.asarray(p, np.float64)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        err = np.abs(p - f)
        err = np.where(np.isnan(err), np.inf, err)
        rel = np.where(f == 0, np.where(err == 0, 0.0, np.inf), err / np.abs(f))
    return err, rel
