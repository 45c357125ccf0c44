"""SLERP (eq. 6) and the angle functions every arc-based method shares.

`N(w) = Na sin((1 - w) psi) / sin(psi) + Nb sin(w psi) / sin(psi)` (Hast 2004), printed
correctly. Two numerical problems of the printed form are handled here once, for SLERP and the
spherical-angular methods (eqs. 12-13):

- **psi -> 0** (`na == nb`): `sin(a psi) / sin(psi)` is `0/0` and `psi = arccos(na.nb)` has an
  infinite derivative. Both coefficient functions are even in `psi`, hence smooth functions of
  `psi^2`, and `psi^2` is a smooth function of the inputs. Below `sin^2 psi < 1e-4` they are
  evaluated by their Taylor series in `psi^2`, with `psi^2 = asin(s)^2` expanded in
  `s^2 = |na x nb|^2 / (|na x nb|^2 + (na.nb)^2)`, a rational function of the inputs; so values
  *and* first and second derivatives are finite and correct at `na == nb`.
- **psi -> pi** (`na == -nb`): the arc is not unique. When `sin psi` is below the dtype's machine
  epsilon and `na.nb < 0`, every arc method follows the half great circle through a
  deterministic unit vector perpendicular to `na` (`any_perpendicular`): `N(w) = na cos(w pi) +
  p sin(w pi)`, unit length, finite gradients.

Elsewhere `psi = atan2(|na x nb|, na.nb)`, which equals `arccos(na.nb)` for unit inputs and is
accurate near 0 and pi. Inputs are assumed unit; non-unit inputs give the same formula applied to
them as given (finite). A zero end normal has no direction: it is treated as `psi = 0`, so SLERP
reduces to the lerp `(1 - w) na + w nb`.
"""

from typing import ClassVar, NamedTuple

import jax.numpy as jnp
from jaxtyping import Array, Bool, Float

from .._numerics import cross, dot, normalize_exact, tiny
from .._xla_cpu import scaled
from .base import AbstractPointwiseInterpolator, span_parameter

# Below this value of sin^2(psi) (psi < 0.01 rad) with na.nb >= 0, the series branch is used.
_SERIES_SIN2 = 1e-4


class Arc(NamedTuple):
    """Angle data of a pair of end normals, per batch element."""

    cos: Float[Array, "..."]  # na . nb (as given, not rescaled)
    psi: Float[Array, "..."]  # the angle; only meaningful where neither flag is set
    psi2: Float[Array, "..."]  # psi^2 by series; only meaningful where `small`
    small: Bool[Array, "..."]  # psi < 0.01 rad (or a zero input): series branch
    antiparallel: Bool[Array, "..."]  # sin psi < eps and na.nb < 0: perpendicular branch


def arc(na: Float[Array, "3 ..."], nb: Float[Array, "3 ..."]) -> Arc:
    """Angle between `na` and `nb` (component-first), split into the three branches above."""
    c = dot(na, nb)
    w = cross(na, nb)
    s2 = dot(w, w)
    denominator = s2 + c * c  # = |na|^2 |nb|^2
    nonzero = denominator > tiny(c.dtype)
    sin2 = jnp.where(nonzero, s2 / jnp.where(nonzero, denominator, 1), 0)
    small = (c >= 0) & (sin2 < _SERIES_SIN2)
    eps = float(jnp.finfo(c.dtype).eps)
    antiparallel = (c < 0) & (sin2 <= eps * eps)
    large = ~(small | antiparallel)
    s = jnp.sqrt(jnp.where(large, s2, 1))
    psi = jnp.where(large, jnp.arctan2(s, jnp.where(large, c, 0)), 0)
    x = jnp.where(small, sin2, 0)
    psi2 = x * (1 + x * (1 / 3 + x * (8 / 45 + x * (4 / 35))))
    return Arc(c, psi, psi2, small, antiparallel)


def _sin_series(y):
    # sin(sqrt(y)) / sqrt(y)
    return 1 - y * (1 / 6 - y * (1 / 120 - y * (1 / 5040)))


def _cos_series(y):
    # cos(sqrt(y))
    return 1 - y * (1 / 2 - y * (1 / 24 - y * (1 / 720 - y * (1 / 40320))))


def sin_ratio(a: Float[Array, "..."], angle: Arc) -> Float[Array, "..."]:
    """`sin(a psi) / sin(psi)`, smooth at `psi = 0` (limit `a`); 0 on the antiparallel branch
    (where callers substitute the perpendicular arc)."""
    regular = ~(angle.small | angle.antiparallel)
    sin_psi = jnp.where(regular, jnp.sin(angle.psi), 1)
    direct = jnp.sin(a * angle.psi) / sin_psi
    series = a * _sin_series(a * a * angle.psi2) / _sin_series(angle.psi2)
    return jnp.where(angle.small, series, jnp.where(angle.antiparallel, 0, direct))


def cos_scaled(a: Float[Array, "..."], angle: Arc) -> Float[Array, "..."]:
    """`cos(a psi)`, smooth at `psi = 0`; `cos(a pi)` on the antiparallel branch."""
    direct = jnp.cos(a * angle.psi)
    series = _cos_series(a * a * angle.psi2)
    return jnp.where(
        angle.small, series, jnp.where(angle.antiparallel, jnp.cos(a * jnp.pi), direct)
    )


def any_perpendicular(v: Float[Array, "3 ..."]) -> Float[Array, "3 ..."]:
    """A unit vector perpendicular to `v`, chosen deterministically: `normalize(v x e)` with `e`
    the coordinate axis of the smallest `|v_i|` (first on ties). Zero `v` gives zero."""
    a = jnp.abs(v)
    use_x = (a[0] <= a[1]) & (a[0] <= a[2])
    use_y = ~use_x & (a[1] <= a[2])
    use_z = ~(use_x | use_y)
    axis = jnp.stack([use_x, use_y, use_z]).astype(v.dtype)
    return normalize_exact(cross(v, axis))


def half_turn(na: Float[Array, "3 ..."], a: Float[Array, "1 ..."]) -> Float[Array, "3 ..."]:
    """The antiparallel branch: `na cos(a pi) + p sin(a pi)`, `p = any_perpendicular(na)`."""
    return na * jnp.cos(a * jnp.pi) + any_perpendicular(na) * jnp.sin(a * jnp.pi)


class Slerp(AbstractPointwiseInterpolator):
    """Spherical linear interpolation (eq. 6, Hast 2004), evaluated as printed with the safe
    angle functions of this module.

    Exact great-circle interpolation at constant angular speed: the float64 reference every
    other method is measured against. Needs `atan2` (the paper: `arccos`), `sin` and a division
    per pixel. `na == nb` gives `na` (finite gradients); `na == -nb` gives the half turn through
    `any_perpendicular(na)`; a zero end gives the lerp.
    """

    name: ClassVar[str] = "slerp"
    equation: ClassVar[str] = "6"
    description: ClassVar[str] = "SLERP: great-circle interpolation with sin ratios (exact)"
    unit_output: ClassVar[bool] = True
    options: ClassVar[tuple[str, ...]] = ()
    z_domain: ClassVar[None] = None

    def __call__(
        self,
        na: Float[Array, "3 ..."],
        nb: Float[Array, "3 ..."],
        t: Float[Array, "..."],
    ) -> Float[Array, "3 ..."]:
        t = span_parameter(t, na)
        angle = arc(na, nb)
        a = sin_ratio(1 - t[0], angle)
        b = sin_ratio(t[0], angle)
        regular = scaled(a, na) + scaled(b, nb)
        return jnp.where(angle.antiparallel[None], half_turn(na, t), regular)
