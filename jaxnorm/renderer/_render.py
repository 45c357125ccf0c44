"""`jaxnorm.render`: the deferred pipeline composed of the renderer's primitives.

1. `rasterize`: the discrete pass (the native kernel or the pure-JAX scanline program:
   spans, fragments with depth only, the z-buffer) gives each pixel's visible triangle half;
   the continuous half then computes per pixel, in closed form, its span's ends, `t`, depth
   and position;
2. `pixel_normals`: the paper's span method once per visible pixel;
3. `shade`: Phong or Blinn-Phong once per pixel;
4. `antialias`: analytic silhouette antialiasing, which also gives gradients through
   visibility (on by default).

Each stage is a public function; `render` checks the inputs and runs them in two programs:
the discrete work without gradients (the z-buffer's visibility, the silhouette pairs to
antialias: `_resolve`), then the continuous rest (`_render`: depth, span parameters,
positions, normals, shading, blend weights), turning the channels-first buffers into
`(H, W, 3)` images once at the end. A gradient runs the first program as the forward
compiled it and linearizes only the second.
"""

from collections.abc import Callable, Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Float, Int

from .._camera import Camera
from .._io import Mesh
from .._memory import check_memory
from .._methods.base import AbstractInterpolator
from .._methods.linear import Linear
from .._xla_cpu import materialize, unfolded
from ._antialias import (
    AbstractSilhouetteRule,
    SilhouettePairs,
    antialias_colour,
    check_rule,
    check_topology,
    count_crossings,
    counted_crossings,
    resized_pairs,
    silhouette_pairs,
    walk_capacity,
)
from ._appearance import corner_colours, surface_inputs
from ._buckets import crossing_bucket, face_bucket, padded_mesh, padded_triangle_method
from ._capacities import PAIR_HEADROOM
from ._capacities import capacities as automatic_capacities
from ._flags import with_flag_errors
from ._pixel_normals import MethodLike, resolve_methods, span_method_normals
from ._rasterize import (
    Capacities,
    Visibility,
    camera_views,
    check_cull,
    check_scene,
    checked_capacities,
    exact_counts,
    float_dtype,
    is_traced,
    known_int,
    values_unknown,
    visible_surface,
    without_gradient,
)
from ._rasterizers import (
    AbstractRasterizer,
    check_rasterizer,
    free_capacities,
    span_length_for,
)
from ._shade import AbstractShadingModel, Light, Material, Phong, shade


class RenderResult(eqx.Module):
    """What `render` returns.

    - `image`: `(H, W, 3)` linear RGB (not clipped), background 0; antialiased unless
      `antialias=False`.
    - `coverage`: `(H, W)` bool, a fragment is visible at the pixel.
    - `depth`: `(H, W)` window depth in `[0, 1]` of the visible fragment; 1 (the cleared
      depth buffer) where uncovered.
    - `triangle`: `(H, W)` int32 face index of the visible fragment, -1 where uncovered.
    - `normal`: `(H, W, 3)` the method's normal at the visible fragment, 0 where uncovered.
    - `num_spans`, `num_fragments`, `longest_span`: what the scene needed (int32 scalars).
    - `num_crossing`: triangles crossing the near plane (clipped, or an error when
      `capacities.near_clipping` is off).
    - `num_antialias_pairs`: pixel pairs the antialiasing examined (0 without it).
    """

    image: Float[Array, "H W 3"]
    coverage: Bool[Array, "H W"]
    depth: Float[Array, "H W"]
    triangle: Int[Array, "H W"]
    normal: Float[Array, "H W 3"]
    num_spans: Int[Array, ""]
    num_fragments: Int[Array, ""]
    longest_span: Int[Array, ""]
    num_crossing: Int[Array, ""]
    num_antialias_pairs: Int[Array, ""]


@eqx.filter_jit
def _resolve(
    mesh: Mesh,
    camera: Camera,
    caps: Capacities,
    cull: str,
    rule: AbstractSilhouetteRule | None,
    dtype,
    rasterizer: AbstractRasterizer,
) -> tuple[Visibility, SilhouettePairs | None]:
    """The render's discrete program, without gradients (the caller stops its inputs'): the
    z-buffer's visibility and the antialiasing's silhouette pairs, found in the image's
    floating dtype `dtype`, in which `_render` evaluates their blend weights. A gradient of
    `render` runs this forward program again as it is; only `_render`, the continuous rest,
    is linearized."""
    visibility = rasterizer.visibility(mesh, camera, caps, cull)
    if rule is None:
        return visibility, None
    pairs = silhouette_pairs(
        visibility.triangle, visibility.depth, mesh, visibility.clip.astype(dtype),
        caps.antialias_pairs, rule, native=not rasterizer.uses_work_lists,
    )
    return visibility, pairs


@eqx.filter_jit
def _render(
    mesh: Mesh,
    camera: Camera,
    lights: tuple[Light, ...],
    material: Material,
    methods: tuple[AbstractInterpolator, ...],
    triangle_method: Int[Array, " F"] | None,
    shading: AbstractShadingModel,
    cull: str,
    caps: Capacities,
    antialias: AbstractSilhouetteRule | None,
    visibility: Visibility,
    pairs: SilhouettePairs | None,
    select_by_count: bool = False,
) -> RenderResult:
    """The render's continuous program (see `_resolve`): the same program whichever
    rasterizer resolved `visibility` and `pairs` (`caps` holds only what it reads:
    `near_clipping` and `span_length`). `select_by_count`: `pairs` is the native walk's
    whole list, its blending slots counted at run time (`antialias_colour`)."""
    dtype = float_dtype(mesh, camera, lights, material)
    gbuffer = visible_surface(mesh, camera, visibility, caps, cull)
    # One materialized normal buffer for the shading to read: its several readers would
    # otherwise each recompute the normals (and their per-pixel gathers) in their fusions.
    normal = materialize(span_method_normals(gbuffer, methods, triangle_method))
    position = gbuffer.position.astype(dtype)
    covered = gbuffer.coverage
    # The mesh's own colours and the material's maps (albedo, specular, shininess, normal).
    surface = surface_inputs(gbuffer, mesh, material, normal, dtype)
    colour = shade(
        surface.normal, position, camera.eye.astype(dtype), lights, material, shading,
        albedo=surface.albedo, specular=surface.specular, shininess=surface.shininess,
    )
    # One materialized image for the blend to read and update, and for the move of its
    # channel axis to read: XLA otherwise recomputes the shading in each reader's fusion
    # (the move's is a transpose, which recomputes it per channel).
    colour = materialize(jnp.where(covered[None], colour, 0).astype(dtype))
    if antialias is not None:
        # Parts narrower than a pixel that no pixel centre shows take their corners'
        # colours, shaded for the blending slots only.
        def corners(face, corner):
            return corner_colours(mesh, camera.eye, lights, material, shading, dtype,
                                  corners=(face, corner))

        colour, num_pairs = antialias_colour(colour, gbuffer, mesh, pairs, corners,
                                             select_by_count=select_by_count)
    else:
        num_pairs = jnp.zeros((), jnp.int32)
    return RenderResult(
        image=jnp.moveaxis(colour, 0, -1),
        coverage=covered,
        depth=gbuffer.depth,
        triangle=gbuffer.triangle,
        normal=jnp.moveaxis(normal, 0, -1),
        num_spans=gbuffer.num_spans,
        num_fragments=gbuffer.num_fragments,
        longest_span=gbuffer.longest_span,
        num_crossing=gbuffer.num_crossing,
        num_antialias_pairs=num_pairs,
    )


def _problems(
    result: RenderResult, caps: Capacities, recurrent: bool, walk: int | None, work_lists: bool
) -> Bool[Array, " 2"]:
    """`[overflow, crossing]`: the scene needs more than the work lists `caps` give (spans,
    fragments, the recurrent loop's span length, `walk` silhouette crossings unless `None`),
    or a triangle crosses the near plane while `caps.near_clipping` is off. From the counts
    the discrete program returned: flags, not checks, so that no program of the render
    holds a host callback (which would keep it out of JAX's persistent compilation cache)."""
    overflow = jnp.zeros((), bool)
    if work_lists:
        overflow = (result.num_spans > caps.spans) | (result.num_fragments > caps.fragments)
    if recurrent:
        overflow = overflow | (result.longest_span > caps.span_length)
    if walk is not None:
        overflow = overflow | (result.num_antialias_pairs > walk)
    crossing = (result.num_crossing > 0) & (not caps.near_clipping)
    return jnp.stack([overflow, crossing])


# The messages of `_checked`'s problems, in their order: face indices, then `_problems`.
_PROBLEMS = (
    "Mesh faces index vertices out of range [0, V).",
    "The scene needs more spans, fragments, span length or antialias pairs than "
    "`capacities` gives; compute enough with jaxnorm.capacities(mesh, camera) "
    "outside the transformation (it returns the exact counts, rounded up), or "
    "render without transforms to get the counts in the error message.",
    "A triangle crosses the near plane but `capacities.near_clipping` is False; "
    "pass capacities with near_clipping=True.",
)


@eqx.filter_jit
def _checked(
    result: RenderResult,
    faces: Int[Array, "F 3"],
    num_vertices: int,
    caps: Capacities,
    recurrent: bool,
    walk: int | None,
    work_lists: bool,
) -> Float[Array, "H W 3"]:
    """`result.image`, with an equinox runtime error if `faces` index vertices out of range
    or the scene overflowed `caps` (`_problems`): the check of a traced render (the values
    cannot be looked at outside). A small program of its own, so that the render's programs
    have no host callback; under an outer `jit` all are inlined there. (The faces are
    checked against the mesh's own vertices, not the padded ones.)"""
    out_of_range = jnp.any((faces < 0) | (faces >= num_vertices))
    problems = _problems(result, caps, recurrent, walk, work_lists)
    flags = jnp.concatenate([out_of_range[None], problems])
    return with_flag_errors(result.image, flags, _PROBLEMS)


def render(
    mesh: Mesh,
    camera: Camera,
    lights: Light | Sequence[Light],
    material: Material | None = None,
    method: MethodLike | Sequence[MethodLike] = Linear(),
    *,
    shading: AbstractShadingModel | None = None,
    cull: str = "none",
    capacities: Capacities | None = None,
    triangle_method: Int[Array, " F"] | None = None,
    fallback: MethodLike | None = None,
    antialias: bool | AbstractSilhouetteRule = True,
    rasterizer: AbstractRasterizer | None = None,
) -> RenderResult:
    """Render a Phong-shaded image, the pixels' normals given by one of the paper's methods.

    The deferred pipeline `rasterize` -> `pixel_normals` -> `shade` -> `antialias` in two
    compiled programs, the discrete work without gradients (the z-buffer, the silhouette
    pairs) and the continuous rest: visibility is resolved by the z-buffer before any normal
    or colour is computed, so normals and shading cost one evaluation per pixel, not per
    fragment, and `jax.grad` reruns the first program as the forward compiled it.

    **Arguments:**

    - `mesh`: a `Mesh` (see `jaxnorm.load_mesh` for files, trimesh meshes, built-ins). A
      mesh with `colours` is shaded with them, interpolated over each triangle, instead of
      `material.albedo`.
    - `camera`: a `Camera` (image size, OpenGL-style projection).
    - `lights`: a `Light` or a sequence of them.
    - `material`: a `Material` (default `Material()`).
    - `method`: the span method, an interpolator object (default `jaxnorm.Linear()`; for
      example `jaxnorm.Dichotomy(jaxnorm.EQ9)`, or one with trainable coefficients), or a tuple
      of them with `triangle_method` choosing one per triangle (the method is a per-span choice;
      every candidate is evaluated on every pixel and the chosen one kept). Recurrent
      methods (eq. 13) run their scanline loop from each pixel's span start, `span_length`
      steps (`capacities.span_length`, else the longest span of the view, or under a
      transform of the scene the image width), so they cost pixels x longest span (see
      `pixel_normals`).
    - `shading`: an `AbstractShadingModel`: `jaxnorm.Phong()` (default, `R.V`) or
      `jaxnorm.BlinnPhong()` (`N.H`).
    - `cull`: `"none"` (OpenGL's default), `"back"` or `"front"` (counter-clockwise front).
    - `capacities`: static work-list sizes, needed only by the pure-JAX rasterizer
      (`ScanlineRasterizer`). The native rasterizer (the default where it is available, see
      `rasterizer`) has no work lists and needs none, also under `jit`/`vmap`/`grad`; given
      some, it reads only `near_clipping` and `span_length`. (Without them under `jit`, near
      clipping stays on, as traced vertices may cross the near plane: each frame then checks
      whether a triangle crosses it and, from a few thousand faces, sets up one primitive per
      face when none does, two otherwise. For a scene that stays in front of the plane,
      `jaxnorm.capacities(mesh, camera)` computed outside switches it off.) With
      `ScanlineRasterizer`, default: computed by `jaxnorm.capacities` (an eager pre-pass,
      possible when `mesh` and `camera` are not traced; compute it once and pass it when
      rendering a scene repeatedly, and always inside `jit`/`vmap`/`grad` of the mesh or
      camera).
    - `triangle_method`: `(F,)` integer index into the `method` tuple for each triangle.
    - `fallback`: a method used on the spans whose end normals lie outside the domain of a
      single `method` (`method.out_of_domain`), e.g. `fallback=jaxnorm.Linear()` for a polynomial
      method used on wide spans.
    - `antialias`: analytic silhouette antialiasing (`jaxnorm.antialias`, after Laine et al.
      2020), default on (`True`: the `jaxnorm.renderer.SilhouetteWalk()` rule; or pass a
      rule object, e.g. `jaxnorm.renderer.CentreTriangle()`, nvdiffrast's). It blends pixels
      next to silhouette edges by their approximate coverage and is what makes gradients
      flow through visibility. With `False` the image is the aliased one, equal to OpenGL's
      and to a per-pixel reference for `"linear"`.
    - `rasterizer`: the discrete pass (visibility and silhouette pairs, no gradient):
      `jaxnorm.renderer.NativeRasterizer()` (a C++ kernel behind XLA's FFI, built on first
      use; CPU) or `jaxnorm.renderer.ScanlineRasterizer()` (pure JAX, any platform: the
      reference, equal to the native one pixel for pixel). Default: the native one where
      `jaxnorm.renderer.native_status()` says it is available, else the pure-JAX one, with
      a one-line note.

    **Returns:**

    A `RenderResult` (image, coverage, depth, triangle id, normals, work counts).

    **Errors and finite results:** wrong shapes, unknown options and bad concrete values
    (NaN/inf vertices, face indices out of range) raise `ValueError`. If the scene needs more
    than `capacities` (`ScanlineRasterizer`), a `ValueError` says how much it needs (under
    `jit`/`vmap`/`grad` of the mesh or camera, an equinox runtime error says so instead).
    A render whose estimated peak memory (from its image size, padded face count and work
    lists; see `jaxnorm._memory`) exceeds the memory available is refused with the
    estimate (`ValueError`), before anything is compiled, also under `jit`/`vmap`/`grad`.
    A mesh without faces is refused (`ValueError`). Zero-area triangles cover no pixel.
    Triangles crossing the near plane are clipped; fragments beyond the far plane are
    discarded. Under `jit`/`vmap`/`grad` of the mesh, non-finite vertices are not checked:
    their triangles are dropped.

    **Gradients:** `jax.grad` flows to lights, material, vertex normals, method coefficients,
    and to the camera and vertex positions through the shading of covered pixels (positions,
    span parameters, view vectors) and, with `antialias=True`, through silhouettes: the
    blend weight of each pixel pair straddling a silhouette edge is differentiated with
    respect to that edge's clip-space vertices. With `antialias=False` the hard z-buffer and
    pixel coverage are not differentiated: no silhouette (visibility) gradient.

    **Example:**

    ```python
    mesh = jaxnorm.load_mesh("icosphere:4")
    camera = jaxnorm.Camera([0, 0, 3], [0, 0, 0], [0, 1, 0], width=256, height=256)
    result = jaxnorm.render(mesh, camera, jaxnorm.Light([2, 2, 3]), method=jaxnorm.Dichotomy())
    ```
    """
    check_scene(mesh, camera)
    if isinstance(lights, Light):
        lights = (lights,)
    lights = tuple(lights)
    if not lights or not all(isinstance(light, Light) for light in lights):
        raise ValueError("`lights` must be a jaxnorm.Light or a non-empty sequence of them.")
    material = Material() if material is None else material
    if not isinstance(material, Material):
        raise ValueError(f"`material` must be a jaxnorm.Material; got {type(material).__name__}.")
    shading = Phong() if shading is None else shading
    if not isinstance(shading, AbstractShadingModel):
        raise ValueError(
            f"`shading` must be a shading model such as jaxnorm.Phong() or jaxnorm.BlinnPhong(); "
            f"got {shading!r}."
        )
    check_cull(cull)
    rule = None if antialias is False else check_rule(antialias)
    methods, triangle_method = resolve_methods(method, triangle_method, fallback, mesh.num_faces)
    if mesh.num_faces == 0:
        raise ValueError(
            "The mesh has no faces: there is nothing to render (a Mesh needs at least one "
            "triangle; jaxnorm.rasterize of it gives an empty G-buffer)."
        )
    if rule is not None:
        check_topology(mesh)
    rasterizer = check_rasterizer(rasterizer)
    traced = is_traced((mesh, camera, lights, material, methods, triangle_method))
    if capacities is not None:
        capacities = checked_capacities(capacities)
    elif rasterizer.uses_work_lists:
        if is_traced((mesh, camera)):
            raise ValueError(
                "The mesh or camera is traced (inside jit/vmap/grad), so the capacities cannot "
                "be computed here: compute them outside with jaxnorm.capacities(mesh, camera) "
                "and pass render(..., capacities=...), or use the native rasterizer, which "
                "needs none."
            )
        capacities = automatic_capacities(mesh, camera, cull=cull)
    # Padded to its size bucket, and without the capacities this render does not use: scenes
    # of similar sizes share the compiled program.
    padded = padded_mesh(mesh)
    recurrent = any(m.recurrent for m in methods)
    used = capacities if capacities is not None else free_capacities(padded, camera)
    if not rasterizer.uses_work_lists:
        used = used._replace(spans=1, fragments=1)
    # Before anything is compiled (static sizes only, so also under jit/vmap/grad).
    check_memory(
        f"A {camera.width}x{camera.height} render of {mesh.num_faces} faces",
        rasterizer.render_memory(camera.width, camera.height, padded.num_faces, used),
        "lower the image size or use a coarser mesh",
    )
    if not recurrent:
        used = used._replace(span_length=1)
    if rule is None or not rule.needs_capacity():
        used = used._replace(antialias_pairs=None)
    dtype = float_dtype(mesh, camera, lights, material)
    if values_unknown((mesh, camera, lights, material, methods, triangle_method)):
        # Under `jit`, what the caller closed over is a constant of its program: not folded
        # by XLA. (Not under an un-jitted `grad`, whose programs take every array as an
        # argument and would be compiled again for the barrier's outputs.)
        padded, camera, lights, material = unfolded((padded, camera, lights, material))
    # The discrete work first, a program of its own without gradients: a gradient of the
    # render then runs this forward program again rather than compiling a linearized copy
    # of it (see `Visibility`).
    visibility, pairs = _resolve(
        without_gradient(padded), without_gradient(camera), used, cull, rule, dtype, rasterizer
    )
    if recurrent and capacities is None:
        used = used._replace(span_length=span_length_for(visibility, camera))
    # The blend runs over the pairs the walk found, not over every slot of its list: a coarse
    # bucket of their number, read from the discrete program where it is concrete, else the
    # capacity given for them (`antialias_pairs`; the native walk's list has a slot for
    # every pixel pair), else (traced, no capacity) the shortest of a few prefixes of the
    # native list that holds them, chosen inside the continuous program at run time. Cut
    # before the continuous program, which is then the same program whichever walk found
    # them.
    walk = None  # the crossings a list holds, checked (where traced) against their count
    select_by_count = False  # the whole list, its blends counted at run time
    if pairs is not None:
        if rasterizer.uses_work_lists:
            walk = walk_capacity(used.antialias_pairs, camera.height, camera.width)
        num_blends = known_int(pairs.num_blends)
        if num_blends is not None:
            pairs = resized_pairs(pairs, crossing_bucket(num_blends))
        elif used.antialias_pairs is not None:
            walk = walk_capacity(used.antialias_pairs, camera.height, camera.width)
            pairs = resized_pairs(pairs, walk)
        else:
            select_by_count = not rasterizer.uses_work_lists
    # Only what the continuous program reads: it is then one program for both rasterizers.
    continuous = Capacities(1, 1, used.span_length, used.near_clipping)
    result = _render(
        padded, camera, lights, material, methods,
        padded_triangle_method(triangle_method, mesh.num_faces), shading, cull, continuous,
        rule, visibility, pairs, select_by_count,
    )
    if traced:
        image = _checked(result, mesh.faces, mesh.vertices.shape[0], used, recurrent, walk,
                         rasterizer.uses_work_lists)
        return eqx.tree_at(lambda r: r.image, result, image)
    if capacities is not None:
        _raise_on_overflow(result, capacities, methods, padded, camera, cull, rule,
                           rasterizer.uses_work_lists)
    return result


def _raise_on_overflow(
    result, capacities, methods, mesh, camera, cull, rule, work_lists: bool
) -> None:
    if not capacities.near_clipping and int(result.num_crossing) > 0:
        raise ValueError(
            f"{int(result.num_crossing)} triangles cross the near plane but "
            "`capacities.near_clipping` is False; pass near_clipping=True (or leave the "
            "capacities None)."
        )
    needed = (int(result.num_spans), int(result.num_fragments), int(result.longest_span))
    recurrent = any(m.recurrent for m in methods)
    if (
        (work_lists and (needed[0] > capacities.spans or needed[1] > capacities.fragments))
        or (recurrent and needed[2] > capacities.span_length)
    ):
        if work_lists and needed[0] > capacities.spans:  # the fragment count is incomplete
            # (With the crossing count, as `capacities` counts: the same program.)
            walk = count_crossings if mesh.opposite is not None else None
            needed = exact_counts(mesh, camera, cull, walk)[:3]
        raise ValueError(
            f"The scene needs {needed[0]} spans, {needed[1]} fragments and spans up to "
            f"{needed[2]} pixels long, more than the capacities {tuple(capacities)} "
            "(spans, fragments, span_length, ...); pass larger capacities or leave them None "
            "(computed automatically)."
        )
    pairs = int(result.num_antialias_pairs)
    if work_lists and rule is not None and rule.needs_capacity():
        available = walk_capacity(capacities.antialias_pairs, camera.height, camera.width)
        if pairs > available:
            raise ValueError(
                f"Antialiasing needs {pairs} silhouette crossings, more than "
                f"capacities.antialias_pairs = {available}; pass a larger value (or leave "
                "the capacities None: jaxnorm.capacities counts them)."
            )



def render_views(
    mesh: Mesh,
    cameras: Camera,
    lights: Light | Sequence[Light] | Callable[[Camera], Light | Sequence[Light]],
    material: Material | None = None,
    method: MethodLike | Sequence[MethodLike] = Linear(),
    *,
    devices: Sequence[jax.Device] | None = None,
    capacities: Capacities | None = None,
    **options,
) -> RenderResult:
    """Render many views of one scene, the views sharded over devices.

    **Arguments:**

    - `mesh`, `material`, `method`: as for `render` (shared by every view).
    - `lights`: as for `render`, shared by every view; or a function of one view's (traced)
      `Camera` returning them, for lights that move with the views, e.g.
      `jaxnorm.Light.following` (a turntable lit from the front in every view).
    - `cameras`: a `Camera` whose array leaves have a leading batch axis `(B, ...)` (stack
      cameras of one image size with `jax.tree.map(lambda *v: jnp.stack(v), *cameras)`).
    - `devices`: devices to shard the views over (default `jax.devices()`); the batch is padded
      to a multiple of their number and the padding dropped.
    - `capacities`: default: enough for every view (with `ScanlineRasterizer`,
      `jaxnorm.capacities` on the batch; with the native rasterizer, which has no work
      lists, only the silhouette crossings of every view, which size the blend list, and
      near clipping, checked on the host).
    - `**options`: `shading`, `cull`, `triangle_method`, `fallback`, `antialias`,
      `rasterizer` as for `render`.

    **Returns:**

    A `RenderResult` whose arrays have a leading axis `B`, sharded over `devices`
    (`jax.sharding.NamedSharding` on a one-axis device mesh named `"views"`).
    """
    if not isinstance(cameras, Camera) or cameras.eye.ndim != 2:
        raise ValueError(
            "`cameras` must be a Camera with a leading batch axis on its leaves (eye (B, 3))."
        )
    check_scene(mesh, cameras)
    grid = views_mesh(devices)
    batch = cameras.eye.shape[0]
    cull = options.get("cull", "none")
    options["rasterizer"] = check_rasterizer(options.get("rasterizer"))
    if capacities is None and options["rasterizer"].uses_work_lists:
        capacities = automatic_capacities(mesh, cameras, cull=cull)
    elif capacities is None:
        capacities = _views_capacities(mesh, cameras, options.get("antialias", True))
    padded = -(-batch // grid.size) * grid.size
    # Every view's buffers at once (one vmapped program), before anything is compiled.
    check_memory(
        f"A {cameras.width}x{cameras.height} render of {batch} views of {mesh.num_faces} "
        "faces",
        padded * options["rasterizer"].render_memory(
            cameras.width, cameras.height, face_bucket(mesh.num_faces),
            checked_capacities(capacities),
        ),
        "lower the image size, the number of views or use a coarser mesh",
    )

    def pad(v):
        extra = jnp.broadcast_to(v[-1:], (padded - batch,) + v.shape[1:])
        return jnp.concatenate([v, extra]) if padded > batch else v

    cameras = jax.tree_util.tree_map(pad, cameras)
    sharding = jax.sharding.NamedSharding(grid, jax.sharding.PartitionSpec("views"))
    cameras = jax.device_put(cameras, sharding)
    result = _render_batch(mesh, cameras, lights, material, method, capacities, options)
    return jax.tree_util.tree_map(lambda v: v[:batch], result)


def _views_capacities(mesh: Mesh, cameras: Camera, antialias) -> Capacities:
    """What a batch of views needs from a rasterizer without work lists: near clipping
    unless no vertex is in front of any view's near plane, and room in the blend list for
    twice the silhouette crossings of the view with most (as `jaxnorm.capacities` counts
    them), so that a vmapped render blends over that many slots, not one per pixel pair."""
    padded = padded_mesh(mesh)
    views = camera_views(cameras)
    near_clipping = any(free_capacities(padded, view).near_clipping for view in views)
    pairs = None
    if antialias is not False and mesh.num_faces > 0 and mesh.opposite is not None:
        with jax.ensure_compile_time_eval():
            crossings = max(int(counted_crossings(padded, view)) for view in views)
        pairs = crossing_bucket(PAIR_HEADROOM * crossings)
    return Capacities(1, 1, cameras.width, near_clipping, pairs)



def views_mesh(devices: Sequence[jax.Device] | None = None) -> jax.sharding.Mesh:
    """The one-axis device mesh, axis `"views"`, that `render_views` shards its views over.

    Its results live on this mesh; a jitted step fed both them and fresh arrays compiles once
    per combination of shardings, so place the fresh ones there too, e.g.
    `jax.device_put(x, NamedSharding(views_mesh(), PartitionSpec()))` (replicated).

    **Arguments:** `devices`: default `jax.devices()`, as for `render_views`.
    """
    devices = list(jax.devices() if devices is None else devices)
    if not devices:
        raise ValueError("`devices` is empty.")
    return jax.sharding.Mesh(np.asarray(devices), ("views",))


@eqx.filter_jit
def _render_batch(mesh, cameras, lights, material, method, capacities, options):
    per_view = not isinstance(lights, Light | Sequence)  # a function of the view's camera
    return jax.vmap(
        lambda camera: render(
            mesh,
            camera,
            lights(camera) if per_view else lights,
            material,
            method,
            capacities=capacities,
            **options,
        )
    )(cameras)
