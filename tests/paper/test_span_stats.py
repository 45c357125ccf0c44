"""`jaxnorm.paper.span_statistics` against the renderer's own counts and closed-form geometry."""

import numpy as np
import trimesh

import jaxnorm
import jaxnorm.paper

# One image size and mesh for the sphere views (the test_antialias scene: icosphere:2 seen
# from (0.3, 0.2, 3) at 32x32), so that they share the counting programs.
SIZE = 32


def test_counts_match_the_renderer():
    mesh = jaxnorm.load_mesh("icosphere:2")
    camera = jaxnorm.Camera([0.3, 0.2, 3.0], [0.0, 0.0, 0.0], width=SIZE, height=SIZE)
    stats = jaxnorm.paper.span_statistics(mesh, camera)
    # The render of test_antialias.py's composition test (the same compiled program).
    result = jaxnorm.render(mesh, camera, jaxnorm.Light([2.0, 1.5, 3.0]), method=jaxnorm.Slerp(),
                            shading=jaxnorm.BlinnPhong())
    assert stats.length.size > 0 and np.all(stats.length >= 1)
    assert stats.num_fragments == int(result.num_fragments) == int(stats.length.sum())
    assert stats.length.max() == int(result.longest_span)
    # every visible face has at least one span
    visible = set(np.unique(np.asarray(result.triangle))) - {-1}
    assert visible <= set(stats.face.tolist())


def test_flat_faces_have_zero_angle_and_sphere_angles_are_bounded():
    box = jaxnorm.load_mesh("box")  # face normals: both ends of every span share one normal
    camera = jaxnorm.Camera([2.0, 1.5, 2.5], [0, 0, 0], width=SIZE, height=SIZE)
    stats = jaxnorm.paper.span_statistics(box, camera)
    assert stats.psi_degrees.size > 0
    np.testing.assert_allclose(stats.psi_degrees, 0, atol=1e-4)  # float32 rounding of atan2

    sphere = trimesh.creation.icosphere(subdivisions=2)
    mesh = jaxnorm.load_mesh(sphere)
    stats = jaxnorm.paper.span_statistics(mesh, camera)
    # span ends lie on a triangle's edges, so their normals are blends of its corner normals:
    # the angle between them cannot exceed the largest corner-normal angle within a face
    n = sphere.vertex_normals[sphere.faces]  # (F, 3, 3)
    cos = np.einsum("fij,fkj->fik", n, n)
    widest = np.degrees(np.arccos(np.clip(cos.min(), -1, 1)))
    assert 0 < stats.psi_degrees.max() <= widest + 1e-3
    summary = stats.summary()
    assert summary["spans"] == stats.length.size
    assert summary["length_q50"] <= summary["max_length"]


def test_empty_view():
    mesh = jaxnorm.load_mesh("icosphere:2")
    camera = jaxnorm.Camera([0, 0, 3.0], [0, 0, 6.0], width=SIZE, height=SIZE)  # looking away
    stats = jaxnorm.paper.span_statistics(mesh, camera)
    assert stats.length.size == 0 and stats.num_fragments == 0
