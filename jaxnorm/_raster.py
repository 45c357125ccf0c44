"""Scanline rasterization with static shapes: near-plane clipping, triangle setup, spans,
fragments and the z-buffer.

Work is proportional to the number of spans and fragments (covered pixels), never to
pixels x triangles. Variable-length lists are enumerated into static capacities with a cumsum
of counts and a scatter of segment starts (`enumerate_segments`).

Conventions (OpenGL, with row 0 at the top; see `jaxnorm._camera`): the pixel `(i, j)` centre
is `(j + 0.5, i + 0.5)`; a centre is covered when it lies inside the projected triangle, and a
centre exactly on an edge follows the top-left rule (rows `y_top <= y < y_bottom`, columns
`x_left <= x < x_right`, which is the edge-function top-left rule). Attributes are linear in
screen space (GLSL `noperspective`), as classic scanline Phong shading interpolates them.

Arrays are component-first. A primitive's corner data are stored `(channels, 3, P)`: channel,
corner, primitive.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float, Int

# Channels of the per-corner data after projection: window x, y, z, then attributes.
X, Y, Z = 0, 1, 2


def enumerate_segments(
    counts: Int[Array, " n"], capacity: int
) -> tuple[Int[Array, " capacity"], Int[Array, " capacity"], Bool[Array, " capacity"], Array]:
    """Flatten `counts[a]` items per owner `a` into `capacity` slots.

    **Arguments:**

    - `counts`: non-negative int32 counts, shape `(n,)`, `n >= 1`.
    - `capacity`: static number of slots.

    **Returns:**

    `(owner, local, valid, total)`: slot `k < total` belongs to owner `owner[k]` as its item
    number `local[k]`; `valid = k < total`; `total = sum(counts)` (may exceed `capacity`: the
    caller must report that, slots beyond `capacity` do not exist).
    """
    ends = jnp.cumsum(counts)
    starts = ends - counts
    total = ends[-1]
    # One mark at each owner's first slot; owners whose start is past the end are dropped.
    marks = jnp.zeros(capacity + 1, jnp.int32).at[jnp.minimum(starts, capacity)].add(1)
    owner = jnp.cumsum(marks[:capacity]) - 1
    owner = jnp.clip(owner, 0, counts.shape[0] - 1)
    slot = jnp.arange(capacity, dtype=jnp.int32)
    local = slot - starts[owner]
    valid = slot < total
    return owner, local, valid, total


def _safe_divide(a: Array, b: Array) -> Array:
    """`a / b` where `b != 0`, else 0, with finite gradients (double where)."""
    ok = b != 0
    return jnp.where(ok, a / jnp.where(ok, b, 1), 0)


def clip_near(
    clip: Float[Array, "4 3 F"], attributes: Float[Array, "A 3 F"]
) -> tuple[Float[Array, "4 3 P"], Float[Array, "A 3 P"], Bool[Array, " P"]]:
    """Clip triangles against the near plane `z_clip + w_clip >= 0` (Sutherland-Hodgman).

    A triangle with one corner in front of the plane becomes one triangle, with two corners a
    quad split into two triangles, winding kept. Each face `f` owns primitives `2 f` and
    `2 f + 1` (`P = 2 F`), so primitive order follows face order. New corners interpolate the
    clip coordinates and attributes linearly in clip space, as OpenGL clipping does.

    **Returns:**

    `(clip, attributes, valid)` for the `2 F` primitives; `valid` is False for empty ones.
    An unclipped triangle keeps its corners bit for bit.
    """
    distance = clip[2] + clip[3]  # (3, F)
    inside = distance >= 0
    n_inside = jnp.sum(inside, axis=0)
    # Rotate the corners so the odd one out comes first: the single inside corner (1 inside)
    # or the single outside corner (2 inside). Rotation keeps the winding.
    odd = jnp.where(n_inside == 1, inside, ~inside)
    first = jnp.argmax(odd, axis=0)
    order = (first[None, :] + jnp.arange(3)[:, None]) % 3  # (3, F)
    data = jnp.concatenate([clip, attributes], axis=0)  # (C, 3, F)
    data = jnp.take_along_axis(data, order[None], axis=1)
    distance = jnp.take_along_axis(distance, order, axis=0)
    a, b, c = data[:, 0], data[:, 1], data[:, 2]
    da, db, dc = distance[0], distance[1], distance[2]
    sab = _safe_divide(da, da - db)
    sac = _safe_divide(da, da - dc)
    ab = a + sab[None] * (b - a)
    ac = a + sac[None] * (c - a)
    one = (n_inside == 1)[None]
    two = (n_inside == 2)[None]
    first_tri = jnp.stack(
        [jnp.where(two, ab, a), jnp.where(one, ab, b), jnp.where(one, ac, c)], axis=1
    )
    second_tri = jnp.stack([ab, c, ac], axis=1)
    prims = jnp.stack([first_tri, second_tri], axis=-1)  # (C, 3, F, 2)
    prims = prims.reshape(prims.shape[:2] + (-1,))
    valid = jnp.stack([n_inside >= 1, n_inside == 2], axis=-1).reshape(-1)
    return prims[:4], prims[4:], valid


class Primitives(eqx.Module):
    """Projected triangles with corners sorted top to bottom (window `y` ascending).

    - `data`: `(C, 3, P)`; channels `X, Y, Z` (window coordinates) then the attributes.
    - `short_left`: the two short edges (top-middle, middle-bottom) are on the left.
    - `row_start`, `num_rows`: first covered pixel row and the number of rows.
    - `valid`: primitive produces pixels (not culled, clipped away, degenerate or non-finite).
    """

    data: Float[Array, "C 3 P"]
    short_left: Bool[Array, " P"]
    row_start: Int[Array, " P"]
    num_rows: Int[Array, " P"]
    valid: Bool[Array, " P"]


def setup_triangles(
    clip: Float[Array, "4 3 P"],
    attributes: Float[Array, "A 3 P"],
    valid: Bool[Array, " P"],
    width: int,
    height: int,
    cull: str,
) -> Primitives:
    """Perspective divide, viewport, culling and the covered row range of each primitive.

    **Arguments:**

    - `clip`: clip coordinates of the corners, `(4, 3, P)`; `w > 0` where `valid`.
    - `attributes`: per-corner attributes `(A, 3, P)`, interpolated linearly in screen space.
    - `valid`: primitives to rasterize.
    - `width`, `height`: image size.
    - `cull`: `"none"`, `"back"` or `"front"` (front = counter-clockwise in OpenGL window
      coordinates, `glFrontFace(GL_CCW)`).
    """
    w = clip[3]
    positive = valid[None] & (w > 0)
    inverse_w = jnp.where(positive, 1 / jnp.where(positive, w, 1), 0)
    ndc = clip[:3] * inverse_w[None]
    x = (ndc[0] + 1) * (width / 2)
    y = (1 - ndc[1]) * (height / 2)
    z = (ndc[2] + 1) / 2
    data = jnp.concatenate([jnp.stack([x, y, z]), attributes], axis=0)  # (C, 3, P)
    finite = jnp.all(jnp.isfinite(data), axis=(0, 1))
    valid = valid & jnp.all(positive, axis=0) & finite
    data = jnp.where(valid[None, None], data, 0)

    # Orientation. Window y points down, so OpenGL's counter-clockwise (front) is negative here.
    x0, x1, x2 = data[X]
    y0, y1, y2 = data[Y]
    signed_area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    if cull == "back":
        valid = valid & (signed_area < 0)
    elif cull == "front":
        valid = valid & (signed_area > 0)
    elif cull != "none":
        raise ValueError(f"Unknown cull mode {cull!r}; use 'none', 'back' or 'front'.")
    valid = valid & (signed_area != 0)

    # Sort the corners top to bottom (stable, so equal y keep their order).
    order = jnp.argsort(data[Y], axis=0, stable=True)  # (3, P)
    data = jnp.take_along_axis(data, order[None], axis=1)
    x0, x1, x2 = data[X]
    y0, y1, y2 = data[Y]
    # The middle corner is right of the long edge (top-bottom) when this cross is negative.
    short_left = (x2 - x0) * (y1 - y0) - (y2 - y0) * (x1 - x0) > 0

    # Rows whose centre y = i + 0.5 satisfies y0 <= y < y2.
    limit = height + 1.0
    top = jnp.ceil(jnp.clip(y0, -1.0, limit) - 0.5).astype(jnp.int32)
    bottom = jnp.ceil(jnp.clip(y2, -1.0, limit) - 0.5).astype(jnp.int32)  # exclusive
    row_start = jnp.maximum(top, 0)
    row_end = jnp.minimum(bottom, height)
    num_rows = jnp.where(valid, jnp.maximum(row_end - row_start, 0), 0)
    return Primitives(data, short_left, row_start, num_rows, valid)


class Spans(eqx.Module):
    """One entry per (primitive, row) pair, with the span's end data.

    - `primitive`, `row`: owner primitive and pixel row.
    - `left`, `right`: end data `(C, S)`: channels `X, Y, Z` then attributes (end normals are
      normalized by the caller).
    - `column_start`, `num_columns`: first covered column and the number of covered pixels.
    - `valid`: the slot holds a real span.
    """

    primitive: Int[Array, " S"]
    row: Int[Array, " S"]
    left: Float[Array, "C S"]
    right: Float[Array, "C S"]
    column_start: Int[Array, " S"]
    num_columns: Int[Array, " S"]
    valid: Bool[Array, " S"]


def _edge(data: Array, a: int, b: int, y: Array) -> tuple[Array, Array]:
    """Point of edge `a -> b` (corner indices) at window row height `y`: `(x, all channels)`.

    `x` is computed as `xa + (y - ya) (xb - xa) / (yb - ya)` so that an exactly representable
    crossing (a centre exactly on an edge) comes out exact and the top-left rule is decided
    without rounding; the other channels use the same screen-space-linear parameter."""
    xa, xb = data[X, a], data[X, b]
    ya, yb = data[Y, a], data[Y, b]
    height = yb - ya
    x = xa + _safe_divide((y - ya) * (xb - xa), height)
    s = _safe_divide(y - ya, height)
    point = data[:, a] + s[None] * (data[:, b] - data[:, a])
    return x, point


def make_spans(prims: Primitives, capacity: int, width: int) -> tuple[Spans, Array]:
    """Enumerate the (primitive, row) spans into `capacity` slots.

    **Returns:**

    `(spans, total)` where `total` is the number of spans the scene needs.
    """
    owner, local, valid, total = enumerate_segments(prims.num_rows, capacity)
    row = prims.row_start[owner] + local
    data = prims.data[:, :, owner]  # (C, 3, S)
    y = row.astype(data.dtype) + 0.5
    upper = y < data[Y, 1]
    x_long, long_point = _edge(data, 0, 2, y)
    x_top, top_point = _edge(data, 0, 1, y)
    x_bottom, bottom_point = _edge(data, 1, 2, y)
    x_short = jnp.where(upper, x_top, x_bottom)
    short_point = jnp.where(upper[None], top_point, bottom_point)
    short_left = prims.short_left[owner]
    left = jnp.where(short_left[None], short_point, long_point)
    right = jnp.where(short_left[None], long_point, short_point)
    x_left = jnp.where(short_left, x_short, x_long)
    x_right = jnp.where(short_left, x_long, x_short)
    left = left.at[X].set(x_left)
    right = right.at[X].set(x_right)
    # Columns whose centre x = j + 0.5 satisfies x_left <= x < x_right.
    limit = width + 1.0
    first = jnp.ceil(jnp.clip(x_left, -1.0, limit) - 0.5).astype(jnp.int32)
    last = jnp.ceil(jnp.clip(x_right, -1.0, limit) - 0.5).astype(jnp.int32)  # exclusive
    column_start = jnp.maximum(first, 0)
    column_end = jnp.minimum(last, width)
    num_columns = jnp.where(valid, jnp.maximum(column_end - column_start, 0), 0)
    spans = Spans(owner, row, left, right, column_start, num_columns, valid)
    return spans, total


class Fragments(eqx.Module):
    """One entry per covered pixel of a span (before the depth test).

    - `span`: owner span slot; `column`, `pixel = row * width + column`.
    - `local`: pixel number along its span (0 at the first covered pixel).
    - `t`: span parameter `(x - x_left) / (x_right - x_left)` at the pixel centre.
    - `valid`: the slot holds a real fragment.
    """

    span: Int[Array, " K"]
    local: Int[Array, " K"]
    column: Int[Array, " K"]
    pixel: Int[Array, " K"]
    t: Float[Array, " K"]
    valid: Bool[Array, " K"]


def make_fragments(spans: Spans, capacity: int, width: int) -> tuple[Fragments, Array]:
    """Enumerate the (span, column) fragments into `capacity` slots.

    **Returns:**

    `(fragments, total)` where `total` is the number of fragments the scene needs.
    """
    owner, local, valid, total = enumerate_segments(spans.num_columns, capacity)
    column = spans.column_start[owner] + local
    x_left = spans.left[X][owner]
    span_width = spans.right[X][owner] - x_left
    x = column.astype(x_left.dtype) + 0.5
    t = _safe_divide(x - x_left, span_width)
    pixel = jnp.where(valid, spans.row[owner] * width + column, -1)
    return Fragments(owner, local, column, pixel, t, valid), total


def resolve_depth(
    pixel: Int[Array, " K"], depth: Float[Array, " K"], valid: Bool[Array, " K"], num_pixels: int
) -> Int[Array, " num_pixels"]:
    """The z-buffer (`glDepthFunc(GL_LESS)` in submission order): for each pixel, the index
    of the visible fragment, or `K` where no fragment covers it.

    The nearest depth wins; among equal depths the earliest fragment (lowest primitive index,
    as the first-drawn triangle wins with GL_LESS) wins. No gradient flows through the choice.
    """
    capacity = pixel.shape[0]
    depth = jax.lax.stop_gradient(depth)
    target = jnp.where(valid, pixel, num_pixels)
    infinity = jnp.array(jnp.inf, depth.dtype)
    nearest = jnp.full(num_pixels + 1, infinity, depth.dtype).at[target].min(
        jnp.where(valid, depth, infinity)
    )
    index = jnp.arange(capacity, dtype=jnp.int32)
    candidate = valid & (depth == nearest[target])
    winner = jnp.full(num_pixels + 1, capacity, jnp.int32).at[target].min(
        jnp.where(candidate, index, capacity)
    )
    return winner[:num_pixels]
