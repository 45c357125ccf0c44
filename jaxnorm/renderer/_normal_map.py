"""Tangent-space normal maps: per-corner tangent frames from the texture coordinates
(after MikkTSpace), and the perturbed normal at each pixel, normalized by one of the paper's
methods.

**Tangents** (Mikkelsen, "Simulation of wrinkled surfaces revisited", 2008, sec. 2-4, the
MikkTSpace convention most bakers use): each face's tangent and bitangent are the
derivatives of position with respect to `u` and `v` (Lengyel 2001:
`T = (e1 dv2 - e2 dv1) / d`, `B = (e2 du1 - e1 du2) / d`, `d = du1 dv2 - du2 dv1`); at each
corner the face tangent is projected onto the plane of the corner's normal (Gram-Schmidt),
normalized and weighted by the corner's angle; corners sharing a vertex and the sign of
`d` (the handedness, MikkTSpace's `bOrient`) accumulate into one tangent, projected once
more onto each corner's normal and normalized. The bitangent is not stored: it is
`sign * cross(N, T)` at the pixel, from the interpolated normal and tangent, as MikkTSpace's
pixel shader forms it. Unlike MikkTSpace, corners are grouped by vertex index rather than by
equal position, normal and texture coordinate: meshes whose vertices are split where their
attributes differ (as OBJ files loaded by trimesh and every glTF file are) get the same
groups; a vertex shared by two UV charts averages the two charts' tangents.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from .._io import Mesh
from .._methods.base import AbstractNormalizer
from .._methods.factor import AbstractFactor
from .._methods.normalizers import Exact
from .._numerics import cross, dot, norm, normalize_exact, safe_divide, tiny
from ._texture import Texture, sample_texture


def _corner_angles(corners: Float[Array, "3 F 3"]) -> Float[Array, "F 3"]:
    """Interior angle at each corner `(F, 3)` of triangles `corners` (component, face,
    corner), 0 for a degenerate corner, with finite gradients."""
    angles = []
    for k in range(3):
        a = corners[..., (k + 1) % 3] - corners[..., k]
        b = corners[..., (k + 2) % 3] - corners[..., k]
        sine, cosine = norm(cross(a, b)), dot(a, b)
        ok = (sine != 0) | (cosine != 0)
        angles.append(jnp.where(ok, jnp.arctan2(sine, jnp.where(ok, cosine, 1)), 0))
    return jnp.stack(angles, axis=-1)


def corner_tangents(mesh: Mesh) -> Float[Array, "F 3 4"]:
    """MikkTSpace-style tangent frames at every face corner, from the mesh's texture
    coordinates (see the module docstring for the construction).

    **Arguments:** `mesh`: a `jaxnorm.Mesh` with `uvs`.

    **Returns:**

    `(F, 3, 4)`: per corner the unit tangent `(x, y, z)` (orthogonal to the corner's
    normal, along increasing `u`) and the handedness `w = +-1`; the bitangent (along
    increasing `v`) is `w cross(N, T)`. A vertex whose faces all have degenerate texture
    coordinates (zero UV area) gets the zero tangent: a normal map then leaves its normal
    unperturbed. Differentiable with respect to the vertices, normals and UVs, finite
    everywhere (the groups are fixed by the face indices and the sign of each face's UV
    area, which have no gradient).
    """
    if mesh.uvs is None:
        raise ValueError("Tangents need texture coordinates; give Mesh(..., uvs=...).")
    # The faces that have texture coordinates (the renderer pads faces, not `uvs`).
    num_faces = mesh.uvs.shape[0]
    faces = mesh.faces[:num_faces]
    num_vertices = mesh.vertices.shape[0]
    corners = jnp.moveaxis(mesh.vertices[faces], -1, 0)  # (3, F, 3 corners)
    uv = mesh.uvs.astype(corners.dtype)
    e1, e2 = corners[..., 1] - corners[..., 0], corners[..., 2] - corners[..., 0]
    du1, dv1 = uv[:, 1, 0] - uv[:, 0, 0], uv[:, 1, 1] - uv[:, 0, 1]
    du2, dv2 = uv[:, 2, 0] - uv[:, 0, 0], uv[:, 2, 1] - uv[:, 0, 1]
    area = du1 * dv2 - du2 * dv1
    face_tangent = safe_divide(e1 * dv2[None] - e2 * dv1[None], area[None])  # (3, F)
    sign = jnp.where(jax.lax.stop_gradient(area) < 0, -1.0, 1.0).astype(corners.dtype)
    normals = mesh.normals[:num_faces].astype(corners.dtype)
    normals = normalize_exact(jnp.moveaxis(normals, -1, 0))
    # (3, F, 3 corners): the face tangent in each corner's tangent plane, unit, by angle.
    projected = face_tangent[..., None] - normals * dot(normals, face_tangent[..., None])[None]
    weighted = normalize_exact(projected) * _corner_angles(corners)[None]
    group = 2 * faces + (sign[:, None] > 0).astype(jnp.int32)  # (F, 3): vertex, handedness
    total = jnp.stack(
        [jax.ops.segment_sum(weighted[c].ravel(), group.ravel(), 2 * num_vertices)
         for c in range(3)]
    )  # (3, 2V)
    tangent = total[:, group]  # (3, F, 3)
    tangent = normalize_exact(tangent - normals * dot(normals, tangent)[None])
    w = jnp.broadcast_to(sign[:, None], faces.shape)
    return jnp.concatenate([jnp.moveaxis(tangent, 0, -1), w[..., None]], axis=-1)


def normalize_with(
    method: AbstractNormalizer | AbstractFactor, v: Float[Array, "3 ..."]
) -> Float[Array, "3 ..."]:
    """`v` made unit by `method`: a per-vector normalizer (`Exact()`, `Newton()`,
    `Taylor()`) is applied as it is; a factor of `1/sqrt(2 + z)` (`ExactFactor()`, a fitted
    `PolynomialFactor` such as `EQ9`) gives `2 v f(4 v.v - 2)`, since
    `|2 v|^2 = 2 + z` with `z = 4 v.v - 2` (in eqs. 8-9's fitted domain `[sqrt 2, 2]` for
    `v.v` in `[0.85, 1]`)."""
    if isinstance(method, AbstractNormalizer):
        return method(v)
    return 2 * v * method(4 * dot(v, v) - 2)[None]


class NormalMap(eqx.Module):
    """A tangent-space normal map: the texture holds unit normals `n` encoded as
    `(n + 1) / 2` in `[0, 1]^3` (x along the tangent, y along the bitangent, z along the
    surface normal: the OpenGL / MikkTSpace "Y+" convention).

    **Arguments:**

    - `texture`: a `jaxnorm.Texture` with 3 channels (its filter and boundary are used).
    - `normalizer`: how the perturbed normal `x T + y B + z N` is made unit at each
      pixel: one of the paper's per-vector normalizers, `jaxnorm.Exact()` (default),
      `jaxnorm.Newton()`, `jaxnorm.Taylor()`, or a factor of `1/sqrt(2 + z)` such as
      `jaxnorm.EQ9` or `jaxnorm.ExactFactor()` (see `normalize_with`). The approximate ones
      leave the length error the paper discusses: it shows in the shading.

    **Zero-length texels** (an encoded `(0.5, 0.5, 0.5)`, or a filter blending opposite
    normals to nothing) decode to the zero vector; such pixels keep the unperturbed surface
    normal `(0, 0, 1)` in tangent space, not a black or NaN pixel.

    **Example:**

    ```python
    bumps = jaxnorm.NormalMap(jaxnorm.Texture(encoded, jaxnorm.Trilinear()), jaxnorm.Newton())
    material = jaxnorm.Material(normal_map=bumps)
    ```
    """

    texture: Texture
    normalizer: AbstractNormalizer | AbstractFactor

    def __init__(self, texture: Texture, normalizer: AbstractNormalizer | AbstractFactor = Exact()):
        if not isinstance(texture, Texture) or texture.texels.shape[-1] != 3:
            raise ValueError(
                "NormalMap `texture` must be a jaxnorm.Texture with 3 channels (the encoded "
                f"x, y, z); got {type(texture).__name__}"
                + (f" with {texture.texels.shape[-1]}" if isinstance(texture, Texture) else "")
                + "."
            )
        if not isinstance(normalizer, AbstractNormalizer | AbstractFactor):
            raise ValueError(
                "NormalMap `normalizer` must be a per-vector normalizer (jaxnorm.Exact(), "
                "jaxnorm.Newton(), jaxnorm.Taylor()) or a factor such as jaxnorm.EQ9; got "
                f"{normalizer!r}."
            )
        self.texture = texture
        self.normalizer = normalizer


def tangent_space_normals(texels: Float[Array, "3 ..."]) -> Float[Array, "3 ..."]:
    """Decode sampled normal-map values `(3, *batch)` in `[0, 1]` to tangent-space vectors
    `2 c - 1`; where that is (numerically) the zero vector, `(0, 0, 1)` (unperturbed)."""
    m = 2 * texels - 1
    zero = dot(m, m) < tiny(m.dtype)
    up = jnp.zeros_like(m).at[2].set(1)
    return jnp.where(zero[None], up, m)


def perturbed_normals(
    normal_map: NormalMap,
    normal: Float[Array, "3 ..."],
    tangent: Float[Array, "4 ..."],
    uv: Float[Array, "2 ..."],
    uv_derivatives: Float[Array, "2 2 ..."] | None = None,
) -> Float[Array, "3 ..."]:
    """The normal-mapped shading normal at each point.

    **Arguments:**

    - `normal_map`: a `NormalMap`.
    - `normal`: `(3, *batch)` interpolated surface normals (for the renderer, the paper's
      span method's normals).
    - `tangent`: `(4, *batch)` interpolated `corner_tangents` (xyz, handedness).
    - `uv`, `uv_derivatives`: the texture coordinates and their derivatives, as
      `sample_texture` takes them.

    **Returns:**

    `(3, *batch)`: `normalizer(x T + y B + z N)` with `(x, y, z)` the decoded map value,
    `T` the interpolated tangent, `B = sign(w) cross(N, T)` (MikkTSpace's pixel-shader
    bitangent) and `N = normal`; unnormalized interpolants, as MikkTSpace prescribes for
    matching a baker. Zero where `normal` is zero (uncovered pixels).
    """
    m = tangent_space_normals(sample_texture(normal_map.texture, uv, uv_derivatives))
    t = tangent[:3].astype(normal.dtype)
    w = jnp.where(tangent[3] < 0, -1, 1).astype(normal.dtype)
    b = w[None] * cross(normal, t)
    v = m[0][None] * t + m[1][None] * b + m[2][None] * normal
    return normalize_with(normal_map.normalizer, v)
