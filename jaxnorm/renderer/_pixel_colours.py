"""Per-pixel albedo from a mesh's corner colours (`Mesh.colours`), for the shading stage.

Each visible pixel's colour is its triangle's three corner colours weighted by the
barycentric coordinates of the pixel's world position (the G-buffer's `position`, the point
the shading stage lights), so colour and lighting are evaluated at the same point.
"""

import jax.numpy as jnp
from jaxtyping import Array, Float

from .._io import Mesh
from .._numerics import dot, max_abs, power_of_two_scale, safe_divide
from ._rasterize import GBuffer


def pixel_colours(gbuffer: GBuffer, mesh: Mesh) -> Float[Array, "3 H W"]:
    """The mesh's colours interpolated at every visible pixel, channels first.

    **Arguments:**

    - `gbuffer`: what `rasterize(mesh, camera, ...)` returned.
    - `mesh`: the rasterized `Mesh`, with `colours` `(F, 3, 3)`.

    **Returns:**

    `(3, H, W)` RGB: at a covered pixel with world position `p` in triangle `(a, b, c)`, the
    corner colours weighted by the barycentric coordinates of `p` (least squares in the
    triangle's plane, clamped to `[0, 1]` and renormalized so that positions a rounding error
    outside the triangle keep a convex blend of its colours); 0 where uncovered. The edge
    vectors are scaled by a power of two (exact) before their dot products, so triangles at
    1e19 or 1e-20 get the same weights as at unit scale. Differentiable with respect to the
    colours, vertices and the G-buffer's positions.
    """
    if mesh.colours is None:
        raise ValueError("The mesh has no `colours`; give Mesh(..., colours=...).")
    covered = gbuffer.triangle >= 0
    face = jnp.where(covered, gbuffer.triangle, 0)
    corners = jnp.moveaxis(mesh.vertices[mesh.faces[face]], (-2, -1), (0, 1))  # (3, 3, H, W)
    a, b, c = corners[0], corners[1], corners[2]
    p = gbuffer.position.astype(a.dtype)
    e0, e1, ep = b - a, c - a, p - a
    scale, _ = power_of_two_scale(jnp.maximum(max_abs(e0), max_abs(e1)))
    e0, e1, ep = e0 * scale[None], e1 * scale[None], ep * scale[None]
    d00, d01, d11 = dot(e0, e0), dot(e0, e1), dot(e1, e1)
    d20, d21 = dot(ep, e0), dot(ep, e1)
    denominator = d00 * d11 - d01 * d01
    w1 = jnp.clip(safe_divide(d11 * d20 - d01 * d21, denominator), 0, 1)
    w2 = jnp.clip(safe_divide(d00 * d21 - d01 * d20, denominator), 0, 1)
    w0 = jnp.clip(1 - w1 - w2, 0, 1)
    total = w0 + w1 + w2
    # A degenerate triangle (no pixel should see one) averages its corners.
    positive = (total > 0)[None]
    weights = jnp.where(positive, jnp.stack([w0, w1, w2]) / jnp.where(positive, total, 1), 1 / 3)
    colours = jnp.moveaxis(mesh.colours.astype(a.dtype)[face], (-2, -1), (0, 1))  # (3c, rgb, H, W)
    # Three products summed explicitly: `jnp.sum(weights[:, None] * colours, axis=0)` gave
    # every channel the red one under jit on XLA's CPU backend (jax 0.10.2, images from
    # spot.obj at 128x128; eager it is right): tests/renderer/test_render_colours.py.
    rgb = weights[0][None] * colours[0] + weights[1][None] * colours[1]
    rgb = rgb + weights[2][None] * colours[2]
    return jnp.where(covered[None], rgb, 0)
