"""The error of a polynomial as a shader computes it: Horner's rule in a binary floating format
(`fitting.Float32()`, `Float16()`, `BFloat16()`), every multiply and add rounded to the format
(or each multiply-add fused into one rounding, as GPUs contract them), over every value of the
format in `[a, b]`. The evaluation itself and the pointwise error are `fitting._polynomial`'s
(`polynomial_values`, `pointwise_errors`; its docstring says why the format arithmetic is exact).
"""

import math
import warnings
from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import ArrayLike

from ._checks import check_coefficients, float64_dtype
from ._formats import AbstractFloatingFormat, Float64
from ._polynomial import horner, pointwise_errors, polynomial_values
from ._result import AbstractResult
from ._schemes import AbstractScheme, check_format
from ._singularity import as_callable, on_domain


class FormatEvaluation(AbstractResult):
    """The error of a polynomial evaluated in a floating format (see `format_error`; also
    the result of `float32_error`, whose old type name `Float32Error` is this type).

    - `format`: the format's label; `fma`: whether multiply-adds were fused.
    - `max_abs_error`, `argmax_abs`, `value_at_argmax_abs`: `max |p_fmt(x) - f(x)|`, the format
      value `x` attaining it and `p_fmt(x)` there.
    - `max_rel_error`, `argmax_rel`: `max |p_fmt(x) - f(x)| / |f(x)|` and where (`inf` if
      `f(x) = 0 != p_fmt(x)` somewhere).
    - `method`: `"exhaustive"` (every value of the format in `[a, b]` checked) or
      `"sampled"` (see `note`; then the maxima are lower bounds).
    - `count`: values checked; `total`: values of the format in `[a, b]`.
    - `note`: what was checked, in words.
    - `compiled_max_abs_error`, `compiled_max_rel_error`: with `compiled=True`, the same
      maxima over the same values for `fitting.horner` compiled by XLA on the default backend
      in the format's JAX dtype, as a JAX renderer runs it (XLA may fuse a multiply and the
      following add into one rounding, so these can differ from the strict figures by about
      an ulp of the format); `None` otherwise.
    """

    format: str = eqx.field(static=True)
    fma: bool = eqx.field(static=True)
    max_abs_error: float = eqx.field(static=True)
    argmax_abs: float = eqx.field(static=True)
    value_at_argmax_abs: float = eqx.field(static=True)
    max_rel_error: float = eqx.field(static=True)
    argmax_rel: float = eqx.field(static=True)
    method: str = eqx.field(static=True)
    count: int = eqx.field(static=True)
    total: int = eqx.field(static=True)
    note: str = eqx.field(static=True)
    compiled_max_abs_error: float | None = eqx.field(static=True, default=None)
    compiled_max_rel_error: float | None = eqx.field(static=True, default=None)

    @property
    def exhaustive(self) -> bool:
        return self.method == "exhaustive"

    @property
    def jit_max_abs_error(self) -> float | None:
        """Deprecated name of `compiled_max_abs_error` (from `Float32Error`)."""
        warnings.warn(
            "`jit_max_abs_error` is now `compiled_max_abs_error`", DeprecationWarning, stacklevel=2
        )
        return self.compiled_max_abs_error

    @property
    def jit_max_rel_error(self) -> float | None:
        """Deprecated name of `compiled_max_rel_error` (from `Float32Error`)."""
        warnings.warn(
            "`jit_max_rel_error` is now `compiled_max_rel_error`", DeprecationWarning, stacklevel=2
        )
        return self.compiled_max_rel_error


def _segments(first: int, last: int, block: int) -> list[tuple[int, int]]:
    """Split the key range `[first, last]` at binade boundaries (blocks of `block` keys of
    equal magnitude spacing, mirrored for negative keys)."""
    out = []
    if last >= 0:
        lo = max(first, 0)
        while lo <= last:
            hi = min(last, (lo // block + 1) * block - 1)
            out.append((lo, hi))
            lo = hi + 1
    if first < 0:
        hi = min(last, -1)
        while hi >= first:
            # magnitudes -hi .. ; block boundary at multiples of `block` in magnitude
            mag = -hi
            lo = max(first, -((mag // block + 1) * block - 1))
            out.append((lo, hi))
            hi = lo - 1
    return sorted(out)


class _Worst:
    """Running maximum of absolute and relative error over chunks."""

    def __init__(self):
        self.abs = (-1.0, math.nan, math.nan)
        self.rel = (-1.0, math.nan)
        self.count = 0
        self.scores: list[tuple[np.ndarray, np.ndarray]] = []

    def add(self, x, p, f, keep_keys=None):
        err, rel = pointwise_errors(f, p)
        k = int(np.argmax(err))
        if err[k] > self.abs[0]:
            self.abs = (float(err[k]), float(x[k]), float(p[k]))
        k = int(np.argmax(rel))
        if rel[k] > self.rel[0]:
            self.rel = (float(rel[k]), float(x[k]))
        self.count += x.shape[0]
        if keep_keys is not None:
            self.scores.append((keep_keys, err, rel))


@jax.jit
def _horner_compiled(coefficients, x):
    return horner(coefficients, x)


def _reference(fn: Callable, x: np.ndarray, a: float, b: float) -> np.ndarray:
    f = np.asarray(fn(jnp.asarray(x, jnp.float64)), np.float64)
    if f.shape != x.shape:
        raise ValueError(f"fn must be elementwise; it mapped shape {x.shape} to {f.shape}.")
    if not np.all(np.isfinite(f)):
        bad = float(x[np.flatnonzero(~np.isfinite(f))[0]])
        raise ValueError(f"f is not finite at {bad!r} in [{a}, {b}]; choose a domain where it is.")
    return f


def format_error(
    fn: Callable,
    coefficients: ArrayLike,
    a: float,
    b: float,
    format: AbstractFloatingFormat,
    *,
    fma: bool = False,
    basis=None,
    scheme: AbstractScheme | None = None,
    compiled: bool = False,
    max_count: int = 2**24,
    samples_per_binade: int = 2**12,
    chunk: int = 2**21,
) -> FormatEvaluation:
    """Maximum absolute and relative error of `horner_in_format(coefficients, x, format)`
    against `fn(x)` (evaluated in float64) over the values `x` of `format` in `[a, b]`.

    **Exhaustive** when `[a, b]` holds at most `max_count` (or 2^16) values of the format
    (always the case for float16 and bfloat16, which have fewer than 2^16 values; float32 on
    `[sqrt(2), 2]` holds 4.9 million). Otherwise **sampled per binade**: in every binade (and the
    subnormal range) that meets `[a, b]`, `samples_per_binade` evenly spaced values (both ends
    included), then every value within one sample spacing (at most 2048 steps) of the 16
    largest sampled absolute and relative errors; `note` states the density. Sampled maxima
    are lower bounds; combine them with `fitting.horner_rounding_bound` and
    `fitting.certified_bound` for an upper bound.

    **Arguments:**

    - `fn`: scalar JAX (or numpy) function, elementwise, finite on `[a, b]`.
    - `coefficients`: ascending powers (rounded to `format`, as a shader stores them).
    - `a`, `b`: the interval, `a <= b`; the values of the format in it are checked.
    - `format`: a binary floating format; `fma`: fused multiply-adds.
    - `basis`: `None` or `fitting.MonomialBasis()` (Horner's rule on ascending powers), or
      `fitting.ChebyshevBasis()` (coefficients of `T_k` on `[a, b]`, evaluated by
      `clenshaw_in_format`).
    - `scheme`: monomial basis only: evaluate by this scheme's program
      (`fitting.Horner()` in `z^2` for a polynomial of one parity, `fitting.Estrin()`), the
      code `fitting.shader_code` emits, instead of Horner's rule over every power.
    - `compiled`: also evaluate `fitting.horner` compiled by XLA in the format's JAX dtype
      (`jnp.float32`, `jnp.float16`, `jnp.bfloat16`; monomial basis only) at the same values,
      reported as `compiled_max_abs_error` and `compiled_max_rel_error`.
    - `max_count`: largest number of values checked exhaustively.
    - `samples_per_binade`: values per binade in sampled mode.
    - `chunk`: values evaluated per batch (memory).

    **Returns:**

    A `FormatEvaluation`.

    **Raises:**

    `ValueError` without float64 in JAX (the reference needs it), for an empty `[a, b]` (no
    value of the format in it), or where `fn` is not finite at a checked value.
    """
    format = check_format(format)
    if isinstance(format, Float64):
        raise ValueError("format_error checks formats narrower than float64 (its reference).")
    float64_dtype()  # the float64 reference
    a, b = float(a), float(b)
    if not (math.isfinite(a) and math.isfinite(b) and a <= b):
        raise ValueError(f"Need finite a <= b; got [{a}, {b}].")
    c = check_coefficients(coefficients)
    fn = on_domain(fn, a, b) if a < b else as_callable(fn)
    if max_count < 1 or samples_per_binade < 2 or chunk < 1:
        raise ValueError("`max_count` and `chunk` must be >= 1, `samples_per_binade` >= 2.")
    first, last = format.key_range(a, b)
    total = last - first + 1
    if total < 1:
        raise ValueError(f"[{a}, {b}] contains no {format.label} value.")
    worst = _Worst()
    monomial = basis is None or basis.label == "monomial"
    if compiled:
        if not monomial:
            raise ValueError("`compiled=True` evaluates fitting.horner: monomial basis only.")
        dtype = jnp.dtype(format.name)
        compiled_worst = _Worst()
        compiled_coefficients = jnp.asarray(format.round(c), dtype)
    if scheme is not None:
        if not isinstance(scheme, AbstractScheme) or not monomial:
            raise ValueError(
                "`scheme` must be fitting.Horner() or fitting.Estrin(), for the monomial basis; "
                f"got {scheme!r}."
            )
    elif not monomial and basis.label != "chebyshev":
        raise ValueError(f"`basis` must be a monomial or Chebyshev basis; got {basis!r}.")

    def evaluate(x):
        return polynomial_values(
            c, x, basis=basis, domain=(a, b), format=format, fma=fma, scheme=scheme
        )

    def check(keys, keep=False):
        for start in range(0, keys.shape[0], chunk):
            k = keys[start : start + chunk]
            x = format.from_key(k)
            reference = _reference(fn, x, a, b)
            worst.add(x, evaluate(x), reference, keep_keys=k if keep else None)
            if compiled:
                p = _horner_compiled(compiled_coefficients, jnp.asarray(x, dtype))
                compiled_worst.add(x, np.asarray(p, np.float64), reference)

    # Formats of 16 bits have fewer than 2^16 values: always every one of them.
    if total <= max(max_count, 2**16):
        for start in range(first, last + 1, chunk):
            check(np.arange(start, min(start + chunk, last + 1)))
        method = "exhaustive"
        note = f"every one of the {total} {format.label} values in [{a!r}, {b!r}]"
    else:
        block = 1 << (format.precision - 1)
        sampled = []
        stride = 1
        for lo, hi in _segments(first, last, block):
            n = hi - lo + 1
            if n <= samples_per_binade:
                sampled.append(np.arange(lo, hi + 1))
            else:
                sampled.append(np.unique(np.linspace(lo, hi, samples_per_binade).round()))
                stride = max(stride, math.ceil(n / (samples_per_binade - 1)))
        keys = np.concatenate(sampled).astype(np.int64)
        check(keys, keep=True)
        all_keys = np.concatenate([s[0] for s in worst.scores])
        abs_err = np.concatenate([s[1] for s in worst.scores])
        rel_err = np.concatenate([s[2] for s in worst.scores])
        centres = np.union1d(
            all_keys[np.argsort(-abs_err, kind="stable")[:16]],
            all_keys[np.argsort(-rel_err, kind="stable")[:16]],
        )
        reach = min(stride, 2048)
        around = np.unique(np.concatenate([np.arange(k - reach, k + reach + 1) for k in centres]))
        around = around[(around >= first) & (around <= last)]
        check(np.setdiff1d(around, keys))
        method = "sampled"
        note = (
            f"{worst.count} of the {total} {format.label} values in [{a!r}, {b!r}]: "
            f"{samples_per_binade} evenly spaced per binade (1 in {stride} where densest), "
            f"then every value within {reach} steps of the 16 largest sampled errors"
        )
    return FormatEvaluation(
        format=format.label,
        fma=bool(fma),
        max_abs_error=worst.abs[0],
        argmax_abs=worst.abs[1],
        value_at_argmax_abs=worst.abs[2],
        max_rel_error=worst.rel[0],
        argmax_rel=worst.rel[1],
        method=method,
        count=int(worst.count),
        total=int(total),
        note=note,
        compiled_max_abs_error=compiled_worst.abs[0] if compiled else None,
        compiled_max_rel_error=compiled_worst.rel[0] if compiled else None,
    )


def horner_rounding_bound(
    coefficients: ArrayLike, a: float, b: float, format: AbstractFloatingFormat
) -> float:
    """A rigorous upper bound on `|horner_in_format(c, x) - p(x)|` over `x` in `[a, b]`, where
    `p` is the exact polynomial with the format-rounded coefficients and `x` a value of the
    format (with or without fused multiply-adds):

        gamma_{2n} sum_j |c_j| r^j + 4 s sum_{j <= n} r^j,   r = max(|a|, |b|),

    `gamma_k = k u / (1 - k u)`, `u = 2^-p` (Higham, *Accuracy and Stability of Numerical
    Algorithms*, eq. 5.3; one rounding per operation, `2n` operations), the last term covering
    underflow (`s` the smallest subnormal: each of the `2n` results that underflows adds at
    most `s / 2`, propagated through the remaining multiplications by `x`). Added to a certified
    bound over the reals (`fitting.certified_bound`) it bounds the error the shader sees.
    Returns `inf` if the evaluation may overflow.
    """
    format = check_format(format)
    c = format.round(check_coefficients(coefficients))
    n = c.shape[0] - 1
    r = max(abs(float(a)), abs(float(b)))
    u = format.unit_roundoff
    if 2 * n * u >= 1:
        return math.inf
    gamma = 2 * n * u / (1 - 2 * n * u)
    size = float(np.polynomial.polynomial.polyval(r, np.abs(c)))
    powers = float(np.polynomial.polynomial.polyval(r, np.ones(n + 1)))
    bound = (gamma * size + 4 * format.smallest_subnormal * powers) * (1 + 1e-12)
    if not math.isfinite(bound) or size > format.max_value / 2:
        return math.inf
    return float(np.nextafter(bound, np.inf))
