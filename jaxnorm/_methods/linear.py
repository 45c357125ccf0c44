"""Classic Phong interpolation: lerp the end normals, then normalize exactly."""

from typing import ClassVar

import equinox as eqx
from jaxtyping import Array, Float

from .._numerics import normalize_exact, normalize_unscaled
from .._xla_cpu import scaled
from .base import AbstractPointwiseInterpolator, span_parameter


class Linear(AbstractPointwiseInterpolator):
    """`normalize((1 - t) na + t nb)`: the classic implementation every speed claim is
    measured against (3 divisions or 1 reciprocal square root per pixel).

    Antiparallel ends (`na = -nb`) at `t = 1/2` give the zero vector (documented finite result).

    **Arguments:**

    - `scaled`: static. `True` (default): the lerped vector is normalized by
      `jaxnorm.Exact()`, scaled by a power of two before squaring, so ends of any finite
      length give unit output. `False`: eq. 2 exactly as the paper writes it (one reciprocal
      square root of `v.v`, three multiplications), correct while `v.v` stays in the dtype's
      normal range (always, for unit ends). The speed claims time `Linear(scaled=False)`,
      the paper's classic implementation; the scaling costs 2-3x when the normal is consumed in
      registers on XLA CPU.
    """

    scaled: bool = eqx.field(default=True, static=True)

    name: ClassVar[str] = "linear"
    equation: ClassVar[str] = "2"
    description: ClassVar[str] = "lerp then exact normalize (classic Phong; the baseline)"
    unit_output: ClassVar[bool] = True
    z_domain: ClassVar[None] = None

    def __call__(
        self,
        na: Float[Array, "3 ..."],
        nb: Float[Array, "3 ..."],
        t: Float[Array, "..."],
    ) -> Float[Array, "3 ..."]:
        v = na + scaled(span_parameter(t, na)[0], nb - na)
        return normalize_exact(v) if self.scaled else normalize_unscaled(v)

    @property
    def options(self) -> tuple[str, ...]:
        return () if self.scaled else ("unscaled",)
