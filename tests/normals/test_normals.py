"""Normals: the worked example (C1), surfaces by autodiff, face/vertex/corner normals against
trimesh, numpy loops and closed forms; degenerate faces; gradients."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import trimesh
from compiled_checks import check_grads, compiles_recorded
from trimesh.geometry import mean_vertex_normals

import jaxnorm
from jaxnorm.paper import worked_example
from jaxnorm.testing import assert_finite_gradients


def test_c1_worked_example():
    example = worked_example()
    computed, printed = example["computed"], example["printed"]
    assert computed["point"] == printed["point"] == (4.0, 1.0, 8.0)
    assert computed["normal"] == printed["normal"] == (-4.0, -8.0, 4.0)
    np.testing.assert_allclose(computed["length"], np.sqrt(96), rtol=1e-15)
    assert round(computed["length"], 1) == printed["length"]
    exact = np.array([-1.0, -2.0, 1.0]) / np.sqrt(6)
    np.testing.assert_allclose(computed["unit_normal"], exact, rtol=1e-15)
    # The printed unit normal is the normal divided by 9.8 (truncated to 6 decimals) ...
    np.testing.assert_allclose(printed["unit_normal"], np.array([-4, -8, 4]) / 9.8, atol=1e-6)
    # ... and so differs from the exact one by ~8.5e-5 and is not unit.
    difference = np.abs(np.array(printed["unit_normal"]) - exact)
    assert 8e-5 < difference[0] < 9e-5 and 1.6e-4 < difference[1] < 1.8e-4
    np.testing.assert_allclose(example["printed_unit_length"], np.sqrt(96) / 9.8, atol=2e-6)


def test_surface_normal_sphere_and_batch():
    def sphere(u, v):  # outward for this (u, v) order: dV/du x dV/dv = sin(u) * position
        return jnp.stack([jnp.sin(u) * jnp.cos(v), jnp.sin(u) * jnp.sin(v), jnp.cos(u)])

    u = jnp.linspace(0.2, 2.9, 5)[:, None]
    v = jnp.linspace(-3.0, 3.0, 4)[None, :]
    n = jaxnorm.surface_normal(sphere, u, v)
    assert n.shape == (5, 4, 3)
    position = jax.vmap(jax.vmap(sphere))(jnp.broadcast_to(u, (5, 4)), jnp.broadcast_to(v, (5, 4)))
    np.testing.assert_allclose(n, position, atol=1e-14)
    raw = jaxnorm.surface_normal(sphere, u, v, unit=False)
    np.testing.assert_allclose(raw, jnp.sin(u)[..., None] * position, atol=1e-14)
    assert jaxnorm.surface_normal(sphere, 1.0, 2.0).shape == (3,)
    float32 = jaxnorm.surface_normal(sphere, jnp.float32(1.0), jnp.float32(2.0))
    assert float32.dtype == jnp.float32


def test_surface_normal_singular_point_is_zero_with_finite_gradient():
    cone = lambda s, t: jnp.stack([s * jnp.cos(t), s * jnp.sin(t), s])  # noqa: E731
    np.testing.assert_array_equal(jaxnorm.surface_normal(cone, 0.0, 0.3), np.zeros(3))
    assert_finite_gradients(lambda s: jaxnorm.surface_normal(cone, s, 0.3), 0.0, modes="rev")
    with pytest.raises(ValueError, match="shape"):
        jaxnorm.surface_normal(lambda s, t: jnp.stack([s, t]), 0.0, 0.0)


def _numpy_vertex_normals(vertices, faces, weighting):
    """Independent loop over faces and corners."""
    out = np.zeros_like(vertices)
    for face in faces:
        p = vertices[face]
        n = np.cross(p[1] - p[0], p[2] - p[0])
        area2 = np.linalg.norm(n)
        if area2 == 0:
            continue
        unit = n / area2
        for i in range(3):
            e1, e2 = p[(i + 1) % 3] - p[i], p[(i + 2) % 3] - p[i]
            angle = np.arccos(np.clip(e1 @ e2 / np.linalg.norm(e1) / np.linalg.norm(e2), -1, 1))
            weight = {"uniform": 1.0, "area": area2 / 2, "angle": angle}[weighting]
            out[face[i]] += weight * unit
    return out / np.linalg.norm(out, axis=1, keepdims=True)


@pytest.fixture(scope="module")
def bumpy():
    mesh = trimesh.creation.icosphere(subdivisions=2)
    rng = np.random.default_rng(1)
    vertices = mesh.vertices * (1 + 0.2 * rng.random((len(mesh.vertices), 1)))
    return trimesh.Trimesh(vertices, mesh.faces, process=False)


def test_face_normals_against_trimesh_and_eq3(bumpy):
    n = np.asarray(jaxnorm.face_normals(bumpy))
    np.testing.assert_allclose(n, bumpy.face_normals, atol=1e-12)
    p = bumpy.vertices[bumpy.faces]
    eq3 = np.cross(p[:, 0] - p[:, 1], p[:, 1] - p[:, 2])
    np.testing.assert_allclose(n, eq3 / np.linalg.norm(eq3, axis=1, keepdims=True), atol=1e-14)


@pytest.mark.parametrize("weighting", ["uniform", "area", "angle"])
def test_vertex_normals_against_numpy_loop_and_trimesh(bumpy, weighting):
    ours = np.asarray(jaxnorm.vertex_normals(bumpy.vertices, bumpy.faces, weighting=weighting))
    np.testing.assert_allclose(
        ours, _numpy_vertex_normals(bumpy.vertices, bumpy.faces, weighting), atol=1e-12
    )
    if weighting == "angle":  # trimesh's Trimesh.vertex_normals is angle-weighted
        np.testing.assert_allclose(ours, bumpy.vertex_normals, atol=1e-12)
    if weighting == "uniform":  # trimesh's mean_vertex_normals sums unit face normals
        mean = mean_vertex_normals(len(bumpy.vertices), bumpy.faces, bumpy.face_normals)
        np.testing.assert_allclose(
            ours, mean / np.linalg.norm(mean, axis=1, keepdims=True), atol=1e-12
        )


@pytest.mark.parametrize("weighting", ["uniform", "area", "angle"])
def test_icosahedron_vertex_normal_is_unit_position(weighting):
    mesh = trimesh.creation.icosahedron()
    n = np.asarray(jaxnorm.vertex_normals(mesh, weighting=weighting))
    position = mesh.vertices / np.linalg.norm(mesh.vertices, axis=1, keepdims=True)
    np.testing.assert_allclose(n, position, atol=1e-14)


def test_cube_crease_30_keeps_faces_flat_and_180_smooths():
    cube = trimesh.creation.box()
    corners = np.asarray(jaxnorm.corner_normals(cube.vertices, cube.faces, 30.0))
    assert corners.shape == (12, 3, 3)
    np.testing.assert_allclose(corners, np.repeat(cube.face_normals[:, None], 3, 1), atol=1e-15)
    smooth = np.asarray(jaxnorm.corner_normals(cube, crease_angle_degrees=180.0))
    np.testing.assert_allclose(
        smooth, np.asarray(jaxnorm.vertex_normals(cube))[cube.faces], atol=1e-15
    )
    normals, index = jaxnorm.split_normals(cube, crease_angle_degrees=30.0)
    assert normals.shape == (24, 3) and index.shape == (12, 3)  # 8 corners x 3 sides
    np.testing.assert_allclose(normals[index], corners, atol=1e-15)


def test_crease_on_smooth_mesh_matches_vertex_normals(bumpy):
    # A crease just above the largest angle between two faces sharing a vertex splits nothing.
    n = bumpy.face_normals
    largest = 0.0
    for incident in bumpy.vertex_faces:
        f = incident[incident >= 0]
        largest = max(largest, np.degrees(np.arccos(np.clip(n[f] @ n[f].T, -1, 1))).max())
    assert 10 < largest < 170
    corners = np.asarray(jaxnorm.corner_normals(bumpy, crease_angle_degrees=largest + 0.5))
    vertex = np.asarray(jaxnorm.vertex_normals(bumpy))
    np.testing.assert_allclose(corners, vertex[bumpy.faces], atol=1e-14)


def test_crease_splits_a_folded_sheet():
    # Two triangles folded by 90 degrees along the edge (0, 1), plus a coplanar neighbour.
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0]], float)
    faces = np.array([[0, 1, 2], [1, 0, 3], [1, 4, 2]])
    corners = np.asarray(jaxnorm.corner_normals(vertices, faces, 45.0))
    np.testing.assert_allclose(corners[0], np.tile([0, 0, 1.0], (3, 1)), atol=1e-15)
    np.testing.assert_allclose(corners[1], np.tile([0, 1.0, 0], (3, 1)), atol=1e-15)
    smooth = np.asarray(jaxnorm.corner_normals(vertices, faces, 120.0))
    assert abs(smooth[0, 0] @ [0, 1.0, 0]) > 0.1  # averaged across the fold


def test_degenerate_faces_contribute_nothing_and_stay_finite():
    bumpy = trimesh.creation.icosahedron()
    faces = np.concatenate([bumpy.faces, [[0, 0, 1], [2, 3, 3]]])  # zero-area faces
    vertices = jnp.asarray(bumpy.vertices)
    np.testing.assert_array_equal(np.asarray(jaxnorm.face_normals(vertices, faces))[-2:], 0)
    for weighting in ("uniform", "area", "angle"):
        with_degenerate = jaxnorm.vertex_normals(vertices, faces, weighting=weighting)
        without = jaxnorm.vertex_normals(vertices, bumpy.faces, weighting=weighting)
        np.testing.assert_allclose(with_degenerate, without, atol=1e-15)
    corners = np.asarray(jaxnorm.corner_normals(vertices, faces, 30.0))
    np.testing.assert_array_equal(corners[-2:], 0)
    # corner_normals runs the angle-weighted vertex machinery too.
    assert_finite_gradients(lambda v: jaxnorm.corner_normals(v, faces, 30.0), vertices, modes="rev")
    # A vertex used only by degenerate faces (and an unused vertex) gets the zero normal.
    lonely = jnp.concatenate([vertices, jnp.array([[5.0, 5, 5], [6.0, 6, 6]])])
    faces2 = np.concatenate([bumpy.faces, [[len(vertices), len(vertices), 0]]])
    n = np.asarray(jaxnorm.vertex_normals(lonely, faces2))
    np.testing.assert_array_equal(n[-2:], 0)


def test_repeated_index_faces_give_zero_normals_under_jit():
    # (1, 0, 1) has edges a and -a: their cross product cancels exactly only when no
    # multiply-add is fused, and XLA fuses them under jit (the normal came out unit-length in
    # 200 of 200 random cases before these faces were zeroed from the connectivity).
    bumpy = trimesh.creation.icosahedron()
    vertices = jnp.asarray(np.random.default_rng(3).normal(size=bumpy.vertices.shape))
    faces = np.concatenate([bumpy.faces, [[1, 0, 1], [2, 5, 2], [4, 4, 7]]])
    normals = jax.jit(lambda v: jaxnorm.face_normals(v, faces))(vertices)
    np.testing.assert_array_equal(np.asarray(normals)[-3:], 0)
    for weighting in ("uniform", "area", "angle"):
        smooth = jax.jit(lambda v, w=weighting: jaxnorm.vertex_normals(v, faces, weighting=w))
        without = jaxnorm.vertex_normals(vertices, bumpy.faces, weighting=weighting)
        np.testing.assert_allclose(smooth(vertices), without, atol=1e-12)


def test_mesh_normals_compile_one_program_per_call_on_a_new_mesh_shape():
    # Called outside jit, each is one compiled program (op by op, a new shape compiled 13-53).
    source = trimesh.creation.uv_sphere(count=[5, 7])  # a mesh shape no other test uses
    vertices, faces = jnp.asarray(source.vertices), source.faces
    calls = {
        "face_normals": lambda: jaxnorm.face_normals(vertices, faces),
        "vertex_normals": lambda: jaxnorm.vertex_normals(vertices, faces, weighting="area"),
        "corner_normals": lambda: jaxnorm.corner_normals(vertices, faces, 25.0),
    }
    for name, call in calls.items():
        with compiles_recorded() as compiled:
            jax.block_until_ready(call())
        assert len(compiled) == 1, (name, compiled)


def test_mesh_gradients_check_grads():
    tetra = jnp.array([[0.0, 0, 0], [1.0, 0.1, 0], [0.2, 1.0, 0.1], [0.3, 0.2, 1.0]])
    faces = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    # First order keeps this test fast; second order is checked on every span method.
    for weighting in ("uniform", "area", "angle"):
        check_grads(
            lambda v: jaxnorm.vertex_normals(v, faces, weighting=weighting),
            (tetra,),
            order=1,
            modes=("fwd", "rev"),
        )
    check_grads(
        lambda v: jaxnorm.corner_normals(v, faces, 100.0), (tetra,), order=1, modes=("rev",)
    )


def test_float32_and_jit():
    mesh = trimesh.creation.icosahedron()
    v32 = jnp.asarray(mesh.vertices, jnp.float32)
    assert jaxnorm.vertex_normals(v32, mesh.faces).dtype == jnp.float32
    assert jaxnorm.corner_normals(v32, mesh.faces, 30.0).dtype == jnp.float32
    jitted = jax.jit(lambda v: jaxnorm.vertex_normals(v, mesh.faces))
    np.testing.assert_allclose(jitted(v32), jaxnorm.vertex_normals(v32, mesh.faces), atol=1e-6)


def test_bad_mesh_input_raises():
    with pytest.raises(ValueError, match="faces"):
        jaxnorm.face_normals(np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"\(V, 3\)"):
        jaxnorm.face_normals(np.zeros((3, 2)), np.array([[0, 1, 2]]))
    with pytest.raises(ValueError, match="indexes vertices"):
        jaxnorm.face_normals(np.zeros((3, 3)), np.array([[0, 1, 3]]))
    with pytest.raises(ValueError, match="weighting"):
        jaxnorm.vertex_normals(np.eye(3), np.array([[0, 1, 2]]), weighting="cotangent")
