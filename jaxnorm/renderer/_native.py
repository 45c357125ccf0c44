"""The native discrete visibility pass: a C++ kernel behind XLA's FFI (CPU), built on first use.

`visible_halves(edges, row_start, num_rows, width, height)` gives, per pixel, the triangle half
whose fragment the z-buffer keeps and that fragment's window depth: the discrete program of
`jaxnorm.renderer._rasterize.visibility_of` (spans, fragments, `resolve_depth`) in one kernel,
equal to the bit to `visible_halves_reference`, which computes it with that pure-JAX program.

The library is compiled from `csrc/visibility.cc` the first time it is needed, as nvdiffrast
builds its plugin: with the system C++ compiler (`$CXX`, else `c++` or `g++`) against the FFI
headers of the installed jaxlib (`jax.ffi.include_dir()`, so the handler speaks the FFI API
version of the jaxlib that loads it), into a cache folder keyed by a hash of the source, the
compiler command and flags, and the jaxlib version: `$JAXNORM_NATIVE_CACHE`, else
`$XDG_CACHE_HOME/jaxnorm/native`, else `~/.cache/jaxnorm/native`. Each build goes to a
temporary file renamed into place, so that processes building at once (pytest-xdist workers)
never load a partial library. `JAXNORM_NATIVE=0` disables the native pass. Without a compiler,
or when the build or the load fails, `native_status()` says why in one line and the renderer
keeps its pure-JAX program.

`JAXNORM_NATIVE_THREADS` (default 0: every thread of XLA's intra-op pool) caps the threads the
kernel uses; the result does not depend on it.
"""

import ctypes
import functools
import hashlib
import importlib.metadata
import os
import platform
import shlex
import shutil
import subprocess
import tempfile
import threading
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from . import _raster
from ._rasterize import scanline_halves

# The kernels, one translation unit each, built into one library.
SOURCES = tuple(
    Path(__file__).parent / "csrc" / name for name in ("visibility.cc", "silhouettes.cc")
)
# What they include (part of the cache key, as the sources are).
HEADERS = (Path(__file__).parent / "csrc" / "arithmetic.h",)
FLAGS = (
    "-O2", "-std=c++17", "-shared", "-fPIC", "-fvisibility=hidden",
    # The kernel repeats XLA's floating-point operations one by one: no contraction of its
    # own (explicit fused multiply-adds only where XLA contracts, see `xla_fuses`), no
    # fast-math.
    "-ffp-contract=off", "-fno-fast-math",
)
TARGET = "jaxnorm_visible_halves"
SILHOUETTE_TARGET = "jaxnorm_silhouette_pairs"
# The FFI target of each exported handler symbol.
_TARGETS = {"JaxnormVisibleHalves": TARGET, "JaxnormSilhouettePairs": SILHOUETTE_TARGET}
# Rows per band: the unit of work of one thread (any value gives the same result).
BAND_ROWS = 16

_lock = threading.Lock()
_status: tuple[bool, str] | None = None


def cache_dir() -> Path:
    """Where built libraries are kept: `$JAXNORM_NATIVE_CACHE`, else
    `$XDG_CACHE_HOME/jaxnorm/native`, else `~/.cache/jaxnorm/native`."""
    explicit = os.environ.get("JAXNORM_NATIVE_CACHE")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "jaxnorm" / "native"


def compiler() -> tuple[list[str] | None, str]:
    """`(command, "")` of the C++ compiler (`$CXX`, else `c++`, else `g++`), or `(None,
    reason)` when there is none."""
    explicit = os.environ.get("CXX")
    if explicit:
        command = shlex.split(explicit)
        if not command or shutil.which(command[0]) is None:
            return None, f"the C++ compiler CXX={explicit!r} was not found"
        return command, ""
    for name in ("c++", "g++"):
        found = shutil.which(name)
        if found:
            return [found], ""
    return None, "no C++ compiler found (set CXX, or install g++ or clang)"


def library_path(command: list[str]) -> Path:
    """The cached library for this source, compiler command, flags and jaxlib version."""
    key = hashlib.sha256()
    for part in (
        *(source.read_bytes() for source in SOURCES + HEADERS),
        "\0".join(command).encode(),
        "\0".join(FLAGS).encode(),
        importlib.metadata.version("jaxlib").encode(),
        jax.ffi.include_dir().encode(),
        platform.machine().encode(),
    ):
        key.update(part)
        key.update(b"\1")
    return cache_dir() / f"libjaxnorm_visibility-{key.hexdigest()[:20]}.so"


def _build(command: list[str], path: Path) -> str:
    """Compile the library to `path` (through a temporary file); "" or the reason it failed."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=path.stem + "-", suffix=".tmp", dir=path.parent)
    os.close(handle)
    try:
        argv = [*command, *FLAGS, "-isystem", jax.ffi.include_dir(), *map(str, SOURCES), "-o",
                temporary]
        try:
            done = subprocess.run(argv, capture_output=True, text=True, timeout=600)
        except (OSError, subprocess.TimeoutExpired) as error:
            return f"the C++ compiler {command[0]!r} could not run ({error})"
        if done.returncode != 0:
            lines = [line for line in done.stderr.splitlines() if "error" in line]
            last = (lines or done.stderr.splitlines() or ["no message"])[0]
            return f"building the native kernels failed: {last.strip()}"
        os.replace(temporary, path)
        return ""
    finally:
        if os.path.exists(temporary):
            os.remove(temporary)


def _load(path: Path):
    """`{FFI target: handler function pointer}` of the library at `path` (raises OSError or
    AttributeError)."""
    library = ctypes.CDLL(str(path))
    return {target: getattr(library, symbol) for symbol, target in _TARGETS.items()}


def _make_available() -> tuple[bool, str]:
    if os.environ.get("JAXNORM_NATIVE", "1") == "0":
        return False, "disabled by JAXNORM_NATIVE=0"
    command, reason = compiler()
    path = None if command is None else library_path(command)
    if path is None or not path.exists():
        if command is None:
            return False, reason
        reason = _build(command, path)
        if reason:
            return False, reason
        origin = f"built {path}"
    else:
        origin = f"loaded {path}"
    try:
        handler = _load(path)
    except (OSError, AttributeError) as error:
        # A damaged cache entry: build it once more.
        reason = _build(command, path) if command is not None else "no compiler to rebuild it"
        if reason:
            return False, f"the cached library {path} failed to load ({error}); {reason}"
        try:
            handler = _load(path)
        except (OSError, AttributeError) as again:
            return False, f"the library {path} failed to load: {again}"
        origin = f"rebuilt {path}"
    for target, function in handler.items():
        jax.ffi.register_ffi_target(target, jax.ffi.pycapsule(function), platform="cpu")
    return True, origin


def native_status() -> tuple[bool, str]:
    """`(available, reason)`: whether the native visibility pass can run here, and one line
    saying why not (or which library is in use). The first call builds or loads the library
    and registers its FFI target; later calls return the same answer."""
    global _status
    with _lock:
        if _status is None:
            _status = _make_available()
        return _status


@functools.cache
def xla_fuses(dtype) -> bool:
    """Whether XLA, as this process configured it, computes `a + s (b - a)` with a fused
    multiply-add in `dtype` (its CPU backend contracts them when it optimizes, on a processor
    with FMA; `--xla_backend_optimization_level=0` does not). The kernel then fuses the same
    two expressions of the discrete program (an edge point's depth, a fragment's depth), so
    that both give the same bits.

    Found out by running the expression once on values whose fused and unfused results differ:
    `-1 + (1/3) * 3` is 0 unfused (the product rounds to 1) and not 0 fused. It follows the
    process's XLA flags (`XLA_FLAGS`); a program compiled with other per-call compiler
    options (`jit(...).lower(...).compile(compiler_options)`) may round the pure-JAX depths
    differently in the last bit, and the two passes then agree on the winners up to ties of
    that size only."""
    dtype = np.dtype(dtype)
    # The inputs are made on the host (1/3 correctly rounded, as XLA divides) and passed as
    # arguments, so that the probe is one program and XLA cannot fold it.
    a = np.full(64, -1, dtype)
    s = np.full(64, 1, dtype) / np.full(64, 3, dtype)
    b = np.full(64, 2, dtype)
    with jax.ensure_compile_time_eval():
        value = jax.jit(lambda a, s, b: a + s * (b - a))(a, s, b)
        return bool(np.any(np.asarray(value) != 0))


def _check(edges, row_start, num_rows, width: int, height: int):
    """The arguments as arrays (`row_start`, `num_rows` int32), or a `ValueError` naming the
    problem."""
    edges = jnp.asarray(edges)
    row_start = jnp.asarray(row_start)
    num_rows = jnp.asarray(num_rows)
    if edges.dtype not in (jnp.float32, jnp.float64):
        raise ValueError(f"`edges` must be float32 or float64; got {edges.dtype}.")
    if edges.ndim != 2 or edges.shape[0] != 12:
        raise ValueError(
            f"`edges` must have shape (12, Q) (corners X, Y, Z of the left then the right edge "
            f"of each triangle half); got {edges.shape}."
        )
    for name, array in (("row_start", row_start), ("num_rows", num_rows)):
        if array.shape != edges.shape[1:]:
            raise ValueError(f"`{name}` must have shape {edges.shape[1:]}; got {array.shape}.")
        if not jnp.issubdtype(array.dtype, jnp.integer):
            raise ValueError(f"`{name}` must be an integer array; got {array.dtype}.")
    for name, size in (("width", width), ("height", height)):
        if not isinstance(size, (int, np.integer)) or isinstance(size, bool) or size < 0:
            raise ValueError(f"`{name}` must be a non-negative Python int; got {size!r}.")
    return edges, row_start.astype(jnp.int32), num_rows.astype(jnp.int32)


def visible_halves(
    edges: Float[Array, "12 Q"],
    row_start: Int[Array, " Q"],
    num_rows: Int[Array, " Q"],
    width: int,
    height: int,
    *,
    threads: int | None = None,
    band_rows: int = BAND_ROWS,
) -> tuple[Int[Array, "H W"], Float[Array, "H W"], Int[Array, " 2"]]:
    """The z-buffer's winner at every pixel, by the native kernel.

    **Arguments:**

    - `edges`: `(12, Q)` float32 or float64, `Primitives.edges` of triangle setup without
      attributes (`_rasterize.setup(..., attributes=False)`): for each half `q = 2 p + h`, the
      left edge's start and end corners then the right edge's, each `X, Y, Z` in window
      coordinates.
    - `row_start`, `num_rows`: `(Q,)` integer, the half's first pixel row and its number of
      rows (0 for an invalid half); the rows must lie in `[0, height)`.
    - `width`, `height`: static image size in pixels.
    - `threads`: at most this many threads (0: every thread of XLA's intra-op pool; default
      `$JAXNORM_NATIVE_THREADS`, else 0); `band_rows`: image rows per unit of work. Neither
      changes the result.

    **Returns:**

    `(half, depth, counts)`: each `(height, width)`, the winning half `q` (-1 where no
    fragment with window depth in `[0, 1]` covers the pixel) and its window depth (1 where
    uncovered), in the dtype of `edges`; ties go to the lowest `q` (`glDepthFunc(GL_LESS)` in
    submission order); `counts`, int32 `[fragments, longest span]`: the covered pixels of
    every span before the depth test and the longest span, as the pure-JAX work lists count
    them.

    No gradient: the inputs' gradients are stopped. Works under `jit` and `vmap` (a batch runs
    view by view). Raises a `RuntimeError` with `native_status()`'s reason when the library is
    unavailable; rows outside the image raise an error when the kernel runs.

    **Example:**

    ```python
    prims, _, _, _ = _rasterize.setup(mesh, camera, "none", jnp.float32, attributes=False)
    half, depth = visible_halves(
        prims.edges, prims.row_start, prims.num_rows, camera.width, camera.height
    )
    ```
    """
    edges, row_start, num_rows = _check(edges, row_start, num_rows, width, height)
    available, reason = native_status()
    if not available:
        raise RuntimeError(f"jaxnorm's native visibility pass is unavailable: {reason}.")
    if threads is None:
        threads = int(os.environ.get("JAXNORM_NATIVE_THREADS", "0") or 0)
    if threads < 0 or band_rows < 1:
        raise ValueError(f"Need threads >= 0 and band_rows >= 1; got {threads}, {band_rows}.")
    call = jax.ffi.ffi_call(
        TARGET,
        (
            jax.ShapeDtypeStruct((height, width), jnp.int32),
            jax.ShapeDtypeStruct((height, width), edges.dtype),
            jax.ShapeDtypeStruct((2,), jnp.int32),
        ),
        vmap_method="sequential",
    )
    return call(
        jax.lax.stop_gradient(edges),
        row_start,
        num_rows,
        width=np.int64(width),
        height=np.int64(height),
        threads=np.int64(threads),
        band_rows=np.int64(band_rows),
        fused=np.int64(xla_fuses(edges.dtype)),
    )


def silhouette_pairs(
    window: Float[Array, "3 V"],
    edges: Int[Array, "3 E"],
    lines: Int[Array, "2 2E"],
    triangle: Int[Array, "H W"],
    depth: Float[Array, "H W"],
) -> tuple[Int[Array, " 2HW"], Int[Array, " 2HW"], Int[Array, " 2HW"], Int[Array, " 2"]]:
    """`SilhouetteWalk`'s pairs, by the native kernel (`csrc/silhouettes.cc`).

    **Arguments:** `window`: `(3, V)` the vertices' window `x`, `y` and depth (float32 or
    float64); `edges`: `(3, E)` int32 each face edge's start, end and own (opposite) vertex;
    `lines`: `(2, 2 E)` int32 the first centre line and the number of lines each edge entry
    crosses (entry `e < E` rows, `E + e` columns; 0 lines for an edge that is no
    silhouette); `triangle`, `depth`: `(H, W)` the G-buffer's visible face and depth (the
    depth in `window`'s dtype).

    **Returns:** `(pair, entry, flags, counts)`: the blending crossings' pairs (`2 p + rows`)
    in increasing order (a pair's outline first, then the other side of a part or gap it
    bounds), the edge entry that blends each and `inner_high + 2 kind` (whether its inner
    pixel is the pair's higher one; `kind` as `SilhouettePairs.kind`), each `(4 H W,)` (two
    slots per pixel pair), the first `counts[0]` slots written (the others are left
    unwritten, so they hold anything: read only the first `counts[0]`); `counts`:
    `[blends, crossings walked]`. No gradient; under `vmap` a batch runs view by view.
    """
    available, reason = native_status()
    if not available:
        raise RuntimeError(f"jaxnorm's native silhouette pass is unavailable: {reason}.")
    height, width = triangle.shape
    size = 4 * height * width
    call = jax.ffi.ffi_call(
        SILHOUETTE_TARGET,
        (
            jax.ShapeDtypeStruct((size,), jnp.int32),
            jax.ShapeDtypeStruct((size,), jnp.int32),
            jax.ShapeDtypeStruct((size,), jnp.int32),
            jax.ShapeDtypeStruct((2,), jnp.int32),
        ),
        vmap_method="sequential",
    )
    window = jax.lax.stop_gradient(window)
    return call(
        window, edges.astype(jnp.int32), lines.astype(jnp.int32), triangle.astype(jnp.int32),
        jax.lax.stop_gradient(depth).astype(window.dtype),
        width=np.int64(width), height=np.int64(height), fused=np.int64(xla_fuses(window.dtype)),
    )


def reference_capacities(row_start, num_rows, edges, width: int) -> tuple[int, int]:
    """`(spans, fragments)` that `visible_halves_reference` needs for concrete inputs (at
    least 1 each)."""
    with jax.ensure_compile_time_eval():
        num_spans = max(int(jnp.sum(num_rows)), 1)
        fragments = _count_fragments(edges, row_start, num_rows, width, num_spans)
        return num_spans, max(int(fragments), 1)


@functools.partial(jax.jit, static_argnums=(3, 4))
def _count_fragments(edges, row_start, num_rows, width: int, span_capacity: int):
    prims = _raster.Primitives(edges, row_start, num_rows, num_rows > 0)
    spans, _ = _raster.make_spans(prims, span_capacity, width)
    return jnp.sum(spans.num_columns)


def visible_halves_reference(
    edges: Float[Array, "12 Q"],
    row_start: Int[Array, " Q"],
    num_rows: Int[Array, " Q"],
    width: int,
    height: int,
    *,
    capacities: tuple[int, int] | None = None,
) -> tuple[Int[Array, "H W"], Float[Array, "H W"], Int[Array, " 2"]]:
    """`visible_halves` by the renderer's pure-JAX discrete program: spans and fragments
    enumerated into static capacities (`_raster.make_spans`, `make_fragments`), each
    fragment's depth at its pixel centre (`_rasterize._span_point`, as `visibility_of`
    computes it), the z-buffer `_raster.resolve_depth`.

    `capacities = (spans, fragments)` are static; `None` counts them from the inputs, which
    must then be concrete (`reference_capacities`). Too small capacities raise an error
    (through `eqx.error_if`) rather than give a wrong image."""
    edges, row_start, num_rows = _check(edges, row_start, num_rows, width, height)
    edges = jax.lax.stop_gradient(edges)
    if edges.shape[1] == 0:  # no halves: nothing covered (the work lists need an owner)
        return (jnp.full((height, width), -1, jnp.int32), jnp.ones((height, width), edges.dtype),
                jnp.zeros(2, jnp.int32))
    if capacities is None:
        if any(isinstance(a, jax.core.Tracer) for a in (edges, row_start, num_rows)):
            raise ValueError(
                "visible_halves_reference needs `capacities=(spans, fragments)` for traced "
                "inputs (inside jit/vmap); `reference_capacities` counts them."
            )
        capacities = reference_capacities(row_start, num_rows, edges, width)
    return _reference(edges, row_start, num_rows, width, height, tuple(int(c) for c in capacities))


@functools.partial(jax.jit, static_argnums=(3, 4, 5))
def _reference(edges, row_start, num_rows, width: int, height: int, capacities: tuple[int, int]):
    """The body of `visible_halves_reference`, one compiled program as the renderer's discrete
    half is (XLA contracts multiply-adds within a program, not across eager operations)."""
    span_capacity, fragment_capacity = capacities
    prims = _raster.Primitives(edges, row_start, num_rows, num_rows > 0)
    half, depth, num_spans, num_fragments, longest = scanline_halves(
        prims, span_capacity, fragment_capacity, width, height
    )
    half = eqx.error_if(
        half.reshape(height, width),
        (num_spans > span_capacity) | (num_fragments > fragment_capacity),
        "visible_halves_reference: the capacities are too small for these triangles.",
    )
    counts = jnp.stack([num_fragments, longest]).astype(jnp.int32)
    return half, depth.reshape(height, width), counts
