"""The antialiasing stage: analytic silhouette antialiasing (after Laine et al. 2020,
"Modular Primitives for High-Performance Differentiable Rendering", sec. 3.4, nvdiffrast's
`antialias`), with the silhouette found from the silhouette edges themselves.

A rasterized image is a step function of the geometry: moving a silhouette changes pixels
only when it crosses a pixel centre, so the image has no gradient with respect to it. This
stage replaces the step by an approximate coverage that moves continuously with the edge.

**The blend (both rules).** A silhouette edge crosses the segment between the centres of
two horizontally (or vertically) adjacent pixels: the *inner* pixel `I` on the side of the
edge's own face, the *outer* pixel `O` on the side where the surface has folded away (or
ends) and shows what lies behind. With `dc` the crossing's distance from `I`'s centre towards
`O`'s (pixels, clamped to `[0, 1]`), the blend weight is `alpha = 1/2 - dc`: an edge crossing
before the midpoint (`alpha > 0`) leaves part of `I`'s pixel to the far side, and `I` gets
`alpha (c_O - c_I)` added; otherwise `O` gets `|alpha| (c_I - c_O)` added. Along a straight
edge this is each pixel's exact box-filter coverage. `dc` follows from the edge's vertices
through the perspective divide and the viewport, and is differentiated: gradients reach the
vertex positions and the camera through silhouettes. The discrete choices (which pairs and
edges) carry no gradient; `alpha` is constant where `dc` is clamped.

**Silhouette edges** are the face edges with no neighbour face (boundary, and non-manifold
edges), and the edges whose neighbour's opposite vertex lies on the same side of the edge in
screen space as the face's own (the surface folds away behind it: a front-facing face next to
a back-facing one). An edge is handled by the pairs it crosses most squarely: horizontal
pairs for an edge more vertical than horizontal, vertical pairs otherwise. Edges with a
vertex in front of the near plane (`z_clip + w_clip < 0`), whose projection does not exist,
are never silhouettes here (finite, no gradient).

**Which edges blend: two rules** (`AbstractSilhouetteRule`).

- `SilhouetteWalk` (the default) walks every silhouette edge across the pixel grid, as a
  line rasterizer does: one crossing per row (or column) centre line that the edge spans.
  A crossing forms the outline when the outer pixel shows something no nearer than the edge
  there (the G-buffer depth of `O` at least the edge's window depth, or background);
  several crossings of one pair keep the nearest edge. Window depth is affine along a
  projected edge, so the edge's depth at a crossing is exact. Work: one test per face edge,
  then per crossing: O(faces + outline pixels), the crossings enumerated into
  `capacities.antialias_pairs`. On a smooth or dense mesh the contour's faces are sub-pixel
  slivers seen edge-on, and the pixel next to the outline is covered by an inner face whose
  edges are not silhouettes: only this rule blends there.
- `CentreTriangle` is nvdiffrast's rule: for every pair of adjacent pixels whose triangles
  differ, the triangle covering the nearer pixel centre blends if one of its own edges is a
  silhouette crossing the segment between the centres (the one crossing farthest towards
  the other pixel). Kept as the reference the default is measured against
  (`experiments/silhouette_gradients.py`); it examines every candidate pair of the image.

**Parts and gaps narrower than a pixel (`SilhouetteWalk`).** The blend is the edge-sampling
boundary integral (Li et al. 2018) restricted to the centre lines: along the segment between
two centres, each outline crossing moves coverage between the colour on its face's side and
the colour behind it, `alpha (c_behind - c_surface)` with the weight above; with one crossing
that is the pair's two colours, as above. A pair can hold two crossings that bound something
neither centre shows, and the walk keeps the second one too (`SilhouettePairs.kind`):

- `PART`: the two faces lie towards each other and both edges are in front of what both
  centres show (a horn, a hoof, a wire or a cone's tapering tip, thinner than the spacing):
  the part's colour is its corners' colours interpolated along the edge (`corner_colour`,
  `corner_colours`: Gouraud, without texture maps), behind it what each outer centre shows;
- `GAP`: the two faces lie away from each other and the farther edge's outer centre shows
  the nearer edge's surface, nearer than the farther edge by less than the edges differ (a
  crack, a slit between panels, a notch): each side separates its inner pixel's surface from
  the gap, which shows `background` (what lies behind a gap that no centre sees is unknown).

Summed over the image, the gradient then moves the coverage the true boundary moves
(measured: `experiments/subpixel_coverage.py`). A pair's third and further crossings, a step
between two surfaces that both end inside one pair, and contour edges whose outer centres
both show a surface slightly nearer than both edges (where a cone leaves a sphere's
outline) are left as before.

Not handled by either rule: intersections of two surfaces (no mesh edge lies there).

The edge topology (`Mesh.opposite`) is built once per mesh on the host.
"""

import abc
from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float, Int

from .._camera import Camera, clip_to_window
from .._io import Mesh
from .._numerics import safe_divide
from .._xla_cpu import gather, materialize, running_sum
from . import _native, _raster
from ._buckets import crossing_bucket, padded_mesh
from ._flags import raise_flags
from ._rasterize import (
    GBuffer,
    check_scene,
    clip_vertices,
    float_dtype,
    is_traced,
    known_int,
    without_gradient,
)
from ._rasterizers import AbstractRasterizer, check_rasterizer

# What a blending edge separates (`SilhouettePairs.kind`; see the module notes).
OUTLINE, PART, GAP = 0, 1, 2

# A crossing may lie this far (pixels) outside the segment between the centres and still
# count, as nvdiffrast allows: rounding in the rasterizer's edge tests.
_CROSSING_SLACK = 1.0 / 16.0


class AbstractSilhouetteRule(eqx.Module):
    """How `antialias` finds the silhouette edge that blends each pixel pair (see the
    module notes of `jaxnorm.renderer._antialias`). Options, no parameters."""

    @abc.abstractmethod
    def needs_capacity(self) -> bool:
        """The rule's work list is sized by `capacities.antialias_pairs`."""


class SilhouetteWalk(AbstractSilhouetteRule):
    """Walk every silhouette edge across the pixel grid and blend each pixel pair it crosses
    where its outer side shows something no nearer than the edge (the default).

    The edge that blends a pair is the one that really forms the outline there, wherever the
    triangle covering the pixel centre is: silhouettes of smooth, dense and scanned meshes
    (whose contour faces are sub-pixel slivers) get their gradient. Work is one test per face
    edge plus one per crossing of a silhouette edge with a row or column centre line,
    enumerated into the static `capacities.antialias_pairs`."""

    def needs_capacity(self) -> bool:
        return True


class CentreTriangle(AbstractSilhouetteRule):
    """nvdiffrast's rule (Laine et al. 2020, sec. 3.4): a pair of adjacent pixels with
    different triangles blends only when the triangle covering the nearer pixel centre owns
    a silhouette edge crossing between the two centres.

    Exact for large triangles; on meshes whose contour faces are sub-pixel slivers it misses
    most of the outline (they rarely cover a pixel centre). Examines every candidate pair of
    the image (no capacity)."""

    def needs_capacity(self) -> bool:
        return False


def check_topology(mesh: Mesh) -> None:
    """Raise a clear error when the mesh has no edge topology (built from traced faces)."""
    if mesh.opposite is None:
        raise ValueError(
            "The mesh has no edge topology (`Mesh.opposite`), needed by antialiasing: it is "
            "built on the host when the Mesh is made from concrete faces. Build the Mesh "
            "outside jit/vmap/grad and move its vertices with mesh.with_vertices(...), pass "
            "`opposite=jaxnorm.renderer.opposite_vertices(faces)`, or render with antialias=False."
        )


def check_rule(rule) -> AbstractSilhouetteRule:
    """`rule` as a silhouette rule: `True` is the default `SilhouetteWalk()`."""
    if rule is True:
        return SilhouetteWalk()
    if not isinstance(rule, AbstractSilhouetteRule):
        raise ValueError(
            "`antialias` must be True, False or a silhouette rule (jaxnorm.renderer."
            f"SilhouetteWalk(), jaxnorm.renderer.CentreTriangle()); got {rule!r}."
        )
    return rule


def _same_sign(a: Array, b: Array) -> Array:
    """Sign bits equal (so +0 and -0 differ, as nvdiffrast's `same_sign`)."""
    return jnp.signbit(a) == jnp.signbit(b)


def _orientation(ax, ay, bx, by, cx, cy):
    """Twice the signed area of the screen-space triangle `a, b, c`."""
    return (bx - ax) * (cy - ay) - (cx - ax) * (by - ay)


class _WindowVertices(eqx.Module):
    """Every vertex in window coordinates (`(V,)` each) and whether it projects."""

    x: Float[Array, " V"]
    y: Float[Array, " V"]
    depth: Float[Array, " V"]
    inside: Bool[Array, " V"]


def _window_vertices(clip: Float[Array, "4 V"], width: int, height: int) -> _WindowVertices:
    """The vertices' clip coordinates (the rasterizer's, `GBuffer.clip`) in window
    coordinates; `inside`: in front of the near plane with `w > 0` and finite (the others
    are never part of a silhouette edge)."""
    inside = clip[2] + clip[3] >= 0
    inside = inside & (clip[3] > 0) & jnp.all(jnp.isfinite(clip), axis=0)
    x, y, depth = clip_to_window(clip, width, height, inside)
    return _WindowVertices(x, y, jax.lax.stop_gradient(depth), inside)


def _silhouette_edges(mesh: Mesh, window: _WindowVertices) -> Bool[Array, "3 F"]:
    """`(3, F)` bool: edge `k` (opposite corner `k`) of each face is a silhouette edge."""
    x, y = jax.lax.stop_gradient((window.x, window.y))
    inside = window.inside
    corners = mesh.faces.T  # (3, F), component-first: one 1-D gather per corner
    opposite = mesh.opposite.T
    cx = [jnp.take(x, corners[k]) for k in range(3)]
    cy = [jnp.take(y, corners[k]) for k in range(3)]
    corners_inside = inside[corners[0]] & inside[corners[1]] & inside[corners[2]]
    own = _orientation(cx[0], cy[0], cx[1], cy[1], cx[2], cy[2])
    # A face repeating a vertex, or of no area on screen, has no outline of its own.
    distinct = (
        (corners[0] != corners[1]) & (corners[1] != corners[2]) & (corners[2] != corners[0])
    ) & (own != 0)
    edges = []
    for k in range(3):
        b, c = (k + 1) % 3, (k + 2) % 3
        has_neighbour = opposite[k] >= 0
        neighbour = jnp.maximum(opposite[k], 0)
        ox = jnp.where(has_neighbour, jnp.take(x, neighbour), cx[k])
        oy = jnp.where(has_neighbour, jnp.take(y, neighbour), cy[k])
        usable = corners_inside & distinct & jnp.where(has_neighbour, inside[neighbour], True)
        wing = _orientation(ox, oy, cx[b], cy[b], cx[c], cy[c])
        edges.append(usable & _same_sign(wing, own))
    return jnp.stack(edges)


class _Blends(eqx.Module):
    """Pixel pairs to blend, one per slot: `inner`, `outer` flat pixel indices `(N,)`, the
    weight `alpha` (`1/2 - dc`, differentiable), `usable` (slots that blend), and what the
    edge separates: `kind` (`SilhouettePairs.kind`; `None`: every slot an `OUTLINE`) and
    `part_colour` `(C, N)`, the colour of a `PART` slot's part (`None`: the inner pixel's)."""

    inner: Int[Array, " N"]
    outer: Int[Array, " N"]
    alpha: Float[Array, " N"]
    usable: Bool[Array, " N"]
    kind: Int[Array, " N"] | None = None
    part_colour: Float[Array, "C N"] | None = None


def _apply_blends(
    colour: Float[Array, "C H W"], blends: _Blends, background: Float[Array, " C"]
) -> Float[Array, "C H W"]:
    """Add `alpha (c_behind - c_surface)` to the inner pixel where `alpha > 0`, else to the
    outer one: `c_surface` the inner pixel's colour (a part's, `blends.part_colour`),
    `c_behind` the outer pixel's (`background` across a gap); see the module notes."""
    channels, height, width = colour.shape
    flat = colour.reshape(channels, -1)
    surface, behind = gather(flat, blends.inner), gather(flat, blends.outer)
    if blends.kind is not None:
        if blends.part_colour is not None:
            surface = jnp.where((blends.kind == PART)[None], blends.part_colour, surface)
        behind = jnp.where((blends.kind == GAP)[None], background[:, None], behind)
    alpha = jnp.where(blends.usable, blends.alpha, 0)
    target = jnp.where(jax.lax.stop_gradient(alpha) > 0, blends.inner, blends.outer)
    target = jnp.where(blends.usable, target, height * width)  # dropped: out of bounds
    out = flat.at[:, target].add(alpha[None] * (behind - surface), mode="drop")
    return out.reshape(channels, height, width)


CornerColours = Float[Array, "C F 3"] | Callable[[Int[Array, " N"], Int[Array, " N"]], Array]
"""The colour at face corners for `antialias`'s sub-pixel parts: a table `(C, F, 3)`
(channel, face, corner), or a function of `(face, corner)` index arrays `(N,)` returning
`(C, N)` (as `render` shades only the corners it needs)."""


def _table_is_cheaper(num_slots: int, num_faces: int) -> bool:
    """Whether shading every corner of the mesh once (`_corner_table`) shades fewer corners
    than the two a slot of `num_slots` slots need."""
    return 2 * num_slots > 3 * num_faces


def _corner_table(
    corner_colour: Callable[[Int[Array, " N"], Int[Array, " N"]], Array], num_faces: int
) -> Float[Array, "C F 3"]:
    """The table `(C, F, 3)` of a `CornerColours` function: every corner of the mesh once."""
    faces = jnp.arange(num_faces, dtype=jnp.int32)
    table = corner_colour(jnp.repeat(faces, 3), jnp.tile(jnp.arange(3), num_faces))
    return table.reshape(table.shape[0], num_faces, 3)


def _part_colours(
    slots: "PairSlots", u: Float[Array, " N"], corner_colour: CornerColours, num_faces: int,
    dtype,
) -> Float[Array, "C N"]:
    """The colour of the part a slot's edge bounds: the edge's corner colours interpolated
    at the crossing (`u` from its start), in `dtype` (read by `PART` slots only)."""
    if callable(corner_colour) and _table_is_cheaper(slots.face.shape[0], num_faces):
        # A long list (under jit, one slot per pixel pair): every corner of the mesh once.
        corner_colour = _corner_table(corner_colour, num_faces)
    if callable(corner_colour):  # two corners a slot, fewer than the mesh has
        first = corner_colour(slots.face, slots.corners[0])
        last = corner_colour(slots.face, slots.corners[1])
    else:
        channels = corner_colour.shape[0]
        flat = corner_colour.reshape(channels, -1)
        first = gather(flat, 3 * slots.face + slots.corners[0])
        last = gather(flat, 3 * slots.face + slots.corners[1])
    first, last = first.astype(dtype), last.astype(dtype)
    along = jnp.clip(jax.lax.stop_gradient(u), 0, 1)[None]
    return first + along * (last - first)


# ----------------------------------------------------------------------------------------
# SilhouetteWalk: the crossings of every silhouette edge with the pixel grid.


class _EdgeCrossings(eqx.Module):
    """The crossings of the face edges with the pixel centre lines, two entries per face edge
    (`(2 E,)`, `E = 3F`; edge `k` of face `f` is `k F + f`): entry `e` for the row centre
    lines it crosses, entry `E + e` for the column ones. `first` is the first line crossed,
    `count` how many, `blends` whether the entry's pairs are the edge's own (the rows of an
    edge more vertical than horizontal, the columns of the others): an edge blends only its
    own pairs, but competes for visibility in both. `start`, `end`, `own`: each face edge's
    vertices, as `_edge_endpoints` gives them."""

    first: Int[Array, " 2E"]
    count: Int[Array, " 2E"]
    blends: Bool[Array, " 2E"]
    start: Int[Array, " E"]
    end: Int[Array, " E"]
    own: Int[Array, " E"]


def _edge_endpoints(mesh: Mesh) -> tuple[Int[Array, " E"], Int[Array, " E"], Int[Array, " E"]]:
    """`(start, end, own)` vertex of each face edge `(3F,)`: the endpoints in increasing index
    order (both faces of an edge then compute its crossings identically, to the bit) and the
    face's own corner opposite the edge."""
    corners = mesh.faces.T
    b = jnp.concatenate([corners[1], corners[2], corners[0]])
    c = jnp.concatenate([corners[2], corners[0], corners[1]])
    own = jnp.concatenate([corners[0], corners[1], corners[2]])
    return jnp.minimum(b, c), jnp.maximum(b, c), own


def _edge_crossings(mesh: Mesh, window: _WindowVertices, height: int, width: int):
    """The crossings of every silhouette edge with the row and column centre lines."""
    silhouette = _silhouette_edges(mesh, window).reshape(-1)  # (3F,), edge-major
    start, end, own = _edge_endpoints(mesh)
    x, y = jax.lax.stop_gradient((window.x, window.y))
    # Into memory once: fused into both halves of the entries below, the silhouette test
    # and the endpoint gathers would run again for every entry of `first` and of `count`.
    silhouette, x0, y0, x1, y1 = materialize((silhouette, x[start], y[start], x[end], y[end]))
    steep = jnp.abs(y1 - y0) >= jnp.abs(x1 - x0)
    low = jnp.concatenate([jnp.minimum(y0, y1), jnp.minimum(x0, x1)])
    high = jnp.concatenate([jnp.maximum(y0, y1), jnp.maximum(x0, x1)])
    lines = jnp.concatenate([jnp.full_like(start, height), jnp.full_like(start, width)])
    # Centre lines `i + 1/2` in [low, high): half-open, so two edges meeting at a vertex
    # never both cross the same line there.
    first = jnp.clip(jnp.ceil(low - 0.5), 0, lines).astype(jnp.int32)
    stop = jnp.clip(jnp.ceil(high - 0.5), 0, lines).astype(jnp.int32)
    finite = jnp.isfinite(low) & jnp.isfinite(high)
    walked = jnp.concatenate([silhouette, silhouette]) & finite
    count = jnp.where(walked, jnp.maximum(stop - first, 0), 0)
    return _EdgeCrossings(first, count, jnp.concatenate([steep, ~steep]), start, end, own)


def count_crossings(mesh: Mesh, camera: Camera) -> Int[Array, ""]:
    """The crossings of silhouette edges with pixel centre lines in this view: the work list
    `SilhouetteWalk` needs (what `capacities.antialias_pairs` sizes)."""
    check_topology(mesh)
    if mesh.num_faces == 0:
        return jnp.zeros((), jnp.int32)
    clip = clip_vertices(mesh, camera, float_dtype(mesh, camera))
    window = _window_vertices(clip, camera.width, camera.height)
    crossings = _edge_crossings(mesh, window, camera.height, camera.width)
    return jnp.sum(crossings.count).astype(jnp.int32)


class SilhouettePairs(eqx.Module):
    """The discrete half of antialiasing (`silhouette_pairs`): which pixel pairs blend, and
    from which edge, `(N,)` slots: the blending pairs first, in increasing pair order, then
    unused slots. Both walks (the pure-JAX one and the native kernel) give this same list,
    so the blends are added in the same order. No gradient flows through any of it; the
    blend weight is evaluated from it and the differentiable vertices (`blend_weights`), the
    pair's pixels and line from its place in the grid (`pair_slots`).

    - `pair`: `2 p + rows` for the pair's lower-index pixel `p` (`rows`: a horizontal pair,
      crossed along a row centre line), 0 in unused slots; `usable`: the slot blends.
    - `edge`: the face edge that blends the pair (`k F + f` for the edge opposite corner `k`
      of face `f`, as `_edge_endpoints` numbers them).
    - `inner_high`: the inner pixel (on the side of the edge's own face) is the pair's
      higher one.
    - `kind`: what the slot's edge separates (`OUTLINE`: the surface the inner pixel shows
      from what the outer one shows; `PART`: a part narrower than the pixel spacing, whose
      two sides cross the pair, from what the outer pixel shows; `GAP`: the inner pixel's
      surface from a gap narrower than the pixel spacing, which shows the background).
    - `count`: the crossings the scene has (the walk's work list: above a capacity, some
      were left out); `num_blends`: the slots that blend.
    """

    pair: Int[Array, " N"]
    edge: Int[Array, " N"]
    inner_high: Bool[Array, " N"]
    kind: Int[Array, " N"]
    usable: Bool[Array, " N"]
    count: Int[Array, ""]
    num_blends: Int[Array, ""]


class PairSlots(eqx.Module):
    """What a `SilhouettePairs` slot means in the image (`pair_slots`), `(N,)` each:
    `inner`, `outer` the pair's flat pixel indices (see the module notes); `start`, `end`
    the blending edge's vertices; `line` the row (`rows`) or column centre line it crosses;
    `inner_index` the inner pixel's column (row) along the pair's axis; `face`, `corners`
    the edge's face and its corners at `start` and `end` (0-2); `inner_high`, `kind` and
    `usable` as in `SilhouettePairs`."""

    inner: Int[Array, " N"]
    outer: Int[Array, " N"]
    start: Int[Array, " N"]
    end: Int[Array, " N"]
    line: Int[Array, " N"]
    rows: Bool[Array, " N"]
    inner_index: Int[Array, " N"]
    face: Int[Array, " N"]
    corners: tuple[Int[Array, " N"], Int[Array, " N"]]
    inner_high: Bool[Array, " N"]
    kind: Int[Array, " N"]
    usable: Bool[Array, " N"]


def pair_slots(pairs: SilhouettePairs, mesh: Mesh, width: int) -> PairSlots:
    """The pixels, line and edge vertices of each slot of `pairs` in an image `width` pixels
    wide (`mesh` as the walk saw it): from the pair's place in the grid and the edge's
    number, so that the walk's output carries four numbers a slot."""
    rows = pairs.pair % 2 == 1
    low_pixel = pairs.pair // 2
    row, column = low_pixel // width, low_pixel % width
    line = jnp.where(rows, row, column)
    low = jnp.where(rows, column, row)
    inner_index = low + pairs.inner_high.astype(jnp.int32)
    outer_index = low + 1 - pairs.inner_high.astype(jnp.int32)

    def flat(index):
        return jnp.where(rows, line * width + index, index * width + line)

    start, end, _ = _edge_endpoints(mesh)
    num_faces = mesh.num_faces
    face, k = pairs.edge % num_faces, pairs.edge // num_faces
    b, c = (k + 1) % 3, (k + 2) % 3
    b_first = mesh.faces[face, b] <= mesh.faces[face, c]  # `_edge_endpoints`' order
    return PairSlots(
        flat(inner_index), flat(outer_index), start[pairs.edge], end[pairs.edge], line, rows,
        inner_index, face, (jnp.where(b_first, b, c), jnp.where(b_first, c, b)),
        pairs.inner_high, pairs.kind, pairs.usable,
    )


def _in_slots(pairs: SilhouettePairs, size: int) -> SilhouettePairs:
    """`pairs` cut or padded to `size` slots (see `resized_pairs`)."""

    def resized(a):
        if a.ndim == 0:
            return a
        return a[:size] if a.shape[0] >= size else jnp.pad(a, (0, size - a.shape[0]))

    return jax.tree_util.tree_map(resized, pairs)


_resized = eqx.filter_jit(_in_slots)


def resized_pairs(pairs: SilhouettePairs, size: int) -> SilhouettePairs:
    """`pairs` in exactly `size` slots: cut (every blending pair stays when `size >=
    pairs.num_blends`) or padded with unused ones, so that the blend's program sees the same
    shapes whichever walk found the pairs. One small program (per pair of sizes)."""
    if size == pairs.usable.shape[0]:
        return pairs
    return _resized(pairs, size)


def _pairs_of_slots(
    pair: Int[Array, " N"],
    entry: Int[Array, " N"],
    inner_high: Bool[Array, " N"],
    kind: Int[Array, " N"],
    num_blends: Int[Array, ""],
    count: Int[Array, ""],
    num_edges: int,
) -> SilhouettePairs:
    """The `SilhouettePairs` of the blending pairs `pair` (`2 p + rows`, increasing), each
    blended by edge entry `entry` (see `_EdgeCrossings`: `e` for rows, `E + e` for columns),
    the first `num_blends` slots used (the others may hold anything: they are masked here)."""
    usable = jnp.arange(pair.shape[0], dtype=jnp.int32) < num_blends
    return SilhouettePairs(
        jnp.where(usable, pair, 0), jnp.where(usable, entry, 0) % num_edges, inner_high & usable,
        jnp.where(usable, kind, OUTLINE), usable, count, num_blends,
    )


def _edge_frame(a: Int[Array, " N"], b: Int[Array, " N"], rows: Bool[Array, " N"],
                window: _WindowVertices) -> tuple[Array, Array, Array, Array]:
    """`(along0, along1, across0, across1)` of edges `a -> b`: along is the axis a centre
    line fixes (y for a row, `rows`), across the pair's axis (window coordinates)."""
    return (
        jnp.where(rows, window.y[a], window.x[a]),
        jnp.where(rows, window.y[b], window.x[b]),
        jnp.where(rows, window.x[a], window.y[a]),
        jnp.where(rows, window.x[b], window.y[b]),
    )


def _crossing(frame, line: Int[Array, " N"]) -> tuple[Array, Array]:
    """`(crossing, u)`: where the edges of `frame` (`_edge_frame`) cross the centre lines
    `line`, across the line (pixels), and the crossings' parameters along the edges."""
    along0, along1, across0, across1 = frame
    centre = line.astype(along0.dtype) + 0.5
    u = safe_divide(centre - along0, along1 - along0)
    return across0 + u * (across1 - across0), u


def blend_weights(
    slots: PairSlots, window: _WindowVertices
) -> tuple[Float[Array, " N"], Float[Array, " N"]]:
    """`(alpha, u)`: the blend weight `alpha = 1/2 - dc` of each slot (differentiable with
    respect to the window vertices; see the module notes) and where its edge crosses the
    line, as a fraction of the way from `start` to `end`."""
    crossing, u = _crossing(_edge_frame(slots.start, slots.end, slots.rows, window), slots.line)
    inner_centre = slots.inner_index.astype(crossing.dtype) + 0.5
    # Distance from the inner centre towards the outer one.
    dc = jnp.where(slots.inner_high, inner_centre - crossing, crossing - inner_centre)
    return 0.5 - jnp.clip(dc, 0, 1), u


def _walk_pairs(
    triangle: Int[Array, "H W"],
    depth: Float[Array, "H W"],
    mesh: Mesh,
    window: _WindowVertices,
    capacity: int,
) -> SilhouettePairs:
    """`SilhouetteWalk`: the pairs crossed by silhouette edges where the edge forms the
    outline, and the other sides of the parts and gaps narrower than a pixel that those
    outlines bound (no gradient: the caller stops the inputs'). The native kernel
    (`csrc/silhouettes.cc`) computes the same list."""
    height, width = triangle.shape
    dtype = window.x.dtype
    crossings = _edge_crossings(mesh, window, height, width)
    entry, local, valid, total = _raster.enumerate_sparse_segments(crossings.count, capacity)
    edge = entry
    line = crossings.first[edge] + local
    blends = crossings.blends[edge]
    num_edges = 3 * mesh.num_faces
    rows = edge < num_edges  # a row centre line: a horizontal pair
    edge = edge % num_edges
    a, b, k = crossings.start[edge], crossings.end[edge], crossings.own[edge]
    frame = _edge_frame(a, b, rows, window)
    crossing, u = _crossing(frame, line)
    along0, along1, across0, across1 = frame
    # The inner side: where the face's own corner lies, across the edge from the line.
    own_along = jnp.where(rows, window.y[k], window.x[k])
    own_across = jnp.where(rows, window.x[k], window.y[k])
    u_own = safe_divide(own_along - along0, along1 - along0)
    inner_high = own_across > across0 + u_own * (across1 - across0)

    low_column = jnp.floor(crossing - 0.5).astype(jnp.int32)  # the pair's lower pixel
    extent = jnp.where(rows, width, height)
    in_image = valid & (low_column >= 0) & (low_column + 1 < extent) & jnp.isfinite(crossing)
    low_column = jnp.clip(low_column, 0, jnp.maximum(extent - 2, 0))
    clipped_line = jnp.clip(line, 0, jnp.where(rows, height, width) - 1)
    inner_index = low_column + inner_high.astype(jnp.int32)
    outer_index = low_column + 1 - inner_high.astype(jnp.int32)

    def flat(index):
        return jnp.where(rows, clipped_line * width + index, index * width + clipped_line)

    inner, outer = flat(inner_index), flat(outer_index)
    # Visibility: the outer pixel shows the background or something no nearer than the
    # edge (window depth is affine along the projected edge).
    edge_depth = window.depth[a] + u * (window.depth[b] - window.depth[a])
    triangle, depth = triangle.reshape(-1), depth.reshape(-1)
    outer_depth = jnp.where(triangle[outer] < 0, jnp.inf, depth[outer])
    tolerance = 8 * jnp.finfo(dtype).eps
    outline = in_image & (outer_depth >= edge_depth - tolerance)
    # Each pair's crossings, nearest first (ties: walking order).
    none = 2 * height * width
    pair = jnp.where(in_image, 2 * (jnp.minimum(inner, outer)) + rows.astype(jnp.int32), none)
    order_pair, _, order = jax.lax.sort(
        (pair, jnp.where(in_image, edge_depth, jnp.inf), jnp.arange(capacity, dtype=jnp.int32)),
        num_keys=2,
    )
    place = jnp.arange(capacity, dtype=jnp.int32)
    run_start = jax.lax.cummax(jnp.where(
        jnp.concatenate([jnp.ones(1, bool), order_pair[1:] != order_pair[:-1]]), place, 0))
    live = order_pair < none

    def first_in_run(flags):
        total = running_sum(flags.astype(jnp.int32))
        return flags & (total - (total - flags.astype(jnp.int32))[run_start] == 1)

    # The pair's outline: its nearest outline crossing (an edge whose pairs are the other
    # axis's still hides the farther edges crossing this pair: at a T-junction, an outline
    # emerging from behind a nearer one).
    is_near = first_in_run(live & outline[order])
    near_at = jax.lax.cummax(jnp.where(is_near, place, -1))
    near = order[jnp.maximum(near_at, 0)]
    other = order
    kind_of_second, second = _second_crossing(
        (crossing[near], inner_high[near], edge_depth[near], a[near], b[near]),
        (crossing[other], inner_high[other], edge_depth[other], a[other], b[other]),
        outline[other], outer_depth[other], tolerance,
    )
    is_second = first_in_run(live & (near_at >= run_start) & (near_at < place) & second)
    kind = jnp.zeros(capacity, jnp.int32).at[jnp.where(is_second, near_at, capacity)].set(
        kind_of_second, mode="drop"
    )
    kind = jnp.where(is_second, kind_of_second, kind)
    # The blending crossings (the pair's own axis's) in pair order, each pair's outline
    # first: compacted to the front.
    blending = (is_near | is_second) & blends[order]
    slot = jnp.where(blending, running_sum(blending.astype(jnp.int32)) - 1, capacity)
    chosen = order[jnp.zeros(capacity, jnp.int32).at[slot].set(place, mode="drop")]
    chosen_kind = jnp.zeros(capacity, jnp.int32).at[slot].set(kind, mode="drop")
    return _pairs_of_slots(
        pair[chosen], entry[chosen], inner_high[chosen], chosen_kind,
        jnp.sum(blending).astype(jnp.int32), total.astype(jnp.int32), num_edges,
    )


def _second_crossing(near, other, other_outline, other_outer_depth, tolerance):
    """Whether crossing `other` of a pair bounds, with the pair's outline crossing `near`,
    a part or a gap narrower than the pixel spacing, and which (`PART`, `GAP`): the one rule
    for both walks (see the module notes). `near`, `other`: `(position across the line,
    inner_high, window depth, start vertex, end vertex)` of each."""
    near_at, near_high, near_depth, near_start, near_end = near
    at, high, edge_depth, start, end = other
    distinct = ((start != near_start) | (end != near_end)) & (at != near_at)
    # Each face lies towards the other crossing (inward: a part between them) or away
    # from it (outward: a gap).
    near_towards = near_high == (at > near_at)
    towards = high == (near_at > at)
    part = near_towards & towards & other_outline
    # A gap: the outer centre of the farther crossing shows the nearer crossing's surface
    # (nearer than the farther edge by less than the edges differ), not another occluder.
    gap = (
        ~near_towards & ~towards & (edge_depth >= near_depth)
        & (other_outer_depth >= near_depth - (edge_depth - near_depth) - tolerance)
    )
    return jnp.where(part, PART, GAP), distinct & (part | gap)


def _native_walk_pairs(
    triangle: Int[Array, "H W"], depth: Float[Array, "H W"], mesh: Mesh, window: _WindowVertices
) -> SilhouettePairs:
    """`_walk_pairs` by the native kernel: the same pairs, from the same edge entries (the
    silhouette test and each edge's lines, O(faces), stay here), without a work list: its
    outputs have two slots per pixel pair, `4 H W` (a pair's outline, and the other side of
    a part or gap narrower than a pixel)."""
    height, width = triangle.shape
    crossings = _edge_crossings(mesh, window, height, width)
    coordinates = jax.lax.stop_gradient(jnp.stack([window.x, window.y, window.depth]))
    pair, entry, flags, counts = _native.silhouette_pairs(
        coordinates,
        jnp.stack([crossings.start, crossings.end, crossings.own]),
        jnp.stack([crossings.first, crossings.count]),
        triangle,
        depth,
    )
    return _pairs_of_slots(
        pair, entry, flags % 2 == 1, flags // 2, counts[0], counts[1], crossings.start.shape[0]
    )


def silhouette_pairs(
    triangle: Int[Array, "H W"],
    depth: Float[Array, "H W"],
    mesh: Mesh,
    clip: Float[Array, "4 V"],
    capacity: int | None,
    rule: AbstractSilhouetteRule,
    native: bool = False,
) -> SilhouettePairs | None:
    """The discrete half of `antialias` for `rule`, from the G-buffer's visible triangle and
    depth and the clip positions the rasterizer used (`mesh` as it saw it, padded); to be
    traced into a discrete program (its inputs' gradients stopped). `None` for a rule that
    finds its pairs and weights in one pass (`CentreTriangle`). `native`: walk with the
    native kernel (no `capacity`) rather than the pure-JAX work list."""
    height, width = triangle.shape
    if isinstance(rule, CentreTriangle) or height * width < 2 or mesh.num_faces == 0:
        return None
    window = _window_vertices(clip, width, height)
    if native:
        return _native_walk_pairs(triangle, depth, mesh, window)
    return _walk_pairs(triangle, depth, mesh, window, walk_capacity(capacity, height, width))


# ----------------------------------------------------------------------------------------
# CentreTriangle: nvdiffrast's rule, from the triangle covering the nearer pixel centre.


def _candidate_pairs(gbuffer: GBuffer, has_silhouette):
    """Flags of the right-neighbour pairs `(H, W-1)` and down-neighbour pairs `(H-1, W)`
    whose triangles differ and whose nearer triangle has a silhouette edge."""
    triangle = gbuffer.triangle
    depth = jax.lax.stop_gradient(gbuffer.depth)
    covered = triangle >= 0
    marked = covered & has_silhouette[jnp.maximum(triangle, 0)]

    def flags(t0, t1, z0, z1, c0, c1, m0, m1):
        first_near = c0 & (~c1 | (z0 < z1))
        return (t0 != t1) & jnp.where(first_near, m0, m1)

    right = flags(
        triangle[:, :-1], triangle[:, 1:], depth[:, :-1], depth[:, 1:],
        covered[:, :-1], covered[:, 1:], marked[:, :-1], marked[:, 1:],
    )
    down = flags(
        triangle[:-1], triangle[1:], depth[:-1], depth[1:],
        covered[:-1], covered[1:], marked[:-1], marked[1:],
    )
    return right, down


def _centre_triangle_blends(
    gbuffer: GBuffer, mesh: Mesh, window: _WindowVertices
) -> tuple[_Blends, Int[Array, ""]]:
    """`CentreTriangle`: every flagged pair of the image and its blend, and their count."""
    height, width = gbuffer.triangle.shape
    dtype = window.x.dtype
    silhouette = _silhouette_edges(mesh, window)  # (3, F)
    right, down = _candidate_pairs(gbuffer, jnp.any(silhouette, axis=0))
    num_right = height * (width - 1)
    flags = jnp.concatenate([right.reshape(-1), down.reshape(-1)]).astype(jnp.int32)
    # The flagged pairs in order (every pair could be one: no capacity).
    pair, _, valid, count = _raster.enumerate_sparse_segments(flags, flags.shape[0])

    # The two pixels of each pair, and which of them holds the nearer triangle.
    is_down = pair >= num_right
    index_right = jnp.minimum(pair, num_right - 1) if num_right else pair
    row_right, column_right = index_right // max(width - 1, 1), index_right % max(width - 1, 1)
    index_down = jnp.maximum(pair - num_right, 0)
    row_down, column_down = index_down // width, index_down % width
    row = jnp.where(is_down, row_down, row_right)
    column = jnp.where(is_down, column_down, column_right)
    pixel0 = row * width + column
    pixel1 = pixel0 + jnp.where(is_down, width, 1)
    triangle = gbuffer.triangle.reshape(-1)
    depth = jax.lax.stop_gradient(gbuffer.depth.reshape(-1))
    t0, t1 = triangle[pixel0], triangle[pixel1]
    first_near = (t0 >= 0) & ((t1 < 0) | (depth[pixel0] < depth[pixel1]))
    face = jnp.maximum(jnp.where(first_near, t0, t1), 0)
    sign = jnp.where(first_near, 1, -1).astype(dtype)  # towards the other pixel
    # Coordinates relative to the near pixel's centre; a vertical pair swaps x and y so the
    # crossing is always sought along the first axis.
    near_row = row + jnp.where(first_near, 0, jnp.where(is_down, 1, 0))
    near_column = column + jnp.where(first_near, 0, jnp.where(is_down, 0, 1))
    corners = mesh.faces[face]  # (N, 3)
    px = window.x[corners] - (near_column.astype(dtype) + 0.5)[:, None]
    py = window.y[corners] - (near_row.astype(dtype) + 0.5)[:, None]
    down_pair = is_down[:, None]
    along, across = jnp.where(down_pair, py, px), jnp.where(down_pair, px, py)

    # Crossing of edge k (corners k+1 -> k+2) with the line through the two centres.
    crossings, steep, meets = [], [], []
    for k in range(3):
        b, c = (k + 1) % 3, (k + 2) % 3
        d_along = along[:, c] - along[:, b]
        d_across = across[:, c] - across[:, b]
        cuts = ~_same_sign(across[:, b], across[:, c])
        numerator = along[:, b] * d_across - across[:, b] * d_along
        crossing = sign * safe_divide(numerator, jnp.where(cuts, d_across, 0))
        crossings.append(crossing)
        meets.append(cuts)
        steep.append(jnp.abs(d_across) >= jnp.abs(d_along))
    crossings = jnp.stack(crossings, axis=1)  # (N, 3)
    meets = jnp.stack(meets, axis=1)
    steep = jnp.stack(steep, axis=1)
    ranked = jnp.where(meets, jax.lax.stop_gradient(crossings), -jnp.inf)
    edge = jnp.argmax(ranked, axis=1)
    chosen = jnp.take_along_axis(crossings, edge[:, None], axis=1)[:, 0]
    pick = jax.nn.one_hot(edge, 3, dtype=bool)
    usable = jnp.any(pick & meets & steep & silhouette.T[face], axis=1)
    stopped = jax.lax.stop_gradient(chosen)
    usable = (
        valid & usable & (stopped > -_CROSSING_SLACK) & (stopped < 1 + _CROSSING_SLACK)
    )
    near = jnp.where(first_near, pixel0, pixel1)
    far = jnp.where(first_near, pixel1, pixel0)
    return _Blends(near, far, 0.5 - jnp.clip(chosen, 0, 1), usable), count


def walk_capacity(capacity: int | None, height: int, width: int) -> int:
    """The crossings `SilhouetteWalk` examines: `capacity`, or for `None` four per pixel
    (an outline crossing every pair of the image twice, with hidden contours)."""
    return max(int(capacity), 1) if capacity is not None else 4 * height * width


# The blend over a list whose blending slots are counted only at run time (the native walk's
# slot per pixel pair, under a transform): the smallest of these lengths, and the whole
# list, that holds them all (`_blend_lengths`).
_FIRST_BLEND_LENGTH = 8192
_BLEND_LENGTH_FACTOR = 16


def _blend_lengths(num_slots: int) -> tuple[int, ...]:
    """The prefix lengths `antialias_colour` chooses from for a list of `num_slots` slots:
    `8192 x 16^k` up to a quarter of the list, then the whole list."""
    lengths = []
    length = _FIRST_BLEND_LENGTH
    while 4 * length <= num_slots:
        lengths.append(length)
        length *= _BLEND_LENGTH_FACTOR
    return (*lengths, num_slots)


def antialias_colour(
    colour: Float[Array, "C H W"],
    gbuffer: GBuffer,
    mesh: Mesh,
    pairs: SilhouettePairs | None,
    corner_colour: CornerColours | None = None,
    background: Float[Array, " C"] | None = None,
    select_by_count: bool = False,
) -> tuple[Float[Array, "C H W"], Int[Array, ""]]:
    """`antialias` without argument checks, the continuous half: `colour` blended over the
    `pairs` that `silhouette_pairs` found (`None`: `CentreTriangle`, which finds its pairs
    here; `mesh` as the rasterizer saw it, padded: its vertices are those of
    `gbuffer.clip`), sub-pixel parts coloured by `corner_colour` (per padded face corner;
    `None`: the inner pixel's colour), gaps showing `background` (`None`: 0). Also returns
    the size of the rule's work list (`SilhouetteWalk`: the crossings; a capacity below it
    leaves crossings out: the caller reports the overflow).

    `select_by_count`: the list is long and its blending slots (first in it) are counted only
    at run time (`pairs.num_blends` traced: the native walk's slot per pixel pair under
    `jit`), so the blend runs over the shortest prefix of `_blend_lengths` that holds them,
    chosen at run time (`lax.switch`; under `vmap`, where the count is batched, every
    prefix is evaluated and the right one selected): a frame with a few thousand silhouette
    pairs pays for 8192 slots, not `4 H W`. The same numbers as the whole list, in value,
    forward and reverse derivatives."""
    channels, height, width = colour.shape
    if height * width < 2 or mesh.num_faces == 0:  # no pair of pixels, or no edge
        return colour, jnp.zeros((), jnp.int32)
    if background is None:
        background = jnp.zeros(channels, colour.dtype)
    window = _window_vertices(gbuffer.clip.astype(colour.dtype), width, height)
    background = background.astype(colour.dtype)
    if pairs is None:
        blends, count = _centre_triangle_blends(gbuffer, mesh, window)
        return _apply_blends(colour, blends, background), count

    def blended(colour, pairs, corner_colour=corner_colour):
        slots = pair_slots(pairs, mesh, width)
        alpha, u = blend_weights(slots, window)
        part_colour = None
        if corner_colour is not None:
            part_colour = _part_colours(slots, u, corner_colour, mesh.num_faces, colour.dtype)
        blends = _Blends(slots.inner, slots.outer, alpha, slots.usable, slots.kind, part_colour)
        return _apply_blends(colour, blends, background)

    lengths = _blend_lengths(pairs.usable.shape[0]) if select_by_count else ()
    if len(lengths) < 2:
        return blended(colour, pairs), pairs.count
    # Every blending slot lies in the first `num_blends` ones (`SilhouettePairs`).
    choice = jnp.sum(pairs.num_blends > jnp.asarray(lengths[:-1], jnp.int32))
    first = longer = corner_colour
    if callable(corner_colour):
        # The corners are shaded outside the branches (each would otherwise hold, and
        # compile, a copy of the shading): every corner of the mesh once, unless the mesh
        # has more corners than the first prefix's slots; then the first prefix shades its
        # slots' own corners, and the table for the longer ones is shaded only when one of
        # them is chosen.
        def table():
            return _corner_table(corner_colour, mesh.num_faces)

        if _table_is_cheaper(lengths[0], mesh.num_faces):
            first = longer = table()
        else:
            shape = jax.eval_shape(table)
            longer = jax.lax.cond(
                choice > 0, table, lambda: jnp.zeros(shape.shape, shape.dtype)
            )
    def prefix(length, part):
        return lambda colour, pairs: blended(colour, _in_slots(pairs, length), part)

    branches = [prefix(n, first if k == 0 else longer) for k, n in enumerate(lengths)]
    return jax.lax.switch(choice, branches, colour, pairs), pairs.count


def antialias(
    colour: Float[Array, "C H W"],
    gbuffer: GBuffer,
    mesh: Mesh,
    camera: Camera,
    *,
    capacity: int | None = None,
    rule: AbstractSilhouetteRule | None = None,
    rasterizer: AbstractRasterizer | None = None,
    corner_colour: Float[Array, "C F 3"] | None = None,
    background: Float[Array, " C"] | float = 0.0,
) -> Float[Array, "C H W"]:
    """Analytic silhouette antialiasing of a rendered image (after Laine et al. 2020,
    sec. 3.4), the blend of each pixel pair taken from the silhouette edge that crosses it.

    Pixel pairs straddling a silhouette edge are blended by the edge's approximate coverage;
    the blend is differentiable with respect to the edge's clip-space vertex positions, which
    are those the rasterizer used (`gbuffer.clip`, as nvdiffrast's `antialias` takes the
    clip-space positions given to `rasterize`): gradients of the result reach `mesh.vertices`
    and `camera` through silhouettes, by way of the G-buffer (see the module notes of
    `jaxnorm.renderer._antialias` for the algorithm). Two compiled programs, as `rasterize`
    has: the pairs to blend (`silhouette_pairs`, no gradient), then the blend with its
    weights from `gbuffer.clip`; a gradient reruns the first as it is.

    **Arguments:**

    - `colour`: `(C, H, W)` any channels (channels first), for example `shade`'s output with
      the background filled in.
    - `gbuffer`: the `rasterize` output the colour was computed from.
    - `mesh`, `camera`: those given to `rasterize`; the mesh gives the edge topology
      (`Mesh.opposite`, built when the Mesh is made from concrete faces), the camera the image
      size; the vertex positions come from `gbuffer.clip`.
    - `capacity`: static number of silhouette crossings the pure-JAX walk examines
      (`Capacities.antialias_pairs`, sized by `jaxnorm.capacities`); `None`: counted now
      when `mesh` and `camera` are concrete, else four per pixel. Ignored by
      `CentreTriangle` and by the native walk, which has no work list.
    - `rule`: `jaxnorm.renderer.SilhouetteWalk()` (default) or
      `jaxnorm.renderer.CentreTriangle()` (nvdiffrast's rule).
    - `rasterizer`: who walks the silhouette edges: `NativeRasterizer()` (a C++ kernel, no
      capacity) or `ScanlineRasterizer()` (pure JAX, with `capacity`); default as for
      `rasterize`. Both find the same pairs.
    - `corner_colour`: `(C, F, 3)` the colour at each face corner (channel, face, corner),
      for parts narrower than a pixel that no pixel centre shows (`SilhouetteWalk`; see the
      module notes): `jaxnorm.renderer.corner_colours` shades them as `render` does.
      `None`: such a part takes the colour of the pixel beside it, so it blends nothing
      and its coverage has no gradient.
    - `background`: scalar or `(C,)`, what a see-through gap narrower than a pixel shows
      (the colour behind every surface; `render`'s is 0).

    **Returns:**

    The antialiased `(C, H, W)` image. A capacity below the crossings the image needs raises
    a `ValueError` with the count (under `jit`, an equinox runtime error, checked in a small
    program of its own: the antialiasing program has no host callback and can enter JAX's
    persistent compilation cache).

    **Example:**

    ```python
    gbuffer = jaxnorm.rasterize(mesh, camera, caps)
    colour = jaxnorm.shade(jaxnorm.pixel_normals(gbuffer), gbuffer.position, camera.eye, light,
                           jaxnorm.Material())
    colour = jnp.where(gbuffer.coverage, colour, 0)
    image = jaxnorm.antialias(colour, gbuffer, mesh, camera, capacity=caps.antialias_pairs)
    ```
    """
    if not isinstance(gbuffer, GBuffer):
        raise ValueError(f"`gbuffer` must be a jaxnorm.GBuffer; got {type(gbuffer).__name__}.")
    check_scene(mesh, camera)
    rule = check_rule(True if rule is None else rule)
    colour = jnp.asarray(colour)
    expected = gbuffer.triangle.shape
    size = (camera.height, camera.width)
    if colour.ndim != 3 or colour.shape[1:] != expected or size != expected:
        raise ValueError(
            f"`colour` must have shape (C, {expected[0]}, {expected[1]}) (channels first, the "
            f"G-buffer's and camera's size); got {colour.shape} for a "
            f"{camera.height}x{camera.width} camera."
        )
    if not jnp.issubdtype(colour.dtype, jnp.floating):
        raise ValueError(f"`colour` must be floating point; got {colour.dtype}.")
    check_topology(mesh)
    # The program sees the mesh as `rasterize` did, padded to its size bucket (so meshes of
    # similar sizes share it): its vertices are the G-buffer's.
    padded = padded_mesh(mesh)
    if gbuffer.clip.shape[-1] != padded.vertices.shape[0]:
        raise ValueError(
            f"The G-buffer holds the clip positions of {gbuffer.clip.shape[-1]} vertices, not "
            f"those of this mesh ({mesh.vertices.shape[0]} vertices, "
            f"{padded.vertices.shape[0]} as rasterized): pass the mesh given to rasterize."
        )
    if capacity is not None and int(capacity) < 1:
        raise ValueError(f"`capacity` must be positive or None; got {capacity}.")
    native = not check_rasterizer(rasterizer).uses_work_lists
    given = capacity
    if native or not rule.needs_capacity():
        capacity = None
    elif capacity is None and not is_traced((mesh, camera)):
        with jax.ensure_compile_time_eval():
            capacity = crossing_bucket(int(counted_crossings(padded, camera)))
    # The discrete half in a program of its own without gradients (a gradient runs it again
    # as it is), then the blend.
    # (In the colour's dtype, in which the blend weights are evaluated.)
    stopped = without_gradient(
        (gbuffer.triangle, gbuffer.depth, padded, gbuffer.clip.astype(colour.dtype))
    )
    pairs = _silhouette_pairs(*stopped, capacity, rule, native)
    num_blends = None if pairs is None else known_int(pairs.num_blends)
    if num_blends is not None:
        # The blend over the pairs found (a coarse bucket of their number), not every slot.
        pairs = resized_pairs(pairs, crossing_bucket(num_blends))
    elif native and given is not None and rule.needs_capacity():
        # Traced: the native walk's list (a slot per pixel pair) cut to the capacity given.
        pairs = resized_pairs(pairs, walk_capacity(given, *expected))
    channels = colour.shape[0]
    background = jnp.broadcast_to(jnp.asarray(background, colour.dtype), (channels,))
    if corner_colour is not None:
        corner_colour = jnp.asarray(corner_colour)
        if corner_colour.shape != (channels, mesh.num_faces, 3):
            raise ValueError(
                f"`corner_colour` must have shape (C, F, 3) = ({channels}, {mesh.num_faces}, "
                f"3) (the colour's channels, the mesh's faces, corners); got "
                f"{corner_colour.shape}."
            )
        corner_colour = padded_corner_colours(corner_colour, padded.num_faces)
    # Traced, native, no capacity: the whole list, the blend choosing its prefix at run time.
    select_by_count = pairs is not None and num_blends is None and native and given is None
    out, count = _antialias(
        colour, gbuffer, padded, pairs, corner_colour, background, select_by_count
    )
    if not rule.needs_capacity() or (native and (num_blends is not None or given is None)):
        return out  # no list was cut
    available = walk_capacity(given if native else capacity, *expected)
    if isinstance(count, jax.core.Tracer):  # inside jit: the check is staged
        return raise_flags(out, (count > available)[None], (_TOO_MANY_CROSSINGS,))
    if int(count) > available:
        raise ValueError(
            f"antialias: the image has {int(count)} silhouette crossings, more than "
            f"`capacity` = {available}; pass a larger capacity (jaxnorm.capacities sizes it) "
            "or None."
        )
    return out


_TOO_MANY_CROSSINGS = (
    "antialias: the image has more silhouette crossings than `capacity`; pass a larger "
    "capacity (jaxnorm.capacities sizes it) or None."
)

# `count_crossings` as one compiled program, shared by its callers.
counted_crossings = eqx.filter_jit(count_crossings)
_silhouette_pairs = eqx.filter_jit(silhouette_pairs)


@eqx.filter_jit
def _antialias(colour, gbuffer, mesh, pairs, corner_colour, background, select_by_count):
    """The antialiased image and the rule's work-list size (the caller checks it: no host
    callback here, so the program can enter JAX's persistent compilation cache)."""
    return antialias_colour(
        colour, gbuffer, mesh, pairs, corner_colour, background, select_by_count
    )


def padded_corner_colours(corner_colour: Float[Array, "C F 3"], num_faces: int):
    """`corner_colour` for the mesh padded to `num_faces` faces (the padding's are 0)."""
    missing = num_faces - corner_colour.shape[1]
    return jnp.pad(corner_colour, ((0, 0), (0, missing), (0, 0))) if missing else corner_colour
