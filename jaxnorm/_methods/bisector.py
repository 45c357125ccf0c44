"""The bisector family: dichotomy (eq. 7) and quadratic interpolation (eqs. 10-11), Romanyuk
2006. Both build the unit bisector `(Na + Nb) / sqrt(2 + z)` of two unit normals, `z = 2 Na.Nb`,
with a pluggable factor `1/sqrt(2 + z)` (`ExactFactor`, or a `PolynomialFactor` such as the
paper's `EQ8` and `EQ9`); their shared part is `_AbstractBisector`.

## Dichotomy (eq. 7)

**The identity behind eq. 7 (claim C4).** For unit `Na` and a unit `N_(1/2^n)` at angle
`theta_n = psi / 2^n` from it, `|Na + N_(1/2^n)|^2 = 2 + 2 cos(theta_n)`, so the printed
`z_(2^n) = sqrt(2 (1 + cos(psi / 2^(n-1))))` must equal `2 cos(theta_n)`; and it does, by the
half-angle formula `2 (1 + cos 2x) = 4 cos^2 x`. Hence `(Na + N_(1/2^n)) / sqrt(2 + z_(2^n))` is
the unit bisector, and the denominator is the next `z`:
`z_(2^(n+1)) = 2 cos(theta_n / 2) = sqrt(2 + 2 cos theta_n) = sqrt(2 + z_(2^n))`; one addition
and one square root per step, as the paper says. The recurrence starts from `z_1 = 2 Na.Nb`
(the printed closed form at `n = 0` gives `2 |cos psi|`, which agrees only for `psi <= 90 deg`).

**Arbitrary t.** Binary subdivision to a static `depth`: the segment `[NL, NR]` containing `t`
is halved `depth` times (the bisector of the two current ends, by eq. 7), keeping the half that
contains `t`; the angle between the ends halves at every level whichever half is kept, so the
`z` sequence is the same for every `t` of a span. Inside the last segment (angle
`psi / 2^depth`) the normal is the linear interpolation of its ends, *not* renormalized by
default (the method's purpose is to avoid the per-pixel normalization): its length deficit is
at most `1 - cos(psi / 2^(depth + 1))`, `7.5e-5` for `psi = 90 deg` at the default `depth = 6`.
`renormalize=True` adds one exact normalization per pixel.

**Polynomial factors.** With a polynomial `p(z) ~ 1/sqrt(2 + z)`, the next `z` is
`(2 + z) p(z)` (`~ sqrt(2 + z)`, one multiplication instead of a square root). The first
(widest) step has `z = 2 Na.Nb`, so the span is inside the factor's fitted domain (`Z_DOMAIN`
for eqs. 8-9) when `psi <= 45 deg`; `out_of_domain` flags the others. Outside the domain the
result is finite but less accurate.

**Antiparallel ends** (`Na.Nb = -1`): the first bisector `Na + Nb` is zero; it is replaced by
`any_perpendicular(Na)` (the same half turn as SLERP), and the recurrence goes on from
`z = 0`, finite everywhere.

`t` outside `[0, 1]` extrapolates linearly beyond the end segment.

## Quadratic interpolation (eqs. 10-11)

`N(t) = G t^2 + P t + Q` (eq. 10) through the left normal `Nl` (t = 0), the midpoint normal `Nc`
(t = 1/2) and the right normal `Nr` (t = 1). Solving the three conditions
`Q = Nl`, `G + P + Q = Nr`, `G/4 + P/2 + Q = Nc` gives

    Q = Nl,   P = 4 Nc - 3 Nl - Nr,   G = 2 Nl + 2 Nr - 4 Nc

(the paper omits this step; verified in the tests). The midpoint normal is the unit bisector
`Nc = (Nl + Nr) / sqrt(2 (1 + Nl.Nr))` (eq. 11), correct since `|Nl + Nr|^2 = 2 + 2 Nl.Nr`; with
`z = 2 Nl.Nr` its factor is the dichotomy's `1/sqrt(2 + z)`, with the same domain.

The curve passes through the three unit normals but is not unit between them; it is never
renormalized. Antiparallel ends: `Nc` is `any_perpendicular(Nl)`, giving the finite curve
`Nl (1 - 2t) + 4 t (1 - t) p`.
"""

from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp
from equinox import AbstractVar
from jaxtyping import Array, Float

from .._numerics import dot, normalize_exact, tiny
from .._xla_cpu import scaled
from .base import AbstractPointwiseInterpolator, span_parameter
from .factor import AbstractFactor, ExactFactor
from .slerp import any_perpendicular


def _check_factor(factor) -> AbstractFactor:
    if not isinstance(factor, AbstractFactor):
        raise ValueError(
            f"`factor` must be a factor object (jaxnorm.ExactFactor(), jaxnorm.EQ8, jaxnorm.EQ9 "
            f"or jaxnorm.PolynomialFactor(coefficients, domain)); got {factor!r}."
        )
    return factor


class _AbstractBisector(AbstractPointwiseInterpolator):
    """What the dichotomy and quadratic interpolation share: the factor `1/sqrt(2 + z)`, its
    fitted domain, and the unit bisector of two end normals."""

    factor: AbstractVar[AbstractFactor]

    @property
    def z_domain(self) -> tuple[float, float] | None:
        return self.factor.domain

    def bisector(
        self,
        na: Float[Array, "3 ..."],
        nb: Float[Array, "3 ..."],
        z: Float[Array, "..."],
        *,
        antiparallel: bool = True,
    ) -> tuple[Float[Array, "3 ..."], Float[Array, "..."]]:
        """`((na + nb) f(z), f(z))` (eq. 11) with `f` the factor and `z = 2 na.nb` (given);
        antiparallel ends (`2 + z = 0`) get `any_perpendicular(na)`, the half turn SLERP takes.
        `antiparallel=False` leaves eq. 11 as printed, without that guard (zero for
        antiparallel ends): the form the paper's speed claim C8 is about, timed so."""
        inverse = self.factor(z)
        middle = scaled(inverse, na + nb)
        if not antiparallel:
            return middle, inverse
        antiparallel = (2 + z) <= tiny(z.dtype)
        return jnp.where(antiparallel[None], any_perpendicular(na), middle), inverse


class Dichotomy(_AbstractBisector):
    """Binary angle halving (eq. 7) to a static `depth`, then linear interpolation inside the
    last segment.

    **Arguments:**

    - `factor`: how `1/sqrt(2 + z)` is evaluated: `ExactFactor()` (default), `EQ8`, `EQ9`
      (the paper's printed polynomials) or any `PolynomialFactor` (its coefficients are pytree
      leaves, so `jax.grad` differentiates them).
    - `depth`: number of halvings (static, default 6): the last segment spans `psi / 2^depth`.
    - `renormalize`: normalize exactly after the last-segment lerp (default False).

    Output is unit only with the exact factor and `renormalize=True`.
    """

    factor: AbstractFactor
    depth: int = eqx.field(static=True)
    renormalize: bool = eqx.field(static=True)

    name: ClassVar[str] = "dichotomy"
    equation: ClassVar[str] = "7-9"
    description: ClassVar[str] = (
        "dichotomy: binary angle halving + lerp in the last segment (eqs. 8-9 opt.)"
    )

    def __init__(
        self,
        factor: AbstractFactor = ExactFactor(),
        *,
        depth: int = 6,
        renormalize: bool = False,
    ):
        if isinstance(depth, bool) or not isinstance(depth, int) or depth < 0:
            raise ValueError(f"`depth` must be a non-negative int (static); got {depth!r}.")
        self.factor = _check_factor(factor)
        self.depth = depth
        self.renormalize = bool(renormalize)

    @property
    def unit_output(self) -> bool:
        return self.factor.exact and self.renormalize

    @property
    def options(self) -> tuple[str, ...]:
        options = () if self.factor.exact else (self.factor.label,)
        if self.depth != 6:
            options += (f"depth={self.depth}",)
        if self.renormalize:
            options += ("renormalize",)
        return options

    def __call__(
        self,
        na: Float[Array, "3 ..."],
        nb: Float[Array, "3 ..."],
        t: Float[Array, "..."],
    ) -> Float[Array, "3 ..."]:
        u = span_parameter(t, na)
        left, right = na, nb
        z = 2 * dot(na, nb)
        for level in range(self.depth):
            if level == 0:
                middle, inverse = self.bisector(left, right, z)
            else:
                inverse = self.factor(z)
                middle = scaled(inverse, left + right)
            z = (2 + z) * inverse
            go_right = u >= 0.5
            left = jnp.where(go_right, middle, left)
            right = jnp.where(go_right, right, middle)
            u = jnp.where(go_right, 2 * u - 1, 2 * u)
        out = left + u * (right - left)
        if self.renormalize:
            out = normalize_exact(out)
        return out


class Quadratic(_AbstractBisector):
    """Quadratic interpolation through the end normals and the bisector (eqs. 10-11).

    **Arguments:**

    - `factor`: how the midpoint factor `1/sqrt(2 (1 + Nl.Nr)) = 1/sqrt(2 + z)` is evaluated:
      `ExactFactor()` (default), `EQ8`, `EQ9` or any `PolynomialFactor` in `z = 2 Nl.Nr`.

    Per pixel: `N(t) = (G t + P) t + Q`, 6 multiplications and 6 additions once `G, P, Q` are
    set up per span. Output is approximately unit.
    """

    factor: AbstractFactor

    name: ClassVar[str] = "quadratic"
    equation: ClassVar[str] = "10-11"
    description: ClassVar[str] = (
        "quadratic interpolation through ends and bisector (midpoint eq. 11)"
    )
    unit_output: ClassVar[bool] = False

    def __init__(self, factor: AbstractFactor = ExactFactor()):
        self.factor = _check_factor(factor)

    @property
    def options(self) -> tuple[str, ...]:
        return () if self.factor.exact else (self.factor.label,)

    def coefficients_gpq(
        self, na: Float[Array, "3 ..."], nb: Float[Array, "3 ..."]
    ) -> tuple[Float[Array, "3 ..."], Float[Array, "3 ..."], Float[Array, "3 ..."]]:
        """The span's `(G, P, Q)` of eq. 10."""
        middle, _ = self.bisector(na, nb, 2 * dot(na, nb))
        g = 2 * na + 2 * nb - 4 * middle
        p = 4 * middle - 3 * na - nb
        return g, p, na

    def __call__(
        self,
        na: Float[Array, "3 ..."],
        nb: Float[Array, "3 ..."],
        t: Float[Array, "..."],
    ) -> Float[Array, "3 ..."]:
        t = span_parameter(t, na)
        g, p, q = self.coefficients_gpq(na, nb)
        return (g * t + p) * t + q
