"""Silhouette gradients against the truth an optimiser needs: `jax.grad` of the antialiased
render, averaged over a motion of about one pixel, against the change of the same loss on an
aliased render supersampled per axis (`jaxnorm.testing.silhouette_gradient_ratios`), within
10 %.

Covered: translation in x and y, scale and rotation; icospheres of 2-5 subdivisions at
64-512 pixels; a real scanned-style mesh (Spot); an object partly in front of another; an
open mesh whose boundary is part of the outline; a camera move; float32 and float64. The
small-step finite-difference checks of the blend formula stay in test_antialias.py."""

import functools
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

import jaxnorm
from jaxnorm.renderer import CentreTriangle
from jaxnorm.testing import Motion, pixel_length, ramp_weights, silhouette_gradient_ratios

SPOT = Path(__file__).parents[1] / "data" / "meshes" / "spot.obj"
TOLERANCE = 0.10  # the bound on |gradient / truth - 1|
EYE_DISTANCE = 4.0
FOV_Y = 40.0


def pixel(size: int, distance: float = EYE_DISTANCE) -> float:
    """World length of one pixel at `distance` from the tests' camera."""
    return pixel_length(camera(size, np.float64), distance)


def camera(size: int, dtype, eye=(0.0, 0.0, EYE_DISTANCE), target=(0.0, 0.0, 0.0)):
    return jaxnorm.Camera(np.asarray(eye, dtype), np.asarray(target, dtype),
                          width=size, height=size, fov_y=FOV_Y)


def posed(mesh: jaxnorm.Mesh, view: jaxnorm.Camera):
    """`theta = (tx, ty, tz, log scale, yaw)` -> the mesh moved, scaled about its centre and
    turned about the vertical axis through its centre, seen by `view`."""
    base = jnp.asarray(mesh.vertices)
    centre = jnp.asarray(np.asarray(mesh.vertices).mean(axis=0))[None]

    def scene(theta):
        cos, sin = jnp.cos(theta[4]), jnp.sin(theta[4])
        local = (base - centre) * jnp.exp(theta[3])
        turned = jnp.stack([cos * local[:, 0] + sin * local[:, 2], local[:, 1],
                            -sin * local[:, 0] + cos * local[:, 2]], axis=1)
        return mesh.with_vertices(turned + centre + theta[None, :3]), view

    return scene


def unit(k: int, dimensions: int = 5) -> np.ndarray:
    direction = np.zeros(dimensions)
    direction[k] = 1
    return direction


def translations(step: float, size: int, dimensions: int = 5) -> list[Motion]:
    """Moves in x and in y by `step`; the y move is measured with weights rising down the
    image (under the default ramp, mostly across, the top's and bottom's changes cancel)."""
    along_y = ramp_weights(size, size, slope=(0.25, 2.0))
    return [Motion(unit(0, dimensions), step),
            Motion(unit(1, dimensions), step, weights=along_y)]


@functools.cache
def sphere(level: int, dtype=np.float32) -> jaxnorm.Mesh:
    """A unit icosphere with smooth (vertex) normals: its shading is continuous inside."""
    mesh = jaxnorm.load_mesh(f"icosphere:{level}")
    return jaxnorm.Mesh(np.asarray(mesh.vertices, dtype), np.asarray(mesh.faces),
                        np.asarray(mesh.normals, dtype))


@functools.cache
def spot() -> jaxnorm.Mesh:
    """Spot turned to show its profile to a camera on +z, centred, 2 units long."""
    mesh = jaxnorm.load_mesh(SPOT)
    vertices = np.asarray(mesh.vertices, np.float64)
    vertices = vertices[:, [2, 1, 0]] * [1, 1, -1]  # a quarter turn about y
    vertices -= (vertices.max(0) + vertices.min(0)) / 2
    vertices *= 2 / np.ptp(vertices, axis=0).max()
    return jaxnorm.Mesh(vertices.astype(np.float32), np.asarray(mesh.faces))


def check(scene, motions, *, supersample, samples=4, **options):
    theta = jnp.zeros(len(motions[0].direction), options.pop("dtype", jnp.float32))
    checks = silhouette_gradient_ratios(scene, theta, motions, supersample=supersample,
                                        samples=samples, **options)
    # Every motion changes the coverage, its net change at least a tenth of its gross
    # per-pixel change (gains on one side of a thin part, losses on the other, cancel): 10 %
    # of the net is then at most 1 % of the gross.
    conditioning = np.array([c.conditioning for c in checks])
    assert np.all(conditioning > 0.1), conditioning
    return np.array([c.ratio for c in checks])


SPHERE_CASES = [
    # (subdivisions, size, supersample): the truth renders at size * supersample <= 1024.
    (2, 64, 8),
    (5, 64, 8),
    (3, 256, 4),
    (4, 512, 2),
]


@pytest.mark.parametrize("level,size,supersample", SPHERE_CASES)
def test_sphere_translation_and_scale(level, size, supersample):
    view = camera(size, np.float32)
    # Scaling by exp(s) moves the outline (radius about 1) by s units of length.
    motions = [*translations(pixel(size), size), Motion(unit(3), pixel(size))]
    ratios = check(posed(sphere(level), view), motions, supersample=supersample)
    np.testing.assert_allclose(ratios, 1, atol=TOLERANCE)


def test_nvdiffrast_rule_misses_sliver_silhouettes():
    """The measure discriminates: the rule that blends only for the triangle covering the
    pixel centre gets a small part of the true derivative on a fine sphere."""
    view = camera(64, np.float32)
    ratios = check(posed(sphere(4), view), [Motion(unit(0), pixel(64))], supersample=8,
                   rule=CentreTriangle())
    assert ratios[0] < 0.5


def test_real_mesh_translation_scale_and_rotation():
    size = 128
    view = camera(size, np.float32)
    step = pixel(size)
    motions = [*translations(step, size), Motion(unit(3), step), Motion(unit(4), step)]
    ratios = check(posed(spot(), view), motions, supersample=8)
    np.testing.assert_allclose(ratios, 1, atol=TOLERANCE)


def test_object_partly_in_front_of_another():
    """A small sphere in front of a large one, moved across it: its outline against the
    large sphere (whose outline it partly hides) and against the background. Each sphere is
    one flat colour (constant normals under a directional light: 1.0 behind, 0.68 in
    front), so that, as in the other tests, only coverage changes the image."""
    size = 96
    back, front = sphere(3), sphere(3)
    vertices = np.concatenate([np.asarray(back.vertices) + [0.4, 0.0, -1.0],
                               0.55 * np.asarray(front.vertices) + [-0.45, 0.1, 1.0]])
    offset = back.vertices.shape[0]
    faces = np.concatenate([np.asarray(back.faces), np.asarray(front.faces) + offset])
    normals = np.concatenate([np.broadcast_to([0.0, 0.0, 1.0], back.normals.shape),
                              np.broadcast_to([0.8, 0.0, 0.6], front.normals.shape)])
    mesh = jaxnorm.Mesh(vertices.astype(np.float32), faces, normals.astype(np.float32))
    moving = (np.arange(vertices.shape[0]) >= offset)[:, None]
    base = jnp.asarray(mesh.vertices)
    centre = jnp.asarray([[-0.45, 0.1, 1.0]], jnp.float32)
    view = camera(size, np.float32)

    def scene(theta):  # the front sphere moved by theta[:3] and scaled by exp(theta[3])
        front = (base - centre) * jnp.exp(theta[3]) + centre + theta[None, :3]
        return mesh.with_vertices(jnp.where(moving, front, base)), view

    two_tone = jaxnorm.Material(ka=0.2, kd=0.8, ks=0.0, albedo=(1.0, 1.0, 1.0))
    light = jaxnorm.Light([0.0, 0.0, 1.0], directional=True)
    step = pixel(size, EYE_DISTANCE - 1.0)
    # Scaling by exp(s) moves the outline (radius 0.55) by 0.55 s.
    motions = [*translations(step, size, 4), Motion(unit(3, 4), step / 0.55)]
    ratios = check(scene, motions, supersample=8, material=two_tone, light=light)
    np.testing.assert_allclose(ratios, 1, atol=TOLERANCE)


def test_open_mesh_with_boundary_edges():
    """A bowl (an icosphere cut open) tilted towards the camera: its rim, boundary edges,
    forms part of the outline, and its inside shows through the opening."""
    size = 96
    whole = sphere(3)
    vertices, faces = np.asarray(whole.vertices), np.asarray(whole.faces)
    kept = faces[vertices[faces].mean(axis=1)[:, 1] < 0.3]
    tilt = np.radians(50.0)
    turn = np.array([[1, 0, 0], [0, np.cos(tilt), -np.sin(tilt)], [0, np.sin(tilt), np.cos(tilt)]])
    bowl = jaxnorm.Mesh((vertices @ turn.T).astype(np.float32), kept)
    assert np.any(np.asarray(bowl.opposite) < 0)  # it has boundary edges
    view = camera(size, np.float32)
    step = pixel(size)
    motions = [*translations(step, size), Motion(unit(3), step)]
    ratios = check(posed(bowl, view), motions, supersample=8)
    np.testing.assert_allclose(ratios, 1, atol=TOLERANCE)


def test_camera_move():
    size = 128
    eye = np.array([0.0, 0.3, EYE_DISTANCE], np.float32)
    mesh = sphere(3)

    def scene(theta):
        return mesh, jaxnorm.Camera(eye + theta, theta, width=size, height=size, fov_y=FOV_Y)

    step = pixel(size)
    motions = [*translations(step, size, 3),
               Motion(unit(2, 3), 8 * step)]  # dolly: the outline moves about 1/8 as far
    ratios = check(scene, motions, supersample=8)
    np.testing.assert_allclose(ratios, 1, atol=TOLERANCE)


def test_float64():
    size = 64
    view = camera(size, np.float64)
    motions = [Motion(unit(0), pixel(size)), Motion(unit(3), pixel(size))]
    ratios = check(posed(sphere(3, np.float64), view), motions, supersample=8,
                   dtype=jnp.float64)
    np.testing.assert_allclose(ratios, 1, atol=TOLERANCE)
