"""The factor `1/sqrt(2 + z)` of the bisector methods (eqs. 7-11), as a pluggable module.

With unit normals `Na`, `Nb` and `z = 2 Na.Nb`, `|Na + Nb|^2 = 2 + z`, so the unit bisector is
`(Na + Nb) / sqrt(2 + z)`: the dichotomy (eq. 7) and the midpoint of quadratic interpolation
(eq. 11) both need this factor. It is evaluated either exactly (`ExactFactor`) or by a
polynomial in `z` fitted on an interval of `z` (`PolynomialFactor`): the paper prints two,
eq. 8 (`EQ8`, degree 1) and eq. 9 (`EQ9`, degree 2).

**The fitted interval.** Eqs. 8 and 9 do not state the interval of `z` they were fitted on;
`Z_DOMAIN = [sqrt 2, 2]` is the interval recovered from the printed digits (`jaxnorm.paper`'s
claims C5-C6): `z = 2 cos(theta)` for an angle `theta` in `[0, 45 deg]` between the two normals
being averaged. The minimax line of `1/sqrt(2 + z)` on it is `0.6400 - 0.0703 z` with relative
error 0.12 %, the paper's figure for eq. 8, and it rounds to the printed `0.64 - 0.07 z`; the
printed, rounded coefficients err by 1.13e-3 there (eq. 9 as printed: 1.0e-3 at `z = 2`).
"""

import abc
import math
from typing import TYPE_CHECKING, ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from equinox import AbstractVar
from jaxtyping import Array, ArrayLike, Float

from .._numerics import tiny

if TYPE_CHECKING:  # equinox's advice for type checkers
    from typing import ClassVar as AbstractClassVar
else:
    from equinox import AbstractClassVar

# The interval of z on which eqs. 8-9 hold: z = 2 cos(theta), theta in [0, 45 deg].
Z_DOMAIN = (math.sqrt(2.0), 2.0)


class AbstractFactor(eqx.Module):
    """An evaluation of `1/sqrt(2 + z)` for `z = 2 Na.Nb` in `[-2, 2]`.

    A concrete factor gives `exact` (class variable: True when the value is exact up to
    rounding), `domain` (the interval of `z` an approximation was fitted on, `None` for the
    exact factor), `label` (short canonical name, e.g. `"eq9"`) and `__call__`.
    """

    exact: AbstractClassVar[bool]
    domain: AbstractVar[tuple[float, float] | None]
    label: AbstractVar[str]

    @abc.abstractmethod
    def __call__(self, z: Float[Array, "..."]) -> Float[Array, "..."]:
        raise NotImplementedError


class ExactFactor(AbstractFactor):
    """`1/sqrt(2 + z)` with a square root: exact, 0 where `2 + z <= 0` (antiparallel normals)
    with a finite gradient there."""

    exact: ClassVar[bool] = True
    domain: ClassVar[None] = None
    label: ClassVar[str] = "exact"

    def __call__(self, z: Float[Array, "..."]) -> Float[Array, "..."]:
        x = 2 + z
        positive = x > tiny(x.dtype)
        return jnp.where(positive, 1 / jnp.sqrt(jnp.where(positive, x, 1)), 0)


class PolynomialFactor(AbstractFactor):
    """`1/sqrt(2 + z) ~ c0 + c1 z + c2 z^2 + ...` by Horner's rule, fitted on `domain`.

    **Arguments:**

    - `coefficients`: ascending coefficients, shape `(degree + 1,)`. A pytree leaf, so
      `jax.grad` differentiates through it (a traced array is kept as given). Python numbers
      are kept as float64 numpy, cast to the dtype of `z` when evaluated.
    - `domain`: `(low, high)`, the interval of `z` the polynomial approximates `1/sqrt(2 + z)`
      on (static Python floats, `-2 <= low < high <= 2`). Methods using the factor flag end
      normals whose `z` lies outside it (`out_of_domain`).
    - `name`: optional short label (e.g. `"eq9"`); default `"poly<degree>"`.

    **Example:**

    ```python
    factor = jaxnorm.PolynomialFactor([0.6812, -0.1185, 0.0140], jaxnorm.Z_DOMAIN)
    jaxnorm.Dichotomy(factor)
    ```
    """

    coefficients: Float[ArrayLike, " n"]
    domain: tuple[float, float] = eqx.field(static=True)
    name: str | None = eqx.field(static=True)

    exact: ClassVar[bool] = False

    def __init__(
        self,
        coefficients: Float[ArrayLike, " n"],
        domain: tuple[float, float],
        *,
        name: str | None = None,
    ):
        if isinstance(coefficients, jax.Array):
            array = coefficients
            if not jnp.issubdtype(array.dtype, jnp.floating):
                array = array.astype(jnp.result_type(float))
        else:
            try:
                array = np.asarray(coefficients, dtype=np.float64)
            except (TypeError, ValueError):
                raise ValueError(
                    "`coefficients` must be a 1-D sequence of numbers (ascending powers of z); "
                    f"got {coefficients!r}."
                ) from None
            if not np.all(np.isfinite(array)):
                raise ValueError(f"`coefficients` must be finite; got {array.tolist()}.")
        if array.ndim != 1 or array.shape[0] == 0:
            raise ValueError(
                "`coefficients` must be a non-empty 1-D array of ascending coefficients of "
                f"1/sqrt(2 + z); got shape {tuple(array.shape)}."
            )
        try:
            low, high = (float(x) for x in domain)
        except (TypeError, ValueError):
            raise ValueError(
                f"`domain` must be two numbers (low, high) of z; got {domain!r}."
            ) from None
        if not (math.isfinite(low) and math.isfinite(high) and -2 <= low < high <= 2):
            raise ValueError(
                f"`domain` must satisfy -2 <= low < high <= 2 (z = 2 Na.Nb); got {domain!r}."
            )
        if name is not None and (not isinstance(name, str) or not name.isidentifier()):
            raise ValueError(f"`name` must be a short identifier such as 'eq9'; got {name!r}.")
        self.coefficients = array
        self.domain = (low, high)
        self.name = name

    @property
    def degree(self) -> int:
        """Degree of the polynomial."""
        return int(self.coefficients.shape[0]) - 1

    @property
    def label(self) -> str:
        return self.name if self.name is not None else f"poly{self.degree}"

    def __call__(self, z: Float[Array, "..."]) -> Float[Array, "..."]:
        from fitting import horner  # on first use: importing fitting is a large part of a start

        return horner(jnp.asarray(self.coefficients).astype(z.dtype), z)


# The paper's printed polynomials for 1/sqrt(2 + z), ascending powers of z.
EQ8 = PolynomialFactor((0.64, -0.07), Z_DOMAIN, name="eq8")
EQ9 = PolynomialFactor((0.681, -0.119, 0.014), Z_DOMAIN, name="eq9")
