"""Texture maps in `render` and normal mapping, against closed forms on planes and spheres,
numpy, and OpenGL texturing the same mesh (llvmpipe)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import trimesh
from texture_reference import SPOT, gl_render_mesh

import jaxnorm
from jaxnorm.renderer import corner_tangents, perturbed_normals

PLANE = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float)
PLANE_FACES = np.array([[0, 1, 2], [0, 2, 3]])
PLANE_UVS = (PLANE[:, :2] + 1) / 2  # u along +x, v along +y


def _camera(width=24, height=24):
    return jaxnorm.Camera([0, 0, 3], [0, 0, 0], [0, 1, 0], width=width, height=height,
                          fov_y=40.0)


def _constant(value, size=(4, 4)):
    value = np.atleast_1d(np.asarray(value, float))
    return jaxnorm.Texture(np.broadcast_to(value, size + value.shape).copy())


def _render(mesh, material, light=None, **options):
    light = jaxnorm.Light([0, 0, 1], directional=True) if light is None else light
    return jaxnorm.render(mesh, _camera(), light, material, antialias=False, **options)


def _covered(result):
    mask = np.asarray(result.coverage)
    assert mask.sum() > 50, "too few covered pixels"
    return mask


def test_constant_maps_equal_the_material_values():
    mesh = jaxnorm.Mesh(PLANE, PLANE_FACES, uvs=PLANE_UVS)
    light = jaxnorm.Light([0.5, 0.3, 2])
    plain = _render(mesh, jaxnorm.Material(albedo=(0.2, 0.5, 0.7), shininess=16.0), light)
    mapped = _render(
        mesh,
        jaxnorm.Material(albedo_map=_constant([0.2, 0.5, 0.7]), shininess=32.0,
                         shininess_map=_constant(0.5), specular_map=_constant(1.0)),
        light,
    )
    covered = _covered(plain)
    np.testing.assert_allclose(
        np.asarray(mapped.image)[covered], np.asarray(plain.image)[covered], rtol=1e-6
    )
    # A specular colour scales the specular term only, channel by channel (closed form).
    only_specular = dict(ka=0.0, kd=0.0, ks=1.0)
    white = _render(mesh, jaxnorm.Material(**only_specular), light)
    tint = _constant([1, 0.5, 0.25])
    tinted = _render(mesh, jaxnorm.Material(**only_specular, specular_map=tint), light)
    np.testing.assert_allclose(np.asarray(tinted.image), np.asarray(white.image) * [1, 0.5, 0.25],
                               rtol=1e-6, atol=1e-7)
    assert float(np.max(white.image)) > 0.1, "the view should hold a highlight"


def test_albedo_map_matches_opengl_texturing_on_spot():
    """Ambient light only (`ka = 1`): the image is the albedo map sampled at each pixel,
    which OpenGL computes by texturing Spot with the same texture (bilinear, repeat)."""
    spot = trimesh.load(SPOT, process=False)
    mesh = jaxnorm.Mesh(np.asarray(spot.vertices, np.float32), spot.faces,
                        uvs=np.asarray(spot.visual.uv, np.float32))
    camera = jaxnorm.Camera([2.2, 0.8, 1.6], [0, 0, 0.3], [0, 1, 0], width=40, height=32,
                            fov_y=40.0)
    texels = np.random.default_rng(0).random((32, 32, 3)).astype(np.float32)
    material = jaxnorm.Material(ka=1.0, kd=0.0, ks=0.0, albedo_map=jaxnorm.Texture(texels))
    result = jaxnorm.render(mesh, camera, jaxnorm.Light([2, 2, 3]), material, antialias=False)
    ids = gl_render_mesh(camera, np.asarray(mesh.vertices), mesh.faces, mesh.uvs)[2]
    gl = gl_render_mesh(camera, np.asarray(mesh.vertices), mesh.faces, mesh.uvs, texels)
    same = (np.asarray(result.triangle) == ids) & (ids >= 0)
    assert same.sum() > 300
    # float32 coordinates: 1.5e-5 of a texel (see test_texture.py).
    np.testing.assert_allclose(np.moveaxis(np.asarray(result.image), -1, 0)[:, same],
                               gl[:, same], atol=3e-5)


def test_tangents_of_a_plane_and_a_mirrored_chart():
    mesh = jaxnorm.Mesh(PLANE, PLANE_FACES, uvs=PLANE_UVS)
    tangents = np.asarray(corner_tangents(mesh))
    np.testing.assert_allclose(tangents, np.broadcast_to([1, 0, 0, 1], (2, 3, 4)), atol=1e-12)
    mirrored = jaxnorm.Mesh(PLANE, PLANE_FACES, uvs=PLANE_UVS * [-1, 1] + [1, 0])
    tangents = np.asarray(corner_tangents(mirrored))
    np.testing.assert_allclose(tangents, np.broadcast_to([-1, 0, 0, -1], (2, 3, 4)), atol=1e-12)
    # Bitangent w cross(N, T) points along increasing v (+y) in both charts.
    for t in (np.array([1, 0, 0, 1.0]), tangents[0, 0]):
        np.testing.assert_allclose(t[3] * np.cross([0, 0, 1], t[:3]), [0, 1, 0], atol=1e-12)


def test_tangents_of_a_sphere_follow_the_longitude():
    """A latitude-longitude sphere with `u = phi / 2 pi`: the tangent at a vertex is
    `d p / d phi` normalized, `(-sin phi, cos phi, 0)` (closed form), to the discretization's
    accuracy; right-handed everywhere."""
    rings, segments = 24, 48
    theta = np.linspace(0.25, np.pi - 0.25, rings)  # no poles: their tangent is undefined
    phi = np.linspace(0, 2 * np.pi, segments + 1)  # a seam: the last column repeats u = 1
    t, p = np.meshgrid(theta, phi, indexing="ij")
    vertices = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    vertices = vertices.reshape(-1, 3)
    uvs = np.stack([p / (2 * np.pi), 1 - t / np.pi], -1).reshape(-1, 2)
    index = np.arange(rings * (segments + 1)).reshape(rings, segments + 1)
    a, b = index[:-1, :-1].ravel(), index[:-1, 1:].ravel()
    c, d = index[1:, :-1].ravel(), index[1:, 1:].ravel()
    faces = np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)])
    mesh = jaxnorm.Mesh(vertices, faces, normals=vertices, uvs=uvs)
    tangents = np.asarray(corner_tangents(mesh))
    corner_phi = p.reshape(-1)[faces]
    truth = np.stack([-np.sin(corner_phi), np.cos(corner_phi), np.zeros_like(corner_phi)], -1)
    # Inside, angle-weighted averages of the faces around a vertex: O(h^2) off the exact
    # tangent, h = 2 pi / 48. On the seam columns and the first and last rings the average
    # is one-sided, O(h) off; they are compared more loosely.
    ring, column = np.divmod(faces, segments + 1)
    inside = (ring > 0) & (ring < rings - 1) & (column > 0) & (column < segments)
    assert inside.sum() > 0.8 * inside.size
    np.testing.assert_allclose(tangents[inside][:, :3], truth[inside], atol=5e-3)
    np.testing.assert_allclose(tangents[~inside][:, :3], truth[~inside], atol=0.1)
    assert np.all(tangents[..., 3] == 1)
    np.testing.assert_allclose(np.linalg.norm(tangents[..., :3], axis=-1), 1, atol=1e-12)
    np.testing.assert_allclose(np.sum(tangents[..., :3] * vertices[faces], -1), 0, atol=1e-12)


def test_tilted_normal_map_shades_with_the_closed_form_normal():
    """A constant map encoding the tangent-space normal `m`: on the plane (T = +x, B = +y,
    N = +z) the shading normal is `m` itself, and a directional light along `l` with
    `kd = 1` gives `max(m.l, 0)`; on the mirrored chart T = -x, so x flips."""
    m = np.array([0.6, -0.3, 0.74])
    m /= np.linalg.norm(m)
    to_light = np.array([0.5, 0.2, 1.0])
    material = jaxnorm.Material(ka=0.0, kd=1.0, ks=0.0, albedo=(1, 1, 1),
                                normal_map=jaxnorm.NormalMap(_constant((m + 1) / 2)))
    light = jaxnorm.Light(to_light, directional=True)
    for uvs, world in ((PLANE_UVS, m), (PLANE_UVS * [-1, 1] + [1, 0], m * [-1, 1, 1])):
        mesh = jaxnorm.Mesh(PLANE, PLANE_FACES, uvs=uvs)
        result = _render(mesh, material, light)
        covered = _covered(result)
        expected = max(world @ (to_light / np.linalg.norm(to_light)), 0)
        np.testing.assert_allclose(np.asarray(result.image)[covered], expected, rtol=1e-6)


def test_flat_and_zero_length_texels_leave_the_normal_unperturbed():
    mesh = jaxnorm.Mesh(PLANE, PLANE_FACES, uvs=PLANE_UVS)
    light = jaxnorm.Light([0.5, 0.3, 2])
    plain = _render(mesh, jaxnorm.Material(), light)
    for encoded in ([0.5, 0.5, 1.0], [0.5, 0.5, 0.5]):  # flat; zero length
        material = jaxnorm.Material(normal_map=jaxnorm.NormalMap(_constant(encoded)))
        mapped = _render(mesh, material, light)
        np.testing.assert_allclose(np.asarray(mapped.image), np.asarray(plain.image), atol=1e-6)


@pytest.mark.parametrize(
    "normalizer", [jaxnorm.Exact(), jaxnorm.Newton(), jaxnorm.Taylor(), jaxnorm.EQ9,
                   jaxnorm.ExactFactor()], ids=lambda n: type(n).__name__
)
def test_perturbed_normals_use_the_chosen_normalizer(normalizer):
    """`x T + y B + z N` (numpy), then each method's formula written out: eq. 2, eq. 4
    (corrected), eq. 5, and a bisector factor `f` as `2 v f(4 v.v - 2)`."""
    rng = np.random.default_rng(0)
    n = rng.normal(size=(3, 7))
    n /= np.linalg.norm(n, axis=0)
    t = np.cross(n.T, rng.normal(size=(7, 3))).T
    t /= np.linalg.norm(t, axis=0)
    w = np.where(rng.random(7) < 0.5, -1.0, 1.0)
    m = rng.normal(size=3) * [0.3, 0.3, 0.1] + [0, 0, 1]
    m = 0.97 * m / np.linalg.norm(m)  # a filtered map value: slightly short
    texture = _constant((m + 1) / 2)
    out = perturbed_normals(jaxnorm.NormalMap(texture, normalizer), jnp.asarray(n),
                            jnp.asarray(np.concatenate([t, w[None]])), jnp.full((2, 7), 0.3))
    b = w * np.cross(n.T, t.T).T
    v = m[0] * t + m[1] * b + m[2] * n
    s = np.sum(v * v, axis=0)
    if isinstance(normalizer, jaxnorm.Exact):
        truth = v / np.sqrt(s)
    elif isinstance(normalizer, jaxnorm.Newton):
        truth = v * (3 - s) / 2
    elif isinstance(normalizer, jaxnorm.Taylor):
        truth = v * (1 - (s - 1) / 2 + 3 / 8 * (s - 1) ** 2)
    elif isinstance(normalizer, jaxnorm.ExactFactor):
        truth = 2 * v / np.sqrt(4 * s)
    else:
        z = 4 * s - 2
        c = np.asarray(normalizer.coefficients, float)
        truth = 2 * v * sum(ck * z**k for k, ck in enumerate(c))
    np.testing.assert_allclose(np.asarray(out), truth, rtol=1e-12)


def test_texel_gradients_of_a_render_match_finite_differences():
    mesh = jaxnorm.Mesh(PLANE * 0.8, PLANE_FACES, uvs=PLANE_UVS)
    camera = _camera(12, 12)
    caps = jaxnorm.capacities(mesh, camera)
    rng = np.random.default_rng(2)
    albedo = jnp.asarray(rng.random((4, 4, 3)))
    # Encoded normals near +z (a gentle bump map).
    normals = jnp.asarray(
        np.concatenate([rng.uniform(0.35, 0.65, (4, 4, 2)), np.full((4, 4, 1), 0.95)], -1)
    )
    weights = jnp.asarray(rng.normal(size=(12, 12, 3)))

    def loss(albedo, normals):
        material = jaxnorm.Material(
            albedo_map=jaxnorm.Texture(albedo, jaxnorm.Trilinear()),
            normal_map=jaxnorm.NormalMap(jaxnorm.Texture(normals), jaxnorm.Newton()),
        )
        image = jaxnorm.render(mesh, camera, jaxnorm.Light([0.5, 0.3, 2]), material,
                               capacities=caps).image
        return jnp.sum(weights * image)

    grads = jax.grad(loss, argnums=(0, 1))(albedo, normals)
    for k, (g, x) in enumerate(zip(grads, (albedo, normals))):
        assert np.all(np.isfinite(np.asarray(g)))
        direction = jnp.asarray(rng.normal(size=x.shape))
        h = 1e-6
        args_plus = [albedo, normals]
        args_minus = [albedo, normals]
        args_plus[k] = x + h * direction
        args_minus[k] = x - h * direction
        numeric = (loss(*args_plus) - loss(*args_minus)) / (2 * h)
        np.testing.assert_allclose(float(jnp.sum(g * direction)), float(numeric), rtol=1e-6)


def test_maps_without_texture_coordinates_or_of_the_wrong_kind_are_refused():
    mesh = jaxnorm.Mesh(PLANE, PLANE_FACES)
    material = jaxnorm.Material(albedo_map=_constant([1, 0, 0]))
    with pytest.raises(ValueError, match="no texture coordinates"):
        _render(mesh, material)
    with pytest.raises(ValueError, match="`albedo_map` must have 1 or 3 channel"):
        jaxnorm.Material(albedo_map=_constant([1, 0]))
    with pytest.raises(ValueError, match="`shininess_map` must have 1 channel"):
        jaxnorm.Material(shininess_map=_constant([1, 0, 0]))
    with pytest.raises(ValueError, match="must be a jaxnorm.Texture"):
        jaxnorm.Material(specular_map=np.ones((2, 2, 3)))
    with pytest.raises(ValueError, match="must be a jaxnorm.NormalMap"):
        jaxnorm.Material(normal_map=_constant([0.5, 0.5, 1]))
    with pytest.raises(ValueError, match="3 channels"):
        jaxnorm.NormalMap(_constant([0.5, 1]))
    with pytest.raises(ValueError, match="normalizer"):
        jaxnorm.NormalMap(_constant([0.5, 0.5, 1]), jaxnorm.Linear())


def test_geometry_gradient_through_the_texture_matches_finite_differences():
    """A tilted, textured plane larger than the view (every pixel covered whatever the small
    motion): d(image)/d(vertices) through the interpolated UVs against central differences.
    Bilinear: a trilinear image jumps where the level of detail does, at the edge between
    the two triangles (their UV derivatives differ, as in OpenGL), which a finite
    difference straddles."""
    vertices = jnp.asarray([[-3, -3, 0.4], [3, -3, -0.6], [3, 3, -0.2], [-3, 3, 0.3]])
    # Off-centre, so that no pixel centre lies on the edge between the two triangles (there
    # the image has a kink: each triangle moves with its own vertices).
    camera = jaxnorm.Camera([0.13, 0.07, 3], [0, 0, 0], [0, 1, 0], width=10, height=10,
                            fov_y=40.0)
    mesh = jaxnorm.Mesh(vertices, PLANE_FACES, uvs=PLANE_UVS * 3)
    caps = jaxnorm.capacities(mesh, camera)
    rng = np.random.default_rng(5)
    material = jaxnorm.Material(ka=1.0, kd=0.0, ks=0.0, albedo_map=jaxnorm.Texture(
        rng.random((16, 16, 3)), jaxnorm.Bilinear()))
    weights = jnp.asarray(rng.normal(size=(10, 10, 3)))

    def loss(v):
        image = jaxnorm.render(mesh.with_vertices(v), camera, jaxnorm.Light([0, 0, 3]),
                               material, capacities=caps, antialias=False).image
        return jnp.sum(weights * image)

    assert bool(jnp.all(jaxnorm.render(mesh, camera, jaxnorm.Light([0, 0, 3]), material,
                                       capacities=caps).coverage))
    direction = jnp.asarray(rng.normal(size=(4, 3)))
    _, tangent = jax.jvp(loss, (vertices,), (direction,))
    h = 1e-6
    numeric = (loss(vertices + h * direction) - loss(vertices - h * direction)) / (2 * h)
    assert abs(float(tangent)) > 1e-3, "the motion should change the image"
    np.testing.assert_allclose(float(tangent), float(numeric), rtol=1e-5)
