"""jaxnorm.testing assertions: pass on known-good input, fail on known-bad input with
messages that say what, where and by how much."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxnorm
from jaxnorm.testing import (
    angle_degrees,
    assert_close_to_slerp,
    assert_finite_gradients,
    assert_unit_normals,
    check_render_gradients,
    compare_to_slerp,
    end_normals_at,
    reference_slerp,
)

# ---- assert_unit_normals ----------------------------------------------------------------------


def test_unit_normals_pass_and_return_the_worst_length_error(key):
    v = jax.random.normal(key, (4, 5, 3))
    error = assert_unit_normals(jaxnorm.normalize(v))
    assert 0 <= error < 1e-15
    assert assert_unit_normals(np.float32([[0, 0.6, 0.8]])) < 1e-6


def test_non_unit_normals_fail_naming_the_worst():
    n = np.tile([0.0, 0.6, 0.8], (2, 3, 1))
    n[1, 2] *= 1.001
    n[0, 1] *= 1.0001
    with pytest.raises(AssertionError) as info:
        assert_unit_normals(n, err_msg="vertex normals")
    message = str(info.value)
    assert message.startswith("vertex normals\n2 of 6 normals are not unit length")
    assert "worst at index [1, 2]" in message and "has length 1.001" in message
    assert assert_unit_normals(n, atol=2e-3) == pytest.approx(1e-3)


def test_nan_zero_and_empty_normals():
    with pytest.raises(AssertionError, match=r"1 of 3 normals are not finite.*index \[2\]"):
        assert_unit_normals([[1.0, 0, 0], [0, 1.0, 0], [0, np.inf, 0]])
    with pytest.raises(AssertionError, match="not unit length"):
        assert_unit_normals([[1.0, 0, 0], [0, 0, 0]])
    assert assert_unit_normals([[1.0, 0, 0], [0, 0, 0]], allow_zero=True) == 0.0
    with pytest.raises(AssertionError, match="every normal is the zero vector"):
        assert_unit_normals(np.zeros((2, 3)), allow_zero=True)
    with pytest.raises(AssertionError, match="empty"):
        assert_unit_normals(np.zeros((0, 3)))
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 3\)"):
        assert_unit_normals(np.ones((3, 2)))
    with pytest.raises(ValueError, match="floating"):
        assert_unit_normals(np.ones((1, 3), int))


# ---- assert_close_to_slerp --------------------------------------------------------------------


def test_reference_slerp_is_slerp():
    na = np.array([1.0, 0, 0])
    nb = np.array([0.0, 1, 0])
    np.testing.assert_allclose(reference_slerp(na, nb, 0.5), [0.5**0.5, 0.5**0.5, 0], atol=1e-15)
    np.testing.assert_allclose(reference_slerp(na, na, 0.3), na)



def test_end_normals_at_given_angles_in_one_plane():
    psi = np.array([[0.0, 30.0], [90.0, 180.0]])
    na, nb = end_normals_at(psi, seed=3)
    assert na.shape == nb.shape == (2, 2, 3)
    assert_unit_normals(np.stack([na, nb]), atol=1e-15)
    np.testing.assert_allclose(angle_degrees(na, nb), psi, atol=1e-12)
    normal = np.cross(na[0, 1], nb[0, 1])  # every pair spans the same plane
    np.testing.assert_allclose(nb @ normal, 0, atol=1e-15)
    assert not np.allclose(end_normals_at(psi, seed=4)[0], na)

def test_exact_methods_are_close_to_slerp():
    result = assert_close_to_slerp(jaxnorm.Slerp(), max_angle_deg=1e-10)
    assert result.max_angle_deg < 1e-12 and result.dtype == "float64"
    assert result.psi_deg.shape == result.angle_error_deg.shape == (91,)
    recurrence = assert_close_to_slerp(
        jaxnorm.SphericalRecurrence(m=16), max_angle_deg=1e-10, psi_range=(0, 170), num_psi=18
    )
    assert recurrence.worst_t in np.arange(17) / 16  # compared at its pixels
    float32 = assert_close_to_slerp(jaxnorm.Slerp(), max_angle_deg=1e-4, dtype=jnp.float32)
    assert float32.dtype == "float32" and 1e-7 < float32.max_angle_deg < 1e-4


def test_eq9_dichotomy_fails_beyond_its_domain_with_where():
    method = jaxnorm.Dichotomy(jaxnorm.EQ9)
    inside = assert_close_to_slerp(method, max_angle_deg=0.01, psi_range=(0, 45))
    assert 5e-3 < inside.max_angle_deg < 1e-2
    with pytest.raises(AssertionError) as info:
        assert_close_to_slerp(method, max_angle_deg=0.1, max_length_error=0.01)
    message = str(info.value)
    assert "is not close to SLERP over psi in [0, 90] deg (91 angles) x 101 values of t" in message
    assert "angle to SLERP 0.457" in message and "exceeds the bound 0.1 deg" in message
    assert "worst at psi = 90 deg" in message and "first exceeded at psi = 74 deg" in message
    assert "length error | |N| - 1 | = 0.03" in message


def test_a_user_function_in_the_public_layout():
    def lerp_normalize(na, nb, t):
        v = (1 - t)[:, None] * na + t[:, None] * nb
        return v / jnp.linalg.norm(v, axis=-1, keepdims=True)

    ours = assert_close_to_slerp(lerp_normalize, max_angle_deg=4.1)
    library = assert_close_to_slerp(jaxnorm.Linear(), max_angle_deg=4.1)
    assert ours.max_angle_deg == pytest.approx(library.max_angle_deg, abs=1e-9)
    assert 4.0 < ours.max_angle_deg  # the lerp is 4.07 deg off at psi = 90

    def blows_up_mid_span(na, nb, t):
        return lerp_normalize(na, nb, t) / (t - 0.5)[:, None]

    with pytest.raises(
        AssertionError,
        match=r"non-finite normals at 2 points .* psi = 10 deg, "
        r"t = 0.5: \[nan, nan, nan\]|inf",
    ):
        assert_close_to_slerp(
            blows_up_mid_span, max_angle_deg=90, psi_range=(10, 20), num_t=3, num_psi=2
        )
    with pytest.raises(ValueError, match="must return shape"):
        assert_close_to_slerp(lambda na, nb, t: na[:, :2], max_angle_deg=1)
    with pytest.raises(ValueError, match="psi_range"):
        assert_close_to_slerp(jaxnorm.Slerp(), max_angle_deg=1, psi_range=(0, 190))



def test_a_normalizer_is_measured_on_the_lerp():
    # lerp + exact normalization is the linear method: the same sweep gives the same errors
    sweep = dict(psi_range=(0, 90), num_psi=7, num_t=11)
    exact = compare_to_slerp(jaxnorm.Exact(), **sweep)
    linear = compare_to_slerp(jaxnorm.Linear(), **sweep)
    assert exact.label == "lerp + exact" and linear.label == "linear"
    np.testing.assert_allclose(exact.angle_error_deg, linear.angle_error_deg, atol=1e-12)
    assert exact.max_length_error < 1e-15
    # an approximate normalizer keeps the lerp's direction but not its length (eq. 4)
    with pytest.raises(AssertionError, match=r"lerp \+ newton is not close .*\n.*length error"):
        assert_close_to_slerp(
            jaxnorm.Newton(), max_angle_deg=4.1, max_length_error=0.1, **sweep
        )
    newton = compare_to_slerp(jaxnorm.Newton(), dtype=jnp.float32, **sweep)
    assert newton.dtype == "float32"
    assert newton.max_angle_deg == pytest.approx(linear.max_angle_deg, rel=1e-5)
    assert 0.11 < newton.max_length_error < 0.12

# ---- assert_finite_gradients ------------------------------------------------------------------


def test_naive_normalization_at_zero_fails_in_both_modes():
    def naive(v):
        return v / jnp.linalg.norm(v)

    with pytest.raises(AssertionError) as info:
        assert_finite_gradients(naive, jnp.zeros(3))
    message = str(info.value)
    assert message.startswith("naive: non-finite values or derivatives")
    assert "value: 3 NaN" in message
    assert "reverse-mode gradient w.r.t. args[0]: 3 NaN" in message
    assert "forward-mode tangent of the output: 3 NaN" in message


def test_inf_derivatives_are_caught_and_modes_selectable():
    with pytest.raises(AssertionError, match=r"reverse-mode .*0 NaN and 1 inf") as info:
        assert_finite_gradients(jnp.sqrt, 0.0, modes="rev")
    assert "forward" not in str(info.value)
    with pytest.raises(AssertionError, match=r"forward-mode .*0 NaN and 1 inf"):
        assert_finite_gradients(jnp.sqrt, 0.0, modes=("fwd",))
    with pytest.raises(ValueError, match="modes"):
        assert_finite_gradients(jnp.sqrt, 1.0, modes=("both",))


def test_safe_library_functions_pass_on_degenerate_pytrees():
    check = assert_finite_gradients(jaxnorm.normalize, jnp.zeros(3))
    np.testing.assert_array_equal(check.gradient[0], 0.0)
    vertices = jnp.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]])
    faces = np.array([[0, 1, 2], [0, 1, 3], [0, 0, 3]])  # collinear, fine, repeated vertex
    mesh = jaxnorm.Mesh(vertices, faces)

    def loss(mesh, weight):
        return weight * jaxnorm.face_normals(mesh.vertices, mesh.faces)

    check = assert_finite_gradients(loss, mesh, 2.0)  # integer faces are left alone
    assert check.gradient[0].faces is None and check.gradient[0].vertices.shape == (4, 3)
    # only the selected argument is differentiated
    check = assert_finite_gradients(lambda a, b: a * b, jnp.ones(2), 2.0, argnums=1)
    assert check.gradient[0] is None and check.gradient[1] == 2.0


# ---- check_render_gradients ---------------------------------------------------------------------


def test_wrong_derivatives_are_reported_per_leaf():
    @jax.custom_jvp
    def cube(x):
        return x**3

    @cube.defjvp
    def cube_jvp(primals, tangents):
        (x,), (dx,) = primals, tangents
        return cube(x), 2 * x**2 * dx  # wrong: should be 3 x^2

    params = {"good": jnp.array([0.3, -1.2]), "bad": jnp.array([0.7, 1.1])}

    def loss(p):
        return jnp.sum(jnp.sin(p["good"])) + jnp.sum(cube(p["bad"]))

    with pytest.raises(AssertionError) as info:
        check_render_gradients(loss, params)
    message = str(info.value)
    assert "params['bad']: grad . u = " in message and "params['good']" not in message
    check = check_render_gradients(lambda p: jnp.sum(jnp.sin(p["good"])), params, directions=2)
    assert [r.name for r in check.comparisons] == ["['bad']"] * 2 + ["['good']"] * 2
    assert all(r.error < 1e-8 for r in check.comparisons)
    np.testing.assert_allclose(check.gradient["good"], jnp.cos(params["good"]))
    np.testing.assert_array_equal(check.gradient["bad"], 0.0)


def test_visibility_changes_are_refused_not_misreported():
    def loss(p):
        return jnp.sum(jnp.abs(p)), p > 0  # the "coverage" flips at 0

    with pytest.raises(AssertionError, match=r"params: a step of 0.01 changes `aux`"):
        check_render_gradients(loss, jnp.array([0.005, 1.0]), has_aux=True, step=1e-2)
    with pytest.raises(ValueError, match="float64 parameters"):
        check_render_gradients(lambda p: jnp.sum(p), jnp.ones(2, jnp.float32))
    with pytest.raises(ValueError, match="scalar"):
        check_render_gradients(lambda p: p, jnp.ones(2))


def test_compare_to_slerp_measures_without_asserting():
    def nan_at_the_end(na, nb, t):
        return jnp.where((t < 1)[:, None], na, jnp.nan)

    result = compare_to_slerp(nan_at_the_end, psi_range=(10, 30), num_psi=3, num_t=5)
    assert result.non_finite == 3 and result.first_non_finite[:2] == (10.0, 1.0)
    assert result.max_angle_deg == np.inf and result.max_length_error == np.inf
    assert result.sweep == "psi in [10, 30] deg (3 angles) x 5 values of t, float64"
    np.testing.assert_allclose(result.psi_deg, [10, 20, 30])


@pytest.mark.parametrize("ortho_scale", [None, 1.5])
def test_pixel_length_moves_a_projected_point_by_one_pixel(ortho_scale):
    # The truth: project two points `pixel_length` apart (across the view axis, at the
    # given distance) with the camera's own matrix; their window rows differ by one pixel.
    from jaxnorm._camera import clip_to_window
    from jaxnorm.testing import pixel_length

    camera = jaxnorm.Camera([0.0, 0.0, 3.0], [0.0, 0.0, 0.0], width=96, height=64, fov_y=40.0,
                            ortho_scale=ortho_scale)
    distance = 2.2
    step = pixel_length(camera, distance)
    points = np.array([[0.1, 0.2, 3.0 - distance], [0.1, 0.2 + step, 3.0 - distance]])
    matrix = np.asarray(camera.matrix(), np.float64)
    clip = matrix[:, :3] @ points.T + matrix[:, 3:]
    _, y, _ = clip_to_window(jnp.asarray(clip), 96, 64, jnp.ones(2, bool))
    assert abs(abs(float(y[1] - y[0])) - 1.0) < 1e-5


def test_translated_vertices_moves_the_masked_vertices_only():
    from jaxnorm.testing import translated_vertices

    mesh = jaxnorm.load_mesh("icosphere:1")
    camera = jaxnorm.Camera([0.0, 0.0, 3.0], [0.0, 0.0, 0.0], width=16, height=16)
    mask = np.arange(len(mesh.vertices)) % 2 == 0
    scene = translated_vertices(mesh, camera, mask, along=(0.0, 0.0, 2.0))
    moved, same_camera = scene(jnp.asarray([0.25, -0.5]))
    assert same_camera is camera
    shift = np.asarray(moved.vertices) - np.asarray(mesh.vertices)
    np.testing.assert_allclose(shift[mask], np.tile([0.0, -0.5, 0.5], (mask.sum(), 1)))
    np.testing.assert_array_equal(shift[~mask], 0)
