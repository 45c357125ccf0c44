"""`jaxnorm.interpolate_attributes` against independent truth: each pixel's ray cast against
its triangle in world space (the perspective-correct barycentrics) with central differences
for the window derivatives, and OpenGL's `smooth` varyings (llvmpipe)."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import trimesh
from texture_reference import SPOT, gl_render_mesh, ray_attributes

import jaxnorm

TILTED_QUAD = np.array([[-1, -1, 0], [1, -1, -0.8], [1, 1, -0.8], [-1, 1, 0.3]], float)
QUAD_FACES = np.array([[0, 1, 2], [0, 2, 3]])
QUAD_UVS = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)


def _scene(name):
    if name == "quad":
        mesh = jaxnorm.Mesh(TILTED_QUAD, QUAD_FACES, uvs=QUAD_UVS)
        camera = jaxnorm.Camera([0.3, 0.2, 3], [0, 0, 0], [0, 1, 0], width=24, height=20,
                                fov_y=50.0)
    elif name == "near_plane":  # the quad's near corner lies behind the camera: clipped
        mesh = jaxnorm.Mesh(TILTED_QUAD * [4, 4, 1], QUAD_FACES, uvs=QUAD_UVS)
        camera = jaxnorm.Camera([0.0, -3.5, 0.6], [0, 2, 0], [0, 0, 1], width=20, height=16,
                                fov_y=60.0, near=0.05)
    else:
        spot = trimesh.load(SPOT, process=False)
        mesh = jaxnorm.Mesh(spot.vertices, spot.faces, uvs=spot.visual.uv)
        camera = jaxnorm.Camera([2.2, 0.8, 1.6], [0, 0, 0.3], [0, 1, 0], width=20, height=16,
                                fov_y=40.0)
    return mesh, camera


def _nonempty(mask):
    assert mask.sum() > 20, "too few covered pixels to compare"
    return mask


@pytest.mark.parametrize("name", ["quad", "near_plane", "spot"])
def test_values_and_derivatives_match_ray_casting(name):
    mesh, camera = _scene(name)
    gbuffer = jaxnorm.rasterize(mesh, camera, jaxnorm.capacities(mesh, camera))
    if name == "near_plane":
        assert int(gbuffer.num_crossing) > 0, "the scene should cross the near plane"
    out = jaxnorm.interpolate_attributes(mesh.uvs, gbuffer, mesh.faces, derivatives=True)
    triangle = np.asarray(gbuffer.triangle)
    value, dx, dy = ray_attributes(
        camera, np.asarray(mesh.vertices), np.asarray(mesh.faces), np.asarray(mesh.uvs), triangle
    )
    covered = _nonempty(triangle >= 0)
    np.testing.assert_allclose(np.asarray(out.value)[:, covered], value[:, covered], atol=1e-9)
    # Central differences of step 1e-4 pixels: truncation ~1e-8 of the second derivative.
    np.testing.assert_allclose(np.asarray(out.dx)[:, covered], dx[:, covered], atol=1e-6)
    np.testing.assert_allclose(np.asarray(out.dy)[:, covered], dy[:, covered], atol=1e-6)
    for field in (out.value, out.dx, out.dy):
        assert np.all(np.asarray(field)[:, ~covered] == 0)


def test_per_vertex_and_per_corner_attributes_agree():
    mesh, camera = _scene("quad")
    gbuffer = jaxnorm.rasterize(mesh, camera, jaxnorm.capacities(mesh, camera))
    per_vertex = jnp.asarray(np.random.default_rng(0).normal(size=(4, 5)))
    a = jaxnorm.interpolate_attributes(per_vertex, gbuffer, mesh.faces)
    b = jaxnorm.interpolate_attributes(per_vertex[mesh.faces], gbuffer, mesh.faces)
    assert a.value.shape == (5, 20, 24) and a.dx is None and a.dy is None
    np.testing.assert_array_equal(np.asarray(a.value), np.asarray(b.value))
    with pytest.raises(ValueError, match="derivatives=True"):
        a.derivatives


def test_geometry_gradient_matches_the_ray_cast_under_motion():
    """d(uv)/d(vertices) through the clip coordinates, against finite differences of the
    ray-cast reference with the vertices moved (the visible triangle held fixed)."""
    mesh, camera = _scene("quad")
    gbuffer = jaxnorm.rasterize(mesh, camera, jaxnorm.capacities(mesh, camera))
    triangle = np.asarray(gbuffer.triangle)
    direction = np.random.default_rng(1).normal(size=TILTED_QUAD.shape)
    matrix = camera.matrix()

    def uv_of(vertices):
        homogeneous = jnp.concatenate([vertices, jnp.ones((vertices.shape[0], 1))], 1)
        clip = jnp.zeros_like(gbuffer.clip).at[:, :4].set((homogeneous @ matrix.T).T)
        moved = eqx.tree_at(lambda g: g.clip, gbuffer, clip)
        return jaxnorm.interpolate_attributes(mesh.uvs, moved, mesh.faces).value

    _, tangent = jax.jvp(uv_of, (jnp.asarray(TILTED_QUAD),), (jnp.asarray(direction),))
    h = 1e-5
    faces, uvs = np.asarray(mesh.faces), np.asarray(mesh.uvs)
    plus = ray_attributes(camera, TILTED_QUAD + h * direction, faces, uvs, triangle)[0]
    minus = ray_attributes(camera, TILTED_QUAD - h * direction, faces, uvs, triangle)[0]
    covered = _nonempty(triangle >= 0)
    np.testing.assert_allclose(
        np.asarray(tangent)[:, covered], ((plus - minus) / (2 * h))[:, covered], atol=1e-6
    )


def test_gradients_are_finite_at_uncovered_and_degenerate_pixels():
    vertices = np.concatenate([TILTED_QUAD, [[0, 0, 0.1], [0, 0, 0.1], [0.5, 0.5, 0.1]]])
    faces = np.concatenate([QUAD_FACES, [[4, 5, 6]]])  # a zero-area triangle
    mesh = jaxnorm.Mesh(vertices, faces)
    camera = _scene("quad")[1]
    gbuffer = jaxnorm.rasterize(mesh, camera, jaxnorm.capacities(mesh, camera))
    # Every pixel of a zero-area triangle pretended visible: its edge functions sum to 0.
    fake = eqx.tree_at(lambda g: g.triangle, gbuffer, jnp.where(gbuffer.triangle >= 0, 2, -1))

    def loss(clip, attributes):
        g = eqx.tree_at(lambda g: g.clip, fake, clip)
        out = jaxnorm.interpolate_attributes(attributes, g, mesh.faces, derivatives=True)
        return jnp.sum(out.value) + jnp.sum(out.dx**2) + jnp.sum(out.dy)

    grads = jax.grad(loss, argnums=(0, 1))(gbuffer.clip, jnp.ones((7, 2)))
    assert all(np.all(np.isfinite(np.asarray(g))) for g in grads)
    assert float(loss(gbuffer.clip, jnp.ones((7, 2)))) == 0  # degenerate: weights 0


def test_bad_shapes_are_refused():
    mesh, camera = _scene("quad")
    gbuffer = jaxnorm.rasterize(mesh, camera, jaxnorm.capacities(mesh, camera))
    with pytest.raises(ValueError, match=r"per vertex \(V, C\) or per face corner"):
        jaxnorm.interpolate_attributes(jnp.ones(4), gbuffer, mesh.faces)
    with pytest.raises(ValueError, match=r"`faces` must have shape \(F, 3\)"):
        jaxnorm.interpolate_attributes(jnp.ones((4, 2)), gbuffer, mesh.faces[:, :2])


@pytest.mark.parametrize("name", ["quad", "spot"])
def test_uvs_match_opengl_smooth_varyings(name):
    mesh, camera = _scene(name)
    mesh32 = jaxnorm.Mesh(
        np.asarray(mesh.vertices, np.float32), mesh.faces, uvs=np.asarray(mesh.uvs, np.float32)
    )
    gbuffer = jaxnorm.rasterize(mesh32, camera, jaxnorm.capacities(mesh32, camera))
    ours = np.asarray(jaxnorm.interpolate_attributes(mesh32.uvs, gbuffer, mesh32.faces).value)
    gl = gl_render_mesh(camera, np.asarray(mesh32.vertices), mesh32.faces, mesh32.uvs)
    same = _nonempty((np.asarray(gbuffer.triangle) == gl[2]) & (gl[2] >= 0))
    # The pixels both see: coverage may differ only at edges (different edge rounding).
    assert same.sum() >= 0.95 * (gl[2] >= 0).sum()
    # float32 in both: a few ulps of uv values up to 2.
    np.testing.assert_allclose(ours[:, same], gl[:2, same], atol=2e-5)
