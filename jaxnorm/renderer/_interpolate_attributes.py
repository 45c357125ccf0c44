"""Attributes interpolated over the visible triangles, perspective-correctly, with their
screen-space derivatives: nvdiffrast's `interpolate` (with `rast_db`) for jaxnorm's G-buffer.

The barycentric coordinates are recomputed in JAX from the G-buffer's triangle ids and the
clip coordinates of the rasterized vertices, as diffren does, so they are differentiable with
respect to the geometry whichever rasterizer found the visible triangle. They are the
2D-homogeneous barycentrics of Olano & Greer ("Triangle scan conversion using 2D homogeneous
coordinates", HWWS 1997, sec. 3): with `c_k = (x_k, y_k, w_k)` the clip coordinates of the
triangle's corners and `p = (x_ndc, y_ndc, 1)` the pixel centre, the perspective-correct
barycentric of corner `k` is `e_k / (e_0 + e_1 + e_2)` with `e_k = (c_{k+1} x c_{k+2}) . p`:
no division by `w`, so triangles clipped by the near plane (corners with `w <= 0`) interpolate
as OpenGL's clipped pieces do. The derivatives with respect to the window coordinates are the
analytic derivatives of that ratio (each `e_k` is linear in `p`).
"""

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float, Int

from .._numerics import safe_divide
from ._rasterize import GBuffer

# Corner k's edge function is the cross product of the other two corners, in this order.
_OTHERS = ((1, 2), (2, 0), (0, 1))


class PixelAttributes(eqx.Module):
    """What `interpolate_attributes` returns.

    - `value`: `(C, H, W)` the attributes at every pixel centre, 0 where uncovered.
    - `dx`, `dy`: `(C, H, W)` their derivatives with respect to the window coordinates `x`
      (to the right, one pixel = 1) and `y` (downwards, along the rows), 0 where uncovered;
      `None` unless `derivatives=True` was asked for.
    """

    value: Float[Array, "C H W"]
    dx: Float[Array, "C H W"] | None
    dy: Float[Array, "C H W"] | None

    @property
    def derivatives(self) -> Float[Array, "2 C H W"]:
        """`(2, C, H, W)`: `dx` and `dy` stacked, the `uv_derivatives` that
        `jaxnorm.sample_texture` takes."""
        if self.dx is None or self.dy is None:
            raise ValueError(
                "These attributes were interpolated without derivatives; call "
                "interpolate_attributes(..., derivatives=True)."
            )
        return jnp.stack([self.dx, self.dy])


def pixel_barycentrics(
    gbuffer: GBuffer, faces: Int[Array, "F 3"], *, derivatives: bool = False
) -> tuple[Float[Array, "3 H W"], Float[Array, "3 H W"] | None, Float[Array, "3 H W"] | None]:
    """Perspective-correct barycentric coordinates of every pixel centre in its visible
    triangle, and on request their window-space derivatives `(d/dx, d/dy)`.

    **Arguments:** as `interpolate_attributes`.

    **Returns:**

    `(weights, d_dx, d_dy)`, each `(3, H, W)` (corner first), 0 where uncovered; the two
    derivatives `None` without `derivatives`. Inside a triangle the weights sum to 1; a
    degenerate triangle (whose edge functions sum to 0, which covers no pixel) gets 0.
    """
    triangle = gbuffer.triangle
    height, width = triangle.shape
    covered = triangle >= 0
    face = jnp.where(covered, triangle, 0)
    clip = gbuffer.clip
    dtype = clip.dtype
    corners = faces[face]  # (H, W, 3)
    x, y, w = (jnp.moveaxis(clip[k][corners], -1, 0) for k in (0, 1, 3))  # (3, H, W) each
    # The pixel centre (j + 0.5, i + 0.5) in normalized device coordinates (jaxnorm.viewport
    # inverted: x = (x_ndc + 1) W / 2, y = (1 - y_ndc) H / 2).
    px = (2 * (jnp.arange(width, dtype=dtype) + 0.5) / width - 1)[None, :]
    py = (1 - 2 * (jnp.arange(height, dtype=dtype) + 0.5) / height)[:, None]
    kx, ky, kw = [], [], []
    for a, b in _OTHERS:
        kx.append(y[a] * w[b] - w[a] * y[b])
        ky.append(w[a] * x[b] - x[a] * w[b])
        kw.append(x[a] * y[b] - y[a] * x[b])
    e = [kx[k] * px + ky[k] * py + kw[k] for k in range(3)]
    total = e[0] + e[1] + e[2]
    weights = jnp.stack([jnp.where(covered, safe_divide(e[k], total), 0) for k in range(3)])
    if not derivatives:
        return weights, None, None
    # d(e_k / s)/dp = (k_k s - e_k sum_j k_j) / s^2; window x = (x_ndc + 1) W / 2 and
    # y = (1 - y_ndc) H / 2, so d/dx = (2 / W) d/dx_ndc and d/dy = -(2 / H) d/dy_ndc.
    squared = total * total
    sum_x, sum_y = kx[0] + kx[1] + kx[2], ky[0] + ky[1] + ky[2]

    def derivative(kk, total_k, factor):
        return jnp.stack(
            [
                jnp.where(covered, factor * safe_divide(kk[k] * total - e[k] * total_k, squared), 0)
                for k in range(3)
            ]
        )

    return weights, derivative(kx, sum_x, 2 / width), derivative(ky, sum_y, -2 / height)


def _weighted(weights: Float[Array, "3 H W"], corner_values: Float[Array, "H W 3 C"]):
    """`sum_k weights[k] corner_values[..., k, :]`, channels first `(C, H, W)`; the three
    products summed explicitly (see jaxnorm/renderer/_pixel_colours.py for why not `jnp.sum`
    over a broadcast)."""
    values = jnp.moveaxis(corner_values, (-2, -1), (0, 1))  # (3, C, H, W)
    out = weights[0][None] * values[0] + weights[1][None] * values[1]
    return out + weights[2][None] * values[2]


def interpolate_attributes(
    attributes: Float[Array, "V C"] | Float[Array, "F 3 C"],
    gbuffer: GBuffer,
    faces: Int[Array, "F 3"],
    *,
    derivatives: bool = False,
) -> PixelAttributes:
    """Per-vertex or per-corner attributes interpolated perspective-correctly at every pixel
    (nvdiffrast's `interpolate`), with their screen-space derivatives on request (its
    `rast_db`).

    **Arguments:**

    - `attributes`: per vertex `(V, C)` (indexed by `faces`) or per face corner `(F, 3, C)`
      (for example `Mesh.uvs`, `Mesh.colours`, `Mesh.normals`).
    - `gbuffer`: a G-buffer of the mesh (`jaxnorm.rasterize`): its `triangle` ids `(H, W)`
      and `clip` `(4, V')` clip coordinates (the mesh's vertices first).
    - `faces`: `(F, 3)` int vertex indices of the rasterized mesh (`mesh.faces`).
    - `derivatives`: static; also return `d/dx` and `d/dy` in window units (pixels; `y`
      grows downwards with the row index). They are analytic, the derivatives of the
      perspective-correct interpolant at the pixel centre, not differences between pixels;
      like every per-triangle derivative they jump across the edges between triangles.

    **Returns:**

    A `PixelAttributes`: `value` `(C, H, W)` and, with `derivatives`, `dx`, `dy`
    `(C, H, W)`; 0 where no triangle covers the pixel. At a pixel centre of triangle
    `(a, b, c)` the value is `sum_k b_k A_k` with the perspective-correct barycentrics `b_k`
    (what OpenGL gives a `smooth` varying at the same point).

    **Gradients** flow to `attributes` and, through the clip coordinates, to the vertex
    positions and the camera (the coverage, which triangle is visible, has none). Every
    division is guarded, so gradients are finite everywhere, degenerate and uncovered
    pixels included.

    **Example:**

    ```python
    gbuffer = jaxnorm.rasterize(mesh, camera, capacities)
    uv = jaxnorm.interpolate_attributes(mesh.uvs, gbuffer, mesh.faces, derivatives=True)
    colour = jaxnorm.sample_texture(texture, uv.value, uv.derivatives)  # (C, H, W)
    ```
    """
    attributes = jnp.asarray(attributes)
    faces = jnp.asarray(faces)
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise ValueError(f"`faces` must have shape (F, 3); got {faces.shape}.")
    if attributes.ndim == 3 and attributes.shape[1] == 3:
        per_corner = True
    elif attributes.ndim == 2:
        per_corner = False
    else:
        raise ValueError(
            f"`attributes` must be per vertex (V, C) or per face corner (F, 3, C); got shape "
            f"{attributes.shape}."
        )
    if not jnp.issubdtype(attributes.dtype, jnp.floating):
        attributes = attributes.astype(gbuffer.clip.dtype)
    weights, d_dx, d_dy = pixel_barycentrics(gbuffer, faces, derivatives=derivatives)
    covered = gbuffer.triangle >= 0
    face = jnp.where(covered, gbuffer.triangle, 0)
    corner_values = attributes[face] if per_corner else attributes[faces[face]]  # (H, W, 3, C)
    dtype = jnp.result_type(attributes.dtype, weights.dtype)
    corner_values = corner_values.astype(dtype)

    def blend(w):
        return None if w is None else _weighted(w.astype(dtype), corner_values)

    return PixelAttributes(blend(weights), blend(d_dx), blend(d_dy))
