"""What the shading stage reads at each pixel besides position and lights: the shading
normal (normal-mapped where the material has a normal map), the albedo (the mesh's colours,
an albedo map), the specular colour and the exponent (their maps). `render` calls
`surface_inputs` once between the normal stage and `shade`; a user composing the primitives
can call it, or its parts (`interpolate_attributes`, `sample_texture`, `corner_tangents`,
`perturbed_normals`), directly.
"""

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float, Int

from .._io import Mesh
from .._numerics import normalize_exact
from ._interpolate_attributes import interpolate_attributes
from ._normal_map import NormalMap, corner_tangents, perturbed_normals
from ._pixel_colours import pixel_colours
from ._rasterize import GBuffer
from ._shade import AbstractShadingModel, Light, Material, shade
from ._texture import sample_texture


class SurfaceInputs(eqx.Module):
    """The per-pixel inputs of `shade` (channels first), what `surface_inputs` returns.

    - `normal`: `(3, H, W)` the shading normal.
    - `albedo`: `(3, H, W)` the diffuse colour, or `None` for `Material.albedo`.
    - `specular`: `(3, H, W)` the specular colour, or `None` for white.
    - `shininess`: `(H, W)` the exponent, or `None` for `Material.shininess`.
    """

    normal: Float[Array, "3 H W"]
    albedo: Float[Array, "3 H W"] | None
    specular: Float[Array, "3 H W"] | None
    shininess: Float[Array, "H W"] | None


def _rgb(values: Float[Array, "C H W"]) -> Float[Array, "3 H W"]:
    return jnp.broadcast_to(values, (3,) + values.shape[1:]) if values.shape[0] == 1 else values


def surface_inputs(
    gbuffer: GBuffer,
    mesh: Mesh,
    material: Material,
    normal: Float[Array, "3 H W"],
    dtype,
) -> SurfaceInputs:
    """The shading inputs at every pixel, from the G-buffer, the mesh and the material.

    **Arguments:**

    - `gbuffer`: the mesh's G-buffer (`jaxnorm.rasterize`).
    - `mesh`: the rasterized `Mesh` (with `uvs` when the material has maps).
    - `material`: a `jaxnorm.Material`.
    - `normal`: `(3, H, W)` the normal stage's output (`jaxnorm.pixel_normals`).
    - `dtype`: the image's floating dtype.

    **Returns:**

    A `SurfaceInputs`. Without maps: `normal` as given, the albedo the mesh's `colours`
    interpolated (`None` without them), no specular colour or exponent: exactly the
    untextured shading. With maps, the texture coordinates are interpolated
    perspective-correctly (with their derivatives when a map filters `Trilinear()`), each
    map sampled, and the normal map applied (`perturbed_normals` with `corner_tangents`).
    Uncovered pixels get 0 (the renderer masks them).

    **Errors:** `ValueError` if the material has maps and the mesh no `uvs`.
    """
    albedo = None if mesh.colours is None else pixel_colours(gbuffer, mesh).astype(dtype)
    if all(m is None for m in material.maps):
        return SurfaceInputs(normal, albedo, None, None)
    if mesh.uvs is None:
        raise ValueError(
            "The material has texture maps but the mesh has no texture coordinates; give "
            "Mesh(..., uvs=...) or a Material without maps."
        )
    textures = [
        m.texture if isinstance(m, NormalMap) else m for m in material.maps if m is not None
    ]
    derivatives = any(t.filter.needs_derivatives for t in textures)
    uv = interpolate_attributes(mesh.uvs, gbuffer, mesh.faces, derivatives=derivatives)
    uv_derivatives = uv.derivatives if derivatives else None
    covered = gbuffer.coverage[None]

    def sample(texture):
        return jnp.where(covered, sample_texture(texture, uv.value, uv_derivatives), 0).astype(
            dtype
        )

    specular = shininess = None
    if material.albedo_map is not None:
        mapped = material.albedo.astype(dtype)[:, None, None] * _rgb(sample(material.albedo_map))
        albedo = mapped if albedo is None else albedo * mapped
    if material.specular_map is not None:
        specular = _rgb(sample(material.specular_map))
    if material.shininess_map is not None:
        shininess = material.shininess.astype(dtype) * sample(material.shininess_map)[0]
    if material.normal_map is not None:
        tangent = interpolate_attributes(corner_tangents(mesh), gbuffer, mesh.faces).value
        mapped = perturbed_normals(
            material.normal_map, normal, tangent.astype(dtype), uv.value, uv_derivatives
        )
        normal = jnp.where(covered, mapped, 0).astype(dtype)
    return SurfaceInputs(normal, albedo, specular, shininess)


def corner_colours(
    mesh: Mesh,
    eye: Float[Array, "3"],
    lights: Light | tuple[Light, ...],
    material: Material,
    model: AbstractShadingModel | None = None,
    dtype=None,
    *,
    corners: tuple[Int[Array, " N"], Int[Array, " N"]] | None = None,
) -> Float[Array, "3 F 3"] | Float[Array, "3 N"]:
    """The shaded colour at face corners: `shade` at the corner's vertex with its own normal
    (normalized) and colour (the mesh's `colours`, else `material.albedo`), without the
    material's maps.

    What `antialias` gives a part narrower than the pixel spacing that no pixel centre
    shows (a tapering horn, a thin wire), interpolated along the edge it crosses: Gouraud
    shading, exact for a flat colour and within the shading's variation over one face
    otherwise. Differentiable with respect to the vertices, normals, colours, lights and
    material.

    **Returns:** `(3, F, 3)` (rgb, face, corner) for every corner, or with `corners =
    (face, corner)` index arrays `(N,)`, `(3, N)` for those corners only."""
    dtype = mesh.vertices.dtype if dtype is None else dtype
    if corners is None:
        vertex, normal, albedo = mesh.vertices[mesh.faces], mesh.normals, mesh.colours
    else:
        face, corner = corners
        vertex = mesh.vertices[mesh.faces[face, corner]]
        normal = mesh.normals[face, corner]
        albedo = None if mesh.colours is None else mesh.colours[face, corner]
    position = jnp.moveaxis(vertex, -1, 0).astype(dtype)
    normal = normalize_exact(jnp.moveaxis(normal, -1, 0).astype(dtype))
    albedo = None if albedo is None else jnp.moveaxis(albedo, -1, 0).astype(dtype)
    return shade(normal, position, jnp.asarray(eye, dtype), lights, material, model,
                 albedo=albedo).astype(dtype)
