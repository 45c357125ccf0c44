"""Independent float64 numpy references for the experiments: exact SLERP (eq. 6 in closed
form, written separately from jaxnorm), angular and length errors, and a Phong intensity.

These are the yardsticks, deliberately *not* jaxnorm code, so that an experiment compares the
library against something it did not compute itself.
"""

import numpy as np


def span_geometry(rng: np.random.Generator, psis_rad: np.ndarray, orientations: int):
    """End normals with exactly the angles `psis_rad` between them, in `orientations` random
    orientations each. Returns na, nb, axis (unit normal of the span plane), each
    (3, P, K) float64."""
    p = psis_rad.shape[0]
    na = rng.normal(size=(3, p, orientations))
    na /= np.linalg.norm(na, axis=0)
    helper = rng.normal(size=(3, p, orientations))
    axis = np.cross(na, helper, axis=0)
    axis /= np.linalg.norm(axis, axis=0)
    tangent = np.cross(axis, na, axis=0)
    psi = psis_rad[None, :, None]
    nb = na * np.cos(psi) + tangent * np.sin(psi)
    return na, nb, axis, tangent


def slerp_along_plane(na, tangent, angle):
    """Exact great-circle point at `angle` (radians, broadcastable) from `na` towards
    `tangent`: the closed form of eq. 6, free of the 1/sin(psi) of the printed form."""
    return na * np.cos(angle) + tangent * np.sin(angle)


def lerp_normalized(na, nb, t):
    """Classic Phong in float64: `normalize((1 - t) na + t nb)`, the image-space reference."""
    v = na + t * (nb - na)
    return v / np.linalg.norm(v, axis=0)


def angle_degrees(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle between the directions of a and b (any lengths), component-first, in degrees;
    atan2 of |a x b| and a.b, accurate at tiny angles."""
    c = np.linalg.norm(np.cross(a, b, axis=0), axis=0)
    d = np.sum(a * b, axis=0)
    return np.degrees(np.arctan2(c, d))


def length_error(a: np.ndarray) -> np.ndarray:
    return np.abs(np.linalg.norm(a, axis=0) - 1)


def phong(
    n: np.ndarray, light: np.ndarray, shininess: float, kd: float = 0.5, ks: float = 0.5
) -> np.ndarray:
    """Diffuse + specular intensity of a white light with viewer = light direction (so R.V =
    2 (N.L)^2 |N|^2... evaluated literally with R = 2 (N.L) N - L), the normal used as given,
    unnormalized, as a shader would use the method's output. Range about [0, 1]."""
    nl = np.sum(n * light, axis=0)
    r = 2 * nl * n - light
    rv = np.sum(r * light, axis=0)
    spec = np.where(nl > 0, np.maximum(rv, 0) ** shininess, 0)
    return kd * np.maximum(nl, 0) + ks * spec
