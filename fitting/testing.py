"""Assertions for tests of polynomial approximations, in the spirit of `numpy.testing`.

`assert_error_bound` checks that a polynomial (ascending coefficients, Horner's form) stays
within a stated absolute and/or relative error of a function on an interval, in one of three
modes, and raises `AssertionError` naming the worst point, the error there, the bound, the
margin, the mode, and a one-line `jaxnorm bounds ...` command that reproduces the numbers.
On success it returns the measured figures (an `ErrorBoundCheck`) so a test can record them.

```python
import fitting
from fitting.testing import assert_error_bound

def test_my_shader_polynomial():
    assert_error_bound("1/sqrt(2+z)", [0.680850, -0.118922, 0.0142535], ("sqrt(2)", 2),
                       abs=2.1e-5, format=fitting.Float16())
```
"""

import math
import shlex
from collections.abc import Callable, Sequence
from typing import Literal

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import ArrayLike, Float

from ._bounds import certified_bound, error_bounds
from ._expr import Expr, parse_constant
from ._format_error import format_error
from ._formats import AbstractFloatingFormat, Float32
from ._polynomial import polynomial_values
from ._result import AbstractResult
from ._schemes import AbstractScheme
from ._singularity import as_callable

Mode = Literal["sampled", "certified", "exhaustive"]
MODES: tuple[str, ...] = ("sampled", "certified", "exhaustive")
# The exhaustive mode refuses intervals holding more values of the format than this (float32
# on [sqrt 2, 2] holds 4.9 million; 2^27 take minutes).
MAX_EXHAUSTIVE = 2**27


class ErrorBoundCheck(AbstractResult):
    """The figures `assert_error_bound` measured (all Python floats, static).

    - `mode`: `"sampled"`, `"certified"` or `"exhaustive"`.
    - `format`: the label of the floating format Horner's rule ran in (`"float32"`), or
      `None` for the real-number modes (coefficients and arithmetic in float64); `fma`:
      whether multiply-adds were fused.
    - `domain`: `(a, b)` as float64.
    - `max_abs_error`, `max_rel_error`: the figures compared with the bounds. Sampled: the
      found maxima over the reals; certified: rigorous upper bounds over the reals;
      exhaustive: the exact maxima over every number of the format in `[a, b]`.
    - `argmax_abs`, `argmax_rel`: the worst points found (certified: where the found maximum
      is, the rigorous bound itself has no single point).
    - `abs_bound`, `rel_bound`: the bounds asserted (`None` if not asserted).
    - `abs_margin`, `rel_margin`: `bound - measured` (positive: room to spare; `None` if not
      asserted).
    - `found_abs_error`, `found_rel_error`: the found maxima over the reals (dense sampling and
      refinement), reported in every mode for comparison.
    - `count`: points checked (sampled: samples; certified: interval cells; exhaustive: every
      number of the format in `[a, b]`).
    - `reproduce`: a one-line `jaxnorm bounds ...` command printing the same figures.
    - `scheme`: the evaluation form in the format (`"Horner"`, or the `scheme` passed).
    """

    mode: str = eqx.field(static=True)
    format: str | None = eqx.field(static=True)
    fma: bool = eqx.field(static=True)
    domain: tuple[float, float] = eqx.field(static=True)
    max_abs_error: float = eqx.field(static=True)
    argmax_abs: float = eqx.field(static=True)
    max_rel_error: float = eqx.field(static=True)
    argmax_rel: float = eqx.field(static=True)
    abs_bound: float | None = eqx.field(static=True)
    rel_bound: float | None = eqx.field(static=True)
    abs_margin: float | None = eqx.field(static=True)
    rel_margin: float | None = eqx.field(static=True)
    found_abs_error: float = eqx.field(static=True)
    found_rel_error: float = eqx.field(static=True)
    count: int = eqx.field(static=True)
    reproduce: str = eqx.field(static=True)
    scheme: str = eqx.field(static=True, default="Horner")


def _bound(name: str, value) -> float | None:
    if value is None:
        return None
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"`{name}` must be a positive finite number; got {value!r}.")
    return value


def _domain(domain) -> tuple[tuple[float, float], tuple[str, str]]:
    if isinstance(domain, str) or not isinstance(domain, Sequence) or len(domain) != 2:
        raise ValueError(
            f"`domain` must be a pair (a, b) of numbers or constant formulas such as "
            f"('sqrt(2)', 2); got {domain!r}."
        )
    values = tuple(parse_constant(end) for end in domain)
    texts = tuple(end.strip() if isinstance(end, str) else repr(float(end)) for end in domain)
    return values, texts


def _check_format(format) -> AbstractFloatingFormat | None:
    if format is None or isinstance(format, AbstractFloatingFormat):
        return format
    raise ValueError(
        f"`format` must be a binary floating format object (fitting.Float32(), "
        f"fitting.Float16(), fitting.BFloat16()); got {format!r}."
    )


def _reproduction(expr: Expr | None, domain_text, coefficients, format, fma, mode) -> str:
    """The `jaxnorm bounds` command that prints the same figures: values attached with `=`
    (a domain or coefficient may start with '-'), and in the exhaustive mode an exhaustive
    limit as large as this helper's, so that the command checks every value too (its default
    samples float32 beyond 2^23 values)."""
    function = shlex.quote(expr.text) if expr is not None else "EXPR"
    domain = shlex.quote(",".join(domain_text))
    coeffs = ",".join(repr(float(c)) for c in coefficients)
    command = f"jaxnorm bounds --function {function} --domain={domain} --coeffs={coeffs}"
    if format is not None and not isinstance(format, Float32):  # float32 is the default
        command += f" --format {format.label}"
    if mode == "exhaustive" and isinstance(format, Float32):  # 16-bit formats always are
        command += f" --exhaustive-limit {MAX_EXHAUSTIVE}"
    notes = []
    if fma:
        notes.append("see its fused multiply-add figures")
    if expr is None:
        notes.append("fn is a Python callable: write its formula in place of EXPR")
    return command + (f"   # {'; '.join(notes)}" if notes else "")


def assert_error_bound(
    fn: Callable | Expr | str,
    coefficients: Float[ArrayLike, " n"],
    domain: tuple[float | str, float | str],
    *,
    abs: float | None = None,
    rel: float | None = None,
    format: AbstractFloatingFormat | None = None,
    fma: bool = False,
    mode: Mode | None = None,
    scheme: AbstractScheme | None = None,
) -> ErrorBoundCheck:
    """Assert that `p(z) = c0 + c1 z + ... ` (Horner's form) stays within `abs` of `fn`
    (`max |fn - p| <= abs`) and/or within `rel` relative to it (`max |fn - p| / |fn| <=
    rel`) on the closed interval `domain`.

    **Modes** (`mode=None` picks the first that applies, top to bottom):

    - `"exhaustive"` (default when `format` is given): the exact maximum over **every**
      number of the format in `[a, b]`, with Horner's rule run in that format and each
      multiply and add rounded separately (as a shader without fused multiply-add runs it),
      against `fn` in float64 (`fitting.format_error`).
    - `"certified"` (default when `fn` is a formula): a rigorous upper bound over the reals
      (outward-rounded interval arithmetic, `fitting.certified_bound`); passing proves the
      bound.
    - `"sampled"` (default when `fn` is a Python callable): the found maximum over the reals,
      16385 samples, their peaks refined (`fitting.error_bounds`); a lower bound on the true
      maximum, sharp for smooth errors. With a `format`: the polynomial evaluated in the
      format as in `"exhaustive"`, at 4096 values per binade of the format and every value
      around the largest errors found (`fitting.format_error`'s sampled mode, what `jaxnorm
      bounds --format` does beyond its exhaustive limit): for float32 on `[0, pi/2]`, which
      holds over 10^9 values. `mode=None` with a `format` picks it where the interval holds
      more than 2^27 values of the format.

    Every mode works in float64 (x64 is switched on inside the call and restored after).

    **Arguments:**

    - `fn`: the exact function: a formula in `z` (`"1/sqrt(2+z)"`, a `fitting.Expr`) or a
      scalar JAX function. `certified` needs a formula; a formula also makes the reproduction
      command complete.
    - `coefficients`: ascending powers, shape `(n,)`, as stored in the shader.
    - `domain`: `(a, b)`, numbers or constant formulas (`("sqrt(2)", 2)`), `a < b`.
    - `abs`, `rel`: the bounds; at least one.
    - `format`: the binary floating format the polynomial is evaluated in for the exhaustive
      mode and the sampled mode in a format (`fitting.Float32()`, `fitting.Float16()`,
      `fitting.BFloat16()`; default `Float32()` when `mode="exhaustive"`); the coefficients
      are rounded to it first, as a shader stores them.
    - `fma`: in a format: fuse each multiply-add into one rounding (as GPU compilers
      usually emit) instead of rounding the multiply and the add separately.
    - `mode`: `"sampled"`, `"certified"` or `"exhaustive"` (strings, as
      `jax.test_util.check_grads(modes=...)`).
    - `scheme`: with a `format`, the evaluation form the shader uses (`fitting.Horner()`, in
      `z^2` for a polynomial of one parity, or `fitting.Estrin()`: the code
      `fitting.shader_code` emits); default: Horner's rule over every power.

    **Returns:**

    An `ErrorBoundCheck` with the measured figures and margins.

    **Raises:**

    `AssertionError` when a bound is exceeded, with the worst point, the error there, the
    bound, the margin, the mode and a `jaxnorm bounds` command that reproduces the figures.
    `ValueError` for bad input (no bound, a bound that is not positive, an empty or reversed
    domain, `certified` with a callable, a format that is not a floating format object, an
    unknown mode, an interval with more than 2^27 values of the format for `exhaustive`).
    """
    __tracebackhide__ = True  # pytest shows the caller, not this helper
    abs_bound = _bound("abs", abs)
    rel_bound = _bound("rel", rel)
    if abs_bound is None and rel_bound is None:
        raise ValueError("assert_error_bound needs a bound: pass abs=..., rel=... or both.")
    if not (isinstance(fn, str) or callable(fn)):
        raise ValueError(
            f"`fn` must be a formula string, a fitting.Expr or a callable; got {fn!r}."
        )
    # Strings, and numpy / math functions of the formula language (np.exp), are formulas.
    fn = as_callable(fn)
    expr = fn if isinstance(fn, Expr) else None
    format = _check_format(format)
    (a, b), domain_text = _domain(domain)
    if mode is None:
        mode = "certified" if expr is not None else "sampled"
        if format is not None:
            lo, hi = format.key_range(a, b)
            mode = "exhaustive" if hi - lo + 1 <= MAX_EXHAUSTIVE else "sampled"
    if mode not in MODES:
        raise ValueError(f"Unknown mode {mode!r}; choose one of {list(MODES)}.")
    if mode == "exhaustive" and format is None:
        format = Float32()
    if format is None and (fma or scheme is not None):
        raise ValueError(
            "`fma` and `scheme` describe the evaluation in a number format: pass `format` too "
            "(e.g. fitting.Float32())."
        )
    if mode == "certified" and (format is not None or fma or scheme is not None):
        raise ValueError(
            "`format`, `fma` and `scheme` apply to modes 'exhaustive' and 'sampled' (in the "
            "format); mode 'certified' works over the reals in float64."
        )
    if mode == "certified" and expr is None:
        raise ValueError(
            "mode 'certified' needs fn as a formula (a string such as '1/sqrt(2+z)' or a "
            "fitting.Expr) to evaluate it in interval arithmetic; use mode 'sampled' or "
            "'exhaustive' for a Python callable."
        )
    c = np.asarray(coefficients, np.float64)
    function = expr if expr is not None else fn
    reproduce = _reproduction(expr, domain_text, c.ravel() if c.ndim else [c], format, fma, mode)

    with jax.enable_x64(True):
        found = error_bounds(function, c, a, b)
        found_abs, found_rel = float(found.max_abs_error), float(found.max_rel_error)
        where_abs, where_rel = float(found.argmax_abs), float(found.argmax_rel)
        if mode == "sampled" and format is None:
            measured_abs, measured_rel, count = found_abs, found_rel, 16385
        elif mode == "certified":
            certified = certified_bound(expr, c, a, b)
            measured_abs, measured_rel = certified.abs_upper, certified.rel_upper
            count = 8192
        else:
            exhaustive = format_error(
                function,
                c,
                a,
                b,
                format,
                fma=fma,
                scheme=scheme,
                max_count=MAX_EXHAUSTIVE if mode == "exhaustive" else 1,
            )
            if mode == "exhaustive" and not exhaustive.exhaustive:
                raise ValueError(
                    f"[{a!r}, {b!r}] holds {exhaustive.total} {format.label} values, more than "
                    f"{MAX_EXHAUSTIVE} for mode 'exhaustive'; check a shorter interval (or "
                    "several) or use mode 'certified'."
                )
            measured_abs, measured_rel = exhaustive.max_abs_error, exhaustive.max_rel_error
            where_abs, where_rel = exhaustive.argmax_abs, exhaustive.argmax_rel
            count = exhaustive.count
            # A 16-bit format is checked exhaustively even when sampling was asked for.
            mode = exhaustive.method
        failures = []
        for kind, bound, measured, where, found_value in (
            ("absolute", abs_bound, measured_abs, where_abs, found_abs),
            ("relative", rel_bound, measured_rel, where_rel, found_rel),
        ):
            if bound is not None and not measured <= bound:
                failures.append(
                    _failure_line(
                        kind,
                        bound,
                        measured,
                        where,
                        found_value,
                        mode,
                        function,
                        c,
                        format,
                        fma,
                        scheme,
                    )
                )
    check = ErrorBoundCheck(
        scheme=_scheme_text(scheme),
        mode=mode,
        format=None if format is None else format.label,
        fma=fma,
        domain=(a, b),
        max_abs_error=measured_abs,
        argmax_abs=where_abs,
        max_rel_error=measured_rel,
        argmax_rel=where_rel,
        abs_bound=abs_bound,
        rel_bound=rel_bound,
        abs_margin=None if abs_bound is None else abs_bound - measured_abs,
        rel_margin=None if rel_bound is None else rel_bound - measured_rel,
        found_abs_error=found_abs,
        found_rel_error=found_rel,
        count=count,
        reproduce=reproduce,
    )
    if failures:
        raise AssertionError(_failure_message(check, expr, fn, c, failures))
    return check


_MODE_TEXT = {
    "sampled": "found maximum over the reals (16385 samples, refined)",
    "sampled_format": "largest error over {format} values of [a, b] sampled per binade, "
    "{format} {scheme}{fma}",
    "certified": "rigorous upper bound over the reals (interval arithmetic, 8192 cells)",
    "exhaustive": "exact maximum over every {format} value in [a, b], {format} {scheme}{fma}",
}


def _failure_line(
    kind, bound, measured, where, found_value, mode, function, c, format, fma, scheme
):
    f = float(function(jnp.asarray(where, jnp.float64)))
    p = float(polynomial_values(c, where, format=format, fma=fma, scheme=scheme))
    if format is not None and scheme is not None:
        evaluated = f"{format.label} {_scheme_text(scheme)}" + (" with fma" if fma else "")
    elif format is not None:
        evaluated = f"{format.label} Horner" + (" with fma" if fma else "")
    else:
        evaluated = "float64"
    line = (
        f"{kind} error {measured:.6g} exceeds the bound {bound:.6g}: margin "
        f"{bound - measured:.3g} ({measured / bound:.3g}x the bound); worst point z = "
        f"{where!r} (f = {f:.9g}, p = {p:.9g} in {evaluated})"
    )
    if mode == "certified":
        if found_value <= bound:
            line += (
                f"; the error found by sampling is {found_value:.6g}, within the bound: the "
                "bound may hold but cannot be certified (try more cells or a wider bound)"
            )
        else:
            line += f"; the error there is {found_value:.6g}, so the bound is violated"
    return line


def _scheme_text(scheme: AbstractScheme | None) -> str:
    """How the format evaluation ran, in words ("Horner", "Horner in z^2", "Estrin")."""
    if scheme is None:
        return "Horner"
    square = getattr(scheme, "square", None) is not False
    return scheme.label + (" in z^2 where one parity" if square else "")


def _failure_message(check: ErrorBoundCheck, expr, fn, coefficients, failures) -> str:
    name = expr.text if expr is not None else getattr(fn, "__name__", repr(fn))
    a, b = check.domain
    key = "sampled_format" if check.mode == "sampled" and check.format else check.mode
    how = _MODE_TEXT[key].format(
        format=check.format,
        fma=" with fused multiply-adds" if check.fma else "",
        scheme=check.scheme,
    )
    lines = [
        f"error bound exceeded: p(z) = {_polynomial_text(coefficients)} against {name} on "
        f"[{a!r}, {b!r}]",
        f"  mode {check.mode!r}: {how} ({check.count} points)",
        *(f"  {line}" for line in failures),
        f"  reproduce: {check.reproduce}",
    ]
    return "\n".join(lines)


def _polynomial_text(coefficients) -> str:
    terms = [repr(float(c)) for c in np.ravel(coefficients)]
    return " + ".join(c if k == 0 else f"({c}) z^{k}" for k, c in enumerate(terms))
