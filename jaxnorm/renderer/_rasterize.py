"""The rasterization stage: a per-pixel G-buffer resolved by the z-buffer before any shading.

The scanline rasterizer's model (near-plane clipping, triangle setup, one span per (triangle,
row), one fragment per covered pixel of a span; see `jaxnorm.renderer._raster`) in two halves:
the discrete one decides which triangle half each pixel shows (`Visibility`: the pure-JAX
program `visibility_of` here, or the native kernel; `jaxnorm.renderer._rasterizers` chooses
and composes them into `rasterize`), and the continuous one (`visible_surface`) computes per
**visible pixel**, in closed form from that half and the pixel's row, what the later stages
need: the span's ends, the pixel's span parameter `t`, depth and world position. Normals and
colours are computed afterwards, once per pixel (`pixel_normals`, `shade`).
"""

from collections.abc import Callable
from typing import Literal, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Float, Int

from .._camera import Camera
from .._io import Mesh
from .._numerics import safe_divide
from .._xla_cpu import gather, materialize, unstack
from . import _raster
from ._buckets import round_up, span_bucket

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


class GBuffer(eqx.Module):
    """What `rasterize` returns: the visible surface at every pixel.

    Every array is per pixel, `(H, W)` (vectors `(3, H, W)`, channels first); row 0 is the
    top of the image. A pixel's *span* is the scanline span of its visible triangle on the
    pixel's row (the triangle's intersection with the row centre line, from its left edge
    to its right edge), the unit over which the paper's methods interpolate normals.

    - `triangle`: mesh face visible at the pixel, -1 where nothing covers it.
    - `depth`: window depth in `[0, 1]` of the visible fragment; 1 (the cleared depth buffer)
      where uncovered.
    - `t`: the span parameter `(x - x_left) / (x_right - x_left)` at the pixel centre, 0 where
      uncovered.
    - `local`: the pixel's number along its span (0 at the span's first covered pixel), the
      step count of a recurrent method (eq. 13); 0 where uncovered.
    - `t_first`, `t_step`: the span parameter at the span's first covered pixel and its step
      from one pixel to the next, `1 / (x_right - x_left)` (where a recurrent method starts
      and how it advances); 0 where uncovered.
    - `position`: `(3, H, W)` world position (screen-space linear, as the span's ends and
      `t` give it), 0 where uncovered.
    - `normal_left`, `normal_right`: `(3, H, W)` the span's end normals, interpolated along
      the triangle's edges in screen space and not yet normalized (the normal stage
      normalizes them exactly); 0 where uncovered.
    - `clip`: `(4, V)` clip coordinates `x, y, z, w` of the mesh's vertices, the positions
      the rasterizer projected (as nvdiffrast passes `antialias` the clip-space positions
      `rasterize` used). `V` is the vertex count the rasterizer saw: the mesh's own vertices
      first, then the padding of its size bucket.
    - `num_spans`, `num_fragments`, `longest_span`, `num_crossing`: what the scene needed
      (int32 scalars): spans, fragments before the depth test, the longest span in pixels,
      and triangles crossing the near plane.
    - `span_length`: static, the steps of a recurrent method's loop (at least the longest
      span).

    Gradients flow to `depth`, `t`, `t_first`, `t_step`, `position`, the end normals and
    `clip` from vertex positions, normals and the camera; the discrete choices (coverage, the
    winning fragment, `local`) have none.
    """

    triangle: Int[Array, "H W"]
    depth: Float[Array, "H W"]
    t: Float[Array, "H W"]
    local: Int[Array, "H W"]
    t_first: Float[Array, "H W"]
    t_step: Float[Array, "H W"]
    position: Float[Array, "3 H W"]
    normal_left: Float[Array, "3 H W"]
    normal_right: Float[Array, "3 H W"]
    clip: Float[Array, "4 V"]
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


def known_int(value) -> int | None:
    """The Python int of a scalar whose value is known here, or `None`: known outside `jit`
    and `vmap`, also under an un-jitted `jax.grad` for a value without gradient (the count of
    a discrete program's output, whose inputs' gradients were stopped)."""
    try:
        return int(value)
    except (jax.errors.ConcretizationTypeError, jax.errors.TracerIntegerConversionError):
        return None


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


def _corners(vertex_clip: Float[Array, "4 V"], mesh: Mesh, dtype, with_attributes: bool):
    """Each triangle's corners: `(clip, attributes, behind, num_crossing)`, the clip
    coordinates `(4, 3, F)`, the attributes `(A, 3, F)` (world position and normal, or no
    channel without `with_attributes`), which corners are behind the near plane `(3, F)`,
    and how many triangles cross it."""
    corners = mesh.faces.T  # (3, F)
    clip = gather(vertex_clip, corners)  # (4, 3, F)
    if with_attributes:
        positions = gather(mesh.vertices.astype(dtype).T, corners)  # (3, 3, F)
        normals = jnp.transpose(mesh.normals.astype(dtype), (2, 1, 0))  # (3, 3, F)
        attributes = jnp.concatenate([positions, normals], axis=0)
    else:
        attributes = jnp.zeros((0,) + clip.shape[1:], dtype)
    behind = clip[2] + clip[3] < 0
    num_crossing = jnp.sum(jnp.any(behind, axis=0) & ~jnp.all(behind, axis=0)).astype(jnp.int32)
    return clip, attributes, behind, num_crossing


# From this many (padded) faces, triangle setup with near clipping chooses at run time to
# skip clipping where no triangle crosses the near plane (`_per_primitive`). Its programs then
# hold a second triangle setup, about 1 s more compiling (measured at 320 faces, 64^2), for
# a frame faster by about a third under `jit` without capacities (icosphere at 256^2,
# forward / forward+gradient: 10.6 / 27.8 -> 7.1 / 22.4 ms at 5120 faces, 38-49 / 83-96 ->
# 30-31 / 56-60 ms at 81920), which smaller meshes do not repay.
SKIP_CLIPPING_FACES = 4096


def _per_primitive(
    per_primitive: Callable, clip: Array, attributes: Array, behind: Bool[Array, "3 F"],
    keep: Bool[Array, " F"], near_clipping: bool, crossing: Int[Array, ""],
):
    """`(per_primitive(clip, attributes, valid), face)` over the primitives the triangles
    make, and the face of each primitive `(P,)`. `per_primitive` maps primitives' corners
    `(4, 3, n)`, `(A, 3, n)` and validity `(n,)` to arrays whose last axis is per primitive
    or per half (`n` or `2 n`); triangles not in `keep` are dropped. The primitives:

    - without `near_clipping`: `P = F`, primitive `f` is triangle `f`, dropped where a corner
      is behind the near plane (the caller checks that none crosses it);
    - with `near_clipping`: `P = 2 F`, `_raster.clip_near`'s (triangle `f` owns primitives
      `2 f` and `2 f + 1`); but from `SKIP_CLIPPING_FACES` faces, where `crossing` (the
      number of triangles crossing the near plane) is 0, primitive `f` is triangle `f` as
      without near clipping and primitives `F ...` are empty (valid False, no rows:
      `per_primitive`'s outputs padded with zeros), so that `per_primitive` does half of
      clipping's work. Both layouts keep the triangles' order (ties keep the order of
      submission). The choice is made at run time (a `jax.lax.cond`, so also under `jit`;
      under `vmap` of a batched `crossing` both ways run)."""
    num_faces = clip.shape[-1]
    in_front = ~jnp.any(behind, axis=0) & keep
    if not near_clipping:
        return per_primitive(clip, attributes, in_front), jnp.arange(num_faces, dtype=jnp.int32)

    def by_clipping(clip, attributes):
        clip, attributes, valid = _raster.clip_near(clip, attributes)
        return per_primitive(clip, attributes, valid & jnp.repeat(keep, 2))

    primitive = jnp.arange(2 * num_faces, dtype=jnp.int32)
    if num_faces < SKIP_CLIPPING_FACES:
        return by_clipping(clip, attributes), primitive // 2

    def unclipped(clip, attributes):
        out = per_primitive(clip, attributes, in_front)
        return jax.tree_util.tree_map(
            lambda a: jnp.concatenate([a, jnp.zeros_like(a)], axis=-1), out
        )

    clipped = crossing > 0
    out = jax.lax.cond(clipped, by_clipping, unclipped, clip, attributes)
    return out, jnp.where(clipped, primitive // 2, primitive % num_faces)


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
    coordinates only (what counting the work needs: a program a third the size). With
    `near_clipping`, the triangles are clipped where one crosses the near plane, and
    otherwise laid out as clipping's primitives without its work (`_per_primitive`)."""
    vertex_clip = clip_vertices(mesh, camera, dtype)
    clip, corner_data, behind, crossing = _corners(vertex_clip, mesh, dtype, attributes)
    if attributes:
        keep = jnp.ones(clip.shape[-1], bool)
    else:
        # With attributes, a primitive whose attributes are not finite is dropped (see
        # `setup_triangles`); without them the same primitives are, so that every stage sees
        # the same triangles. (Non-finite positions give non-finite window coordinates,
        # which `setup_triangles` drops either way: the normals are what is left.)
        keep = jnp.all(jnp.isfinite(mesh.normals), axis=(1, 2))

    def setup_primitives(clip, corner_data, valid):
        return _raster.setup_triangles(
            clip, corner_data, valid, camera.width, camera.height, cull
        )

    prims, face = _per_primitive(
        setup_primitives, clip, corner_data, behind, keep, near_clipping, crossing
    )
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


class Visibility(eqx.Module):
    """The discrete half of rasterization: which triangle half each pixel shows.

    What the z-buffer decided, computed from the geometry without gradients (by the pure-JAX
    scanline program, `visibility_of`, or the native kernel). The continuous half,
    `visible_surface`, re-evaluates the pixel's span, depth, span parameter and position from
    these indices and the differentiable geometry, in closed form per pixel. A gradient
    therefore never linearizes the discrete work: its program is the continuous half only,
    and the discrete half is the forward's own compiled program, run again.

    - `half`: `(H W,)` the triangle half (`2 p + h` of primitive `p`, see
      `_raster.Primitives`) of the visible fragment, -1 where uncovered.
    - `triangle`: `(H, W)` mesh face of the visible fragment, -1 where uncovered.
    - `depth`: `(H, W)` window depth of the visible fragment (1 where uncovered), no
      gradient: for the discrete work of later stages (the silhouettes' depth tests).
    - `clip`: `(4, V)` the vertices' clip coordinates it projected (as `GBuffer.clip`), no
      gradient.
    - `num_spans`, `num_fragments`, `longest_span`, `num_crossing`: as in `GBuffer`.
    - `valid`, `order`, `short_left`: `(P,)`, `(3, P)` and `(P,)`, triangle setup's
      decisions for each primitive (`_raster.Primitives`: it produces pixels, its corners
      top to bottom, its short edges on the left), so that the continuous half sets up only
      what has a gradient (`_raster.sorted_corners`): one triangle setup a frame.
    """

    half: Int[Array, " HW"]
    triangle: Int[Array, "H W"]
    depth: Float[Array, "H W"]
    clip: Float[Array, "4 V"]
    num_spans: Int[Array, ""]
    num_fragments: Int[Array, ""]
    longest_span: Int[Array, ""]
    num_crossing: Int[Array, ""]
    valid: Bool[Array, " P"]
    order: Int[Array, "3 P"]
    short_left: Bool[Array, " P"]


def values_unknown(tree) -> bool:
    """Some leaf of `tree` has no value here even without its gradient: under `jit` or
    `vmap` of it, not under an un-jitted `jax.grad`, whose values without their gradient
    are concrete. (Nothing traced is known at once: the gradient's stops, each an eager
    operation outside a trace, are only applied to a traced tree.)"""
    return is_traced(tree) and is_traced(without_gradient(tree))


def without_gradient(tree):
    """`tree` with `jax.lax.stop_gradient` on its floating arrays (other leaves unchanged).

    Applied before calling a jitted discrete stage: the stage's inputs then carry symbolic
    zero tangents, so `jax.grad` runs the stage's compiled forward program as it is instead
    of compiling a linearized copy of it."""

    def stop(leaf):
        return jax.lax.stop_gradient(leaf) if eqx.is_inexact_array(leaf) else leaf

    return jax.tree_util.tree_map(stop, tree)


def scanline_halves(
    prims: _raster.Primitives, span_capacity: int, fragment_capacity: int, width: int,
    height: int,
) -> tuple[Int[Array, " HW"], Float[Array, " HW"], Int[Array, ""], Int[Array, ""],
           Int[Array, ""]]:
    """The pure-JAX scanline program's z-buffer over triangle halves `prims`: spans and
    fragments enumerated into static work lists of `span_capacity` and `fragment_capacity`
    slots, each fragment's depth at its pixel centre (`_span_point`), the depth test
    (`_raster.resolve_depth`). The reference of the native kernel.

    Returns `(half, depth, num_spans, num_fragments, longest_span)`: per pixel `(H W,)` the
    winning half (-1 uncovered) and its window depth (1 uncovered), and what the scene
    needed (beyond a capacity, slots do not exist: the caller must check)."""
    spans, num_spans = _raster.make_spans(prims, span_capacity, width)
    ends = unstack(spans.ends)
    # What a fragment reads for its depth, materialized: otherwise XLA fuses the span
    # computation into the gather and redoes it per fragment.
    depth_rows = materialize(
        jnp.stack(_depth_rows(ends[: len(ends) // 2], ends[len(ends) // 2 :]))
    )
    spans = materialize(spans)
    fragments, num_fragments = _raster.make_fragments(spans, fragment_capacity, width)
    owner = fragments.span
    _, depth = _span_point(
        fragments.column, unstack(gather(depth_rows, owner)), fragments.valid
    )
    visible = fragments.valid & (depth >= 0) & (depth <= 1)
    winner = _raster.resolve_depth(fragments.pixel, depth, visible, width * height)
    # Materialized: the per-pixel gathers below would otherwise make XLA recompute each
    # fragment's chain of gathers at every pixel.
    owner, depth, winner = materialize((owner, depth, winner))
    covered = winner < fragment_capacity
    index = jnp.minimum(winner, fragment_capacity - 1)
    half = jnp.where(covered, spans.half[owner[index]], -1)
    depth = jnp.where(covered, depth[index], 1)
    return half, depth, num_spans, num_fragments, jnp.max(spans.num_columns)


def visibility_of(mesh: Mesh, camera: Camera, caps: Capacities, cull: str) -> Visibility:
    """The pure-JAX scanline program's visibility (the reference discrete pass): triangle
    setup, then `scanline_halves` in `caps`' work lists; to be traced into a discrete program
    (its inputs' gradients stopped)."""
    dtype = float_dtype(mesh, camera)
    width, height = camera.width, camera.height
    prims, face, num_crossing, vertex_clip = setup(
        mesh, camera, cull, dtype, caps.near_clipping, attributes=False
    )
    half, depth, num_spans, num_fragments, longest = scanline_halves(
        prims, caps.spans, caps.fragments, width, height
    )
    return Visibility(
        half=half,
        triangle=jnp.where(half >= 0, face[jnp.maximum(half, 0) // 2], -1).reshape(
            height, width
        ),
        depth=depth.reshape(height, width),
        clip=vertex_clip,
        num_spans=num_spans,
        num_fragments=num_fragments,
        longest_span=longest,
        num_crossing=num_crossing,
        valid=prims.valid,
        order=prims.order,
        short_left=prims.short_left,
    )


def sorted_primitive_corners(
    vertex_clip: Float[Array, "4 V"], mesh: Mesh, camera: Camera, visibility: Visibility,
    near_clipping: bool,
) -> Float[Array, "C 3 P"]:
    """The continuous half's triangle setup: `_raster.sorted_corners` of the primitives
    (`setup`'s, in its layout) from the differentiable vertices `vertex_clip` and the
    discrete pass's decisions in `visibility` (validity, corner order, and whether it
    clipped: `num_crossing > 0`)."""
    dtype = vertex_clip.dtype
    clip, attributes, behind, _ = _corners(vertex_clip, mesh, dtype, True)

    def corners(clip, attributes, _):
        # The layout's first `n` primitives (all of them, or the unclipped first half).
        n = clip.shape[-1]
        return _raster.sorted_corners(
            clip, attributes, visibility.valid[:n], visibility.order[:, :n], camera.width,
            camera.height,
        )

    sorted_corners, _ = _per_primitive(
        corners, clip, attributes, behind, jnp.ones(clip.shape[-1], bool), near_clipping,
        visibility.num_crossing,
    )
    return sorted_corners


@eqx.filter_jit
def visible_surface(
    mesh: Mesh, camera: Camera, visibility: Visibility, caps: Capacities, cull: str
) -> GBuffer:
    """The continuous half of `rasterize`: the G-buffer of the pixels `visibility` resolved.

    Per pixel, in closed form from its triangle half and row (as nvdiffrast and diffren
    recompute barycentrics from the triangle id): the span's ends on the pixel's row
    (`_raster.pixel_span_ends`), its first covered column, and the pixel's `t`, depth and position,
    from the (differentiable) geometry. The depth uses the operations the discrete half used
    per fragment (`_span_point`), so the two agree to the bit. No work per span slot or per
    fragment; per face, only what has a gradient (the corners' window coordinates and
    attributes, `_raster.sorted_corners`): culling, the corner order and the covered rows
    come from the discrete pass (`visibility`)."""
    dtype = float_dtype(mesh, camera)
    width, height = camera.width, camera.height
    vertex_clip = clip_vertices(mesh, camera, dtype)
    corners = sorted_primitive_corners(vertex_clip, mesh, camera, visibility, caps.near_clipping)
    half = visibility.half
    covered = half >= 0
    pixel = jnp.arange(width * height, dtype=jnp.int32)
    row, column = pixel // width, pixel % width
    ends = unstack(
        _raster.pixel_span_ends(corners, visibility.short_left, jnp.maximum(half, 0), row)
    )
    left, right = ends[: len(ends) // 2], ends[len(ends) // 2 :]
    rows = _depth_rows(left, right)
    pixel_t, pixel_depth = _span_point(column, rows, covered)
    pixel_depth = jnp.where(covered, pixel_depth, 1)
    x_left, span_width = rows[0], rows[1]
    column_start, _ = _raster.covered_columns(x_left, right[_raster.X], width)
    local = jnp.where(covered, column - column_start, 0)
    first_x = column_start.astype(dtype) + 0.5
    t_first = jnp.where(covered, safe_divide(first_x - x_left, span_width), 0)
    t_step = jnp.where(covered, safe_divide(jnp.ones_like(span_width), span_width), 0)

    def per_pixel(a, b=None):
        return jnp.where(covered, a if b is None else a + pixel_t * (b - a), 0)

    # Channel by channel: the backward pass of `pixel_t[None] * (3, H W)` would be a reduction
    # over the channel axis, slow on XLA's CPU backend.
    position = jnp.stack([per_pixel(a, b) for a, b in zip(left[POSITION], right[POSITION])])
    normal_left = jnp.stack([per_pixel(a) for a in left[NORMAL]])
    normal_right = jnp.stack([per_pixel(b) for b in right[NORMAL]])
    # The G-buffer is read many times by later stages (neighbour pairs, gathers); materialize
    # it so that XLA does not recompute the per-pixel gather chains for every reader.
    buffers = materialize(
        (pixel_depth, pixel_t, t_first, t_step, position, normal_left, normal_right)
    )
    pixel_depth, pixel_t, t_first, t_step, position, normal_left, normal_right = buffers

    def image(a):
        return a.reshape(a.shape[:-1] + (height, width))

    return GBuffer(
        triangle=visibility.triangle,
        depth=image(pixel_depth),
        t=image(pixel_t),
        local=image(local),
        t_first=image(t_first),
        t_step=image(t_step),
        position=image(position),
        normal_left=image(normal_left),
        normal_right=image(normal_right),
        clip=vertex_clip,
        num_spans=visibility.num_spans,
        num_fragments=visibility.num_fragments,
        longest_span=visibility.longest_span,
        num_crossing=visibility.num_crossing,
        span_length=caps.span_length,
    )


def empty_gbuffer(clip, width: int, height: int, span_length: int) -> GBuffer:
    """The G-buffer of a mesh without faces: nothing covered, every count 0."""
    dtype = clip.dtype
    zero = jnp.zeros((), jnp.int32)
    scalar = jnp.zeros((height, width), dtype)
    vector = jnp.zeros((3, height, width), dtype)
    return GBuffer(
        triangle=jnp.full((height, width), -1, jnp.int32),
        depth=jnp.ones((height, width), dtype),
        t=scalar,
        local=jnp.zeros((height, width), jnp.int32),
        t_first=scalar,
        t_step=scalar,
        position=vector,
        normal_left=vector,
        normal_right=vector,
        clip=clip,
        num_spans=zero,
        num_fragments=zero,
        longest_span=zero,
        num_crossing=zero,
        span_length=span_length,
    )
