"""Normals of analytic surfaces (eqs. 1-2) and of triangle meshes (eq. 3): face, vertex and
per-corner (split at creases) normals.

Mesh functions take `vertices: (V, 3) float` and `faces: (F, 3) int` (counter-clockwise seen
from outside), or a `trimesh.Trimesh` as `vertices` with `faces=None`. Vertex positions are
traced (differentiable); face indices are static connectivity (numpy on the host). What the
connectivity alone decides (faces repeating a vertex index, the corners around each vertex) is
worked out on the host; the arithmetic then runs as one compiled program per mesh shape (called
outside `jit`, op-by-op dispatch would compile every small operation separately).

**Degenerate faces** (zero area, including repeated vertex indices) have the zero face normal
and contribute nothing to any vertex or corner normal, with finite gradients. A vertex used only
by degenerate faces, or by no face, gets the zero normal; so do the corners of a degenerate face.
"""

import functools
from collections.abc import Callable
from typing import Literal

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from ._numerics import cross, dot, norm, normalize_exact, power_of_two_scale, tiny
from ._validation import as_array, as_host

Weighting = Literal["uniform", "area", "angle"]
_WEIGHTINGS = ("uniform", "area", "angle")


def surface_normal(
    V: Callable[[Array, Array], Array],
    s: Float[ArrayLike, "..."],
    t: Float[ArrayLike, "..."],
    *,
    unit: bool = True,
) -> Float[Array, "... 3"]:
    """Normal of the analytic surface `V(s, t) = [X, Y, Z](s, t)` by automatic
    differentiation: `dV/ds x dV/dt` (eq. 1), normalized by its length (eq. 2).

    **Arguments:**

    - `V`: a JAX-traceable function of two scalars returning shape `(3,)`.
    - `s`, `t`: parameters, broadcasting together to a batch shape `(...)`.
    - `unit`: normalize (default) or return the raw cross product.

    **Returns:**

    Shape `(..., 3)`, in the floating dtype of `s`, `t`. Where the surface is singular
    (`dV/ds x dV/dt = 0`) the unit normal is the zero vector (finite gradient).

    **Example:**

    ```python
    V = lambda s, t: jnp.stack([2 * s, t**2, 4 + 2 * s * t])
    jaxnorm.surface_normal(V, 2.0, 1.0)  # (-4, -8, 4) / sqrt(96)
    ```
    """
    s = jnp.asarray(s)
    t = jnp.asarray(t)
    dtype = jnp.result_type(s, t, float)
    batch = jnp.broadcast_shapes(s.shape, t.shape)
    s = jnp.broadcast_to(s, batch).astype(dtype).reshape(-1)
    t = jnp.broadcast_to(t, batch).astype(dtype).reshape(-1)

    def one(s, t):
        value = jnp.asarray(V(s, t))
        if value.shape != (3,):
            raise ValueError(
                f"The surface function must return shape (3,) for scalar s, t; got {value.shape}."
            )
        d_ds, d_dt = jax.jacfwd(lambda s, t: jnp.asarray(V(s, t)), argnums=(0, 1))(s, t)
        return cross(d_ds, d_dt)

    n = jax.vmap(one, out_axes=1)(s, t)  # (3, N)
    if unit:
        n = normalize_exact(n)
    return jnp.moveaxis(n, 0, -1).reshape(batch + (3,)).astype(dtype)


def _mesh_arrays(vertices, faces) -> tuple[Array, np.ndarray]:
    if faces is None:
        try:
            import trimesh
        except ImportError:  # pragma: no cover - trimesh is a dependency
            trimesh = None
        if trimesh is None or not isinstance(vertices, trimesh.Trimesh):
            raise ValueError(
                "`faces` is required unless `vertices` is a trimesh.Trimesh; pass "
                "(vertices (V, 3), faces (F, 3))."
            )
        vertices, faces = vertices.vertices, vertices.faces
    if hasattr(vertices, "vertices") and hasattr(vertices, "faces"):
        raise ValueError("Pass a trimesh.Trimesh alone (faces=None), not together with `faces`.")
    vertices = as_host(vertices)
    floating = jnp.issubdtype(jnp.result_type(vertices), jnp.floating)
    vertices = as_array(vertices, jnp.result_type(vertices if floating else float))
    if vertices.ndim != 2 or vertices.shape[1] != 3:
        raise ValueError(f"`vertices` must have shape (V, 3); got {vertices.shape}.")
    if isinstance(faces, jax.core.Tracer):
        raise ValueError("`faces` is static connectivity: pass a numpy array, not a traced one.")
    faces = np.asarray(faces)
    if faces.ndim != 2 or faces.shape[1] != 3 or not np.issubdtype(faces.dtype, np.integer):
        raise ValueError(
            f"`faces` must be an (F, 3) integer array; got {faces.shape} {faces.dtype}."
        )
    if faces.size and (faces.min() < 0 or faces.max() >= vertices.shape[0]):
        raise ValueError(
            f"`faces` indexes vertices 0..{vertices.shape[0] - 1}; got indices in "
            f"[{faces.min()}, {faces.max()}]."
        )
    return vertices, faces


def _repeated_index_faces(faces: np.ndarray) -> np.ndarray | None:
    """`(F,) bool`: the faces repeating a vertex index, or `None` when there are none.

    Such a face (1, 0, 1) has edges a and -a, whose cross product cancels exactly only when
    nothing contracts it into a fused multiply-add (XLA does under jit): they are known from
    the static connectivity, so their normals are zeroed outright."""
    repeated = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2])
    repeated = repeated | (faces[:, 0] == faces[:, 2])
    return repeated if repeated.any() else None


def _face_cross(vertices: Array, faces: Array, repeated: Array | None) -> Float[Array, "3 F"]:
    """Unnormalized eq. 3 normals `(v1 - v2) x (v2 - v3)`, component-first; length = 2 area
    times one power of two common to the mesh; zero for the `repeated` faces
    (`_repeated_index_faces`).

    The edges are scaled by that power of two (exact, no gradient) so that the products can
    neither overflow (a mesh at 1e19 in float32) nor underflow (at 1e-20); every use of the
    result is a direction or a ratio of areas, which the common scale leaves unchanged."""
    corners = vertices.T[:, faces]  # (3, F, 3 corners)
    v1, v2, v3 = corners[:, :, 0], corners[:, :, 1], corners[:, :, 2]
    a, b = v1 - v2, v2 - v3
    scale = _edge_scale(a, b)
    normal = cross(a * scale, b * scale)
    return normal if repeated is None else jnp.where(repeated[None], 0, normal)


def _edge_scale(*edges: Array) -> Array:
    """The power of two bringing the largest edge component of the mesh to `[1, 4)`."""
    largest = jnp.max(jnp.stack([jnp.max(jnp.abs(e), initial=0) for e in edges]))
    return power_of_two_scale(largest)[0]


def face_normals(vertices, faces=None) -> Float[Array, "F 3"]:
    """Unit face normals by eq. 3, `normalize((v1 - v2) x (v2 - v3))` (equal to
    `(v2 - v1) x (v3 - v1)`: counter-clockwise faces point outward, as in trimesh).

    **Arguments:**

    - `vertices`: `(V, 3) float`, or a `trimesh.Trimesh` (then `faces=None`).
    - `faces`: `(F, 3) int`.

    **Returns:**

    `(F, 3)` unit normals in the dtype of `vertices`; degenerate faces give the zero vector.
    """
    vertices, faces = _mesh_arrays(vertices, faces)
    return _face_normals(vertices, faces, _repeated_index_faces(faces))


@jax.jit
def _face_normals(vertices, faces, repeated):
    return normalize_exact(_face_cross(vertices, faces, repeated)).T


def _corner_angles(vertices: Array, faces: Array) -> Float[Array, "F 3"]:
    """Interior angle at each corner, `atan2(|e1 x e2|, e1.e2)`, 0 (finite gradient) where an
    edge has zero length."""
    corners = vertices.T[:, faces]  # (3, F, 3)
    # Angles do not depend on the scale: the common power of two keeps the products finite.
    corners = corners * _edge_scale(corners[:, :, 1:] - corners[:, :, :1])
    # The three corners at once, along the last axis (one set of kernels, not three: a third
    # of the compiling): corner i's edges go to corners i + 1 and i + 2.
    e1 = jnp.roll(corners, -1, axis=2) - corners
    e2 = jnp.roll(corners, -2, axis=2) - corners
    sine = norm(cross(e1, e2))
    cosine = dot(e1, e2)
    ok = (dot(e1, e1) > tiny(cosine.dtype)) & (dot(e2, e2) > tiny(cosine.dtype))
    ok = ok & (sine * sine + cosine * cosine > tiny(cosine.dtype))
    angle = jnp.arctan2(jnp.where(ok, sine, 0), jnp.where(ok, cosine, 1))
    return jnp.where(ok, angle, 0)


def _check_weighting(weighting: str) -> None:
    if weighting not in _WEIGHTINGS:
        raise ValueError(f"Unknown weighting {weighting!r}; use one of {_WEIGHTINGS}.")


def _corner_weighted_normals(vertices, faces, repeated, weighting: str) -> Float[Array, "3 F 3"]:
    """Each face's contribution to each of its corners' normals, `(3, F, 3 corners)`."""
    raw = _face_cross(vertices, faces, repeated)  # (3, F)
    unit = normalize_exact(raw)
    if weighting == "uniform":
        contribution = jnp.broadcast_to(unit[:, :, None], unit.shape + (3,))
    elif weighting == "area":
        contribution = jnp.broadcast_to(raw[:, :, None] / 2, raw.shape + (3,))
    else:
        contribution = unit[:, :, None] * _corner_angles(vertices, faces)[None]
    return contribution


def vertex_normals(vertices, faces=None, weighting: Weighting = "angle") -> Float[Array, "V 3"]:
    """Vertex normals: the normalized weighted sum of the normals of the faces meeting at each
    vertex.

    **Arguments:**

    - `vertices`: `(V, 3) float`, or a `trimesh.Trimesh` (then `faces=None`).
    - `faces`: `(F, 3) int`.
    - `weighting`: `"uniform"` (the paper's equal weights: the sum of unit face normals, as
      trimesh's `mean_vertex_normals`), `"area"` (unit normal times face area) or `"angle"`
      (unit normal times the corner angle, Thuermer & Wuethrich 1998, as trimesh's
      `Trimesh.vertex_normals`; the default).

    **Returns:**

    `(V, 3)` unit normals in the dtype of `vertices`; zero for vertices without a
    non-degenerate face.
    """
    vertices, faces = _mesh_arrays(vertices, faces)
    _check_weighting(weighting)
    return _vertex_normals(vertices, faces, _repeated_index_faces(faces), weighting)


@functools.partial(jax.jit, static_argnames="weighting")
def _vertex_normals(vertices, faces, repeated, weighting):
    contribution = _corner_weighted_normals(vertices, faces, repeated, weighting)  # (3, F, 3)
    summed = jnp.zeros((3, vertices.shape[0]), vertices.dtype)
    summed = summed.at[:, faces.reshape(-1)].add(contribution.reshape(3, -1))
    return normalize_exact(summed).T


def _vertex_corner_table(faces: np.ndarray, num_vertices: int) -> np.ndarray:
    """`(V, max_valence)` flat corner ids `3 f + i` of each vertex, padded with -1."""
    flat = faces.reshape(-1)
    order = np.argsort(flat, kind="stable")
    counts = np.bincount(flat, minlength=num_vertices)
    width = max(int(counts.max()) if counts.size else 0, 1)
    table = -np.ones((num_vertices, width), dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    sorted_vertices = flat[order]
    slots = np.arange(flat.size) - starts[sorted_vertices]
    table[sorted_vertices, slots] = order
    return table


def corner_normals(
    vertices,
    faces=None,
    crease_angle_degrees: float = 30.0,
    *,
    weighting: Weighting = "angle",
) -> Float[Array, "F 3 3"]:
    """Per-corner (split) normals: at corner `i` of face `f`, the normalized weighted sum of the
    normals of the faces `g` around that vertex whose normal is within `crease_angle_degrees`
    of face `f`'s (`n_f . n_g >= cos(crease)`), as Blender's auto-smooth / split normals and
    libigl's `per_corner_normals`. Faces on the two sides of an edge sharper than the crease
    angle keep their own normals; `crease_angle_degrees >= 180` gives `vertex_normals`, 0 gives
    flat shading (only coplanar neighbours are averaged).

    **Arguments:**

    - `vertices`: `(V, 3) float`, or a `trimesh.Trimesh` (then `faces=None`).
    - `faces`: `(F, 3) int`.
    - `crease_angle_degrees`: the crease angle (a static Python number or a traced scalar).
    - `weighting`: as for `vertex_normals`.

    **Returns:**

    `(F, 3, 3)`: `[f, i]` is the unit normal of corner `i` of face `f`, in the dtype of
    `vertices`. Corners of degenerate faces are zero. Use `split_normals` for a deduplicated
    normal buffer plus a normal index buffer.
    """
    vertices, faces = _mesh_arrays(vertices, faces)
    _check_weighting(weighting)
    table = _vertex_corner_table(faces, vertices.shape[0])  # (V, K)
    neighbours = table[faces.reshape(-1)]  # (3F, K) corner ids around each corner's vertex
    valid = neighbours >= 0
    return _corner_normals(
        vertices, faces, _repeated_index_faces(faces), np.where(valid, neighbours, 0), valid,
        crease_angle_degrees, weighting
    )


@functools.partial(jax.jit, static_argnames="weighting")
def _corner_normals(vertices, faces, repeated, neighbours, valid, crease_angle_degrees, weighting):
    """`corner_normals` of `neighbours` `(3F, K)`: the corner ids around each corner's vertex
    where `valid`, 0 elsewhere."""
    num_faces = faces.shape[0]
    contribution = _corner_weighted_normals(vertices, faces, repeated, weighting)
    contribution = contribution.reshape(3, -1)  # (3, 3F)
    unit = normalize_exact(_face_cross(vertices, faces, repeated))  # (3, F)
    own_face = jnp.repeat(jnp.arange(num_faces), 3)  # (3F,)
    cosine = dot(unit[:, own_face][:, :, None], unit[:, neighbours // 3])  # (3F, K)
    threshold = jnp.cos(jnp.deg2rad(jnp.asarray(crease_angle_degrees, vertices.dtype)))
    # A tolerance of a few ulps keeps exactly-coplanar neighbours together at crease 0.
    eps = 8 * float(jnp.finfo(vertices.dtype).eps)
    smooth = valid & (cosine >= threshold - eps)
    summed = jnp.sum(jnp.where(smooth[None], contribution[:, neighbours], 0), axis=-1)
    # A degenerate own face has the zero normal: its corners stay zero.
    own_nonzero = dot(unit, unit)[own_face] > 0.5
    summed = jnp.where(own_nonzero[None], summed, 0)
    return jnp.moveaxis(normalize_exact(summed).reshape(3, num_faces, 3), 0, -1)


def split_normals(
    vertices,
    faces=None,
    crease_angle_degrees: float = 30.0,
    *,
    weighting: Weighting = "angle",
    decimals: int = 6,
) -> tuple[np.ndarray, np.ndarray]:
    """A deduplicated normal buffer and a normal index buffer from `corner_normals`, the layout
    of OBJ `f v//vn` and of split normals in Blender. Host-side (numpy), not traceable: the
    number of distinct normals depends on the values.

    **Arguments:** as `corner_normals`, plus `decimals`: corner normals of the same vertex
    equal after rounding to this many decimals share one entry.

    **Returns:**

    `(normals, normal_index)`: `normals` `(N, 3)` float unit normals, `normal_index` `(F, 3)`
    int such that `normals[normal_index[f, i]]` is the normal of corner `i` of face `f`.
    """
    vertices, faces = _mesh_arrays(vertices, faces)
    corners = np.asarray(corner_normals(vertices, faces, crease_angle_degrees, weighting=weighting))
    flat = corners.reshape(-1, 3)
    key = np.concatenate([faces.reshape(-1, 1).astype(np.float64), np.round(flat, decimals)], 1)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return flat[first], inverse.reshape(faces.shape)
