"""The rasterization stage: a per-pixel G-buffer resolved by the z-buffer before any shading.

`rasterize` walks the scene as a scanline rasterizer does (near-plane clipping, triangle
setup, one span per (triangle, row), one fragment per covered pixel of a span; see
`jaxnorm.renderer._raster`), computes each fragment's depth only, resolves visibility with
the z-buffer, and then gathers per **visible pixel** what the later stages need: the
triangle, the span and the pixel's span parameter `t`, the depth and the world position.
Normals and colours are computed afterwards, once per pixel (`pixel_normals`, `shade`).
"""

from typing import Literal, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Float, Int

from .._camera import Camera
from .._io import Mesh
from .._numerics import safe_divide
from . import _raster
from ._buckets import padded_mesh, round_up, span_bucket

# Channels of the per-corner attributes after X, Y, Z: world position, then normal.
POSITION = slice(3, 6)
NORMAL = slice(6, 9)

Cull = Literal["none", "back", "front"]


class Capacities(NamedTuple):
    """Static sizes of the renderer's work lists.

    - `spans`: (triangle, row) pairs.
    - `fragments`: covered pixels summed over triangles, before the depth test.
    - `span_length`: pixels of the longest span (used only by recurrent methods, whose
      scanline loop runs `span_length` steps for every span).
    - `near_clipping`: clip triangles against the near plane (each face then costs two
      primitives in triangle setup). `jaxnorm.capacities` turns it off when no triangle
      crosses the near plane; a scene that needs it while it is off raises an error.
    - `antialias_pairs`: neighbouring pixel pairs that `antialias` examines (pairs with
      different triangles whose nearer triangle has a silhouette edge); `None` means every
      pair of the image (always enough, slower).
    """

    spans: int
    fragments: int
    span_length: int
    near_clipping: bool = True
    antialias_pairs: int | None = None


def checked_capacities(capacities) -> Capacities:
    """`capacities` as a `Capacities` of Python ints and bools; positive sizes."""
    values = tuple(capacities)
    if len(values) < 3 or len(values) > 5:
        raise ValueError(
            "Capacities need (spans, fragments, span_length[, near_clipping[, antialias_pairs]]); "
            f"got {values}."
        )
    caps = Capacities(*(int(c) for c in values[:3]), *map(bool, values[3:4]))
    if len(values) == 5 and values[4] is not None:
        caps = caps._replace(antialias_pairs=int(values[4]))
    sizes = caps[:3] + (() if caps.antialias_pairs is None else (caps.antialias_pairs,))
    if min(sizes) < 1:
        raise ValueError(f"Capacities must be positive; got {caps}.")
    return caps


class SpanTable(eqx.Module):
    """The spans of a scene, one slot per (primitive, row), component-first.

    - `face`: `(S,)` mesh face of the span.
    - `row`: `(S,)` pixel row.
    - `column_start`, `num_columns`: first covered column and covered pixels.
    - `x_left`, `width`: window `x` of the left end at the row centre and `x_right - x_left`.
    - `normal_left`, `normal_right`: `(3, S)` the end normals, interpolated along the edges
      in screen space (not yet normalized; the normal stage normalizes them exactly).
    - `valid`: `(S,)` the slot holds a real span.
    """

    face: Int[Array, " S"]
    row: Int[Array, " S"]
    column_start: Int[Array, " S"]
    num_columns: Int[Array, " S"]
    x_left: Float[Array, " S"]
    width: Float[Array, " S"]
    normal_left: Float[Array, "3 S"]
    normal_right: Float[Array, "3 S"]
    valid: Bool[Array, " S"]


class GBuffer(eqx.Module):
    """What `rasterize` returns: the visible surface at every pixel, plus the span table.

    Per-pixel arrays have shape `(H, W)` (vectors `(3, H, W)`, channels first); row 0 is the
    top of the image.

    - `triangle`: mesh face visible at the pixel, -1 where nothing covers it.
    - `depth`: window depth in `[0, 1]` of the visible fragment; 1 (the cleared depth buffer)
      where uncovered.
    - `span`: slot in `spans` of the visible fragment's span (its triangle and row), -1 where
      uncovered.
    - `t`: the span parameter `(x - x_left) / (x_right - x_left)` at the pixel centre, 0 where
      uncovered.
    - `local`: the pixel's number along its span (0 at the span's first covered pixel), the
      step count of a recurrent method (eq. 13); 0 where uncovered.
    - `position`: `(3, H, W)` world position (screen-space linear, as the span's ends and
      `t` give it), 0 where uncovered.
    - `clip`: `(4, V)` clip coordinates `x, y, z, w` of the mesh's vertices, the positions
      the rasterizer projected (as nvdiffrast passes `antialias` the clip-space positions
      `rasterize` used). `V` is the vertex count the rasterizer saw: the mesh's own vertices
      first, then the padding of its size bucket.
    - `spans`: the `SpanTable`.
    - `num_spans`, `num_fragments`, `longest_span`, `num_crossing`: what the scene needed
      (int32 scalars): spans, fragments before the depth test, the longest span in pixels,
      and triangles crossing the near plane.
    - `span_length`: static, `capacities.span_length` (the steps of a recurrent method's loop).

    Gradients flow to `depth`, `t`, `position` and `clip` (and to the span table) from vertex
    positions and the camera; the discrete choices (coverage, the winning fragment) have none.
    """

    triangle: Int[Array, "H W"]
    depth: Float[Array, "H W"]
    span: Int[Array, "H W"]
    t: Float[Array, "H W"]
    local: Int[Array, "H W"]
    position: Float[Array, "3 H W"]
    clip: Float[Array, "4 V"]
    spans: SpanTable
    num_spans: Int[Array, ""]
    num_fragments: Int[Array, ""]
    longest_span: Int[Array, ""]
    num_crossing: Int[Array, ""]
    span_length: int = eqx.field(static=True)

    @property
    def coverage(self) -> Bool[Array, "H W"]:
        """A fragment is visible at the pixel."""
        return self.triangle >= 0


def float_dtype(*trees):
    """The floating dtype that the arrays of `trees` promote to (the default float if none)."""
    leaves = [
        leaf
        for leaf in jax.tree_util.tree_leaves(trees)
        if hasattr(leaf, "dtype") and jnp.issubdtype(leaf.dtype, jnp.floating)
    ]
    return jnp.result_type(*leaves) if leaves else jnp.result_type(float)


def is_traced(tree) -> bool:
    """Any leaf of `tree` is a JAX tracer (we are inside jit/vmap/grad of it)."""
    return any(isinstance(leaf, jax.core.Tracer) for leaf in jax.tree_util.tree_leaves(tree))


def check_scene(
    mesh: Mesh, camera: Camera, *, concrete: str | None = None, advice: str = ""
) -> None:
    """Raise a `ValueError` naming the problem unless `mesh` is a `jaxnorm.Mesh` and `camera`
    a `jaxnorm.Camera`; with `concrete` (the calling function's name), also when either is
    traced (inside jit/vmap/grad), which that function cannot work with (`advice` ends the
    message)."""
    if not isinstance(mesh, Mesh):
        raise ValueError(f"`mesh` must be a jaxnorm.Mesh; got {type(mesh).__name__}.")
    if not isinstance(camera, Camera):
        raise ValueError(f"`camera` must be a jaxnorm.Camera; got {type(camera).__name__}.")
    if concrete is not None and is_traced((mesh, camera)):
        raise ValueError(
            f"{concrete}() needs concrete mesh and camera values; call it outside "
            f"jit/vmap/grad{advice}."
        )


def check_cull(cull: str) -> None:
    if cull not in ("none", "back", "front"):
        raise ValueError(f"Unknown cull mode {cull!r}; use 'none', 'back' or 'front'.")


def clip_vertices(mesh: Mesh, camera: Camera, dtype) -> Float[Array, "4 V"]:
    """The mesh's vertices in clip coordinates, `(4, V)` component-first: the positions the
    rasterizer projects (one vertex shader run per vertex, as OpenGL does), kept in the
    G-buffer for `antialias`."""
    matrix = camera.matrix().astype(dtype)
    return matrix[:, :3] @ mesh.vertices.astype(dtype).T + matrix[:, 3:]


def _project(
    vertex_clip: Float[Array, "4 V"], mesh: Mesh, dtype, near_clipping: bool, with_attributes: bool
):
    """Corners to clip space and near clipping.

    Returns `(clip, attributes, valid, face, num_crossing)` (`attributes`: world position and
    normal, or no channel without `with_attributes`). Without clipping, triangles with a
    corner in front of the near plane are dropped and counted in `num_crossing`."""
    corners = mesh.faces.T  # (3, F)
    clip = _raster.gather(vertex_clip, corners)  # (4, 3, F)
    if with_attributes:
        positions = _raster.gather(mesh.vertices.astype(dtype).T, corners)  # (3, 3, F)
        normals = jnp.transpose(mesh.normals.astype(dtype), (2, 1, 0))  # (3, 3, F)
        attributes = jnp.concatenate([positions, normals], axis=0)
    else:
        attributes = jnp.zeros((0,) + clip.shape[1:], dtype)
    behind = clip[2] + clip[3] < 0  # (3, F): corner in front of the near plane
    num_crossing = jnp.sum(jnp.any(behind, axis=0) & ~jnp.all(behind, axis=0)).astype(jnp.int32)
    if near_clipping:
        clip, attributes, valid = _raster.clip_near(clip, attributes)
        face = jnp.arange(valid.shape[0], dtype=jnp.int32) // 2
    else:
        valid = ~jnp.any(behind, axis=0)
        face = jnp.arange(valid.shape[0], dtype=jnp.int32)
    return clip, attributes, valid, face, num_crossing


def setup(
    mesh: Mesh,
    camera: Camera,
    cull: str,
    dtype,
    near_clipping: bool = True,
    *,
    attributes: bool = True,
):
    """Triangle setup: `(primitives, face of each primitive, triangles crossing near, the
    vertices' clip coordinates)`. With `attributes=False` the primitives carry window
    coordinates only (what counting the work needs: a program a third the size)."""
    vertex_clip = clip_vertices(mesh, camera, dtype)
    clip, corner_data, valid, face, crossing = _project(
        vertex_clip, mesh, dtype, near_clipping, attributes
    )
    if not attributes:
        # With attributes, a primitive whose attributes are not finite is dropped (see
        # `setup_triangles`); without them the same primitives are, so that every stage sees
        # the same triangles. (Non-finite positions give non-finite window coordinates,
        # which `setup_triangles` drops either way: the normals are what is left.)
        valid = valid & jnp.all(jnp.isfinite(mesh.normals), axis=(1, 2))[face]
    prims = _raster.setup_triangles(clip, corner_data, valid, camera.width, camera.height, cull)
    return prims, face, crossing, vertex_clip


# The counting pass runs first at a guessed span capacity, which depends only on the mesh's
# (padded) face count and the image height: every view of a mesh at one image size shares
# that program, and a second pass (at the exact capacity, rounded up) is only needed when
# the guess is short. 2^18 spans (about 20 MB of span tables, by `jaxnorm._memory`'s
# estimate) hold the views of meshes up to 100k faces at 512^2 that the first-frame
# benchmark renders.
_SPAN_GUESS_LIMIT = 2**18


def span_guess(mesh: Mesh, camera: Camera) -> int:
    """Two primitives per face (near clipping) of at most `height` rows each, capped."""
    return round_up(min(2 * mesh.num_faces * camera.height, _SPAN_GUESS_LIMIT), 1)


@eqx.filter_jit
def _count(mesh: Mesh, camera: Camera, cull: str, span_capacity: int, also):
    """`(spans, crossing, fragments, longest, also)`: `spans` (the total the scene needs) and
    `crossing` are exact at any capacity; the fragment counts only when `spans` fits; `also`
    is `also(mesh, camera)` (0 for `None`), counted in the same program."""
    prims, _, crossing, _ = setup(mesh, camera, cull, float_dtype(mesh, camera), attributes=False)
    spans, total = _raster.make_spans(prims, span_capacity, camera.width)
    extra = jnp.zeros((), jnp.int32) if also is None else also(mesh, camera)
    return total, crossing, jnp.sum(spans.num_columns), jnp.max(spans.num_columns), extra


def exact_counts(
    mesh: Mesh, camera: Camera, cull: str, also=None
) -> tuple[int, int, int, int, int]:
    """Spans, fragments, the longest span and the triangles crossing the near plane that the
    scene needs (the maximum over a camera batch), and the maximum of `also(mesh, camera)`
    (an int32 count of the scene, such as the antialias work list; 0 for `None`), computed
    in the same program: a first frame compiles one counting program, not two."""
    if mesh.num_faces == 0:
        return 0, 0, 0, 0, 0
    views = camera_views(camera)

    def count_views(span_capacity: int) -> np.ndarray:
        """`(views, 5)` the counts of every view at `span_capacity`."""
        return np.array(
            [[int(v) for v in _count(mesh, c, cull, span_capacity, also)] for c in views]
        )

    # Always in this context (which `capacities` needs inside an outer `jit`): a compiled
    # program is cached per context, so every caller then shares the same programs.
    with jax.ensure_compile_time_eval():
        guess = span_guess(mesh, camera)
        counted = count_views(guess)
        spans = int(counted[:, 0].max())
        if spans > guess:  # the fragments of some view were not all counted
            counted = count_views(span_bucket(spans))
    spans, crossing, fragments, longest, extra = (int(v) for v in counted.max(axis=0))
    return spans, fragments, longest, crossing, extra


def exact_span_count(mesh: Mesh, camera: Camera, cull: str) -> int:
    """The spans one view of the scene needs (the first pass of `exact_counts` alone)."""
    if mesh.num_faces == 0:
        return 0
    with jax.ensure_compile_time_eval():  # the context of `exact_counts`: the same program
        return int(_count(mesh, camera, cull, span_guess(mesh, camera), None)[0])


def camera_views(camera: Camera) -> list[Camera]:
    """The views of a camera batch (any leading batch shape) one by one, leaves on the host.

    The capacity pre-passes loop over them: every view reuses the single-view compilation
    (a `vmap` would compile the counting programs again for every batch size)."""
    if camera.eye.ndim == 1:
        return [camera]
    flat = jax.tree_util.tree_map(np.asarray, flatten_cameras(camera))
    return [
        jax.tree_util.tree_map(lambda v, k=k: v[k], flat) for k in range(flat.eye.shape[0])
    ]


def flatten_cameras(camera: Camera) -> Camera:
    """A camera batch with any leading batch shape as one batch axis."""
    batch = camera.eye.shape[:-1]
    return jax.tree_util.tree_map(lambda v: v.reshape((-1,) + v.shape[len(batch) :]), camera)


def rasterize(
    mesh: Mesh, camera: Camera, capacities: Capacities, *, cull: Cull = "none"
) -> GBuffer:
    """Rasterize `mesh` seen by `camera` into a G-buffer, visibility resolved by the z-buffer.

    Work follows spans and fragments (covered pixels before the depth test): each fragment
    gets only its depth; after the depth test (`glDepthFunc(GL_LESS)` in submission order:
    the nearest depth wins, ties go to the lower face index), everything else is gathered
    once per pixel. Two compiled programs: the discrete half (`resolve_visibility`: spans,
    fragments, the depth test; no gradient) and the continuous half (`visible_surface`:
    depth, `t` and positions of the visible pixels from the differentiable geometry), so
    that `jax.grad` runs the first as the forward compiled it and linearizes the second.

    **Arguments:**

    - `mesh`: a `jaxnorm.Mesh`.
    - `camera`: a `jaxnorm.Camera` (image size, OpenGL-style projection).
    - `capacities`: static work-list sizes, from `jaxnorm.capacities(mesh, camera)`. The
      counts the scene needed come back in the G-buffer: compare them to the capacities
      (`render` does, with a clear error) because slots beyond a capacity do not exist.
    - `cull`: `"none"` (OpenGL's default), `"back"` or `"front"` (counter-clockwise front).

    **Returns:**

    A `GBuffer`. Conventions: pixel `(i, j)` has its centre at window `(j + 0.5, i + 0.5)`;
    a centre on an edge follows the top-left rule; attributes are linear in screen space
    (GLSL `noperspective`). Triangles crossing the near plane are clipped (when
    `capacities.near_clipping`), fragments beyond the far plane discarded, zero-area and
    non-finite triangles cover nothing. The compiled program sees the mesh padded to
    coarse face and vertex counts (powers of four from 2048; zero-area faces after the real
    ones, which change nothing in the result), so that meshes of similar sizes share it.

    **Example:**

    ```python
    mesh = jaxnorm.load_mesh("icosphere:3")
    camera = jaxnorm.Camera([0, 0, 3], [0, 0, 0], width=64, height=64)
    gbuffer = jaxnorm.rasterize(mesh, camera, jaxnorm.capacities(mesh, camera))
    ```
    """
    check_scene(mesh, camera)
    check_cull(cull)
    # Padded to its size bucket: meshes of similar sizes share the compiled program.
    return rasterize_unchecked(padded_mesh(mesh), camera, checked_capacities(capacities), cull)


def _depth_rows(left: list[Array], right: list[Array]) -> list[Array]:
    """`[x_left, width, z_left, z_right]` of spans whose ends have channels `left`, `right`:
    what a fragment's or a pixel's `t` and depth are computed from (`_span_point`)."""
    return [left[_raster.X], right[_raster.X] - left[_raster.X], left[_raster.Z],
            right[_raster.Z]]


def _span_point(column: Int[Array, " N"], rows: list[Array], valid: Bool[Array, " N"]):
    """`(t, depth)` at the centre of pixel column `column` on spans of `_depth_rows` `rows`
    (gathered per point): `t = (x - x_left) / width`, 0 where not `valid` (padding slots
    extrapolate far past their span), and the window depth there. Both halves of
    rasterization compute them here, the discrete one per fragment and the continuous one
    per visible pixel, so the two agree to the bit."""
    x_left, width, z_left, z_right = rows
    x = column.astype(x_left.dtype) + 0.5
    t = jnp.where(valid, safe_divide(x - x_left, width), 0)
    return t, z_left + t * (z_right - z_left)


def _table(ends, face, row, column_start, num_columns, valid):
    """`(table, left, right)`: the `SpanTable` of spans with end data `ends` (`(2 C, S)`, as
    `_raster.Spans.ends`) and the given integer columns, and the ends' channel lists."""
    ends = _raster.unstack(ends)
    left, right = ends[: len(ends) // 2], ends[len(ends) // 2 :]
    x_left, width, _, _ = _depth_rows(left, right)
    table = SpanTable(
        face=face,
        row=row,
        column_start=column_start,
        num_columns=num_columns,
        x_left=x_left,
        width=width,
        normal_left=jnp.stack(left[NORMAL]),
        normal_right=jnp.stack(right[NORMAL]),
        valid=valid,
    )
    return table, left, right


def span_table(prims: _raster.Primitives, face: Int[Array, " P"], capacity: int, width: int):
    """The spans of `prims` (primitive `p` of mesh face `face[p]`) in `capacity` slots.

    Returns `(spans, num_spans, table, depth_rows, position_rows)`: the `_raster.Spans`, the
    spans the scene needs, the `SpanTable`, and what a pixel of a span reads for its depth
    (`(4, S)`: `x_left`, width, `z_left`, `z_right`) and position (`(6, S)`: left then right
    end), each materialized."""
    spans, num_spans = _raster.make_spans(prims, capacity, width)
    table, left, right = _table(
        spans.ends, face[spans.primitive], spans.row, spans.column_start, spans.num_columns,
        spans.valid,
    )
    # What a fragment needs for its depth, and what a visible pixel needs, each gathered
    # row by row from one span table.
    depth_rows = jnp.stack(_depth_rows(left, right))
    position_rows = jnp.stack(left[POSITION] + right[POSITION])
    # Materialize the span tables: otherwise XLA fuses the span computation into each
    # gather and redoes it per fragment.
    depth_rows, position_rows, spans, table = _raster.materialize(
        (depth_rows, position_rows, spans, table)
    )
    return spans, num_spans, table, depth_rows, position_rows


class Visibility(eqx.Module):
    """The discrete half of rasterization: which span and pixel of it each pixel shows.

    What the z-buffer decided and the work lists' integer bookkeeping, computed from the
    geometry without gradients (`resolve_visibility`). The continuous half,
    `visible_surface`, re-evaluates depth, span parameter and position from these indices
    and the differentiable geometry. A gradient therefore never linearizes the enumeration
    of spans and fragments or the depth test: its program is the continuous half only, and
    the discrete half is the forward's own compiled program, run again.

    - `span_half`: `(S,)` the triangle half (`2 p + h` of primitive `p`, see
      `_raster.Primitives`) of each span slot; `span_row`, `column_start`, `num_columns`,
      `span_valid`: `(S,)` as in `SpanTable`.
    - `pixel_span`: `(H W,)` span slot of the visible fragment, -1 where uncovered;
      `pixel_local`: its pixel number along the span (0 where uncovered).
    - `triangle`: `(H, W)` mesh face of the visible fragment, -1 where uncovered.
    - `depth`: `(H, W)` window depth of the visible fragment (1 where uncovered), no
      gradient: for the discrete work of later stages (the silhouettes' depth tests).
    - `clip`: `(4, V)` the vertices' clip coordinates it projected (as `GBuffer.clip`), no
      gradient.
    - `num_spans`, `num_fragments`, `longest_span`, `num_crossing`: as in `GBuffer`.
    """

    span_half: Int[Array, " S"]
    span_row: Int[Array, " S"]
    column_start: Int[Array, " S"]
    num_columns: Int[Array, " S"]
    span_valid: Bool[Array, " S"]
    pixel_span: Int[Array, " HW"]
    pixel_local: Int[Array, " HW"]
    triangle: Int[Array, "H W"]
    depth: Float[Array, "H W"]
    clip: Float[Array, "4 V"]
    num_spans: Int[Array, ""]
    num_fragments: Int[Array, ""]
    longest_span: Int[Array, ""]
    num_crossing: Int[Array, ""]


def without_gradient(tree):
    """`tree` with `jax.lax.stop_gradient` on its floating arrays (other leaves unchanged).

    Applied before calling a jitted discrete stage: the stage's inputs then carry symbolic
    zero tangents, so `jax.grad` runs the stage's compiled forward program as it is instead
    of compiling a linearized copy of it."""

    def stop(leaf):
        return jax.lax.stop_gradient(leaf) if eqx.is_inexact_array(leaf) else leaf

    return jax.tree_util.tree_map(stop, tree)


def visibility_of(mesh: Mesh, camera: Camera, caps: Capacities, cull: str) -> Visibility:
    """The body of `resolve_visibility`, to be traced into a discrete program (its inputs'
    gradients stopped)."""
    dtype = float_dtype(mesh, camera)
    width, height = camera.width, camera.height
    prims, face, num_crossing, vertex_clip = setup(
        mesh, camera, cull, dtype, caps.near_clipping, attributes=False
    )
    spans, num_spans = _raster.make_spans(prims, caps.spans, width)
    ends = _raster.unstack(spans.ends)
    # What a fragment reads for its depth, materialized: otherwise XLA fuses the span
    # computation into the gather and redoes it per fragment.
    depth_rows = _raster.materialize(
        jnp.stack(_depth_rows(ends[: len(ends) // 2], ends[len(ends) // 2 :]))
    )
    spans = _raster.materialize(spans)
    fragments, num_fragments = _raster.make_fragments(spans, caps.fragments, width)
    owner = fragments.span
    _, depth = _span_point(
        fragments.column, _raster.unstack(_raster.gather(depth_rows, owner)), fragments.valid
    )
    visible = fragments.valid & (depth >= 0) & (depth <= 1)
    winner = _raster.resolve_depth(fragments.pixel, depth, visible, width * height)
    # Materialized: the per-pixel gathers below would otherwise make XLA recompute each
    # fragment's chain of gathers at every pixel.
    owner, depth, local, winner = _raster.materialize((owner, depth, fragments.local, winner))
    covered = winner < caps.fragments
    index = jnp.minimum(winner, caps.fragments - 1)
    span = owner[index]
    return Visibility(
        span_half=spans.half,
        span_row=spans.row,
        column_start=spans.column_start,
        num_columns=spans.num_columns,
        span_valid=spans.valid,
        pixel_span=jnp.where(covered, span, -1),
        pixel_local=jnp.where(covered, local[index], 0),
        triangle=jnp.where(covered, face[spans.primitive[span]], -1).reshape(height, width),
        depth=jnp.where(covered, depth[index], 1).reshape(height, width),
        clip=vertex_clip,
        num_spans=num_spans,
        num_fragments=num_fragments,
        longest_span=jnp.max(spans.num_columns),
        num_crossing=num_crossing,
    )


def resolve_visibility(mesh: Mesh, camera: Camera, caps: Capacities, cull: str) -> Visibility:
    """The discrete half of `rasterize` (checked arguments, `mesh` padded): triangle setup,
    spans, fragments (depth only) and the z-buffer, without gradients (see `Visibility`).

    One jitted program; its inputs' gradients are stopped first, so that `jax.grad` reuses
    the forward's compiled program."""
    return _resolve_visibility(without_gradient(mesh), without_gradient(camera), caps, cull)


_resolve_visibility = eqx.filter_jit(visibility_of)


@eqx.filter_jit
def visible_surface(
    mesh: Mesh, camera: Camera, visibility: Visibility, caps: Capacities, cull: str
) -> GBuffer:
    """The continuous half of `rasterize`: the G-buffer of the pixels `visibility` resolved,
    depth, span parameter `t`, position and the span table's ends evaluated from the
    (differentiable) geometry, by the same operations the discrete half used for depth, so
    the two agree to the bit."""
    dtype = float_dtype(mesh, camera)
    width, height = camera.width, camera.height
    prims, face, _, vertex_clip = setup(mesh, camera, cull, dtype, caps.near_clipping)
    table, left, right = _table(
        _raster.span_ends(prims.edges, visibility.span_half, visibility.span_row),
        face[visibility.span_half // 2], visibility.span_row, visibility.column_start,
        visibility.num_columns, visibility.span_valid,
    )
    # What a visible pixel reads, gathered from one materialized table (else XLA fuses the
    # span computation into the gathers and redoes it per pixel).
    rows = jnp.stack(_depth_rows(left, right) + left[POSITION] + right[POSITION])
    rows, table = _raster.materialize((rows, table))

    # Everything below is per pixel.
    span = visibility.pixel_span
    covered = span >= 0
    gathered = _raster.unstack(_raster.gather(rows, span))
    column = jnp.arange(width * height, dtype=jnp.int32) % width
    pixel_t, pixel_depth = _span_point(column, gathered[:4], covered)
    pixel_depth = jnp.where(covered, pixel_depth, 1)
    ends = gathered[4:]
    # Channel by channel: the backward pass of `pixel_t[None] * (3, H W)` would be a reduction
    # over the channel axis, slow on XLA's CPU backend.
    position = jnp.stack(
        [jnp.where(covered, a + pixel_t * (b - a), 0) for a, b in zip(ends[:3], ends[3:])]
    )
    # The G-buffer is read many times by later stages (neighbour pairs, gathers); materialize
    # it so that XLA does not recompute the per-pixel gather chains for every reader.
    pixel_depth, pixel_t, position = _raster.materialize((pixel_depth, pixel_t, position))
    return GBuffer(
        triangle=visibility.triangle,
        depth=pixel_depth.reshape(height, width),
        span=span.reshape(height, width),
        t=pixel_t.reshape(height, width),
        local=visibility.pixel_local.reshape(height, width),
        position=position.reshape(3, height, width),
        clip=vertex_clip,
        spans=table,
        num_spans=visibility.num_spans,
        num_fragments=visibility.num_fragments,
        longest_span=visibility.longest_span,
        num_crossing=visibility.num_crossing,
        span_length=caps.span_length,
    )


def rasterize_unchecked(
    mesh: Mesh, camera: Camera, caps: Capacities, cull: str
) -> GBuffer:
    """`rasterize` for checked arguments (`caps` a `Capacities` of Python ints, `mesh`
    padded): `resolve_visibility`, then `visible_surface`, two compiled programs."""
    if mesh.num_faces == 0:
        clip = clip_vertices(mesh, camera, float_dtype(mesh, camera))
        return _empty_gbuffer(clip, camera.width, camera.height, caps.span_length)
    visibility = resolve_visibility(mesh, camera, caps, cull)
    return visible_surface(mesh, camera, visibility, caps, cull)


def _empty_gbuffer(clip, width: int, height: int, span_length: int) -> GBuffer:
    dtype = clip.dtype
    zero = jnp.zeros((), jnp.int32)
    empty_int = jnp.zeros(1, jnp.int32)
    empty = jnp.zeros(1, dtype)
    table = SpanTable(
        empty_int, empty_int, empty_int, empty_int, empty, empty,
        jnp.zeros((3, 1), dtype), jnp.zeros((3, 1), dtype), jnp.zeros(1, bool),
    )
    return GBuffer(
        triangle=jnp.full((height, width), -1, jnp.int32),
        depth=jnp.ones((height, width), dtype),
        span=jnp.full((height, width), -1, jnp.int32),
        t=jnp.zeros((height, width), dtype),
        local=jnp.zeros((height, width), jnp.int32),
        position=jnp.zeros((3, height, width), dtype),
        clip=clip,
        spans=table,
        num_spans=zero,
        num_fragments=zero,
        longest_span=zero,
        num_crossing=zero,
        span_length=span_length,
    )
