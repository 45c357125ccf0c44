"""The inputs of the speed experiments: random unit end normals, the measured average
triangle (`spans.json`), and the span batches the kernels of `jaxnorm.paper.speed_kernels` run
on (float32, component-first)."""

import json
import os

import jax.numpy as jnp
import numpy as np

# A unit light direction, not aligned with any axis (the kernels take it as an argument).
LIGHT = np.array([0.3, 0.5, 0.81]) / np.linalg.norm([0.3, 0.5, 0.81])


def unit_frames(rng: np.random.Generator, n: int):
    """n random unit vectors `(3, n)` and a unit tangent perpendicular to each (float64)."""
    na = rng.normal(size=(3, n))
    na /= np.linalg.norm(na, axis=0)
    other = rng.normal(size=(3, n))
    axis = np.cross(na.T, other.T).T
    axis /= np.linalg.norm(axis, axis=0)
    return na, np.cross(axis.T, na.T).T


def random_pairs(rng: np.random.Generator, n: int, psi_max_degrees: float, dtype=np.float32):
    """Unit end normals `(3, n)` with angle psi uniform in `[0, psi_max]` between them."""
    na, tangent = unit_frames(rng, n)
    psi = np.radians(rng.uniform(0, psi_max_degrees, size=n))
    nb = na * np.cos(psi) + tangent * np.sin(psi)
    return na.astype(dtype), nb.astype(dtype), psi


def pairs_with_angles(rng: np.random.Generator, psi_degrees, n: int):
    """n unit end-normal pairs `(3, n)` whose angles are drawn from the samples `psi_degrees`."""
    na, tangent = unit_frames(rng, n)
    psi = np.radians(rng.choice(np.asarray(psi_degrees, np.float64), size=n))
    nb = na * np.cos(psi) + tangent * np.sin(psi)
    return na.astype(np.float32), nb.astype(np.float32)


def average_triangle(path: str, size: int):
    """The measured average triangle of `spans.json` (written by `spans.py`) at resolution
    `size` (or the middle measured one): `{"size", "m", "psi_samples_degrees", "row"}`, m the
    pixel-weighted mean span length rounded to a whole pixel; None when the file is missing."""
    if not os.path.exists(path):
        return None
    with open(path) as f:
        data = json.load(f)
    rows = {r["size"]: r for r in data["average_triangle"]}
    if not rows:
        return None
    size = size if size in rows else sorted(rows)[len(rows) // 2]
    m = max(1, int(round(rows[size]["pixel_weighted_mean_span_length"])))
    psi = np.asarray(data["pixel_weighted_samples"][str(size)]["psi_degrees"], np.float64)
    return {"size": size, "m": m, "psi_samples_degrees": psi, "row": rows[size]}


def span_batch(na, nb, m: int):
    """Device arrays `(na, nb, t0, dt, light)` for spans of m pixels at pixel centres
    `t = (k + 1/2) / m`."""
    s = na.shape[1]
    t0 = jnp.full((s,), 0.5 / m, jnp.float32)
    dt = jnp.full((s,), 1.0 / m, jnp.float32)
    return jnp.asarray(na), jnp.asarray(nb), t0, dt, jnp.asarray(LIGHT, jnp.float32)
