"""Coarse static sizes, so that a new scene of a similar size reuses a compiled program.

XLA compiles one program per combination of static sizes: the mesh's face and vertex counts
(array shapes) and the work-list capacities. Rounding each up to a coarse bucket makes the
programs of one bucket shared by every scene that falls in it, at the price of the padding's
work: capacities, face and vertex counts are rounded up on a ladder of four steps per octave
(`4, 5, 6, 7 x 2^k`: at most 25 % more work in each list, which powers of two would raise to
100 %, noticeable where the per-face work dominates, at high face counts); meshes are padded
with degenerate faces that cover nothing.
"""

import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Int

from .._io import Mesh

# Smallest padded face and vertex counts (meshes below them share one program).
_MIN_FACES = 1024
_MIN_VERTICES = 1024


def round_up(n: int, minimum: int) -> int:
    """`n` (at least `minimum`, a power of two) rounded up on a ladder of four steps per
    octave: `4, 5, 6, 7 x 2^k` (by at most 25 %)."""
    n = max(int(n), minimum)
    step = 1 << max(n.bit_length() - 3, 0)
    return -(-n // step) * step


def face_bucket(num_faces: int) -> int:
    """The padded face count of a mesh of `num_faces` faces (0 stays 0)."""
    return round_up(num_faces, _MIN_FACES) if num_faces else 0


def vertex_bucket(num_vertices: int) -> int:
    """The padded vertex count of a mesh of `num_vertices` vertices."""
    return round_up(num_vertices, _MIN_VERTICES)


def padded_mesh(mesh: Mesh) -> Mesh:
    """`mesh` with faces and vertices padded to their buckets.

    Padding faces are `(0, 0, 0)`: zero-area, they cover no pixel, cross no plane and are
    never a silhouette (no neighbours, `opposite = -1`); they come after the real faces, so
    the real faces keep their indices and their submission order. Padding vertices and
    normals repeat the first ones (finite, so every per-vertex stage stays finite). Works on
    traced meshes (the padding is a concatenation: gradients reach the real vertices and
    normals only); a mesh already at its buckets is returned as it is."""
    faces, vertices = mesh.num_faces, mesh.vertices.shape[0]
    extra_faces = face_bucket(faces) - faces
    extra_vertices = vertex_bucket(vertices) - vertices if faces else 0
    if extra_faces == 0 and extra_vertices == 0:
        return mesh

    arrays = [mesh.vertices, mesh.faces, mesh.normals]
    plan = [(extra_vertices, None), (extra_faces, 0), (extra_faces, None)]
    if mesh.opposite is not None:
        arrays.append(mesh.opposite)
        plan.append((extra_faces, -1))
    # Concrete arrays are padded on the host, traced ones in one small program: eager jnp
    # operations (under `jax.grad` of an un-jitted loss) would each compile a program.
    traced = [k for k, array in enumerate(arrays) if isinstance(array, jax.core.Tracer)]
    padded = [
        array if k in traced else jnp.asarray(_pad(np, np.asarray(array), *rows))
        for k, (array, rows) in enumerate(zip(arrays, plan))
    ]
    if traced:
        done = _pad_traced(tuple(arrays[k] for k in traced), tuple(plan[k] for k in traced))
        for k, array in zip(traced, done):
            padded[k] = array
    if mesh.opposite is None:
        return eqx.tree_at(lambda m: (m.vertices, m.faces, m.normals), mesh, tuple(padded))
    return eqx.tree_at(
        lambda m: (m.vertices, m.faces, m.normals, m.opposite), mesh, tuple(padded)
    )


def _pad(xp, array, extra: int, value):
    """`array` with `extra` rows appended: copies of its first row, or `value`."""
    if extra == 0:
        return array
    fill = array[:1] if value is None else xp.full((1,) + array.shape[1:], value, array.dtype)
    return xp.concatenate([array, xp.broadcast_to(fill, (extra,) + array.shape[1:])])


@functools.partial(jax.jit, static_argnums=1)
def _pad_traced(arrays: tuple, plan: tuple) -> tuple:
    return tuple(_pad(jnp, array, *rows) for array, rows in zip(arrays, plan))


def padded_triangle_method(
    triangle_method: Int[Array, " F"] | None, num_faces: int
) -> Int[Array, " G"] | None:
    """The per-face method index padded with method 0 to `face_bucket(num_faces)` faces."""
    if triangle_method is None:
        return None
    extra = face_bucket(num_faces) - num_faces
    if extra == 0:
        return triangle_method
    if isinstance(triangle_method, jax.core.Tracer):
        return _pad_traced((triangle_method,), ((extra, 0),))[0]
    return jnp.asarray(_pad(np, np.asarray(triangle_method), extra, 0))
