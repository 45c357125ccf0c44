"""Coarse static sizes, so that a new scene of a similar size reuses a compiled program.

XLA compiles one program per combination of static sizes: the mesh's face and vertex counts
(array shapes) and the work-list capacities. Rounding each up to a coarse bucket makes the
programs of one bucket shared by every scene that falls in it, at the price of the padding's
work. The buckets are coarse (`coarse_up`): 1k-100k faces fall in four face buckets,
so rendering meshes of that range compiles at most four forward programs, if every other
static size is a function of the face bucket and the image size for such scenes:

- faces: `2048 x 4^k`;
- vertices: the face bucket, or `4^j` times it for meshes with more vertices than that (a
  closed mesh has about half as many vertices as faces, a triangle soup three times);
- spans: `4096 x 2^j`: the spans a mesh needs grow more slowly than its faces (about
  `F + H sqrt(F)` for `F` faces seen whole in `H` rows), so the meshes of one face bucket
  mostly fall in one span bucket of a finer ladder (powers of four doubled the warm frame
  of 8832- and 20480-face meshes at 512²: 262144 spans where they need 77k-107k);
- fragments: `(3/2) 4^j` times the pixel count, at least 1024: a closed mesh framed in the
  image, seen without culling, covers a third to three quarters of it twice, between about
  0.4 and 1.5 fragments per pixel: one bucket;
- silhouette crossings: `256 x 4^j` (cheap each);
- the longest span (recurrent methods only) keeps a finer ladder, `round_up`.

Meshes are padded with degenerate faces that cover nothing. What the padding costs a warm
frame is measured by `experiments/bench_first_frame.py --meshes` (the README's first-frame
section).
"""

import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Int

from .._io import Mesh

# The smallest buckets (and the units of the ladders): smaller scenes share them.
_MIN_FACES = 2048
_MIN_SPANS = 4096
_MIN_FRAGMENTS = 1024
_MIN_CROSSINGS = 256


def round_up(n: int, minimum: int) -> int:
    """`n` (at least `minimum`, a power of two) rounded up on a ladder of four steps per
    octave: `4, 5, 6, 7 x 2^k` (by at most 25 %)."""
    n = max(int(n), minimum)
    step = 1 << max(n.bit_length() - 3, 0)
    return -(-n // step) * step


def coarse_up(n: int, unit: int, factor: int = 4) -> int:
    """The smallest `unit x factor^k` (`k >= 0`) at least `n`: a coarse bucket (padding by up
    to `factor` times, so that many sizes share it)."""
    bucket = max(int(unit), 1)
    while bucket < n:
        bucket *= factor
    return bucket


def face_bucket(num_faces: int) -> int:
    """The padded face count of a mesh of `num_faces` faces (0 stays 0)."""
    return coarse_up(num_faces, _MIN_FACES) if num_faces else 0


def vertex_bucket(num_vertices: int, num_faces: int) -> int:
    """The padded vertex count of a mesh of `num_vertices` vertices and `num_faces` faces: the
    face bucket or `4^j` times it (so that meshes of one face bucket share it)."""
    return coarse_up(num_vertices, max(face_bucket(num_faces), _MIN_FACES))


def span_bucket(num_spans: int) -> int:
    """The span capacity for a scene needing `num_spans` spans: `4096 x 2^j`."""
    return coarse_up(num_spans, _MIN_SPANS, 2)


def fragment_bucket(num_fragments: int, num_pixels: int) -> int:
    """The fragment capacity for a scene needing `num_fragments` fragments in an image of
    `num_pixels` pixels: `(3/2) 4^j num_pixels` (`j` of either sign), at least 1024."""
    unit = 3 * num_pixels // 2
    while unit // 4 >= max(num_fragments, _MIN_FRAGMENTS):
        unit //= 4
    return coarse_up(num_fragments, max(unit, _MIN_FRAGMENTS))


def crossing_bucket(num_crossings: int) -> int:
    """The capacity for `num_crossings` silhouette crossings (`SilhouetteWalk`'s work list)."""
    return coarse_up(num_crossings, _MIN_CROSSINGS)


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
    extra_vertices = vertex_bucket(vertices, faces) - vertices if faces else 0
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
        array if k in traced else jax.device_put(_pad(np, np.asarray(array), *rows))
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
