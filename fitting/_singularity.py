"""Poles and other singularities of a formula *between* the sample points, found with interval
arithmetic.

Sampling `f` on a grid only proves it finite at the grid points: `1/z` on `[-1, 2]` is finite
at every point of a 4097-point grid and still has a pole at 0, and a fit that ignores it
returns coefficients near 1e16. For a formula (`fitting.Expr`) the outward-rounded interval
enclosure settles the question for every real in `[a, b]`:

1. cover `[a, b]` by cells and enclose `f` on each; a cell whose enclosure is finite cannot
   contain a point where `f` is undefined or unbounded;
2. bisect the remaining cells (interval arithmetic overestimates, so a cell near, but not
   containing, a singularity can be flagged; its halves usually are not) until they are a few
   floats wide;
   (when many cells stay flagged, those with the largest `|f|` at their centre are kept);
3. confirm each surviving cell with point values, so that rounding at the edge of a function's
   domain (`sqrt(1 - z**2)` at `z = 1`, where the enclosure of `1 - z**2` dips a rounding error
   below 0) is not mistaken for a singularity: the cell is singular if `f` is not finite at a
   float in it, or if `|f|` grows without bound towards it (at the cell `|f|` exceeds twice its
   value `1e-6 (b - a)` away, on each side inside `[a, b]`).

Functions given as plain JAX callables have no interval form; for them only the samples (and
`fitting.remez`'s levelled-error test) can detect trouble.
"""

import dataclasses
import functools
import math
from collections.abc import Callable

import jax.numpy as jnp
import numpy as np

from ._compile import function_values
from ._expr import FUNCTIONS, Expr, canonical_function
from ._interval import Interval

_INITIAL_CELLS = 1024
_MAX_LEVELS = 80
_MAX_FLAGGED = 4096
_MAX_CONFIRMED = 64


@dataclasses.dataclass(frozen=True)
class Singularity:
    """Where a formula is undefined or unbounded inside a domain.

    - `z`: a float64 within a few ulps of the singular point.
    - `kind`: `"undefined"` (`f` is inf or NaN at a float) or `"unbounded"` (`|f|` grows without
      bound towards `z`, as at a pole or a logarithmic singularity).
    - `value`: `f` at `z` (float64, may be inf or NaN).
    """

    z: float
    kind: str
    value: float


def _flagged_cells(expr: Expr, a: float, b: float) -> np.ndarray:
    """Cells a few floats wide whose enclosure stays non-finite after bisection: `(k, 2)`."""
    edges = np.linspace(a, b, _INITIAL_CELLS + 1)
    edges[0], edges[-1] = a, b
    lo, hi = edges[:-1], edges[1:]
    tiny = []
    for _ in range(_MAX_LEVELS):
        enclosure = expr.enclose(Interval(lo, hi))
        bad = ~(np.isfinite(enclosure.lo) & np.isfinite(enclosure.hi))
        lo, hi = lo[bad], hi[bad]
        if lo.size == 0:
            break
        mid = 0.5 * (lo + hi)
        splittable = (mid > lo) & (mid < hi) & (hi - lo > 4 * np.spacing(np.abs(mid)))
        tiny.append(np.stack([lo[~splittable], hi[~splittable]], axis=-1))
        lo, hi, mid = lo[splittable], hi[splittable], mid[splittable]
        if lo.size > _MAX_FLAGGED // 2:
            # Overestimation can flag many cells (near a double pole the enclosure of
            # `(z - 1)**2` written as `z*z - 2*z + 1` contains 0 within `sqrt(width)` of it):
            # keep bisecting those where `|f|` at the centre is largest (NaN and inf first),
            # which is where a singularity is.
            values = np.abs(np.asarray(expr(jnp.asarray(mid, jnp.float64)), np.float64))
            score = np.where(np.isfinite(values), values, np.inf)
            keep = np.argsort(-score, kind="stable")[: _MAX_FLAGGED // 2]
            lo, hi, mid = lo[keep], hi[keep], mid[keep]
        lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
    else:
        tiny.append(np.stack([lo, hi], axis=-1))
    return np.concatenate(tiny) if tiny else np.zeros((0, 2))


def _confirm(fn: Callable, cell: np.ndarray, a: float, b: float) -> Singularity | None:
    lo, hi = float(cell[0]), float(cell[1])
    centre = 0.5 * (lo + hi)
    points = np.array([lo, centre, hi])
    values = np.asarray(fn(jnp.asarray(points, jnp.float64)), np.float64)
    if not np.all(np.isfinite(values)):
        k = int(np.argmax(~np.isfinite(values)))
        return Singularity(float(points[k]), "undefined", float(values[k]))
    at_cell = float(np.max(np.abs(values)))
    offset = 1e-6 * (b - a)
    away = [x for x in (lo - offset, hi + offset) if a <= x <= b]
    if not away:
        return None
    nearby = np.abs(np.asarray(fn(jnp.asarray(away, jnp.float64)), np.float64))
    if np.all(np.isfinite(nearby)) and at_cell > 2 * float(np.max(nearby)):
        return Singularity(centre, "unbounded", float(values[1]))
    return None


def find_singularity(expr: Expr, a: float, b: float) -> Singularity | None:
    """A point of `[a, b]` where the formula `expr` is undefined or unbounded, or None if
    interval arithmetic proves it finite on every real of `[a, b]` (up to the confirmation
    described in the module docstring). Needs float64 (`jax_enable_x64`) for the point checks.
    """
    cells = _flagged_cells(expr, float(a), float(b))
    for cell in cells[:_MAX_CONFIRMED]:
        found = _confirm(expr, cell, float(a), float(b))
        if found is not None:
            return found
    return None


def finite_values(fn: Callable, x, what: str, a: float, b: float) -> np.ndarray:
    """`fn` at the points `x` (`evaluate`'s one small program), checked real and finite: a
    `ValueError` names the first point and the stretch where it is not (`what`: which points,
    for the message)."""
    x = np.asarray(x, np.float64)
    values = function_values(fn, x)
    if np.iscomplexobj(values):
        raise ValueError(
            f"f must be real on [{a!r}, {b!r}]; fn returned {values.dtype} values ({what})."
        )
    bad = ~np.isfinite(values)
    if bool(np.any(bad)):
        where = float(x[np.argmax(bad)])
        raise ValueError(
            f"f is not finite at z = {where!r} in [{a!r}, {b!r}] ({what}): {_stretch(x, bad)}; "
            "choose a domain on which f is finite."
        )
    return values.astype(np.float64)


def _stretch(x: np.ndarray, bad: np.ndarray) -> str:
    """Where on the sample `x` f is not finite, in words: the first run of bad samples, from
    its first to its last point (`"on z in [-1, 0]"`), with the other runs counted."""
    bad = np.asarray(bad)
    x = np.asarray(x)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], bad.astype(np.int8), [0]])))
    starts, stops = edges[::2], edges[1::2] - 1
    first = f"[{float(x[starts[0]])!r}, {float(x[stops[0]])!r}]"
    if stops[0] > starts[0]:
        text = f"f is not finite on the whole stretch z in {first} of the samples"
    else:
        text = "f is not finite at that sample only"
    if starts.shape[0] > 1:
        text += f" (and on {starts.shape[0] - 1} more stretches)"
    return text


def _refusal(kind: str, name: str) -> ValueError:
    return ValueError(
        f"fn = {name} is a {kind}, which JAX cannot trace; pass a formula string such as "
        "'exp(z)' or its JAX counterpart (from jax.numpy or jax.scipy.special), which "
        "is traceable."
    )


def as_callable(fn) -> Callable:
    """`fn` as fitting calls it: a formula string becomes a `fitting.Expr`; a numpy ufunc or
    a `math` function of one argument that names a formula function (`np.exp`, `math.atan`)
    becomes that formula (`Expr("exp(z)")`, which also gives interval bounds); another numpy
    or `math` function, which JAX cannot trace, is refused with what to pass instead; a JAX
    callable is returned as it is."""
    if isinstance(fn, str):
        return Expr(fn)
    if isinstance(fn, Expr):
        return fn
    module = getattr(fn, "__module__", None) or ""
    name = getattr(fn, "__name__", None)
    if isinstance(fn, np.ufunc) or module == "math" or module.split(".")[0] == "numpy":
        kind = "numpy ufunc" if isinstance(fn, np.ufunc) else f"{module or 'numpy'} function"
        qualified = f"{'numpy' if isinstance(fn, np.ufunc) else module}.{name}"
        canonical = canonical_function(name or "")
        if canonical is not None and FUNCTIONS[canonical][2] == 1:
            return Expr(f"{canonical}(z)")
        raise _refusal(kind, qualified)
    if not callable(fn):
        raise ValueError(
            f"fn must be a formula string (such as 'exp(z)'), a fitting.Expr or a JAX-traceable "
            f"function; got {type(fn).__name__} {fn!r}."
        )
    return fn


# A removable singularity's limit is extrapolated (Neville, in h -> 0) from f at z0 +- h,
# h = (b - a) / 64 halved this many times; accepted when two successive extrapolations agree
# to this relative tolerance, and the two sides (inside [a, b]) agree to it too.
_LIMIT_STEPS = 8
_LIMIT_RTOL = 1e-8


def removable_limit(fn: Callable, z0: float, a: float, b: float) -> tuple[float, float] | None:
    """`(limit, away)`: the limit of `fn` at `z0` and a nearby point where `fn` is finite,
    if `fn` tends to the same finite limit from each side of `z0` inside `[a, b]` (a removable
    singularity such as `sin(z)/z` at 0); None otherwise (a pole, a jump, oscillation)."""
    h = (b - a) / 64 * 0.5 ** np.arange(_LIMIT_STEPS)
    estimates = []
    for side in (1.0, -1.0):
        points = z0 + side * h
        if not (a <= points[0] <= b):
            continue
        values = np.asarray(fn(jnp.asarray(points, jnp.float64)), np.float64)
        if not np.all(np.isfinite(values)):
            return None
        # Neville's tableau: polynomial extrapolation of values(h) to h = 0.
        table = values.copy()
        diagonal = [table[0]]
        for k in range(1, _LIMIT_STEPS):
            table = table[1:] + (table[1:] - table[:-1]) * h[k:] / (h[:-k] - h[k:])
            diagonal.append(table[0])
        # Higher orders cancel more of the truncation error and amplify more of the
        # rounding: the estimate is the one that changed least from the order below.
        changes = np.abs(np.diff(diagonal))[1:]
        k = int(np.argmin(changes)) + 2
        limit = diagonal[k]
        if not changes[k - 2] <= _LIMIT_RTOL * (1 + abs(limit)):
            return None
        # Where f is well conditioned next to z0 (sin(z)/z, not (1 - cos z)/z^2), its value
        # a few floats away is the limit to an ulp, and closer than the extrapolation.
        step = max(float(np.spacing(abs(z0))), float(np.finfo(np.float64).tiny))
        near = z0 + side * step * 2.0 ** np.arange(30, -1, -10)
        near_values = np.asarray(fn(jnp.asarray(near, jnp.float64)), np.float64)
        if np.all(np.abs(near_values - limit) <= _LIMIT_RTOL * (1 + abs(limit))):
            limit = near_values[-1]
        estimates.append((float(limit), float(points[-1])))
    if not estimates:
        return None
    if len(estimates) == 2:
        (left, _), (right, _) = estimates
        if not abs(left - right) <= _LIMIT_RTOL * (1 + abs(left)):
            return None
    return estimates[0]


# At most this many removable singularities are resolved in one domain.
_MAX_REMOVABLE = 8


@functools.lru_cache(maxsize=256)
def _on_domain(expr: Expr, a: float, b: float) -> Expr:
    for _ in range(_MAX_REMOVABLE + 1):
        found = find_singularity(expr, a, b)
        if found is None:
            return expr
        if found.kind == "undefined" and math.isnan(found.value):
            limit = removable_limit(expr, found.z, a, b)
            if limit is not None:
                expr = expr.with_limit(found.z, *limit)
                continue
        if found.kind == "undefined":
            # Where f is not finite on the samples themselves, say on which stretch (the
            # message of the sampled check: "the whole stretch z in [-1, 0]" for log(z)).
            finite_values(expr, np.linspace(a, b, 4097), "on a dense grid", a, b)
        what = (
            f"is undefined at z = {found.z!r} (f = {found.value})"
            if found.kind == "undefined"
            else f"is unbounded near z = {found.z:.12g} (a pole or singularity; f = "
            f"{found.value:.3g} there)"
        )
        raise ValueError(
            f"f = {expr.text} {what}, inside the domain [{a}, {b}] (found by interval "
            "arithmetic between the sample points); choose a domain that excludes it."
        )
    raise ValueError(
        f"f = {expr.text} has more than {_MAX_REMOVABLE} removable singularities in "
        f"[{a}, {b}]; choose a shorter domain."
    )


def on_domain(fn, a: float, b: float) -> Callable:
    """`fn` as fitting evaluates it on `[a, b]` (`as_callable`), and for a formula: each
    removable singularity (0/0 with a finite limit, `sin(z)/z` at 0) evaluated by its limit
    (listed in `Expr.notes`), after interval arithmetic has found it; a pole, a singularity or
    an undefined point anywhere in `[a, b]`, between samples included, raises `ValueError`.
    Needs float64 (`jax_enable_x64`)."""
    fn = as_callable(fn)
    if not isinstance(fn, Expr):
        return fn
    return _on_domain(fn, float(a), float(b))


def require_bounded(fn: Callable, a: float, b: float) -> None:
    """Raise `ValueError` if `fn` is a formula (`fitting.Expr`) with a pole, a singularity or an
    undefined point anywhere in `[a, b]` that is not a removable singularity (`on_domain`)."""
    on_domain(fn, a, b)
