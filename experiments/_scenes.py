"""The scenes the renderer experiments share, built only from the public `jaxnorm` API.

The standard scene is a coarse icosphere (so spans are wide and the end normals far apart:
the methods differ visibly) under one point light, seen by a perspective camera.
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

import jaxnorm

STANDARD_MESH = "icosphere:2"
STANDARD_EYE = (0.0, 0.0, 3.0)
STANDARD_LIGHT = (2.0, 2.0, 3.0)


@dataclasses.dataclass(frozen=True)
class Scene:
    mesh: jaxnorm.Mesh
    camera: jaxnorm.Camera
    light: jaxnorm.Light
    material: jaxnorm.Material
    capacities: jaxnorm.Capacities
    name: str


def standard_scene(
    size: int,
    mesh: str | jaxnorm.Mesh = STANDARD_MESH,
    *,
    eye=STANDARD_EYE,
    target=(0.0, 0.0, 0.0),
    fov_y: float = 40.0,
    light=STANDARD_LIGHT,
    material: jaxnorm.Material | None = None,
    name: str | None = None,
) -> Scene:
    mesh_obj = jaxnorm.load_mesh(mesh)
    camera = jaxnorm.Camera(
        np.asarray(eye, np.float32),
        np.asarray(target, np.float32),
        np.asarray((0.0, 1.0, 0.0), np.float32),
        width=size,
        height=size,
        fov_y=fov_y,
    )
    light_obj = jaxnorm.Light(np.asarray(light, np.float32))
    material = material or jaxnorm.Material(
        ka=np.float32(0.1),
        kd=np.float32(0.7),
        ks=np.float32(0.5),
        shininess=np.float32(32.0),
        albedo=np.asarray((0.8, 0.6, 0.4), np.float32),
    )
    caps = jaxnorm.capacities(mesh_obj, camera)
    return Scene(
        mesh_obj,
        camera,
        light_obj,
        material,
        caps,
        name or (mesh if isinstance(mesh, str) else "mesh"),
    )


def renderer(scene: Scene, method, **kwargs):
    """A jitted `(light, material) -> RenderResult` for one method, capacities fixed (the
    mesh is passed traced, so XLA does not constant-fold it)."""

    def run(light, material, mesh):
        return jaxnorm.render(
            mesh,
            scene.camera,
            light,
            material,
            method=method,
            capacities=scene.capacities,
            **kwargs,
        )

    jitted = jax.jit(run)
    return lambda light, material: jitted(light, material, scene.mesh)


def as_float32(tree):
    return jax.tree_util.tree_map(
        lambda x: (
            x.astype(jnp.float32)
            if isinstance(x, jax.Array) and jnp.issubdtype(x.dtype, jnp.floating)
            else x
        ),
        tree,
    )
