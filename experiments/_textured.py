"""The textured scene the texture experiments share, from the public `jaxnorm` API: Spot
with its own texture coordinates, cameras around it, its lights, and the procedural maps
the experiments recover or render with."""

import os

import jax
import jax.numpy as jnp
import numpy as np
import trimesh

import jaxnorm

SPOT = os.path.join(os.path.dirname(__file__), "..", "tests", "data", "meshes", "spot.obj")
CAMERA_DISTANCE = 3.2


def spot_mesh() -> jaxnorm.Mesh:
    """Spot with its texture coordinates (vertices split where the UV charts meet, as
    trimesh loads an OBJ), centred, its longest side 2 units; smooth normals from the
    vertices merged by position, so the UV seams are not creases."""
    loaded = trimesh.load(SPOT, process=False)
    vertices = np.asarray(loaded.vertices, np.float64)
    vertices -= (vertices.max(0) + vertices.min(0)) / 2
    vertices *= 2 / np.ptp(vertices, axis=0).max()
    faces = np.asarray(loaded.faces, np.int32)
    unique, merged = np.unique(np.round(vertices, 9), axis=0, return_inverse=True)
    merged = merged.reshape(-1)
    normals = np.asarray(jaxnorm.vertex_normals(unique, merged[faces]))[merged]
    return jaxnorm.Mesh(
        vertices.astype(np.float32),
        faces,
        normals.astype(np.float32),
        uvs=np.asarray(loaded.visual.uv, np.float32),
    )


def ring_cameras(num_views: int, size: int, offset: float = 0.3) -> jaxnorm.Camera:
    """`num_views` cameras around Spot, stacked into one batched `Camera`."""
    cameras = []
    for k in range(num_views):
        azimuth = 2 * np.pi * k / num_views + offset
        elevation = np.radians(25.0 if k % 2 == 0 else -25.0)
        eye = CAMERA_DISTANCE * np.array(
            [np.cos(elevation) * np.sin(azimuth), np.sin(elevation),
             np.cos(elevation) * np.cos(azimuth)], np.float32,
        )
        cameras.append(jaxnorm.Camera(eye, np.zeros(3, np.float32), np.array([0, 1, 0], np.float32),
                                      width=size, height=size, fov_y=40.0))
    return jax.tree.map(lambda *leaves: jnp.stack(leaves), *cameras)


def lights(camera: jaxnorm.Camera):
    return (jaxnorm.Light.following(camera),
            jaxnorm.Light(np.array([0.3, 1.0, 0.2], np.float32), np.full(3, 0.4, np.float32),
                          directional=True))


def true_albedo(size: int) -> np.ndarray:
    """`(size, size, 3)` in `[0.05, 0.95]`: coloured checks with stripes and dots."""
    t = (np.arange(size) + 0.5) / size
    u, v = np.meshgrid(t, t)
    checks = ((np.floor(u * 8) + np.floor(v * 8)) % 2)[..., None]
    colour = np.stack([0.5 + 0.4 * np.sin(2 * np.pi * u), 0.5 + 0.4 * np.cos(2 * np.pi * v),
                       0.5 + 0.4 * np.sin(2 * np.pi * (u + v))], -1)
    stripes = (np.sin(2 * np.pi * 24 * (u - v)) > 0.6)[..., None]
    dots = ((((u * 12) % 1 - 0.5) ** 2 + ((v * 12) % 1 - 0.5) ** 2) < 0.06)[..., None]
    image = np.where(checks > 0, colour, 1 - colour)
    image = np.where(stripes, 0.15, image)
    image = np.where(dots, 0.9, image)
    return np.clip(image, 0.05, 0.95).astype(np.float32)


def true_normal_map(size: int) -> np.ndarray:
    """`(size, size, 3)` encoded tangent-space normals `(n + 1) / 2` of a height field of
    bumps on a grid, `n = normalize(-dh/du, -dh/dv, 1)` (in texture-space units)."""
    t = (np.arange(size) + 0.5) / size
    u, v = np.meshgrid(t, t)
    k = 2 * np.pi * 6
    amplitude = 0.025
    dh_du = amplitude * k * np.cos(k * u) * np.sin(k * v) * 1.5
    dh_dv = amplitude * k * np.sin(k * u) * np.cos(k * v) * 1.5
    n = np.stack([-dh_du, -dh_dv, np.ones_like(u)], -1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return ((n + 1) / 2).astype(np.float32)
