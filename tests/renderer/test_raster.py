"""Rasterization: coverage, top-left rule, depth order, clipping, enumeration, against the
independent per-pixel reference in `render_reference.py`."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import render_reference as ref

import jaxnorm
from jaxnorm._xla_cpu import running_sum
from jaxnorm.renderer import _raster
from jaxnorm.renderer._rasterize import SKIP_CLIPPING_FACES

LIGHTS = [((2.0, 1.5, 4.0), (1.0, 1.0, 1.0), False)]
MATERIAL = (0.1, 0.7, 0.4, 16.0, (0.9, 0.6, 0.3))


def random_triangles(seed, count, spread=1.2):
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-spread, spread, size=(count, 1, 3)) * np.array([1, 1, 0.5])
    vertices = (centres + rng.normal(scale=0.6, size=(count, 3, 3))).reshape(-1, 3)
    faces = np.arange(3 * count).reshape(count, 3)
    normals = rng.normal(size=(count, 3, 3)) * 0.3 + np.array([0.0, 0.0, 1.0])
    return vertices, faces, normals


def reference_of(mesh, camera, cull="none"):
    return ref.render(
        np.asarray(mesh.vertices),
        np.asarray(mesh.faces),
        np.asarray(mesh.normals),
        np.asarray(camera.matrix()),
        camera.width,
        camera.height,
        np.asarray(camera.eye),
        LIGHTS,
        MATERIAL,
        cull=cull,
    )


# One capacity for all the small scenes, so that they share compilations.
SMALL = jaxnorm.Capacities(spans=1024, fragments=8192, span_length=64)


PADDED_FACES = 16
PADDED_VERTICES = 48


def padded(mesh):
    """The mesh with zero-area faces appended up to PADDED_FACES faces, so that the small
    scenes share one compilation (and every scene also checks that degenerate faces draw
    nothing)."""
    extra = PADDED_FACES - mesh.num_faces
    unused = PADDED_VERTICES - mesh.vertices.shape[0]
    assert extra >= 0 and unused >= 0, "the test scene is larger than the padding"
    faces = np.concatenate([np.asarray(mesh.faces), np.zeros((extra, 3), int)])
    normals = np.concatenate([np.asarray(mesh.normals), np.zeros((extra, 3, 3))])
    vertices = np.concatenate([np.asarray(mesh.vertices), np.zeros((unused, 3))])
    return jaxnorm.Mesh(vertices, faces, normals)


def render_of(mesh, camera, **kwargs):
    kwargs.setdefault("capacities", SMALL)
    kwargs.setdefault("antialias", False)  # the aliased image is what the reference draws
    return jaxnorm.render(
        padded(mesh),
        camera,
        [jaxnorm.Light(p, c, directional=d) for p, c, d in LIGHTS],
        jaxnorm.Material(*MATERIAL),
        **kwargs,
    )


def assert_nonempty(mask):
    assert mask.any(), "empty selection: the comparison would pass trivially"


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("cull", ["none", "back"])
def test_coverage_depth_and_triangle_ids_match_reference(seed, cull):
    vertices, faces, normals = random_triangles(seed, 12)
    mesh = jaxnorm.Mesh(vertices, faces, normals)
    camera = jaxnorm.Camera([0.3, -0.2, 5.0], [0.0, 0.0, 0.0], width=37, height=29, fov_y=50.0)
    expected = reference_of(mesh, camera, cull)
    result = render_of(mesh, camera, cull=cull)
    assert_nonempty(expected["coverage"])
    np.testing.assert_array_equal(np.asarray(result.coverage), expected["coverage"])
    np.testing.assert_array_equal(np.asarray(result.triangle), expected["triangle"])
    np.testing.assert_allclose(np.asarray(result.depth), expected["depth"], rtol=0, atol=1e-12)
    assert int(result.num_fragments) == expected["fragments"]


def test_depth_order_of_overlapping_triangles():
    # Two big triangles crossing each other in depth: each wins where it is nearer.
    vertices = np.array(
        [
            [-1.5, -1.0, 0.5],
            [1.5, -1.0, -0.5],
            [0.0, 1.5, 0.0],
            [-1.5, 1.0, -0.5],
            [1.5, 1.0, 0.5],
            [0.0, -1.5, 0.0],
        ]
    )
    mesh = jaxnorm.Mesh(vertices, [[0, 1, 2], [3, 4, 5]], None)
    camera = jaxnorm.Camera([0.0, 0.0, 4.0], [0.0, 0.0, 0.0], width=32, height=32, fov_y=50.0)
    result = render_of(mesh, camera)
    expected = reference_of(mesh, camera)
    triangle = np.asarray(result.triangle)
    np.testing.assert_array_equal(triangle, expected["triangle"])
    # Triangle 0 has z = -x/3 and triangle 1 z = x/3: on the middle row, where both cover,
    # triangle 0 (nearer the camera at z = 4) wins left of the centre, triangle 1 right of it.
    assert np.all(triangle[16, 8:15] == 0) and np.all(triangle[16, 17:24] == 1)


def test_equal_depth_first_triangle_wins():
    vertices = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]])
    mesh = jaxnorm.Mesh(np.concatenate([vertices, vertices]), [[0, 1, 2], [3, 4, 5]], None)
    camera = jaxnorm.Camera([0.0, 0.0, 3.0], [0.0, 0.0, 0.0], width=32, height=32)
    triangle = np.asarray(render_of(mesh, camera).triangle)
    assert_nonempty(triangle >= 0)
    assert set(np.unique(triangle)) == {-1, 0}


def exact_camera(size):
    # Orthographic camera with window x = world x and window y = size - world y, exactly.
    half = size / 2
    return jaxnorm.Camera(
        [half, half, 10.0], [half, half, 0.0], width=size, height=size, ortho_scale=half
    )


def test_top_left_rule_tiles_shared_edges_exactly():
    # A fan of triangles whose vertices sit on pixel centres and corners: many pixel centres
    # lie exactly on shared edges; each must be covered exactly once.
    size = 32
    points = np.array(
        [[2.5, 2.5], [13.5, 2.5], [13.5, 13.5], [2.5, 13.5], [8.0, 8.0], [8.5, 2.0], [2.0, 8.5]]
    )
    vertices = np.concatenate([points, np.zeros((len(points), 1))], axis=1)
    vertices[:, 1] = size - vertices[:, 1]
    faces = [[4, 0, 5], [4, 5, 1], [4, 1, 2], [4, 2, 3], [4, 3, 6], [4, 6, 0]]
    mesh = jaxnorm.Mesh(vertices, faces, None)
    camera = exact_camera(size)
    result = render_of(mesh, camera)
    expected = reference_of(mesh, camera)
    np.testing.assert_array_equal(np.asarray(result.coverage), expected["coverage"])
    np.testing.assert_array_equal(np.asarray(result.triangle), expected["triangle"])
    # No pixel is covered twice: fragments == covered pixels (the fan does not overlap).
    assert int(result.num_fragments) == int(np.sum(expected["coverage"]))
    # The square [2.5, 13.5]^2 covers the centres 3..13 (inclusive top/left, exclusive
    # bottom/right) -> columns and rows 2..12.
    coverage = np.asarray(result.coverage)
    assert coverage[2:13, 2:13].all() and coverage.sum() == 11 * 11


def test_zero_area_and_far_away_triangles_cover_nothing():
    vertices = np.array(
        [
            [0.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [2.0, 2.0, 0.0],
            [0.0, 0.0, -500.0],
            [1.0, 0.0, -500.0],
            [0.0, 1.0, -500.0],
        ]
    )
    mesh = jaxnorm.Mesh(vertices, [[0, 1, 2], [0, 0, 1], [3, 4, 5]], None)
    camera = jaxnorm.Camera([0.0, 0.0, 3.0], [0.0, 0.0, 0.0], width=32, height=32)
    result = render_of(mesh, camera)
    assert int(result.num_fragments) == 0 and not np.asarray(result.coverage).any()
    assert np.all(np.isfinite(np.asarray(result.image)))


def test_near_plane_clipping_equals_discarding_nearer_fragments():
    # All corners have w > 0 but one lies nearer than the near plane: clipping the triangle
    # must cover exactly the pixels whose interpolated depth is >= 0 (the reference discards
    # fragments outside [0, 1] without clipping).
    vertices = np.array([[-1.0, -1.0, 0.0], [1.0, -0.8, 0.0], [0.1, 0.9, 2.7]])
    mesh = jaxnorm.Mesh(vertices, [[0, 1, 2]], [[0.0, 0.0, 1.0]] * 3)
    camera = jaxnorm.Camera([0.0, 0.0, 3.0], [0.0, 0.0, 0.0], width=32, height=32, near=0.5)
    result = render_of(mesh, camera)
    expected = reference_of(mesh, camera)
    assert_nonempty(expected["coverage"])
    np.testing.assert_array_equal(np.asarray(result.coverage), expected["coverage"])
    np.testing.assert_allclose(np.asarray(result.image), expected["image"], atol=1e-9)


def test_triangle_behind_the_eye_is_clipped_not_wrapped():
    # One corner behind the camera (w < 0): without clipping its projection would flip.
    vertices = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 0.5, 6.0]])
    mesh = jaxnorm.Mesh(vertices, [[0, 1, 2]], [[0.0, 0.0, 1.0]] * 3)
    camera = jaxnorm.Camera([0.0, 0.0, 3.0], [0.0, 0.0, 0.0], width=32, height=32, near=0.5)
    result = render_of(mesh, camera)
    coverage = np.asarray(result.coverage)
    depth = np.asarray(result.depth)
    assert_nonempty(coverage)
    assert np.all((depth[coverage] >= 0) & (depth[coverage] <= 1))
    # The visible part is the triangle's region with z < 2.5 (in front of the near plane):
    # it reaches the bottom rows (the base edge) and widens towards the image top.
    assert coverage[-8:].any() and np.all(np.isfinite(np.asarray(result.image)))


def test_clip_near_keeps_unclipped_corners_bit_for_bit():
    clip = jnp.asarray(np.random.default_rng(3).uniform(0.5, 2.0, size=(4, 3, 5)))
    attributes = jnp.asarray(np.random.default_rng(4).normal(size=(2, 3, 5)))
    out_clip, out_attributes, valid = jax.jit(_raster.clip_near)(clip, attributes)
    assert np.asarray(valid).tolist() == [True, False] * 5
    np.testing.assert_array_equal(np.asarray(out_clip[:, :, 0::2]), np.asarray(clip))
    np.testing.assert_array_equal(np.asarray(out_attributes[:, :, 0::2]), np.asarray(attributes))


def test_near_clipping_without_a_crossing_triangle_renders_as_clipping_does():
    # With near clipping on (as under `jit` without capacities) and no triangle crossing the
    # near plane, triangle setup skips clipping and lays the triangles out without its second
    # primitives (a run-time choice, in the discrete and the continuous program alike); one
    # more triangle crossing the plane far outside the view makes it clip them all. Image,
    # visible faces, depth and gradient must be the same both ways. (A mesh large enough
    # for the choice to be made, `SKIP_CLIPPING_FACES`.)
    mesh = jaxnorm.load_mesh("icosphere:4")
    assert mesh.num_faces >= SKIP_CLIPPING_FACES
    light = jaxnorm.Light([2.0, 2.0, 3.0])
    eye = np.array([0.3, 0.2, 3.0])
    forward = -eye / np.linalg.norm(eye)
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    cam = jaxnorm.Camera(eye, [0, 0, 0], width=40, height=36)
    # 0.5 behind the camera and 1 in front of it, 3 to the side (71 degrees, outside the view)
    outside = eye + np.array([[-0.5, 3.0], [1.0, 3.0], [1.0, 4.0]]) @ np.stack([forward, right])
    v = np.asarray(mesh.vertices)
    outside = outside.astype(v.dtype)
    crossing_mesh = jaxnorm.Mesh(
        np.concatenate([v, outside]),
        np.concatenate([np.asarray(mesh.faces), [[len(v), len(v) + 1, len(v) + 2]]]),
        np.concatenate([np.asarray(mesh.normals), np.full((1, 3, 3), 0.6)]),
    )
    # (Outside the view it needs no clipping, which `capacities` knows: switched on here.)
    caps = jaxnorm.capacities(crossing_mesh, cam)._replace(near_clipping=True)

    @jax.jit
    def frame(scene, vertices):
        result = jaxnorm.render(scene.with_vertices(vertices), cam, light, capacities=caps)
        return result.image, result.triangle, result.depth, result.num_crossing

    def loss(vertices, scene):
        return jnp.mean(frame(scene, vertices)[0] ** 2)

    vertices = jnp.asarray(v)
    with_outside = jnp.concatenate([vertices, jnp.asarray(outside)])
    alone = frame(mesh, vertices)
    clipped = frame(crossing_mesh, with_outside)
    assert int(alone[3]) == 0 and int(clipped[3]) == 1
    assert (np.asarray(alone[1]) >= 0).sum() > 600
    np.testing.assert_array_equal(np.asarray(alone[1]), np.asarray(clipped[1]))
    # (Equal to the bit with XLA's default options; the suite's cheap ones round some
    # operations differently in the two programs, by an ulp.)
    for got, expected in zip([alone[0], alone[2]], [clipped[0], clipped[2]]):
        np.testing.assert_allclose(np.asarray(got), np.asarray(expected), rtol=1e-13, atol=1e-15)
    grad = jax.jit(jax.grad(loss))
    np.testing.assert_allclose(
        np.asarray(grad(vertices, mesh)), np.asarray(grad(with_outside, crossing_mesh))[: len(v)],
        rtol=1e-11, atol=1e-15,
    )


# Every case padded with zero counts (which own no segment) to one length, with one capacity:
# one compilation for all of them.
ENUMERATE_LENGTH, ENUMERATE_CAPACITY = 5, 16
enumerate_segments = jax.jit(_raster.enumerate_segments, static_argnums=1)


@pytest.mark.parametrize("counts", [[0], [3], [2, 0, 0, 5, 1], [0, 0, 4, 0]])
def test_enumerate_segments_against_a_loop(counts):
    padded_counts = counts + [0] * (ENUMERATE_LENGTH - len(counts))
    counts_array = jnp.asarray(padded_counts, jnp.int32)
    capacity = ENUMERATE_CAPACITY
    assert capacity >= sum(counts) + 3  # padding slots beyond the segments
    owner, local, valid, total = enumerate_segments(counts_array, capacity)
    expected = [(a, k) for a, c in enumerate(counts) for k in range(c)]
    assert int(total) == len(expected)
    assert np.asarray(valid).tolist() == [True] * len(expected) + [False] * (
        capacity - len(expected)
    )
    pairs = list(zip(np.asarray(owner)[: len(expected)], np.asarray(local)[: len(expected)]))
    assert [(int(a), int(k)) for a, k in pairs] == expected


def test_the_discrete_and_continuous_halves_agree_to_the_bit():
    # `resolve_visibility` computes each fragment's depth for the z-buffer without gradients;
    # `visible_surface` evaluates the visible pixels' depth again from the differentiable
    # geometry: the same operations, the same numbers (the silhouette pairs read the first).
    from jaxnorm.renderer._buckets import padded_mesh
    from jaxnorm.renderer._rasterize import visible_surface
    from jaxnorm.renderer._rasterizers import resolve_visibility

    mesh = jaxnorm.load_mesh("torus:24")
    cam = jaxnorm.Camera([0.5, 2.0, 2.5], [0, 0, 0], width=48, height=40)
    caps = jaxnorm.capacities(mesh, cam)
    padded = padded_mesh(mesh)
    visibility = resolve_visibility(padded, cam, caps, "none")
    gbuffer = visible_surface(padded, cam, visibility, caps, "none")
    assert int(jnp.sum(gbuffer.coverage)) > 500
    np.testing.assert_array_equal(np.asarray(visibility.depth), np.asarray(gbuffer.depth))
    np.testing.assert_array_equal(np.asarray(visibility.triangle), np.asarray(gbuffer.triangle))


def test_the_pixel_s_span_recomputed_in_closed_form_is_the_enumerated_one():
    # The continuous half finds each visible pixel's span (its ends, first column and the
    # pixel's step along it) per pixel from the triangle half and row alone; the span
    # enumeration of the discrete half is the independent truth.
    from jaxnorm.renderer._buckets import padded_mesh
    from jaxnorm.renderer._rasterize import float_dtype, setup, visible_surface
    from jaxnorm.renderer._rasterizers import resolve_visibility

    mesh = jaxnorm.load_mesh("torus:24")
    cam = jaxnorm.Camera([0.5, 2.0, 2.5], [0, 0, 0], width=48, height=40)
    caps = jaxnorm.capacities(mesh, cam)
    padded = padded_mesh(mesh)
    visibility = resolve_visibility(padded, cam, caps, "none")
    gbuffer = visible_surface(padded, cam, visibility, caps, "none")
    prims, _, _, _ = setup(padded, cam, "none", float_dtype(padded, cam), caps.near_clipping)
    spans, _ = _raster.make_spans(prims, caps.spans, cam.width)
    half, row = np.asarray(spans.half), np.asarray(spans.row)
    start, count = np.asarray(spans.column_start), np.asarray(spans.num_columns)
    ends = np.asarray(spans.ends)
    channels = ends.shape[0] // 2
    lookup = {(int(h), int(r)): k for k, (h, r) in enumerate(zip(half, row)) if count[k] > 0}
    pixel_half = np.asarray(visibility.half).reshape(40, 48)
    local = np.asarray(gbuffer.local)
    checked = 0
    for i, j in zip(*np.nonzero(pixel_half >= 0)):
        k = lookup[(int(pixel_half[i, j]), int(i))]
        assert start[k] <= j < start[k] + count[k]
        assert local[i, j] == j - start[k]
        x_left, x_right = ends[0, k], ends[channels, k]
        t = ((j + 0.5) - x_left) / (x_right - x_left)
        assert abs(float(gbuffer.t[i, j]) - t) <= 1e-5
        np.testing.assert_allclose(
            np.asarray(gbuffer.normal_left[:, i, j]), ends[6:9, k], rtol=1e-6, atol=1e-6
        )
        checked += 1
    assert checked > 500


@pytest.mark.parametrize("cull", ["none", "back"])
@pytest.mark.parametrize("eye", [(0.5, 2.0, 2.5), (0.2, 0.3, 0.35)])  # the second clips
def test_a_pixel_s_span_ends_by_either_route_are_the_edge_table_s(monkeypatch, eye, cull):
    # `pixel_span_ends` reads a point's span from the sorted corners, through the halves'
    # edge table or without it (chosen by the points per half): both must give, bit for
    # bit, what `span_ends` gathers from triangle setup's own edge table, and the discrete
    # pass's decisions (validity, corner order, short side) must be setup's.
    from jaxnorm.renderer._buckets import padded_mesh
    from jaxnorm.renderer._rasterize import Visibility, setup, sorted_primitive_corners

    mesh = padded_mesh(jaxnorm.load_mesh("torus:24"))
    cam = jaxnorm.Camera(eye, [0, 0, 0], width=48, height=40)
    prims, _, num_crossing, vertex_clip = setup(mesh, cam, cull, jnp.float32, True)
    # Near clipping on; only the second view has triangles it clips.
    assert (int(num_crossing) > 0) == (eye[2] < 1)
    unused = dict.fromkeys(
        ["half", "triangle", "depth", "clip", "num_spans", "num_fragments", "longest_span",
         "short_left"]
    )
    decisions = Visibility(
        num_crossing=num_crossing, valid=prims.valid, order=prims.order, **unused
    )
    corners = sorted_primitive_corners(vertex_clip, mesh, cam, decisions, True)
    valid = np.asarray(prims.valid)
    assert valid.sum() > 100
    np.testing.assert_array_equal(np.asarray(corners)[..., valid],
                                  np.asarray(prims.corners)[..., valid])
    halves = np.nonzero(np.repeat(valid, 2) & (np.asarray(prims.num_rows) > 0))[0]
    rng = np.random.default_rng(0)
    half = jnp.asarray(rng.choice(halves, 5000), jnp.int32)
    row = jnp.asarray(prims.row_start)[half] + jnp.asarray(
        rng.integers(0, 1 << 20, 5000) % np.maximum(np.asarray(prims.num_rows)[half], 1),
        jnp.int32,
    )
    truth = np.asarray(_raster.span_ends(prims.edges, half, row))
    for per_half in (0, 10**9):  # always the table, never the table
        monkeypatch.setattr(_raster, "_TABLE_PIXELS_PER_HALF", per_half)
        ends = _raster.pixel_span_ends(corners, prims.short_left, half, row)
        np.testing.assert_array_equal(np.asarray(ends), truth)


@pytest.mark.parametrize("n", [1, 127, 128, 129, 128 * 128, 128 * 128 + 5, 300_001])
def test_running_sum_equals_cumsum(n):
    counts = np.random.default_rng(n).integers(0, 50, n).astype(np.int32)
    np.testing.assert_array_equal(np.asarray(running_sum(jnp.asarray(counts))),
                                  np.cumsum(counts))


def test_a_traced_face_with_non_finite_normals_covers_nothing():
    # Under jit the mesh is not checked on the host: a face whose normals are not finite is
    # dropped by the discrete half (the z-buffer) as by the continuous one, so the image
    # stays finite and the face is seen nowhere.
    import equinox as eqx

    mesh = jaxnorm.load_mesh("icosphere:2")
    cam = jaxnorm.Camera([0, 0, 3], [0, 0, 0], width=40, height=40)
    caps = jaxnorm.capacities(mesh, cam)
    shown = np.asarray(jaxnorm.render(mesh, cam, jaxnorm.Light([2, 2, 3]), capacities=caps,
                                      antialias=False).triangle)
    face = int(np.bincount(shown[shown >= 0]).argmax())

    @jax.jit
    def render(normals):
        broken = eqx.tree_at(lambda m: m.normals, mesh, normals)
        return jaxnorm.render(broken, cam, jaxnorm.Light([2, 2, 3]), capacities=caps,
                              antialias=False)

    result = render(mesh.normals.at[face].set(jnp.nan))
    assert face not in np.asarray(result.triangle)
    assert np.all(np.isfinite(np.asarray(result.image)))
