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
corner, primitive. Rows of a stacked array are read with `unstack` (a split) rather than by
indexing: the transpose of an indexed row is a pad to the whole array, so the backward pass
of the `C` rows of a `(C, N)` table would move `C^2 N` numbers; a split transposes to one
concatenate.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float, Int

from .._camera import clip_to_window
from .._numerics import safe_divide
from .._xla_cpu import gather, materialize, running_sum, unstack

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
    ends = running_sum(counts)
    starts = ends - counts
    total = ends[-1]
    # One mark at each owner's first slot; owners whose start is past the end are dropped.
    marks = jnp.zeros(capacity + 1, jnp.int32).at[jnp.minimum(starts, capacity)].add(1)
    owner = running_sum(marks[:capacity]) - 1
    owner = jnp.clip(owner, 0, counts.shape[0] - 1)
    slot = jnp.arange(capacity, dtype=jnp.int32)
    local = slot - starts[owner]
    valid = slot < total
    return owner, local, valid, total


def enumerate_sparse_segments(
    counts: Int[Array, " n"], capacity: int
) -> tuple[Int[Array, " capacity"], Int[Array, " capacity"], Bool[Array, " capacity"], Array]:
    """`enumerate_segments` for counts that are mostly zero (the silhouette edges among all
    face edges, the flagged pixel pairs among all pairs): the same `(owner, local, valid,
    total)`, found by a binary search of each slot in the running count, so the work follows
    `capacity` rather than `n` (one mark per owner, as `enumerate_segments` scatters, would
    cost more than the rest of the antialiasing stage)."""
    ends = running_sum(counts)
    slot = jnp.arange(capacity, dtype=jnp.int32)
    owner = jnp.minimum(jnp.searchsorted(ends, slot, side="right"), counts.shape[0] - 1)
    owner = owner.astype(jnp.int32)
    local = slot - (ends[owner] - counts[owner])
    return owner, local, slot < ends[-1], ends[-1]


def _cut(a: Array, b: Array, s: Array, start: int, stop: int | None) -> Array:
    """Channels `start:stop` of `a + s (b - a)`."""
    return a[start:stop] + s[None] * (b[start:stop] - a[start:stop])


def _window_parameter(a: Array, b: Array, s: Array) -> Array:
    """The window-space parameter of the clip-space point `a + s (b - a)` on the projected
    edge, `s w_b / ((1 - s) w_a + s w_b)`, so that clipping keeps `noperspective` attributes
    linear in window space (the value at the new corner is the one the unclipped triangle
    has there). Where an end has `w <= 0` the projected edge does not exist and `s` is used."""
    wa, wb = a[3], b[3]
    w = wa + s * (wb - wa)
    projectable = (wa > 0) & (wb > 0) & (w > 0)
    return jnp.where(projectable, safe_divide(s * wb, jnp.where(projectable, w, 1)), s)


def clip_near(
    clip: Float[Array, "4 3 F"], attributes: Float[Array, "A 3 F"]
) -> tuple[Float[Array, "4 3 P"], Float[Array, "A 3 P"], Bool[Array, " P"]]:
    """Clip triangles against the near plane `z_clip + w_clip >= 0` (Sutherland-Hodgman).

    A triangle with one corner in front of the plane becomes one triangle, with two corners a
    quad split into two triangles, winding kept. Each face `f` owns primitives `2 f` and
    `2 f + 1` (`P = 2 F`), so primitive order follows face order. New corners interpolate the
    clip coordinates linearly in clip space and the attributes (all `noperspective`) linearly
    in window space (see `_window_parameter`).

    **Returns:**

    `(clip, attributes, valid)` for the `2 F` primitives; `valid` is False for empty ones.
    An unclipped triangle keeps its corners bit for bit.
    """
    distance = clip[2] + clip[3]  # (3, F)
    inside = distance >= 0
    n_inside = jnp.sum(inside, axis=0)
    # Rotate the corners so the odd one out comes first: the single inside corner (1 inside)
    # or the single outside corner (2 inside). Rotation keeps the winding.
    odd = jnp.where((n_inside == 1)[None], inside, ~inside)
    data = jnp.concatenate([clip, attributes, distance[None]], axis=0)  # (C + 1, 3, F)
    corners = unstack(data, axis=1)
    by_one = odd[1][None]
    by_two = (odd[2] & ~odd[1] & ~odd[0])[None]

    def rotated(k):
        return jnp.where(
            by_one, corners[(k + 1) % 3], jnp.where(by_two, corners[(k + 2) % 3], corners[k])
        )

    a, b, c = rotated(0), rotated(1), rotated(2)
    da, db, dc = a[-1], b[-1], c[-1]
    a, b, c = a[:-1], b[:-1], c[:-1]
    sab = safe_divide(da, da - db)
    sac = safe_divide(da, da - dc)
    ab = jnp.concatenate([_cut(a, b, sab, 0, 4), _cut(a, b, _window_parameter(a, b, sab), 4, None)])
    ac = jnp.concatenate([_cut(a, c, sac, 0, 4), _cut(a, c, _window_parameter(a, c, sac), 4, None)])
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
    """Projected triangles, each split at its middle corner into two halves (upper: rows above
    the middle corner, lower: the others), as a scanline rasterizer walks them.

    Half `q = 2 p + h` of primitive `p` (`h = 0` upper, `1` lower):

    - `edges`: `(4 C, 2P)`: the left edge's start and end corners, then the right edge's,
      each with channels `X, Y, Z` (window coordinates) then the attributes.
    - `row_start`, `num_rows`: `(2P,)` first covered pixel row and the number of rows.
    - `valid`: `(P,)` the primitive produces pixels (not culled, clipped away, degenerate or
      non-finite).
    - `corners`: `(C, 3, P)` the primitive's corners sorted top to bottom (window `y`), the
      same channels; `short_left`: `(P,)` the short edges (corner 0 -> 1 for the upper half,
      1 -> 2 for the lower) are on the left, the long edge 0 -> 2 on the right. What
      `edges` is made of, a third the size; `order`: `(3, P)` int8, which corner of the
      primitive (0, 1, 2 as given) each sorted corner is. `None` for halves given by their
      edges alone (the native pass's reference).
    """

    edges: Float[Array, "4C Q"]
    row_start: Int[Array, " Q"]
    num_rows: Int[Array, " Q"]
    valid: Bool[Array, " P"]
    corners: Float[Array, "C 3 P"] | None = None
    short_left: Bool[Array, " P"] | None = None
    order: Int[Array, "3 P"] | None = None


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
    positive = valid[None] & (clip[3] > 0)
    window = clip_to_window(clip, width, height, positive)
    data = jnp.concatenate([jnp.stack(window), attributes], axis=0)  # (C, 3, P)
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

    # Sort the corners top to bottom with a three-element sorting network (stable: equal y
    # keep their order), on the corners' indices: the permutation is per primitive, and each
    # channel is selected once (sorting the `(C, P)` corner data itself, then choosing each
    # half's edges from it, made XLA evaluate the chain of selections at every element of
    # every channel of the edges: most of triangle setup's time).
    ys = unstack(data[Y])
    order = [jnp.full(valid.shape, k, jnp.int8) for k in range(3)]
    for i, j in ((0, 1), (1, 2), (0, 1)):
        swap = ys[j] < ys[i]
        ys[i], ys[j] = jnp.where(swap, ys[j], ys[i]), jnp.where(swap, ys[i], ys[j])
        order[i], order[j] = (
            jnp.where(swap, order[j], order[i]), jnp.where(swap, order[i], order[j])
        )
    y0, y1, y2 = ys  # comparisons only: no gradient through these
    unsorted = unstack(data, axis=1)
    x0, x1, x2 = (_select_corner(unstack(data[X]), k) for k in order)
    # The middle corner is right of the long edge (top-bottom) when this cross is negative.
    short_left = (x2 - x0) * (y1 - y0) - (y2 - y0) * (x1 - x0) > 0
    # Per primitive, into memory: fused into the selections below (and, in one program with
    # the continuous half, into its per-corner selections), the sorting network and the
    # orientation test would run again for every element of every channel.
    order, short_left, valid = materialize((jnp.stack(order), short_left, valid))
    c0, c1, c2 = (_select_corner(unsorted, k[None]) for k in order)  # (C, P) each

    # Rows whose centre y = i + 0.5 satisfies y0 <= y < y1 (upper half), y1 <= y < y2 (lower).
    limit = height + 1.0
    boundary = jnp.ceil(jnp.clip(jnp.stack([y0, y1, y2]), -1.0, limit) - 0.5).astype(jnp.int32)
    boundary = jnp.clip(boundary, 0, height)
    row_start = jnp.stack([boundary[0], boundary[1]], axis=-1).reshape(-1)
    row_end = jnp.stack([boundary[1], boundary[2]], axis=-1).reshape(-1)
    valid_half = jnp.repeat(valid, 2)
    num_rows = jnp.where(valid_half, jnp.maximum(row_end - row_start, 0), 0)
    edges = _edge_table(c0, c1, c2, short_left)
    return Primitives(
        edges, row_start, num_rows, valid, corners=jnp.stack([c0, c1, c2], axis=1),
        short_left=short_left, order=order,
    )


def sorted_corners(
    clip: Float[Array, "4 3 P"],
    attributes: Float[Array, "A 3 P"],
    valid: Bool[Array, " P"],
    order: Int[Array, "3 P"],
    width: int,
    height: int,
) -> Float[Array, "C 3 P"]:
    """`Primitives.corners` of `setup_triangles`, from the decisions it made (`valid`,
    `order`: no gradient) and the differentiable corners: the perspective divide, the
    viewport and the corners taken in `order`, nothing else. The continuous half of
    rasterization sets its triangles up with this, so that a frame decides culling, the
    corner order and the covered rows once (in the discrete pass). The values of valid
    primitives are `setup_triangles`' to the bit; the others are 0."""
    positive = valid[None] & (clip[3] > 0)
    window = clip_to_window(clip, width, height, positive)
    data = jnp.concatenate([jnp.stack(window), attributes], axis=0)  # (C, 3, P)
    data = jnp.where(valid[None, None], data, 0)
    unsorted = unstack(data, axis=1)
    return jnp.stack([_select_corner(unsorted, k[None]) for k in order], axis=1)


def _edge_table(c0: Array, c1: Array, c2: Array, short_left: Array) -> Float[Array, "4C Q"]:
    """`Primitives.edges` from the sorted corners' channels `(C, P)` each."""
    edges = jnp.stack(
        [jnp.concatenate(_half_edges(c0, c1, c2, h, short_left[None])) for h in (0, 1)],
        axis=-1,
    )  # (4 C, P, 2)
    return edges.reshape(edges.shape[0], -1)


def _half_edges(c0, c1, c2, lower, short_left) -> list[Array]:
    """The left edge's start and end corners, then the right edge's, of the upper (`lower`
    false) or lower half of a triangle with sorted corners `c0, c1, c2`: the long edge
    `0 -> 2` and the short edge `0 -> 1` (upper) or `1 -> 2` (lower). The one home of the
    rule, for the halves' edge table and for a pixel's own span (`pixel_span_ends`)."""
    short_a = jnp.where(lower, c1, c0)
    short_b = jnp.where(lower, c2, c1)
    return [
        jnp.where(short_left, short_a, c0),
        jnp.where(short_left, short_b, c2),
        jnp.where(short_left, c0, short_a),
        jnp.where(short_left, c2, short_b),
    ]


def _select_corner(corners: list[Array], which: Array) -> Array:
    """Corner `which` (0, 1 or 2, broadcast against the corners' data) of three corners'
    data, by two selections: the values bit for bit, the derivative to the corner chosen."""
    first, second, third = corners
    return jnp.where(which == 0, first, jnp.where(which == 1, second, third))


class Spans(eqx.Module):
    """One entry per (primitive, row) pair, with the span's end data.

    - `primitive`, `row`: owner primitive and pixel row; `half`: the owner triangle half
      (`2 primitive + h`, see `Primitives`).
    - `ends`: `(2 C, S)`: the left end's channels (`X, Y, Z`, then attributes; end normals
      are normalized by the caller), then the right end's.
    - `column_start`, `num_columns`: first covered column and the number of covered pixels.
    - `valid`: the slot holds a real span.
    """

    primitive: Int[Array, " S"]
    half: Int[Array, " S"]
    row: Int[Array, " S"]
    ends: Float[Array, "2C S"]
    column_start: Int[Array, " S"]
    num_columns: Int[Array, " S"]
    valid: Bool[Array, " S"]

    @property
    def left(self) -> Float[Array, "C S"]:
        """Left end data, component-first `(C, S)`."""
        return self.ends[: self.ends.shape[0] // 2]

    @property
    def right(self) -> Float[Array, "C S"]:
        """Right end data, component-first `(C, S)`."""
        return self.ends[self.ends.shape[0] // 2 :]


def edge_point(a: list[Array], b: list[Array], y: Array) -> list[Array]:
    """The point of edge `a -> b` (lists of per-channel `(S,)` columns) at row height `y`.

    `x` is computed as `xa + (y - ya) (xb - xa) / (yb - ya)` so that an exactly representable
    crossing (a centre exactly on an edge) comes out exact and the top-left rule is decided
    without rounding; the other channels use the screen-space-linear parameter
    `s = (y - ya) / (yb - ya)`."""
    height = b[Y] - a[Y]
    x = a[X] + safe_divide((y - a[Y]) * (b[X] - a[X]), height)
    s = safe_divide(y - a[Y], height)
    return [x] + [ac + s * (bc - ac) for ac, bc in zip(a[Y:], b[Y:])]


def span_ends(edges: Float[Array, "4C Q"], half: Int[Array, " S"], row: Int[Array, " S"]):
    """The ends of the spans of triangle halves `half` on pixel rows `row`: `(2 C, S)`, the
    left end's channels (`X, Y, Z`, then attributes) at the row centre, then the right's."""
    rows = unstack(gather(edges, half))  # 4 C rows (S,)
    channels = len(rows) // 4
    corner = [rows[k * channels : (k + 1) * channels] for k in range(4)]
    y = row.astype(rows[0].dtype) + 0.5
    return jnp.stack(edge_point(corner[0], corner[1], y) + edge_point(corner[2], corner[3], y))


# `pixel_span_ends` builds the halves' edge table when the image has at least this many
# pixels per half: gathering a point's four edge ends from the table (by its half) is the
# cheapest per point, and building it (72 numbers per primitive with attributes) the
# dearest per primitive. Measured on XLA's CPU backend (icospheres, the continuous half
# alone, in one process): with the table, 10-25 % faster at 1280 faces at 512^2-1024^2
# (64-256 pixels per half); without it, 1.5x and 3x faster at 20480 faces at 512^2 and
# 81920 faces at 256^2 (4 and 0.25 pixels per half).
_TABLE_PIXELS_PER_HALF = 32


def pixel_span_ends(
    corners: Float[Array, "C 3 P"],
    short_left: Bool[Array, " P"],
    half: Int[Array, " S"],
    row: Int[Array, " S"],
):
    """`span_ends(Primitives.edges, half, row)`, the same numbers bit for bit, from the
    primitives' sorted corners and `short_left` (`Primitives`): through the halves' edge
    table when there are many points per half (`_TABLE_PIXELS_PER_HALF`), else without it:
    each point works out which sorted corner each of its span's four edge ends is
    (`_half_edges`' rule on corner numbers) and gathers those."""
    channels, _, num_primitives = corners.shape
    if half.shape[0] >= _TABLE_PIXELS_PER_HALF * 2 * num_primitives:
        return span_ends(_edge_table(*unstack(corners, axis=1), short_left), half, row)
    primitive = half // 2
    lower = (half % 2) == 1
    left = gather(short_left, primitive)
    ends = _half_edges(0, 1, 2, lower, left)  # the sorted corner (0-2) of each edge end
    table = corners.reshape(channels, 3 * num_primitives)
    ends = [unstack(gather(table, end * num_primitives + primitive)) for end in ends]
    y = row.astype(corners.dtype) + 0.5
    return jnp.stack(edge_point(ends[0], ends[1], y) + edge_point(ends[2], ends[3], y))


def covered_columns(
    x_left: Float[Array, " S"], x_right: Float[Array, " S"], width: int
) -> tuple[Int[Array, " S"], Int[Array, " S"]]:
    """`(first, end)`: the columns `first <= j < end` of a span from window `x_left` to
    `x_right` whose centres `x = j + 0.5` satisfy `x_left <= x < x_right` (the top-left rule),
    clipped to the image `[0, width)`. The one home of the rule, for the span enumeration and
    for a visible pixel's own span."""
    limit = width + 1.0
    first = jnp.ceil(jnp.clip(x_left, -1.0, limit) - 0.5).astype(jnp.int32)
    last = jnp.ceil(jnp.clip(x_right, -1.0, limit) - 0.5).astype(jnp.int32)  # exclusive
    return jnp.maximum(first, 0), jnp.minimum(last, width)


def make_spans(prims: Primitives, capacity: int, width: int) -> tuple[Spans, Array]:
    """Enumerate the (primitive, row) spans into `capacity` slots.

    **Returns:**

    `(spans, total)` where `total` is the number of spans the scene needs.
    """
    owner, local, valid, total = enumerate_segments(prims.num_rows, capacity)
    row = prims.row_start[owner] + local
    ends = span_ends(prims.edges, owner, row)
    channels = ends.shape[0] // 2
    column_start, column_end = covered_columns(ends[X], ends[channels + X], width)
    num_columns = jnp.where(valid, jnp.maximum(column_end - column_start, 0), 0)
    spans = Spans(owner // 2, owner, row, ends, column_start, num_columns, valid)
    return spans, total


class Fragments(eqx.Module):
    """One entry per covered pixel of a span (before the depth test).

    - `span`: owner span slot; `column`, `pixel = row * width + column`.
    - `local`: pixel number along its span (0 at the first covered pixel).
    - `valid`: the slot holds a real fragment.
    """

    span: Int[Array, " K"]
    local: Int[Array, " K"]
    column: Int[Array, " K"]
    pixel: Int[Array, " K"]
    valid: Bool[Array, " K"]


def make_fragments(spans: Spans, capacity: int, width: int) -> tuple[Fragments, Array]:
    """Enumerate the (span, column) fragments into `capacity` slots.

    **Returns:**

    `(fragments, total)` where `total` is the number of fragments the scene needs.
    """
    owner, local, valid, total = enumerate_segments(spans.num_columns, capacity)
    column = spans.column_start[owner] + local
    pixel = jnp.where(valid, spans.row[owner] * width + column, -1)
    return Fragments(owner, local, column, pixel, valid), total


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
