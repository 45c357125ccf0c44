"""Silhouette antialiasing: the edge topology, the blend against exact box-filter coverage,
gradients through silhouettes against central finite differences of the antialiased image
(float64), the missing silhouette term without antialiasing, and finite gradients on
degenerate, edge-on, sub-pixel and near-plane-crossing triangles."""

import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import trimesh

import jaxnorm
from jaxnorm.renderer import opposite_vertices

SIZE = 32
CAPS = jaxnorm.Capacities(spans=2048, fragments=4096, span_length=64)
LIGHT = jaxnorm.Light([2.0, 1.5, 3.0])


def test_opposite_vertices_of_closed_open_and_non_manifold_meshes():
    tetrahedron = np.array([[0, 1, 2], [0, 3, 1], [1, 3, 2], [2, 3, 0]])
    opposite = opposite_vertices(tetrahedron)
    # Across each edge of a tetrahedron lies the one vertex the face does not use.
    for f, face in enumerate(tetrahedron):
        missing = ({0, 1, 2, 3} - set(face)).pop()
        assert opposite[f].tolist() == [missing] * 3
    quad = np.array([[0, 1, 2], [0, 2, 3]])  # shared diagonal 0-2
    assert opposite_vertices(quad).tolist() == [[-1, 3, -1], [-1, -1, 1]]
    fan = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])  # edge 0-1 shared by three faces
    assert np.all(opposite_vertices(fan)[:, 2] == -1)
    degenerate = np.array([[0, 1, 2], [0, 0, 1], [2, 1, 3]])
    assert opposite_vertices(degenerate).tolist() == [[3, -1, -1], [-1, -1, -1], [-1, -1, 0]]
    mesh = jaxnorm.Mesh(np.eye(3), [[0, 1, 2]])
    assert mesh.opposite.tolist() == [[-1, -1, -1]]
    with pytest.raises(ValueError, match="opposite"):
        jaxnorm.Mesh(np.eye(3), [[0, 1, 2]], opposite=[[0, 1]])


def flat_rectangle(left, right, bottom, top):
    """An axis-aligned rectangle (two triangles) in the z = 0 plane, window units."""
    vertices = np.array([[left, bottom, 0], [right, bottom, 0], [right, top, 0], [left, top, 0]])
    return jaxnorm.Mesh(vertices, [[0, 1, 2], [0, 2, 3]])


def window_camera(eye_z=10.0):
    """Orthographic: world (x, y) = window (x, SIZE - y), so pixel centres are at .5."""
    half = SIZE / 2
    return jaxnorm.Camera([half, half, eye_z], [half, half, 0.0], width=SIZE, height=SIZE,
                          ortho_scale=half)


def box_coverage(left, right, bottom, top):
    """Exact area of each pixel covered by the rectangle (rows from the top)."""
    edges = np.arange(SIZE + 1.0)
    x = np.clip(np.minimum(edges[1:], right) - np.maximum(edges[:-1], left), 0, 1)
    y_top, y_bottom = SIZE - top, SIZE - bottom
    y = np.clip(np.minimum(edges[1:], y_bottom) - np.maximum(edges[:-1], y_top), 0, 1)
    return y[:, None] * x[None, :]


def test_straight_edges_get_exact_box_coverage_and_interior_edges_stay():
    bounds = (6.3, 20.8, 9.6, 25.35)  # every edge between two pixel centres, off the midpoint
    mesh = flat_rectangle(*bounds)
    camera = window_camera()
    white = jaxnorm.Material(ka=1.0, kd=0.0, ks=0.0, albedo=(1.0, 1.0, 1.0))
    result = jaxnorm.render(mesh, camera, LIGHT, white, capacities=CAPS)
    aliased = jaxnorm.render(mesh, camera, LIGHT, white, capacities=CAPS, antialias=False)
    image = np.asarray(result.image)[..., 0]
    coverage = box_coverage(*bounds)
    # Away from the four corners (where two edges meet a pixel) the blend is the pixel's
    # exact coverage: one straight edge crossing it.
    rows_inside = (coverage > 0).any(axis=1).nonzero()[0]
    columns_inside = (coverage > 0).any(axis=0).nonzero()[0]
    corner = np.zeros_like(coverage, bool)
    for i in rows_inside[[0, -1]]:
        for j in columns_inside[[0, -1]]:
            corner[i, j] = True
    np.testing.assert_allclose(image[~corner], coverage[~corner], atol=1e-12)
    # The shared diagonal is an interior edge: nothing changes inside the rectangle.
    interior = coverage == 1
    assert interior.sum() > 100
    np.testing.assert_array_equal(image[interior], np.asarray(aliased.image)[..., 0][interior])
    assert int(result.num_antialias_pairs) > 0


def test_public_primitives_compose_to_render():
    mesh = jaxnorm.load_mesh("icosphere:2")
    camera = jaxnorm.Camera([0.3, 0.2, 3.0], [0.0, 0.0, 0.0], width=SIZE, height=SIZE)
    caps = jaxnorm.capacities(mesh, camera)

    @eqx.filter_jit  # the composition as one program (eagerly, every op would compile alone)
    def compose(mesh, camera):
        gbuffer = jaxnorm.rasterize(mesh, camera, caps)
        normal = jaxnorm.pixel_normals(gbuffer, jaxnorm.Slerp())
        colour = jaxnorm.shade(normal, gbuffer.position, camera.eye, LIGHT, jaxnorm.Material(),
                               jaxnorm.BlinnPhong())
        colour = jnp.where(gbuffer.coverage[None], colour, 0)
        return gbuffer, colour, jaxnorm.antialias(colour, gbuffer, mesh, camera)

    gbuffer, colour, image = compose(mesh, camera)
    result = jaxnorm.render(mesh, camera, LIGHT, method=jaxnorm.Slerp(),
                            shading=jaxnorm.BlinnPhong(), capacities=caps)
    np.testing.assert_allclose(np.moveaxis(np.asarray(image), 0, -1), np.asarray(result.image),
                               atol=1e-6)
    np.testing.assert_array_equal(np.asarray(gbuffer.triangle), np.asarray(result.triangle))
    changed = np.any(np.asarray(image) != np.asarray(colour), axis=0)
    assert 0 < changed.sum() < 0.2 * SIZE * SIZE
    with pytest.raises(ValueError, match="channels first"):
        jaxnorm.antialias(jnp.moveaxis(colour, 0, -1), gbuffer, mesh, camera)
    # The pure-JAX walk's work list: too small a capacity is an error (the native walk has
    # none: a capacity is ignored there).
    scanline = jaxnorm.renderer.ScanlineRasterizer()
    with pytest.raises(Exception, match="capacity"):
        jaxnorm.antialias(colour, gbuffer, mesh, camera, capacity=1, rasterizer=scanline)
    if jaxnorm.renderer.native_status()[0]:
        np.testing.assert_array_equal(
            np.asarray(jaxnorm.antialias(colour, gbuffer, mesh, camera, capacity=1)),
            np.asarray(jaxnorm.antialias(colour, gbuffer, mesh, camera, rasterizer=scanline)),
        )


def test_antialias_program_has_no_host_callback_and_a_traced_overflow_still_raises():
    # A host callback keeps a program out of JAX's persistent compilation cache: the
    # antialiasing program returns its crossing count, and a traced call checks it in a small
    # program of its own (`raise_flags`), which holds the callback.
    mesh = jaxnorm.load_mesh("icosphere:1")
    camera = jaxnorm.Camera([0.3, 0.2, 3.0], [0.0, 0.0, 0.0], width=16, height=16)
    gbuffer = jaxnorm.rasterize(mesh, camera, CAPS)
    colour = jnp.ones((1, 16, 16))

    def image(capacity):  # the pure-JAX walk, which has a work list to overflow
        return lambda colour: jaxnorm.antialias(
            colour, gbuffer, mesh, camera, capacity=capacity,
            rasterizer=jaxnorm.renderer.ScanlineRasterizer(),
        )

    def callbacks(jaxpr) -> int:
        return sum(
            ("callback" in eqn.primitive.name)
            + sum(callbacks(sub) for sub in jax.extend.core.jaxprs_in_params(eqn.params))
            for eqn in jaxpr.eqns
        )

    found = {}

    def walk(jaxpr):
        for eqn in jaxpr.eqns:
            name = str(eqn.params.get("name", ""))
            for key in ("_antialias", "raise_flags"):
                if key in name:
                    subs = jax.extend.core.jaxprs_in_params(eqn.params)
                    found[key] = found.get(key, 0) + sum(callbacks(sub) for sub in subs)
            for sub in jax.extend.core.jaxprs_in_params(eqn.params):
                walk(sub)

    walk(jax.make_jaxpr(image(256))(colour).jaxpr)
    assert found["_antialias"] == 0 and found["raise_flags"] > 0, found
    with pytest.raises(ValueError, match=r"silhouette crossings, more than `capacity` = 1"):
        image(1)(colour)
    with pytest.raises(Exception, match="more silhouette crossings than `capacity`"):
        jax.block_until_ready(jax.jit(image(1))(colour))
    with pytest.raises(ValueError, match="clip positions of"):
        jaxnorm.antialias(colour, gbuffer, jaxnorm.load_mesh("icosphere:5"), camera)


@functools.cache
def sphere():
    source = trimesh.creation.icosphere(subdivisions=2)
    return jaxnorm.Mesh(np.asarray(source.vertices), source.faces,
                        np.asarray(source.vertex_normals)[source.faces])


def sphere_camera(eye=(0.05, 0.03, 3.2)):
    return jaxnorm.Camera(jnp.asarray(eye), [0.0, 0.0, 0.0], width=SIZE, height=SIZE,
                          fov_y=40.0)


def assert_matches_finite_differences(value_and_grad, x, directions, step=1e-6, rtol=1e-4):
    """jax.grad against central differences along `directions` of a jitted value_and_grad."""
    _, gradient = value_and_grad(x)
    assert np.all(np.isfinite(np.asarray(gradient)))
    numeric = []
    for direction in directions:
        direction = jnp.asarray(direction, jnp.float64)
        up, _ = value_and_grad(x + step * direction)
        down, _ = value_and_grad(x - step * direction)
        numeric.append((float(up) - float(down)) / (2 * step))
        analytic = float(jnp.sum(gradient * direction))
        # Central differences in float64: truncation ~h^2, rounding ~1e-16 |loss| / h; the
        # antialiased image is continuous and piecewise smooth in the geometry, so the two
        # agree unless a pixel centre crosses an edge within h (not in these scenes).
        np.testing.assert_allclose(analytic, numeric[-1], rtol=rtol, atol=1e-7)
    return gradient, np.array(numeric)


def sphere_loss(params, target, material, antialias=True):
    """Squared error against `target` of the sphere shifted by `params[:3]`, seen from
    `params[3:]`, and the image (aux); one compilation serves every sphere test (its image
    output renders the targets too)."""
    # `sphere()` must have been built eagerly first (see `sphere_image`): a Mesh first built
    # while tracing would be cached holding tracers.
    mesh = sphere()
    moved = mesh.with_vertices(mesh.vertices + params[None, :3])
    image = jaxnorm.render(moved, sphere_camera(params[3:]), LIGHT, material, capacities=CAPS,
                           antialias=antialias).image
    return jnp.sum((image - target) ** 2), image


SPHERE_VALUE_AND_GRAD = jax.jit(jax.value_and_grad(sphere_loss, has_aux=True))
SPHERE_SHADING_GRAD = jax.jit(
    jax.grad(lambda *a: sphere_loss(*a, antialias=False), has_aux=True)
)


def sphere_image(params, material):
    """The antialiased image of the sphere shifted by `params[:3]` seen from `params[3:]`."""
    sphere()  # built eagerly, before any trace
    (_, image), _ = SPHERE_VALUE_AND_GRAD(jnp.asarray(params), jnp.zeros((SIZE, SIZE, 3)),
                                          material)
    return image


def sphere_value_and_grad(target, material):
    sphere()  # built eagerly, before any trace
    def value_and_grad(params):
        (value, _), gradient = SPHERE_VALUE_AND_GRAD(params, target, material)
        return value, gradient

    return value_and_grad
EYE = np.array([0.05, 0.03, 3.2])
SHADED = jaxnorm.Material()
FLAT = jaxnorm.Material(1.0, 0.0, 0.0, 1.0, (1.0, 1.0, 1.0))  # one colour: only outlines move


@pytest.mark.parametrize("shaded", [True, False])
def test_sphere_moved_sideways_matches_finite_differences(shaded):
    material = SHADED if shaded else FLAT
    target = sphere_image(np.r_[0.11, -0.07, 0.0, EYE], material)  # the shifted sphere
    params = jnp.asarray(np.r_[0.013, 0.007, 0.0, EYE])
    gradient, numeric = assert_matches_finite_differences(
        sphere_value_and_grad(target, material), params, np.eye(6)[:3]
    )
    # Towards the target (which sits at +x, -y): the loss falls that way.
    assert gradient[0] < 0 and gradient[1] > 0
    # Without antialiasing the gradient sees only the shading of covered pixels: the
    # silhouette term is missing (all of it for the flat colour; measured about 20 % of the
    # x derivative for the shaded sphere at this size).
    shading_only = np.asarray(SPHERE_SHADING_GRAD(params, target, material)[0])[:3]
    if shaded:
        assert abs(shading_only[0] - numeric[0]) > 0.1 * abs(numeric[0])
    else:
        np.testing.assert_array_equal(shading_only, 0.0)
        assert np.all(np.abs(numeric[:2]) > 1.0)


def test_camera_eye_gradient_through_silhouettes():
    target = sphere_image(np.r_[0.0, 0.0, 0.0, 0.25, -0.1, 3.0], SHADED)
    params = jnp.asarray(np.r_[0.0, 0.0, 0.0, EYE])
    assert_matches_finite_differences(
        sphere_value_and_grad(target, SHADED), params, np.eye(6)[3:]
    )


def test_rotated_cube_matches_finite_differences():
    box = trimesh.creation.box(extents=(1.2, 1.2, 1.2))
    mesh = jaxnorm.Mesh(np.asarray(box.vertices), box.faces)  # flat normals, shared corners
    camera = jaxnorm.Camera([0.4, 0.9, 3.0], [0.0, 0.0, 0.0], width=SIZE, height=SIZE,
                            fov_y=45.0)
    weights = jnp.asarray(np.random.default_rng(3).uniform(0.5, 1.5, (SIZE, SIZE, 3)))

    def loss(angles):
        a, b = angles[0], angles[1]
        rotation_y = jnp.array([[jnp.cos(a), 0, jnp.sin(a)], [0, 1, 0],
                                [-jnp.sin(a), 0, jnp.cos(a)]])
        rotation_x = jnp.array([[1, 0, 0], [0, jnp.cos(b), -jnp.sin(b)],
                                [0, jnp.sin(b), jnp.cos(b)]])
        vertices = mesh.vertices @ (rotation_x @ rotation_y).T
        # Flat normals rotate with the faces.
        normals = mesh.normals @ (rotation_x @ rotation_y).T
        moved = eqx.tree_at(lambda m: (m.vertices, m.normals), mesh, (vertices, normals))
        return jnp.sum(weights * jaxnorm.render(moved, camera, LIGHT, capacities=CAPS).image)

    gradient, _ = assert_matches_finite_differences(
        jax.jit(jax.value_and_grad(loss)), jnp.array([0.31, 0.17]), np.eye(2)
    )
    assert np.all(np.abs(np.asarray(gradient)) > 1e-2)


def test_no_nan_gradients_for_degenerate_edge_on_subpixel_and_near_plane_triangles():
    vertices = np.array(
        [
            [-0.5, -0.5, 0.0], [0.5, -0.5, 0.0], [0.0, 0.5, 0.0],  # ordinary
            [0.6, 0.6, 0.0], [0.6, 0.6, 0.0], [0.8, 0.7, 0.0],  # zero area (repeated point)
            [-0.8, 0.0, 0.6], [-0.9, 0.5, 0.3], [-0.7, -0.4, 0.9],  # edge-on: plane has the eye
            [0.70, -0.70, 0.1], [0.701, -0.70, 0.1], [0.70, -0.701, 0.1],  # sub-pixel
            [-2.0, -0.2, 2.95], [2.0, -0.2, 2.95], [0.0, -0.3, -2.0],  # crosses the near plane
        ]
    )
    faces = np.arange(15).reshape(5, 3)
    methods = (jaxnorm.Linear(), jaxnorm.Slerp(), jaxnorm.SphericalRecurrence(),
               jaxnorm.Dichotomy(), jaxnorm.Quadratic())
    choice = jnp.arange(5) % 5
    mesh = jaxnorm.Mesh(vertices, faces)
    caps = CAPS._replace(near_clipping=True)

    def loss(vertices, eye):
        camera = jaxnorm.Camera(eye, [0.0, 0.0, 0.0], width=SIZE, height=SIZE, near=0.1)
        result = jaxnorm.render(mesh.with_vertices(vertices), camera, LIGHT, None, methods,
                                triangle_method=choice, capacities=caps)
        return jnp.sum(result.image ** 2), result

    (value, result), grads = jax.jit(jax.value_and_grad(loss, argnums=(0, 1), has_aux=True))(
        jnp.asarray(vertices), jnp.array([0.0, 0.0, 3.0])
    )
    assert np.isfinite(float(value)) and int(result.num_crossing) == 1
    assert int(result.num_antialias_pairs) > 0
    for g in grads:
        assert np.all(np.isfinite(np.asarray(g)))
    triangle = np.asarray(result.triangle)
    assert np.any(triangle == 0) and np.any(triangle == 4) and not np.any(triangle == 1)


def test_traced_faces_need_topology_for_antialiasing():
    vertices = jnp.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    camera = jaxnorm.Camera([0.3, 0.3, 3.0], [0.3, 0.3, 0.0], width=16, height=16)

    @jax.jit
    def image(faces):
        return jaxnorm.render(jaxnorm.Mesh(vertices, faces), camera, LIGHT, capacities=CAPS).image

    with pytest.raises(ValueError, match="edge topology"):
        image(jnp.array([[0, 1, 2]]))


def test_a_mesh_without_faces_has_no_crossings_and_leaves_the_image():
    mesh = jaxnorm.Mesh(np.zeros((3, 3)), np.zeros((0, 3), int))
    camera = window_camera()
    gbuffer = jaxnorm.rasterize(mesh, camera, CAPS)
    colour = jnp.ones((3, SIZE, SIZE))
    np.testing.assert_array_equal(np.asarray(jaxnorm.antialias(colour, gbuffer, mesh, camera)),
                                  np.asarray(colour))
    assert int(jaxnorm.renderer.count_crossings(mesh, camera)) == 0
