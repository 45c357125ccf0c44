"""Coarse static sizes, so that a new scene of a similar size reuses a compiled program.

XLA compiles one program per combination of static sizes: the mesh's face and vertex counts
(array shapes) and the work-list capacities. Rounding each up to a coarse bucket makes the
programs of one bucket shared by every scene that falls in it, at the price of the padding's
work: capacities, face and vertex counts go to powers of two (at most 2x the work of a
list, 1.4x on average); meshes are padded with degenerate faces that cover nothing.
"""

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
    """The power of two at least `n` and `minimum` (itself a power of two)."""
    return 1 << (max(int(n), minimum) - 1).bit_length()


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

    def pad(array, extra, value=None):
        if extra == 0:
            return array
        # Concrete arrays are padded on the host: eager jnp operations would compile a small
        # program for every new shape.
        xp = jnp if isinstance(array, jax.core.Tracer) else np
        array = array if xp is jnp else np.asarray(array)
        fill = array[:1] if value is None else xp.full((1,) + array.shape[1:], value, array.dtype)
        padded = xp.concatenate([array, xp.broadcast_to(fill, (extra,) + array.shape[1:])])
        return jnp.asarray(padded)

    fields = [
        pad(mesh.vertices, extra_vertices),
        pad(mesh.faces, extra_faces, 0),
        pad(mesh.normals, extra_faces),
    ]
    if mesh.opposite is None:
        return eqx.tree_at(lambda m: (m.vertices, m.faces, m.normals), mesh, tuple(fields))
    fields.append(pad(mesh.opposite, extra_faces, -1))
    return eqx.tree_at(
        lambda m: (m.vertices, m.faces, m.normals, m.opposite), mesh, tuple(fields)
    )


def padded_triangle_method(
    triangle_method: Int[Array, " F"] | None, num_faces: int
) -> Int[Array, " G"] | None:
    """The per-face method index padded with method 0 to `face_bucket(num_faces)` faces."""
    if triangle_method is None:
        return None
    extra = face_bucket(num_faces) - num_faces
    if extra == 0:
        return triangle_method
    xp = jnp if isinstance(triangle_method, jax.core.Tracer) else np
    triangle_method = triangle_method if xp is jnp else np.asarray(triangle_method)
    return jnp.asarray(xp.concatenate([triangle_method, xp.zeros(extra, triangle_method.dtype)]))
