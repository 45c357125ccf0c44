"""Per-vector normalizers: exact (eq. 2), one Newton-Raphson step (eq. 4, corrected and as
printed) and Lyon's three-term Taylor series (eq. 5).

**Erratum in eq. 4.** The paper prints `N_n = (N / 3)(3 - N.N)`. One Newton-Raphson step for
`y = 1/sqrt(x)` (root of `f(y) = 1/y^2 - x`) is `y_1 = y_0 (3 - x y_0^2) / 2`; from the guess
`y_0 = 1` (a nearly unit vector) it is `y_1 = (3 - x) / 2`, so the corrected formula is
`N_n = (N / 2)(3 - N.N)`, the form of Barrera, Hast & Bengtsson (SCCG 2006), whom the paper cites.
Evidence that the printed `/3` is a transcription error: (a) the printed map sends every unit
vector to `2/3` of itself (`(1/3)(3 - 1) = 2/3`), so it does not even fix unit vectors; its only
fixed length is 0; (b) the corrected map fixes unit length with zero derivative there
(`d/dl [l (3 - l^2)/2] = 3(1 - l^2)/2 = 0` at `l = 1`), the quadratic convergence of Newton's
method; (c) the stated cost, 1 division, 6 multiplications, 3 additions, is that of
`N * ((3 - N.N) / 2)` (and equally of the printed form). Both are registered: `"newton"` is the
corrected one, `"newton_printed"` the printed one.

Eq. 5 (Lyon 1993) is the Taylor series of `1/sqrt(x)` about `x = 1` to three terms,
`1 - (x - 1)/2 + 3/8 (x - 1)^2`: printed correctly.
"""

from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from .._numerics import dot, normalize_exact, normalize_unscaled
from .base import AbstractNormalizer

# Ascending Taylor coefficients of 1/sqrt(x) about x = 1, in powers of (x - 1) (eq. 5).
TAYLOR_COEFFICIENTS = (1.0, -0.5, 0.375)


class Exact(AbstractNormalizer):
    """`v / |v|` (eq. 2), gradient-safe: the zero vector maps to zero with zero gradient.

    **Arguments:**

    - `scaled`: static. `True` (default): the vector is first multiplied by the power of two
      that brings its largest component to `[1, 4)` (exact), like a robust `hypot`, so that
      every finite non-zero vector becomes unit in float32 and float64 (`[1e30, 0, 0]`,
      `[1e-19, 2e-19, 0]`) with finite gradients. `False`: eq. 2 as the paper writes it,
      with the paper's operation count; vectors whose squared length overflows or leaves the
      normal range come back zero or too long.

    Cost as written in the paper's classic form `v / sqrt(v.v)`: 3 divisions, 3 multiplications,
    2 additions, 1 square root; this implementation divides once (`1 / |v|`) and multiplies
    three times (`scaled=False`); the scaling adds 3 multiplications, 3 comparisons and a few
    integer operations on the exponent bits.
    """

    scaled: bool = eqx.field(default=True, static=True)

    name: ClassVar[str] = "exact"
    equation: ClassVar[str] = "2"
    description: ClassVar[str] = "exact v / |v| (gradient-safe at 0, scaled before squaring)"
    unit_output: ClassVar[bool] = True

    @property
    def options(self) -> tuple[str, ...]:
        return () if self.scaled else ("unscaled",)

    def __call__(self, v: Float[Array, "3 ..."]) -> Float[Array, "3 ..."]:
        return normalize_exact(v) if self.scaled else normalize_unscaled(v)


class Newton(AbstractNormalizer):
    """One Newton-Raphson step for `1/sqrt(N.N)` from the guess 1: `N (3 - N.N) / 2` (eq. 4,
    corrected; see the module docstring for the erratum).

    Accurate only for nearly unit input: with `N.N = 1 + e` the result has length
    `1 - 3 e^2 / 8 + O(e^3)`. Zero maps to zero; NaN gives NaN. Cost: 1 division,
    6 multiplications, 3 additions (the paper's count).
    """

    name: ClassVar[str] = "newton"
    options: ClassVar[tuple[str, ...]] = ()
    equation: ClassVar[str] = "4"
    description: ClassVar[str] = "one Newton-Raphson step N(3 - N.N)/2 (eq. 4 corrected)"
    unit_output: ClassVar[bool] = False

    def __call__(self, v: Float[Array, "3 ..."]) -> Float[Array, "3 ..."]:
        return v * ((3 - dot(v, v)) / 2)[None]


class NewtonPrinted(AbstractNormalizer):
    """Eq. 4 exactly as printed, `(N / 3)(3 - N.N)`: maps unit vectors to length `2/3`. Kept
    to document the erratum; do not shade with it."""

    name: ClassVar[str] = "newton_printed"
    options: ClassVar[tuple[str, ...]] = ()
    equation: ClassVar[str] = "4 (printed)"
    description: ClassVar[str] = "eq. 4 as printed, N(3 - N.N)/3 (erratum: unit -> 2/3)"
    unit_output: ClassVar[bool] = False

    def __call__(self, v: Float[Array, "3 ..."]) -> Float[Array, "3 ..."]:
        return v * ((3 - dot(v, v)) / 3)[None]


class Taylor(AbstractNormalizer):
    """Lyon's three-term Taylor series of `1/sqrt(N.N)` about 1 (eq. 5):
    `N (1 - (N.N - 1)/2 + 3/8 (N.N - 1)^2)`.

    With `N.N = 1 + e` the result has length `1 + 5 e^3 / 16 + O(e^4)`. Zero maps to zero.
    """

    name: ClassVar[str] = "taylor"
    options: ClassVar[tuple[str, ...]] = ()
    equation: ClassVar[str] = "5"
    description: ClassVar[str] = "Lyon's 3-term Taylor series of 1/sqrt(N.N) about 1"
    unit_output: ClassVar[bool] = False

    def __call__(self, v: Float[Array, "3 ..."]) -> Float[Array, "3 ..."]:
        from fitting import horner  # on first use: importing fitting is a large part of a start

        coefficients = jnp.asarray(TAYLOR_COEFFICIENTS, dtype=v.dtype)
        return v * horner(coefficients, dot(v, v) - 1)[None]
