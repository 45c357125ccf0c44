"""Bad input at the API's front doors: `normalize`, `Mesh`, `Camera`, `Light`, `Material`.

Each class of defect is tested with several inputs: a clear `ValueError` naming the problem,
or a documented, finite and correct result.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxnorm

TRIANGLE = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
# The suite runs with x64 on: float32 scenes need every array argument in float32.
F32_ORIGIN = jnp.float32([0, 0, 0])
F32_UP = jnp.float32([0, 1, 0])
F32_WHITE = jnp.float32([1, 1, 1])


# --- exact normalization of very large and very small vectors -----------------------------


EXTREME = [
    [1e30, 0, 0],
    [1e-19, 2e-19, 0],
    [3e38, 3e38, 3e38],  # squares overflow even for the largest component alone
    [-3.4e38, 1, 0],
    [1.5e-38, -1.2e-38, 1.2e-38],  # normal numbers whose squares underflow to zero
    [1e-30, 1e30, 0],  # components of wildly different size
    [3, 0, 4],
]


@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
def test_normalize_makes_every_finite_nonzero_vector_unit(dtype):
    v = jnp.asarray(EXTREME, dtype)
    if dtype == jnp.float64:
        v = jnp.concatenate([v, jnp.asarray([[1e300, 1e300, 0], [1e-300, 0, 3e-300]], dtype)])
    normalized = jaxnorm.normalize(v)
    assert normalized.dtype == dtype
    out = np.asarray(normalized, np.float64)
    assert np.all(np.isfinite(out))
    np.testing.assert_allclose(np.linalg.norm(out, axis=-1), 1, atol=4 * jnp.finfo(dtype).eps)
    # The direction is right: compare with float64 numpy on exactly representable input.
    exact = np.asarray(v, np.float64)
    scale = np.max(np.abs(exact), axis=-1, keepdims=True)
    reference = (exact / scale) / np.linalg.norm(exact / scale, axis=-1, keepdims=True)
    np.testing.assert_allclose(out, reference, atol=4 * jnp.finfo(dtype).eps)


@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
def test_normalize_gradients_are_finite_and_scale_correctly(dtype):
    vectors = jnp.asarray([[1e30, 2e30, -2e30], [1e-19, 2e-19, 0], [3, 0, 4], [0, 0, 0]], dtype)
    jacobians = jax.jit(jax.vmap(jax.jacfwd(jaxnorm.normalize)))(vectors)
    reverse = jax.jit(jax.vmap(jax.jacrev(jaxnorm.normalize)))(vectors)
    for v, jac, jac_rev in zip(np.asarray(vectors, np.float64), jacobians, reverse):
        jac, jac_rev = np.asarray(jac, np.float64), np.asarray(jac_rev, np.float64)
        assert np.all(np.isfinite(jac)) and np.all(np.isfinite(jac_rev))
        norm = float(np.linalg.norm(v))
        if norm == 0:
            assert np.all(jac == 0) and np.all(jac_rev == 0)  # documented zero gradient
            continue
        u = v / norm
        expected = (np.eye(3) - np.outer(u, u)) / norm  # d(v/|v|)/dv
        tolerance = dict(rtol=1e-5, atol=1e-6 * np.abs(expected).max())
        np.testing.assert_allclose(jac, expected, **tolerance)
        np.testing.assert_allclose(jac_rev, expected, **tolerance)


def test_normalize_zero_and_nonfinite_are_documented():
    out = np.asarray(jaxnorm.normalize(jnp.float32([[0, 0, 0], [np.nan, 1, 0], [np.inf, 0, 0]])))
    assert np.all(out[0] == 0)
    assert np.all(np.isnan(out[1])) and np.isnan(out[2, 0])


def test_span_methods_normalize_scaled_end_normals():
    na = jnp.float32([[1e30, 0, 0], [1e-19, 2e-19, 0]])
    nb = jnp.float32([[0, 1e30, 0], [0, 3e-19, 1e-19]])
    out = np.asarray(jaxnorm.interpolate(na, nb, jnp.float32([0.5, 0.25]), jaxnorm.Linear()))
    np.testing.assert_allclose(np.linalg.norm(out, axis=-1), 1, atol=1e-6)


# --- face indices are range-checked before the cast to int32 ------------------------------


@pytest.mark.parametrize(
    "faces",
    [
        np.array([[0, 1, 2**40]], np.int64),  # wraps to [0, 1, 0] in int32
        np.array([[0, 1, 2**32 + 1]], np.int64),  # wraps to [0, 1, 1]
        np.array([[0, 1, -(2**33)]], np.int64),
        np.array([[0, 1, 2**63]], np.uint64),
        np.array([[0, 1, 3]]),
        np.array([[-1, 1, 2]]),
    ],
)
def test_mesh_face_indices_out_of_range_are_refused(faces):
    with pytest.raises(ValueError, match=r"out of range.*\[0, 3\)"):
        jaxnorm.Mesh(TRIANGLE, faces)


@pytest.mark.parametrize("faces", [[[0.0, 1.0, 2.0]], np.array([[True, False, True]])])
def test_mesh_faces_must_be_integers(faces):
    with pytest.raises(ValueError, match="integer"):
        jaxnorm.Mesh(TRIANGLE, faces)


# --- Mesh vertices: NaN said as NaN, coordinates beyond the float range ---------------------


@pytest.mark.parametrize(
    ("value", "word"), [(np.nan, "NaN"), (np.inf, "inf"), (-np.inf, "inf")]
)
def test_mesh_nonfinite_vertices_name_the_problem(value, word):
    vertices = TRIANGLE.copy()
    vertices[1, 2] = value
    with pytest.raises(ValueError, match=rf"1 vertex holds {word} \(first: vertex 1"):
        jaxnorm.Mesh(vertices, [[0, 1, 2]])


@pytest.mark.parametrize("scale", [1e37, 1e38, 3e38])
def test_float32_coordinates_beyond_the_limit_are_refused(scale):
    with pytest.raises(ValueError, match="largest coordinate.*float32"):
        jaxnorm.Mesh(jnp.asarray(TRIANGLE * scale, jnp.float32), [[0, 1, 2]])
    with pytest.raises(ValueError, match="largest coordinate.*float32"):
        jaxnorm.Camera(jnp.float32([0, 0, scale]), F32_ORIGIN, F32_UP, width=4, height=4)
    with pytest.raises(ValueError, match="largest coordinate.*float32"):
        jaxnorm.Light(jnp.float32([scale, 0, 0]), F32_WHITE)


def test_values_beyond_the_dtype_are_out_of_range_not_nonfinite():
    # Python floats are weakly typed: with float32 arrays beside them the working dtype is
    # float32, and 1e39 would become inf in the cast.
    with pytest.raises(ValueError, match="beyond the largest float32"):
        jaxnorm.Material(ka=1e39, albedo=np.float32([0.5, 0.5, 0.5]))
    eye, target = jnp.float32([0, 0, 3]), jnp.float32([0, 0, 0])
    with pytest.raises(ValueError, match="`far` holds 1e\\+39, beyond the largest float32"):
        jaxnorm.Camera(eye, target, jnp.float32([0, 1, 0]), width=4, height=4, far=1e39)



@pytest.mark.parametrize("scale", [1e19, 1e25, 1e-20])
def test_mesh_without_normals_far_from_unit_scale_gets_its_flat_normals(scale):
    # Used to be "normals must be finite" at 1e19: the edge products overflowed float32.
    mesh = jaxnorm.Mesh(jnp.asarray(TRIANGLE * scale, jnp.float32), [[0, 1, 2]])
    np.testing.assert_allclose(np.asarray(mesh.normals), np.broadcast_to([0, 0, 1.0], (1, 3, 3)))


@pytest.mark.parametrize("weighting", ["uniform", "area", "angle"])
def test_vertex_normals_do_not_depend_on_the_mesh_scale(weighting):
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=1)
    vertices = np.asarray(sphere.vertices, np.float32)
    reference = np.asarray(jaxnorm.vertex_normals(vertices, sphere.faces, weighting))
    for scale in (1e-20, 1e19, 1e30):
        scaled = jaxnorm.vertex_normals(vertices * np.float32(scale), sphere.faces, weighting)
        np.testing.assert_allclose(np.asarray(scaled), reference, atol=1e-6)


# --- Camera messages ----------------------------------------------------------------------


@pytest.mark.parametrize("eye", [[0, 0, 1e30], [1e30, -1e30, 2e30], [0, 0, 1e-30]])
def test_far_or_near_eye_is_not_reported_as_parallel_up(eye):
    camera = jaxnorm.Camera(eye, [0, 0, 0], [0, 1, 0], width=4, height=4)
    view = np.asarray(camera.view_matrix(), np.float64)
    assert np.all(np.isfinite(view))
    np.testing.assert_allclose(np.linalg.norm(view[:3, :3], axis=1), 1, atol=1e-6)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(up=[0, 0, 0]), "`up` is the zero vector"),
        (dict(up=[0, 0, 5]), "parallel"),
        (dict(eye=[0, 0, 1e30], up=[0, 0, 1e-30]), "parallel"),
        (dict(eye=[0, 0, np.nan]), "`eye` must be finite; it holds NaN"),
        (dict(fov_y=np.inf), "`fov_y` must be finite; it holds inf"),
        (dict(width=100000, height=100000), "int32"),
        (dict(width=46341, height=46341), "int32"),
    ],
)
def test_camera_bad_values(kwargs, message):
    arguments = dict(eye=[0, 0, 3], target=[0, 0, 0], up=[0, 1, 0], width=4, height=4)
    arguments.update(kwargs)
    with pytest.raises(ValueError, match=message):
        jaxnorm.Camera(**arguments)


# --- Material and Light -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(ka=np.nan), "`ka` must be finite; it holds NaN"),
        (dict(kd=np.inf), "`kd` must be finite; it holds inf"),
        (dict(ks=-0.1), "`ks` must be >= 0"),
        (dict(ka=-1), "`ka` must be >= 0"),
        (dict(shininess=0), "`shininess` must be > 0"),
        (dict(shininess=-3), "`shininess` must be > 0"),
        (dict(shininess=np.nan), "`shininess` must be finite"),
        (dict(albedo=(0.5, np.nan, 0.5)), r"`albedo` must be finite; it holds NaN at index \(1,\)"),
        (dict(albedo=(0.5, -0.5, 0.5)), "`albedo` must be >= 0"),
    ],
)
def test_material_bad_values(kwargs, message):
    with pytest.raises(ValueError, match=message):
        jaxnorm.Material(**kwargs)


@pytest.mark.parametrize(
    ("args", "kwargs", "message"),
    [
        (([np.nan, 0, 0],), {}, "Light position must be finite; it holds NaN"),
        (([[1, 2, 3], [0, np.inf, 0]],), {}, r"holds inf at index \(1, 1\)"),
        (([0, 0, 0],), dict(directional=True), "zero vector"),
        (([1, 2, 3], (1, -0.5, 1)), {}, "Light colour must be >= 0"),
        (([1, 2, 3], (1, np.nan, 1)), {}, "Light colour must be finite"),
        (([np.nan, 1, 0],), dict(directional=True), "Light direction must be finite"),
    ],
)
def test_light_bad_values(args, kwargs, message):
    with pytest.raises(ValueError, match=message):
        jaxnorm.Light(*args, **kwargs)


def test_material_and_light_are_not_checked_under_transforms():
    # Documented: traced values are not checked (they are unknown); the constructors work.
    @jax.jit
    def build(ka, position):
        return jaxnorm.Material(ka=ka).ka + jaxnorm.Light(position).position[0]

    assert np.isnan(float(build(jnp.nan, jnp.zeros(3))))
    grad = jax.grad(lambda s: jaxnorm.Material(shininess=s).shininess * 2)(8.0)
    assert float(grad) == 2


# --- the renderer inherits the fix: scaled scenes and scaled normals ----------------------


def _scene(scale: float, normal_scale: float = 1.0):
    sphere = jaxnorm.load_mesh("icosphere:1")
    mesh = jaxnorm.Mesh(
        jnp.asarray(np.asarray(sphere.vertices) * scale, jnp.float32),
        np.asarray(sphere.faces),
        jnp.asarray(np.asarray(sphere.normals) * normal_scale, jnp.float32),
    )
    camera = jaxnorm.Camera(
        jnp.float32([0, 0.5 * scale, 3 * scale]),
        F32_ORIGIN,
        F32_UP,
        width=16,
        height=16,
        near=jnp.float32(0.1 * scale),
        far=jnp.float32(10 * scale),
    )
    light = jaxnorm.Light(jnp.float32([2 * scale, 2 * scale, 3 * scale]), F32_WHITE)
    material = jaxnorm.Material(albedo=jnp.float32([0.8, 0.6, 0.4]))
    return mesh, camera, light, material


def _render(scene):
    result = jaxnorm.render(*scene)
    assert result.image.dtype == jnp.float32
    return np.asarray(result.image)


@pytest.fixture(scope="module")
def reference_image():
    image = _render(_scene(1.0))
    assert (image.sum(-1) > 0).sum() > 50  # the sphere is in view
    return image


@pytest.mark.parametrize("scale", [1e-20, 1e19, 1e30, 1e36])
def test_scenes_far_beyond_unit_scale_render_like_the_unit_scene(scale, reference_image):
    image = _render(_scene(scale))
    np.testing.assert_allclose(image, reference_image, atol=1e-4)


@pytest.mark.parametrize("normal_scale", [1e-30, 1e30, 3e38])
def test_scaled_vertex_normals_light_like_unit_normals(normal_scale, reference_image):
    image = _render(_scene(1.0, normal_scale))
    np.testing.assert_allclose(image, reference_image, atol=1e-5)


def test_capacities_refuse_a_render_beyond_the_memory_available(monkeypatch):
    import jaxnorm._memory

    mesh = jaxnorm.load_mesh("icosphere:1")
    # The view of test_render.py's small scenes (the same counting programs).
    camera = jaxnorm.Camera([0.4, 0.6, 3.2], [0, 0, 0], width=32, height=32, fov_y=40.0)
    # Pretend the machine has just less than the estimate (the compilation allowance plus at
    # least the 1024 pixels' buffers and the 1024 fragments' tables): refused, with it.
    available = jaxnorm._memory.COMPILE_BYTES + 64 * 1024
    monkeypatch.setattr(jaxnorm._memory, "available_memory", lambda: available)
    with pytest.raises(ValueError, match=r"32x32 render of 80 faces .* needs about 128\.\d MiB"):
        jaxnorm.capacities(mesh, camera)
    monkeypatch.setattr(jaxnorm._memory, "available_memory", lambda: 2**40)
    assert jaxnorm.capacities(mesh, camera).fragments > 0


RASTERIZERS = [
    pytest.param(
        jaxnorm.renderer.NativeRasterizer(),
        id="native",
        marks=pytest.mark.skipif(
            not jaxnorm.renderer.native_status()[0],
            reason=f"native rasterizer unavailable: {jaxnorm.renderer.native_status()[1]}",
        ),
    ),
    pytest.param(jaxnorm.renderer.ScanlineRasterizer(), id="scanline"),
]


@pytest.mark.parametrize("rasterizer", RASTERIZERS)
def test_render_refuses_a_scene_beyond_the_memory_available(monkeypatch, rasterizer):
    import jaxnorm._memory

    mesh = jaxnorm.load_mesh("icosphere:1")
    camera = jaxnorm.Camera([0, 0, 3], [0, 0, 0], width=4096, height=4096)
    light = jaxnorm.Light([2, 2, 3])
    # A fresh process's first forward render of this scene by the native rasterizer raised
    # its peak resident memory by 2.4 GiB (measured; the pure-JAX one's pixel buffers alone
    # are 0.5 GiB): with 512 MiB it is refused at render's entry, before anything is
    # compiled, also under jit (the estimate needs only static sizes). The pure-JAX
    # rasterizer is given capacities (its automatic ones are checked by jaxnorm.capacities).
    monkeypatch.setattr(jaxnorm._memory, "available_memory", lambda: 512 * 2**20)
    caps = None if not rasterizer.uses_work_lists else jaxnorm.Capacities(2**14, 2**22, 8)
    message = r"4096x4096 render of 80 faces needs about [0-9.]+ GiB .* 512\.0 MiB available"
    with pytest.raises(ValueError, match=message):
        jaxnorm.render(mesh, camera, light, capacities=caps, rasterizer=rasterizer)
    render = jax.jit(
        lambda m: jaxnorm.render(m, camera, light, capacities=caps, rasterizer=rasterizer).image
    )
    with pytest.raises(ValueError, match=message):
        render(mesh)
    cameras = jax.tree_util.tree_map(lambda v: jnp.stack([v, v]), camera)
    with pytest.raises(ValueError, match=r"render of 2 views of 80 faces needs about"):
        jaxnorm.render_views(mesh, cameras, light, capacities=caps, rasterizer=rasterizer)
    with pytest.raises(ValueError, match=r"4096x4096 rasterization of 80 faces needs about"):
        jaxnorm.rasterize(mesh, camera, caps, rasterizer=rasterizer)
