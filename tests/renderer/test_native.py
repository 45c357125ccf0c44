"""The native visibility pass (`jaxnorm.renderer._native`) against the renderer's pure-JAX
discrete program, bit for bit: the winning triangle half and its depth at every pixel, on
icospheres, random soups with exact depth ties, pixel centres on edges and corners, near-plane
clipping, culling, degenerate and off-screen triangles, float32 and float64, under `jit`,
`vmap` and `grad`, with any number of threads; its build (a fresh cache, several processes at
once, no compiler) and its errors.

The pure-JAX truth is the renderer's own program: `_rasterizers.resolve_visibility` (the
discrete half `render` runs) and `visible_halves_reference` (the same spans, fragments and
z-buffer on the same triangle halves)."""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxnorm
from jaxnorm.renderer import ScanlineRasterizer, _native, _rasterize
from jaxnorm.renderer._buckets import padded_mesh
from jaxnorm.renderer._rasterizers import resolve_visibility

ROOT = Path(__file__).resolve().parents[2]

AVAILABLE, REASON = _native.native_status()
# Skipped only where the pass cannot be built by design (no compiler, or switched off); with a
# compiler, a failed build fails the tests.
_EXPECTED_MISSING = os.environ.get("JAXNORM_NATIVE") == "0" or _native.compiler()[0] is None
needs_native = pytest.mark.skipif(
    not AVAILABLE and _EXPECTED_MISSING, reason=f"native pass unavailable: {REASON}"
)


def test_native_pass_builds_where_a_compiler_exists():
    if _EXPECTED_MISSING:
        assert not AVAILABLE and REASON
    else:
        assert AVAILABLE, REASON


def as_dtype(tree, dtype):
    """`tree` with its floating arrays in `dtype`."""
    return jax.tree_util.tree_map(
        lambda leaf: leaf.astype(dtype) if jnp.issubdtype(leaf.dtype, jnp.floating) else leaf,
        tree,
        is_leaf=lambda leaf: isinstance(leaf, jax.Array),
    )


def halves_of(mesh, camera, dtype, cull="none", near_clipping=True):
    """`(edges, row_start, num_rows, face of each primitive)` of the scene's triangle setup."""
    prims, face, _, _ = _rasterize.setup(
        mesh, camera, cull, dtype, near_clipping, attributes=False
    )
    return prims.edges, prims.row_start, prims.num_rows, face


def bits(array):
    """The raw bits of a float array (so that -0 differs from 0 and NaN compares equal)."""
    array = np.asarray(array)
    return array.view(np.uint32 if array.dtype == np.float32 else np.uint64)


def assert_same(native, reference, min_covered=1):
    """Native and reference `(half, depth, counts)` are equal to the bit, and cover enough
    pixels."""
    half, depth, counts = (np.asarray(a) for a in native)
    ref_half, ref_depth, ref_counts = (np.asarray(a) for a in reference)
    np.testing.assert_array_equal(counts, ref_counts)
    assert half.dtype == np.int32 and depth.dtype == ref_depth.dtype
    assert (half >= 0).sum() >= min_covered, "the scene covers too few pixels to test anything"
    np.testing.assert_array_equal(half, ref_half)
    np.testing.assert_array_equal(bits(depth), bits(ref_depth))
    assert np.all(depth[half < 0] == 1)


def check_scene(mesh, camera, dtype, cull="none", near_clipping=True, min_covered=1):
    """Native == reference on the scene's halves; returns the native `(half, depth,
    counts)`."""
    edges, row_start, num_rows, _ = halves_of(mesh, camera, dtype, cull, near_clipping)
    size = (camera.width, camera.height)
    native = _native.visible_halves(edges, row_start, num_rows, *size)
    reference = _native.visible_halves_reference(edges, row_start, num_rows, *size)
    assert_same(native, reference, min_covered)
    return native


def check_against_renderer(mesh, camera, dtype, cull="none"):
    """The native pass gives `resolve_visibility`'s triangle ids and depths (the discrete
    program `render` runs), in `dtype`."""
    mesh, camera = as_dtype(padded_mesh(mesh), dtype), as_dtype(camera, dtype)
    caps = jaxnorm.capacities(mesh, camera, cull=cull)
    visibility = resolve_visibility(mesh, camera, caps, cull, ScanlineRasterizer())
    half, depth, counts, face = _native_visibility(mesh, camera, cull, caps.near_clipping)
    np.testing.assert_array_equal(
        np.asarray(counts), [int(visibility.num_fragments), int(visibility.longest_span)]
    )
    half = np.asarray(half)
    triangle = np.where(half >= 0, np.asarray(face)[np.maximum(half, 0) // 2], -1)
    assert (triangle >= 0).sum() > 20
    np.testing.assert_array_equal(triangle, np.asarray(visibility.triangle))
    np.testing.assert_array_equal(bits(depth), bits(visibility.depth))


@eqx.filter_jit
def _native_visibility(mesh, camera, cull, near_clipping):
    """Triangle setup and the native pass in one program, as the renderer's discrete program
    runs them (so that XLA computes the triangle setup as it does there)."""
    edges, row_start, num_rows, face = halves_of(
        mesh, camera, _rasterize.float_dtype(mesh, camera), cull, near_clipping
    )
    return (
        *_native.visible_halves(edges, row_start, num_rows, camera.width, camera.height),
        face,
    )


POSES = [
    ((0.0, 0.0, 3.0), 45.0),
    ((0.7, -1.1, 2.2), 50.0),
    ((2.5, 1.5, -0.5), 30.0),
    ((0.0, 0.3, 1.6), 80.0),  # close: triangles larger than the image, many off-screen
]


@needs_native
@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
@pytest.mark.parametrize("pose", range(len(POSES)))
def test_icospheres_match_the_renderer_program(pose, dtype):
    eye, fov = POSES[pose]
    mesh = jaxnorm.load_mesh("icosphere:3")
    camera = jaxnorm.Camera(eye, (0.0, 0.0, 0.0), width=61, height=47, fov_y=fov)
    check_against_renderer(mesh, camera, dtype)


@needs_native
@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
@pytest.mark.parametrize(
    "name, size", [("icosphere:1", (16, 16)), ("icosphere:2", (97, 80)), ("icosphere:4", (128, 96))]
)
@pytest.mark.parametrize("cull", ["none", "back", "front"])
def test_icospheres_sizes_and_culling(name, size, cull, dtype):
    mesh = jaxnorm.load_mesh(name)
    camera = jaxnorm.Camera((0.4, 0.9, 2.6), (0.0, 0.1, 0.0), width=size[0], height=size[1])
    half, _, _ = check_scene(mesh, camera, dtype, cull, min_covered=size[0] * size[1] // 10)
    q = np.asarray(half)[np.asarray(half) >= 0]
    if cull == "front":
        # Only the inside of the far hemisphere shows: different halves than with "back".
        back = check_scene(mesh, camera, dtype, "back")[0]
        assert not np.any(np.isin(q, np.asarray(back)))


def soup(seed, count, ties):
    """Random triangles around the origin, with `ties` exact duplicates (equal depths at every
    pixel: the lower face must win) and coplanar overlapping triangles in the plane z = 0."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-1.2, 1.2, size=(count, 1, 3)) * np.array([1, 1, 0.5])
    triangles = centres + rng.normal(scale=0.6, size=(count, 3, 3))
    flat = rng.uniform(-1.0, 1.0, size=(count // 2, 3, 3))
    flat[..., 2] = 0.0
    triangles = np.concatenate([triangles, flat])
    duplicates = triangles[rng.choice(len(triangles), size=ties, replace=False)]
    triangles = np.concatenate([triangles, duplicates])
    order = rng.permutation(len(triangles))
    triangles = triangles[order]
    faces = np.arange(3 * len(triangles)).reshape(-1, 3)
    return jaxnorm.Mesh(triangles.reshape(-1, 3), faces, None)


@needs_native
@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_soups_with_ties(seed, dtype):
    mesh = soup(seed, 60, ties=25)
    for camera in (
        jaxnorm.Camera((0.3, 0.2, 4.0), (0.0, 0.0, 0.0), width=64, height=56),
        # Orthographic: the plane z = 0 has one window depth, so its overlaps tie exactly.
        jaxnorm.Camera((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), width=50, height=50, ortho_scale=2.0),
    ):
        check_scene(mesh, camera, dtype, min_covered=500)
    check_against_renderer(mesh, camera, dtype)


@needs_native
def test_ties_go_to_the_earlier_triangle():
    # Two identical triangles (every depth ties), then a third, nearer one over part of them.
    base = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]])
    near = np.array([[-0.2, -0.2, 0.5], [1.0, -0.2, 0.5], [0.4, 0.6, 0.5]])
    mesh = jaxnorm.Mesh(np.concatenate([base, base, near]), [[0, 1, 2], [3, 4, 5], [6, 7, 8]])
    camera = jaxnorm.Camera((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), width=32, height=32)
    edges, row_start, num_rows, face = halves_of(mesh, camera, jnp.float64)
    half = np.asarray(_native.visible_halves(edges, row_start, num_rows, 32, 32)[0])
    triangle = np.where(half >= 0, np.asarray(face)[np.maximum(half, 0) // 2], -1)
    assert set(np.unique(triangle)) == {-1, 0, 2}
    assert (triangle == 0).sum() > 50 and (triangle == 2).sum() > 20


def exact_camera(size):
    # Orthographic camera with window x = world x and window y = size - world y, exactly.
    half = size / 2
    return jaxnorm.Camera(
        [half, half, 10.0], [half, half, 0.0], width=size, height=size, ortho_scale=half
    )


@needs_native
@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
def test_pixel_centres_on_edges_and_corners(dtype):
    # Vertices on pixel centres, corners and half-integer grids: many centres lie exactly on
    # edges and corners, where the top-left rule decides.
    size = 32
    points = np.array(
        [[2.5, 2.5], [13.5, 2.5], [13.5, 13.5], [2.5, 13.5], [8.0, 8.0], [8.5, 2.0], [2.0, 8.5]]
    )
    fan = [[4, 0, 5], [4, 5, 1], [4, 1, 2], [4, 2, 3], [4, 3, 6], [4, 6, 0]]
    rng = np.random.default_rng(7)
    grid = rng.integers(0, 2 * size, size=(30, 3, 2)) / 2.0
    vertices = np.concatenate([points, grid.reshape(-1, 2)])
    faces = np.concatenate([np.array(fan), len(points) + np.arange(90).reshape(30, 3)])
    depth = np.concatenate([np.zeros(len(points)), rng.uniform(-2, 2, size=90)])
    vertices = np.concatenate([vertices, depth[:, None]], axis=1)
    vertices[:, 1] = size - vertices[:, 1]
    mesh = jaxnorm.Mesh(vertices, faces, None)
    check_scene(mesh, exact_camera(size), dtype, min_covered=300)
    check_against_renderer(mesh, exact_camera(size), dtype)


@needs_native
@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
def test_near_plane_clipping(dtype):
    # The eye just outside the sphere, a near plane that cuts it: triangles cross the plane
    # and are clipped into one or two primitives each.
    mesh = jaxnorm.load_mesh("icosphere:3")
    camera = jaxnorm.Camera(
        (0.0, 0.2, 1.3), (0.0, 0.0, 0.0), width=48, height=40, fov_y=90.0, near=0.45
    )
    mesh64 = as_dtype(mesh, jnp.float64)
    assert int(_rasterize.setup(mesh64, camera, "none", jnp.float64)[2]) > 10  # crossing
    check_scene(mesh, camera, dtype, near_clipping=True, min_covered=1000)
    check_against_renderer(mesh, camera, dtype)
    # A triangle with a corner behind the eye, and fragments nearer than the near plane.
    vertices = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 0.5, 6.0],
                         [-1.0, -1.0, 0.0], [1.0, -0.8, 0.0], [0.1, 0.9, 2.7]])
    mesh = jaxnorm.Mesh(vertices, [[0, 1, 2], [3, 4, 5]], None)
    camera = jaxnorm.Camera((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), width=32, height=32, near=0.5)
    check_scene(mesh, camera, dtype, near_clipping=True, min_covered=100)
    # Without clipping the crossing triangles are dropped and fragments outside [0, 1] too.
    check_scene(mesh, camera, dtype, near_clipping=False, min_covered=0)


@needs_native
@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
def test_degenerate_off_screen_and_far_triangles(dtype):
    vertices = np.array(
        [
            [0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 2.0, 0.0],  # zero area
            [0.0, 0.0, -500.0], [1.0, 0.0, -500.0], [0.0, 1.0, -500.0],  # beyond far
            [30.0, 30.0, 0.0], [31.0, 30.0, 0.0], [30.0, 31.0, 0.0],  # off-screen
            [-9.0, -7.0, -1.0], [9.0, -7.0, 1.0], [0.0, 9.0, 0.0],  # larger than the image
            [-0.5, -0.5, 80.0], [0.5, -0.5, -200.0], [0.0, 0.5, 0.0],  # spans near and far
            [0.2, 0.2, 0.5], [0.2, 0.2, 0.5], [0.2, 0.2, 0.5],  # a point
        ]
    )
    faces = np.arange(len(vertices)).reshape(-1, 3)
    mesh = jaxnorm.Mesh(vertices, faces, None)
    camera = jaxnorm.Camera((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), width=40, height=30, far=50.0)
    half, _, _ = check_scene(mesh, camera, dtype, min_covered=600)
    check_scene(mesh, camera, dtype, near_clipping=False, min_covered=600)
    face = np.asarray(halves_of(mesh, camera, dtype)[3])
    half = np.asarray(half)
    covered = np.unique(face[half[half >= 0] // 2])
    assert 3 in covered and 4 in covered and not np.isin(covered, [0, 1, 2, 5]).any()


@needs_native
def test_an_empty_scene_and_no_halves():
    edges = jnp.zeros((12, 4))
    zero = jnp.zeros(4, jnp.int32)
    half, depth, counts = _native.visible_halves(edges, zero, zero, 5, 3)
    assert np.all(np.asarray(half) == -1) and np.all(np.asarray(depth) == 1)
    assert not np.any(np.asarray(counts))
    assert_same((half, depth, counts),
                _native.visible_halves_reference(edges, zero, zero, 5, 3), 0)
    for visible in (_native.visible_halves, _native.visible_halves_reference):
        half, depth, counts = visible(jnp.zeros((12, 0)), zero[:0], zero[:0], 5, 3)
        assert half.shape == depth.shape == (3, 5) and np.all(np.asarray(half) == -1)
        assert np.all(np.asarray(depth) == 1) and not np.any(np.asarray(counts))
    assert _native.visible_halves(edges, zero, zero, 0, 0)[0].shape == (0, 0)


@needs_native
def test_threads_and_bands_do_not_change_the_result():
    mesh = jaxnorm.load_mesh("icosphere:4")
    camera = jaxnorm.Camera((0.5, 0.4, 2.4), (0.0, 0.0, 0.0), width=90, height=77)
    edges, row_start, num_rows, _ = halves_of(mesh, camera, jnp.float32)
    results = [
        _native.visible_halves(edges, row_start, num_rows, 90, 77, threads=t, band_rows=b)
        for t, b in ((1, 77), (1, 1), (2, 16), (8, 3), (0, 16), (5, 100))
    ]
    reference = _native.visible_halves_reference(edges, row_start, num_rows, 90, 77)
    for result in results:
        assert_same(result, reference, min_covered=2000)


@needs_native
def test_jit_and_vmap():
    mesh = jaxnorm.load_mesh("icosphere:2")
    cameras = [
        jaxnorm.Camera(eye, (0.0, 0.0, 0.0), width=40, height=36)
        for eye in ((0.0, 0.0, 3.0), (1.5, 0.5, 2.0), (-2.0, 1.0, 1.0))
    ]
    views = [halves_of(mesh, c, jnp.float64)[:3] for c in cameras]
    edges, row_start, num_rows = (jnp.stack(parts) for parts in zip(*views))
    jitted = jax.jit(_native.visible_halves, static_argnums=(3, 4))
    batched = jax.vmap(_native.visible_halves, in_axes=(0, 0, 0, None, None))
    batched = jax.jit(batched, static_argnums=(3, 4))
    half, depth, batch_counts = batched(edges, row_start, num_rows, 40, 36)
    assert half.shape == depth.shape[:1] + (36, 40) == (3, 36, 40)
    counts = [_native.reference_capacities(r, n, e, 40) for e, r, n in views]
    capacities = tuple(max(c[k] for c in counts) for k in range(2))
    reference = jax.jit(
        jax.vmap(
            lambda e, r, n: _native.visible_halves_reference(
                e, r, n, 40, 36, capacities=capacities
            )
        )
    )(edges, row_start, num_rows)
    for k, view in enumerate(views):
        native = (half[k], depth[k], batch_counts[k])
        assert_same(native, tuple(r[k] for r in reference), min_covered=200)
        assert_same(jitted(*view, 40, 36), native, min_covered=200)


@needs_native
def test_under_grad_with_stopped_gradients():
    # The ids pick which pixels count; the gradient flows through the scale only.
    mesh = jaxnorm.load_mesh("icosphere:2")
    camera = jaxnorm.Camera((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), width=32, height=32)

    def covered_sum(scale):
        scaled = mesh.with_vertices(mesh.vertices * jax.lax.stop_gradient(scale))
        edges, row_start, num_rows, _ = halves_of(scaled, camera, jnp.float64)
        half, depth, _ = _native.visible_halves(edges, row_start, num_rows, 32, 32)
        return jnp.sum(jnp.where(half >= 0, scale * (1 - depth), 0.0))

    value, gradient = jax.value_and_grad(covered_sum)(1.0)
    half, depth, _ = _native.visible_halves(*halves_of(mesh, camera, jnp.float64)[:3], 32, 32)
    expected = np.sum(np.where(np.asarray(half) >= 0, 1 - np.asarray(depth), 0.0))
    assert expected > 0
    np.testing.assert_allclose([value, gradient], [expected, expected], rtol=1e-12)
    # Gradients of the inputs themselves are stopped by the wrapper: zero, not an error.
    edges, row_start, num_rows, _ = halves_of(mesh, camera, jnp.float64)
    grad = jax.grad(lambda e: jnp.sum(_native.visible_halves(e, row_start, num_rows, 32, 32)[1]))
    assert not np.any(np.asarray(grad(edges)))


@needs_native
def test_bad_arguments_are_clear_errors():
    edges, row_start, num_rows = jnp.zeros((12, 3)), jnp.zeros(3, jnp.int32), jnp.ones(3, jnp.int32)
    with pytest.raises(ValueError, match=r"`edges` must have shape \(12, Q\)"):
        _native.visible_halves(jnp.zeros((11, 3)), row_start, num_rows, 4, 4)
    with pytest.raises(ValueError, match="float32 or float64"):
        _native.visible_halves(edges.astype(jnp.int32), row_start, num_rows, 4, 4)
    with pytest.raises(ValueError, match=r"`num_rows` must have shape \(3,\)"):
        _native.visible_halves(edges, row_start, num_rows[:2], 4, 4)
    with pytest.raises(ValueError, match="`width` must be a non-negative Python int"):
        _native.visible_halves(edges, row_start, num_rows, -1, 4)
    # Value problems are found by the kernel: an error with a message, not a crash.
    with pytest.raises(Exception, match=r"half 2 covers rows \[4, 5\), outside the image's rows"):
        _native.visible_halves(edges, jnp.array([0, 1, 4], jnp.int32), num_rows, 4, 4)
    # The kernel checks what it is given itself (a caller bypassing the wrapper).
    call = jax.ffi.ffi_call(
        _native.TARGET,
        (jax.ShapeDtypeStruct((4, 4), jnp.int32), jax.ShapeDtypeStruct((4, 4), jnp.int32),
         jax.ShapeDtypeStruct((2,), jnp.int32)),
        vmap_method="sequential",
    )
    attributes = {k: np.int64(v) for k, v in
                  dict(width=4, height=4, threads=1, band_rows=16, fused=0).items()}
    with pytest.raises(Exception, match="edges must be float32 or float64"):
        call(jnp.zeros((12, 3), jnp.int32), row_start, num_rows, **attributes)
    call = jax.ffi.ffi_call(
        _native.TARGET,
        (jax.ShapeDtypeStruct((4, 5), jnp.int32), jax.ShapeDtypeStruct((4, 5), jnp.float32),
         jax.ShapeDtypeStruct((2,), jnp.int32)),
        vmap_method="sequential",
    )
    with pytest.raises(Exception, match=r"outputs must have shape \(height, width\) = \(4, 4\)"):
        call(jnp.zeros((12, 3), jnp.float32), row_start, num_rows, **attributes)


def _python(code: str, env: dict, timeout=300) -> subprocess.CompletedProcess:
    # The native pass on unless the case switches it off (this run may have it off).
    env = {**os.environ, "PYTHONPATH": str(ROOT), "JAX_PLATFORMS": "cpu", "JAXNORM_NATIVE": "1",
           **env}
    return subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=timeout
    )


STATUS = """
import jax.numpy as jnp
from jaxnorm.renderer import _native
available, reason = _native.native_status()
print("STATUS", available, reason)
try:
    _native.visible_halves(jnp.zeros((12, 1)), jnp.zeros(1, jnp.int32), jnp.zeros(1, jnp.int32),
                           2, 2)
    print("CALL ok")
except RuntimeError as error:
    print("CALL", error)
"""


@pytest.mark.parametrize(
    "env, reason",
    [
        ({"CXX": "/nonexistent/c++"}, "the C++ compiler CXX='/nonexistent/c++' was not found"),
        ({"CXX": "false"}, "building the native kernels failed"),
        ({"JAXNORM_NATIVE": "0"}, "disabled by JAXNORM_NATIVE=0"),
    ],
)
def test_without_a_compiler_the_pass_is_unavailable_with_a_reason(tmp_path, env, reason):
    done = _python(STATUS, {"JAXNORM_NATIVE_CACHE": str(tmp_path / "cache"), **env})
    assert done.returncode == 0, done.stderr
    assert f"STATUS False {reason}" in done.stdout
    assert "CALL jaxnorm's native visibility pass is unavailable: " + reason in done.stdout
    cache = tmp_path / "cache"
    assert not (cache.exists() and any(cache.iterdir())), "a failed build left files behind"


@needs_native
def test_processes_building_at_once_share_one_library(tmp_path):
    cache = tmp_path / "cache"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "JAX_PLATFORMS": "cpu",
           "JAXNORM_NATIVE_CACHE": str(cache)}
    children = [
        subprocess.Popen([sys.executable, "-c", STATUS], env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    outputs = [child.communicate(timeout=600) for child in children]
    for child, (out, err) in zip(children, outputs):
        assert child.returncode == 0, err
        assert "STATUS True " in out and "CALL ok" in out, out
    assert [p.suffix for p in cache.iterdir()] == [".so"]  # one library, no temporary left
    again = _python(STATUS, {"JAXNORM_NATIVE_CACHE": str(cache)})
    assert f"STATUS True loaded {next(cache.iterdir())}" in again.stdout, again.stderr


@pytest.mark.slow
def test_the_wheel_ships_the_sources(tmp_path):
    import importlib.util

    isolation = [] if importlib.util.find_spec("hatchling") is None else ["--no-build-isolation"]
    done = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", *isolation, "-w",
         str(tmp_path), str(ROOT)],
        capture_output=True, text=True, timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    (wheel,) = tmp_path.glob("jaxnorm-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "jaxnorm/renderer/csrc/visibility.cc" in names
    assert "jaxnorm/renderer/_native.py" in names


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_the_multiply_add_probe_says_what_xla_does(dtype):
    # On random values, XLA's `a + s (b - a)` differs from numpy's (two roundings, never
    # fused) exactly when XLA contracts it into a fused multiply-add.
    rng = np.random.default_rng(5)
    a, s, b = (rng.standard_normal(4096).astype(dtype) for _ in range(3))
    xla = np.asarray(jax.jit(lambda a, s, b: a + s * (b - a))(a, s, b))
    assert _native.xla_fuses(dtype) == bool(np.any(xla != a + s * (b - a)))
