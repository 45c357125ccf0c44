"""Renderer gradients: jax.grad against central finite differences in float64, and no NaN
gradients on degenerate input (zero-area triangles, zero normals, span ends on pixel
centres, zero-width spans)."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import trimesh

import jaxnorm
from jaxnorm.testing import assert_finite_gradients, check_render_gradients

SIZE = 24
CAPS = jaxnorm.Capacities(spans=1024, fragments=4096, span_length=64)


def scene_mesh():
    source = trimesh.creation.icosphere(subdivisions=1)
    return np.asarray(source.vertices), np.asarray(source.faces), np.asarray(
        source.vertex_normals
    )[source.faces]


def make_loss(method_kind):
    vertices, faces, normals = scene_mesh()
    # Move the vertex nearest the camera and a corner normal of a face around it (visible).
    nearest = int(np.argmax(vertices @ np.asarray(PARAMS["eye"])))
    face = int(np.nonzero((faces == nearest).any(axis=1))[0][0])
    corner = int(np.nonzero(faces[face] == nearest)[0][0])
    weights = jnp.asarray(np.random.default_rng(0).uniform(0.5, 1.5, size=(SIZE, SIZE, 3)))

    def render(params):
        shifted = jnp.asarray(vertices).at[nearest].add(params["vertex"])
        moved = jnp.asarray(normals).at[face, corner].add(params["normal"])
        mesh = jaxnorm.Mesh(shifted, faces, moved)
        camera = jaxnorm.Camera(params["eye"], [0.0, 0.0, 0.0], width=SIZE, height=SIZE,
                                fov_y=40.0)
        lights = [jaxnorm.Light(params["light"], params["colour"]),
                  jaxnorm.Light(params["direction"], directional=True)]
        material = jaxnorm.Material(params["ka"], params["kd"], params["ks"],
                                    params["shininess"], params["albedo"])
        if method_kind == "dichotomy":
            factor = jaxnorm.PolynomialFactor(params["coefficients"], jaxnorm.Z_DOMAIN)
            method = jaxnorm.Dichotomy(factor)
        else:
            method = method_kind
        return jaxnorm.render(mesh, camera, lights, material, method, capacities=CAPS,
                              antialias=False)

    def loss(params):
        return jnp.sum(weights * render(params).image)

    def loss_and_coverage(params):
        result = render(params)
        return jnp.sum(weights * result.image), result.coverage

    return loss, loss_and_coverage


# float64 leaves that are not weakly typed: finite differences replace one leaf at a time by
# a strongly typed array, which would otherwise be a new signature (a new compilation) for
# every scalar leaf.
PARAMS = dict(
    light=jnp.array([2.0, 1.5, 3.0]),
    colour=jnp.array([1.0, 0.9, 0.8]),
    direction=jnp.array([-1.0, 2.0, 0.5]),
    ka=jnp.array(0.1),
    kd=jnp.array(0.7),
    ks=jnp.array(0.5),
    shininess=jnp.array(12.0),
    albedo=jnp.array([0.9, 0.6, 0.3]),
    eye=jnp.array([0.3, 0.5, 3.0]),
    vertex=jnp.zeros(3),
    normal=jnp.zeros(3),
    coefficients=jnp.array([0.681, -0.119, 0.014]),  # eq. 9's printed coefficients
)
PARAMS = {k: jnp.asarray(np.asarray(v, np.float64)) for k, v in PARAMS.items()}


# One method with trainable coefficients covers every parameter (light, material, camera,
# vertex, normal, coefficients); "linear" gradients are checked for NaN below.
@pytest.mark.parametrize("method_kind", ["dichotomy"])
def test_gradients_match_finite_differences(method_kind):
    _, loss_and_coverage = make_loss(method_kind)
    params = dict(PARAMS)
    if method_kind != "dichotomy":
        del params["coefficients"]
    # One random direction per parameter, d/dh loss(p + h u) against grad . u; the coverage is
    # the aux: finite differences only see the shading if no pixel changes coverage. Central
    # differences in float64 with h = 1e-6: truncation ~h^2 and rounding ~1e-16 |loss| / h ~
    # 1e-8 relative to the loss (~500 here).
    check = check_render_gradients(
        loss_and_coverage, params, has_aux=True, step=1e-6, rtol=1e-5, atol=1e-6, seed=1
    )
    assert len(check.comparisons) == len(params)
    gradient = check.gradient
    # The method's coefficients, vertex and normal gradients are not trivially zero.
    assert np.abs(np.asarray(gradient["vertex"])).max() > 1e-3
    assert np.abs(np.asarray(gradient["normal"])).max() > 1e-3
    if method_kind == "dichotomy":
        assert np.abs(np.asarray(gradient["coefficients"])).max() > 1e-3


def degenerate_scene():
    """Vertices on pixel centres and corners of an exact orthographic view: span ends fall
    exactly on pixel centres, apex rows have zero-width spans; plus a zero-area triangle, a
    triangle with zero corner normals and one with antiparallel corner normals."""
    points = np.array(
        [[4.5, 3.5], [16.5, 3.5], [10.5, 12.5], [4.0, 14.0], [12.0, 20.0], [4.5, 20.5],
         [18.5, 14.5], [22.0, 20.0], [20.0, 8.0]]
    )
    vertices = np.concatenate([points, np.zeros((len(points), 1))], axis=1)
    vertices[:, 1] = SIZE - vertices[:, 1]
    faces = np.array([[0, 1, 2], [3, 4, 5], [0, 0, 1], [6, 7, 8], [1, 8, 2]])
    up = np.array([0.0, 0.0, 1.0])
    normals = np.broadcast_to(up, (5, 3, 3)).copy()
    normals[1] = [[0.6, 0.0, 0.8], [-0.6, 0.0, 0.8], [0.0, 0.6, 0.8]]
    normals[3] = 0.0  # zero normals
    normals[4] = [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], up]  # antiparallel ends on some spans
    return vertices, faces, normals


def test_no_nan_gradients_on_degenerate_input():
    vertices, faces, normals = degenerate_scene()
    half = SIZE / 2
    methods = (jaxnorm.Linear(), jaxnorm.Slerp(), jaxnorm.SphericalRecurrence(),
               jaxnorm.Dichotomy(), jaxnorm.Quadratic())
    choice = jnp.arange(len(faces)) % len(methods)

    def loss(vertices, normals, light, eye, shininess):
        mesh = jaxnorm.Mesh(vertices, faces, normals)
        camera = jaxnorm.Camera(eye, [half, half, 0.0], width=SIZE, height=SIZE,
                                ortho_scale=half)
        material = jaxnorm.Material(0.1, 0.7, 0.5, shininess, (1.0, 1.0, 1.0))
        result = jaxnorm.render(mesh, camera, jaxnorm.Light(light), material, methods,
                                capacities=CAPS, triangle_method=choice)
        return jnp.sum(result.image), result.coverage > 0, result.triangle

    args = (jnp.asarray(vertices), jnp.asarray(normals), jnp.array([half, half, 0.0]),
            jnp.array([half, half, 10.0]), jnp.array(8.0))
    # The light sits in the triangles' plane (N.L = 0 on the flat faces, L parallel to them).
    check = assert_finite_gradients(loss, *args, modes="rev")
    _, covered, triangle = check.value
    assert np.asarray(covered).sum() > 50
    # The zero-area face draws nothing; the zero-normal face is drawn (ambient only).
    triangle = np.asarray(triangle)
    assert not np.any(triangle == 2) and np.any(triangle == 3)


@pytest.mark.parametrize("size", [24, 40])
def test_no_nan_gradients_from_padding_fragments(size):
    # Automatic capacities leave padding slots past the last fragment; they extrapolate far
    # beyond their span (huge t), where the polynomial methods' normals overflow. The
    # gradients must not see them (regression: these sizes once gave NaN for every
    # parameter with dichotomy and quadratic).
    source = trimesh.creation.icosphere(subdivisions=2)
    # float32 on purpose: in float64 the overflow does not happen.
    mesh = jaxnorm.Mesh(np.float32(source.vertices), source.faces,
                        np.float32(source.vertex_normals)[source.faces])
    camera = jaxnorm.Camera(jnp.float32([0, 0, 3]), jnp.float32([0, 0, 0]), width=size,
                            height=size, fov_y=40.0)
    camera = jax.tree.map(
        lambda x: x.astype(jnp.float32) if eqx.is_inexact_array(x) else x, camera
    )
    caps = jaxnorm.capacities(mesh, camera)
    material = jaxnorm.Material(*(np.float32(v) for v in (0.1, 0.7, 0.4, 32.0)),
                                albedo=np.float32([0.8, 0.8, 0.8]))

    def loss(light, coefficients):
        lights = jaxnorm.Light(light, np.float32([1, 1, 1]))
        method = jaxnorm.Dichotomy(jaxnorm.PolynomialFactor(coefficients, jaxnorm.Z_DOMAIN))
        image = jaxnorm.render(mesh, camera, lights, material, method, capacities=caps).image
        quadratic = jaxnorm.render(mesh, camera, lights, material, jaxnorm.Quadratic(),
                                   capacities=caps).image
        assert image.dtype == quadratic.dtype == jnp.float32
        return jnp.mean(image**2) + jnp.mean(quadratic**2)

    # One compiled program for both renders and their gradients.
    grads = jax.jit(jax.grad(loss, argnums=(0, 1)))(jnp.float32([2, 2, 3]),
                                                    jnp.float32([0.681, -0.119, 0.014]))
    for g in grads:
        assert np.all(np.isfinite(np.asarray(g))), grads
        assert np.any(np.asarray(g) != 0)
