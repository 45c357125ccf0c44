"""The paper's worked example of eqs. 1-2 (claim C1), recomputed.

`V(s, t) = [2s, t^2, 4 + 2st]`; at `s = 2, t = 1` the paper prints the point `(4, 1, 8)`, the
normal `(-4, -8, 4)`, its length `9.8` and the unit normal `(-0.408163, -0.816326, 0.408163)`.
The length is `sqrt(96) = 9.797959...`; the printed components are `-4/9.8`, `-8/9.8`, `4/9.8`
(`0.4081632...`, `0.8163265...` truncated), i.e. divided by the length rounded to 9.8: they are
off by about `8.5e-5` (2.1e-4 relative) from the exact `(-1, -2, 1)/sqrt(6)`, and the printed
vector has length `sqrt(96)/9.8 = 0.99979`, not 1.
"""

import jax
import jax.numpy as jnp
import numpy as np

from jaxnorm import surface_normal

PRINTED = {
    "point": (4.0, 1.0, 8.0),
    "normal": (-4.0, -8.0, 4.0),
    "length": 9.8,
    "unit_normal": (-0.408163, -0.816326, 0.408163),
}


def worked_example_surface(s, t):
    """The paper's example surface `V(s, t) = [2s, t^2, 4 + 2st]`."""
    return jnp.stack([2 * s, t**2, 4 + 2 * s * t])


@jax.jit  # one program, not one per operation
def _figures(s, t):
    return (
        worked_example_surface(s, t),
        surface_normal(worked_example_surface, s, t, unit=False),
        surface_normal(worked_example_surface, s, t),
    )


def worked_example() -> dict[str, dict]:
    """The example's figures computed in float64 beside the printed ones.

    **Returns:**

    `{"computed": {...}, "printed": PRINTED}` with keys `point`, `normal`, `length`,
    `unit_normal` (tuples of floats), and `"printed_unit_length"`, the length of the printed
    unit normal.
    """
    s = jnp.asarray(2.0, jnp.float64)
    t = jnp.asarray(1.0, jnp.float64)
    point, normal, unit = (np.asarray(x, np.float64) for x in _figures(s, t))
    computed = {
        "point": tuple(point.tolist()),
        "normal": tuple(normal.tolist()),
        "length": float(np.linalg.norm(normal)),
        "unit_normal": tuple(unit.tolist()),
    }
    return {
        "computed": computed,
        "printed": PRINTED,
        "printed_unit_length": float(np.linalg.norm(PRINTED["unit_normal"])),
    }
