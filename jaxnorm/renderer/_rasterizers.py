"""The discrete visibility pass as an option object: which program decides, at every pixel,
the triangle half the z-buffer keeps (`Visibility`).

- `NativeRasterizer()`: a C++ scanline kernel behind XLA's FFI (`jaxnorm.renderer._native`),
  multi-threaded and deterministic, with per-pixel outputs of static shape: no work lists,
  so no `capacities` for spans and fragments. The default where the kernel is available
  (CPU, a C++ compiler at first use).
- `ScanlineRasterizer()`: the pure-JAX scanline program (spans and fragments enumerated into
  the static work lists `capacities` sizes, a scatter-min z-buffer): the reference the
  native kernel is tested against bit for bit, and the fallback everywhere else (no
  compiler, a GPU).

Both give the same `Visibility`; everything after it (the continuous half of `rasterize`,
normals, shading, antialiasing) is one program whichever produced it.
"""

import abc
import os
import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._camera import Camera
from .._io import Mesh
from .._memory import check_memory, native_render_memory, render_memory
from .._xla_cpu import unfolded
from . import _native
from ._buckets import padded_mesh, round_up
from ._rasterize import (
    Capacities,
    Cull,
    GBuffer,
    Visibility,
    check_cull,
    check_scene,
    checked_capacities,
    clip_vertices,
    empty_gbuffer,
    float_dtype,
    is_traced,
    known_int,
    setup,
    values_unknown,
    visibility_of,
    visible_surface,
    without_gradient,
)


class AbstractRasterizer(eqx.Module):
    """How `rasterize` and `render` resolve visibility (the discrete pass, no gradient).

    A subclass says whether it enumerates work lists (`uses_work_lists`: then it needs
    `Capacities.spans` and `fragments`) and gives `visibility`, traced into the discrete
    program with its inputs' gradients stopped."""

    @property
    @abc.abstractmethod
    def uses_work_lists(self) -> bool:
        """The pass needs `capacities.spans` and `capacities.fragments`."""

    @abc.abstractmethod
    def visibility(
        self, mesh: Mesh, camera: Camera, caps: Capacities, cull: str
    ) -> Visibility:
        """The `Visibility` of `mesh` (padded) seen by `camera`."""

    @abc.abstractmethod
    def render_memory(self, width: int, height: int, num_faces: int, caps: Capacities) -> int:
        """Estimated peak bytes of one render of `num_faces` (padded) faces at
        `width x height` with this pass and capacities `caps` (see `jaxnorm._memory`)."""


class ScanlineRasterizer(AbstractRasterizer):
    """The pure-JAX scanline program: triangle setup, spans and fragments enumerated into
    `capacities`' work lists, each fragment's depth, a scatter-min z-buffer
    (`glDepthFunc(GL_LESS)` in submission order). Runs on every platform; the reference of
    `NativeRasterizer`."""

    @property
    def uses_work_lists(self) -> bool:
        return True

    def visibility(self, mesh, camera, caps, cull):
        return visibility_of(mesh, camera, caps, cull)

    def render_memory(self, width, height, num_faces, caps):
        return render_memory(width, height, num_faces, caps.spans, caps.fragments)


class NativeRasterizer(AbstractRasterizer):
    """The C++ scanline kernel (CPU): the same spans, fragments, depths and depth test as
    `ScanlineRasterizer`, equal to it pixel for pixel and to the bit in depth, without
    work lists (its outputs are per pixel, `(H, W)`), so `capacities` are not needed.
    Raises a `ValueError` naming the reason when the kernel is not available (see
    `native_status`)."""

    @property
    def uses_work_lists(self) -> bool:
        return False

    def visibility(self, mesh, camera, caps, cull):
        available, reason = native_status()
        if not available:
            raise ValueError(f"The native rasterizer is not available: {reason}.")
        dtype = float_dtype(mesh, camera)
        prims, face, num_crossing, vertex_clip = setup(
            mesh, camera, cull, dtype, caps.near_clipping, attributes=False
        )
        half, depth, counts = _native.visible_halves(
            prims.edges, prims.row_start, prims.num_rows, camera.width, camera.height
        )
        half = half.reshape(-1)
        covered = half >= 0
        triangle = jnp.where(covered, face[jnp.maximum(half, 0) // 2], -1)
        return Visibility(
            half=half,
            triangle=triangle.reshape(camera.height, camera.width),
            depth=depth,
            clip=vertex_clip,
            num_spans=jnp.sum(prims.num_rows).astype(jnp.int32),
            num_fragments=counts[0],
            longest_span=counts[1],
            num_crossing=num_crossing,
            valid=prims.valid,
            order=prims.order,
            short_left=prims.short_left,
        )

    def render_memory(self, width, height, num_faces, caps):
        return native_render_memory(width, height, num_faces)


def native_status() -> tuple[bool, str]:
    """`(available, reason)`: whether `NativeRasterizer` can run here (on the CPU backend,
    its library built or buildable), and if not, why, in one line."""
    if jax.default_backend() != "cpu":
        return False, (
            f"the kernel runs on the CPU and the default backend is {jax.default_backend()!r}"
        )
    return _native.native_status()


_noted = False


def default_rasterizer() -> AbstractRasterizer:
    """`NativeRasterizer()` where `native_status()` says it is available, else
    `ScanlineRasterizer()`, with a one-line note the first time (unless the native pass was
    turned off on purpose, `JAXNORM_NATIVE=0`)."""
    global _noted
    available, reason = native_status()
    if available:
        return NativeRasterizer()
    if not _noted and os.environ.get("JAXNORM_NATIVE") != "0":
        _noted = True
        warnings.warn(
            f"jaxnorm: the native rasterizer is not available ({reason}); using the pure-JAX "
            "one (jaxnorm.renderer.ScanlineRasterizer, which sizes work lists).",
            RuntimeWarning,
            stacklevel=3,
        )
    return ScanlineRasterizer()


def check_rasterizer(rasterizer) -> AbstractRasterizer:
    """`rasterizer`, or the default for `None`; a clear error for anything else."""
    if rasterizer is None:
        return default_rasterizer()
    if not isinstance(rasterizer, AbstractRasterizer):
        raise ValueError(
            "`rasterizer` must be jaxnorm.renderer.NativeRasterizer() or "
            f"jaxnorm.renderer.ScanlineRasterizer(); got {rasterizer!r}."
        )
    return rasterizer


@eqx.filter_jit
def _resolve_visibility(mesh, camera, caps, cull, rasterizer):
    return rasterizer.visibility(mesh, camera, caps, cull)


def resolve_visibility(
    mesh: Mesh,
    camera: Camera,
    caps: Capacities,
    cull: str,
    rasterizer: AbstractRasterizer = ScanlineRasterizer(),
) -> Visibility:
    """The discrete half of `rasterize` (checked arguments, `mesh` padded): `rasterizer`'s
    visibility, without gradients (see `Visibility`).

    One jitted program; its inputs' gradients are stopped first, so that `jax.grad` reuses
    the forward's compiled program."""
    return _resolve_visibility(
        without_gradient(mesh), without_gradient(camera), caps, cull, rasterizer
    )


@eqx.filter_jit
def _clip_matrix(camera: Camera):
    """`camera.matrix()` as one compiled program: run eagerly, its 35 operations compile one
    small program each (about 0.8 s of a first frame on a 2-core CPU)."""
    return camera.matrix()


def free_capacities(mesh: Mesh, camera: Camera) -> Capacities:
    """The capacities of a rasterizer without work lists (`NativeRasterizer`) when the user
    gives none: near clipping unless no vertex lies in front of the near plane (checked on
    the host where the mesh's and camera's values are known: outside jit/vmap, also under an
    un-jitted `jax.grad`, whose values without their gradient are concrete, so that a first
    gradient reuses the forward's discrete program; traced, always on), no antialiasing
    work list (`None`: room for every crossing). `spans`, `fragments` and `span_length` are
    placeholders: the first two are not used, the last is set from the discrete pass's
    longest span (`span_length_for`)."""
    near_clipping = True
    if not values_unknown((mesh, camera)) and mesh.num_faces > 0:
        mesh, camera = without_gradient(mesh), without_gradient(camera)
        matrix = np.asarray(_clip_matrix(camera), np.float64)
        vertices = np.asarray(mesh.vertices, np.float64)
        clip = matrix[:, :3] @ vertices.T + matrix[:, 3:]
        near_clipping = bool(np.any(clip[2] + clip[3] < 0))
    return Capacities(1, 1, 1, near_clipping)


def span_length_for(visibility: Visibility, camera: Camera) -> int:
    """The steps of a recurrent method's loop for a render without capacities: the longest
    span `visibility` counted (rounded up), where it is concrete; under a transform of the
    scene, every column of a row (always enough)."""
    longest = known_int(visibility.longest_span)
    if longest is None:
        return camera.width
    return round_up(max(longest, 1), 8)


def rasterize(
    mesh: Mesh,
    camera: Camera,
    capacities: Capacities | None = None,
    *,
    cull: Cull = "none",
    rasterizer: AbstractRasterizer | None = None,
) -> GBuffer:
    """Rasterize `mesh` seen by `camera` into a G-buffer, visibility resolved by the z-buffer.

    Two compiled programs. The discrete half (`rasterizer`: the native kernel or the pure-JAX
    scanline program; no gradient) walks the spans and fragments (covered pixels before the
    depth test), computes each fragment's depth only and keeps, per pixel, the nearest
    (`glDepthFunc(GL_LESS)` in submission order: ties go to the lower face index). The
    continuous half (`visible_surface`) then computes each visible pixel's span, `t`, depth,
    position and end normals in closed form from the differentiable geometry, so that
    `jax.grad` runs the first as the forward compiled it and linearizes only the second.

    **Arguments:**

    - `mesh`: a `jaxnorm.Mesh`.
    - `camera`: a `jaxnorm.Camera` (image size, OpenGL-style projection).
    - `capacities`: static work-list sizes, from `jaxnorm.capacities(mesh, camera)`; needed
      only by `ScanlineRasterizer` under `jit`/`vmap`/`grad` of the mesh or camera (computed
      here otherwise). The counts the scene needed come back in the G-buffer: compare them
      to the capacities (`render` does, with a clear error) because slots beyond a capacity
      do not exist. `NativeRasterizer` reads only `near_clipping` and `span_length`.
    - `cull`: `"none"` (OpenGL's default), `"back"` or `"front"` (counter-clockwise front).
    - `rasterizer`: `jaxnorm.renderer.NativeRasterizer()` or `ScanlineRasterizer()`; default:
      the native one where it is available (`jaxnorm.renderer.native_status()`).

    **Returns:**

    A `GBuffer`. Conventions: pixel `(i, j)` has its centre at window `(j + 0.5, i + 0.5)`;
    a centre on an edge follows the top-left rule; attributes are linear in screen space
    (GLSL `noperspective`). Triangles crossing the near plane are clipped (when
    `capacities.near_clipping`), fragments beyond the far plane discarded, zero-area and
    non-finite triangles cover nothing. A rasterization whose estimated peak memory exceeds
    the memory available is refused with the estimate (`ValueError`, before anything is
    compiled). The compiled programs see the mesh padded to
    coarse face and vertex counts (zero-area faces after the real ones, which change nothing
    in the result), so that meshes of similar sizes share them.

    **Example:**

    ```python
    mesh = jaxnorm.load_mesh("icosphere:3")
    camera = jaxnorm.Camera([0, 0, 3], [0, 0, 0], width=64, height=64)
    gbuffer = jaxnorm.rasterize(mesh, camera)
    ```
    """
    from ._capacities import capacities as automatic_capacities

    check_scene(mesh, camera)
    check_cull(cull)
    rasterizer = check_rasterizer(rasterizer)
    # Padded to its size bucket: meshes of similar sizes share the compiled programs.
    padded = padded_mesh(mesh)
    if capacities is not None:
        caps = checked_capacities(capacities)
    elif not rasterizer.uses_work_lists:
        caps = free_capacities(padded, camera)
    elif is_traced((mesh, camera)):
        raise ValueError(
            "The mesh or camera is traced (inside jit/vmap/grad), so the capacities of "
            "ScanlineRasterizer cannot be computed here: compute them outside with "
            "jaxnorm.capacities(mesh, camera) and pass them, or use NativeRasterizer(), "
            "which needs none."
        )
    else:
        caps = automatic_capacities(mesh, camera, cull=cull)
    if mesh.num_faces == 0:
        clip = clip_vertices(padded, camera, float_dtype(mesh, camera))
        return empty_gbuffer(clip, camera.width, camera.height, caps.span_length)
    if not rasterizer.uses_work_lists:
        caps = caps._replace(spans=1, fragments=1)
    # Before anything is compiled (static sizes only, so also under jit/vmap/grad).
    check_memory(
        f"A {camera.width}x{camera.height} rasterization of {mesh.num_faces} faces",
        rasterizer.render_memory(camera.width, camera.height, padded.num_faces, caps),
        "lower the image size or use a coarser mesh",
    )
    if values_unknown((mesh, camera)):
        # Under `jit`, what the caller closed over is a constant of its program: not folded
        # by XLA (see `render`).
        padded, camera = unfolded((padded, camera))
    visibility = resolve_visibility(padded, camera, caps, cull, rasterizer)
    if capacities is None and not rasterizer.uses_work_lists:
        caps = caps._replace(span_length=span_length_for(visibility, camera))
    return visible_surface(padded, camera, visibility, caps, cull)
