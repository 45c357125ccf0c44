"""`Camera.framing`: the whole mesh in view, centred, at any scale and position; flat meshes
seen face-on; bad meshes refused with the problem named. Checked by projecting the vertices
through the camera's matrices (numpy, nothing compiled), on the real mesh `spot.obj` and on
meshes made here; `Light.following` against its closed form."""

import os

import jax
import numpy as np
import pytest
import trimesh

import jaxnorm
from jaxnorm._camera import bounding_sphere, framing_direction

SPOT = os.path.join(os.path.dirname(__file__), "..", "data", "meshes", "spot.obj")


@pytest.fixture(scope="module")
def spot():
    return trimesh.load(SPOT, force="mesh")


def _moved(mesh: trimesh.Trimesh, scale: float, offset) -> jaxnorm.Mesh:
    moved = mesh.copy()
    moved.apply_scale(scale)
    moved.apply_translation(offset)
    return jaxnorm.Mesh(np.asarray(moved.vertices), np.asarray(moved.faces))


def _ndc(camera: jaxnorm.Camera, vertices) -> np.ndarray:
    """Normalized device coordinates `(V, 3)` of the vertices, in float64."""
    matrix = np.asarray(camera.matrix(), np.float64)
    clip = np.c_[np.asarray(vertices, np.float64), np.ones(len(vertices))] @ matrix.T
    assert np.all(clip[:, 3] > 0)  # in front of the eye
    return clip[:, :3] / clip[:, 3:]


def _check_framed(camera, mesh, *, largest_at_least=0.45):
    ndc = _ndc(camera, np.asarray(mesh.vertices))
    assert np.all(np.isfinite(ndc))
    # Inside the view volume with a margin (the sphere fits with 10 % to spare) ...
    assert np.abs(ndc[:, :2]).max() <= 1 / 1.05
    assert np.all((ndc[:, 2] > -1) & (ndc[:, 2] < 1))
    # ... centred: the projected bounding box's centre near the image centre ...
    low, high = ndc[:, :2].min(axis=0), ndc[:, :2].max(axis=0)
    np.testing.assert_array_less(np.abs((low + high) / 2), 0.2)
    # ... and covering a reasonable part of the image (not a speck).
    assert (high - low).max() >= 2 * largest_at_least, (low, high)


@pytest.mark.parametrize(
    "scale, offset",
    [
        (1.0, (0.0, 0.0, 0.0)),  # the file as it is (its own scale and position)
        (1e4, (3e5, -1e5, 2e4)),  # large and far from the origin
        (1e-3, (5.0, -3.0, 2.0)),  # small and far from the origin, relative to its size
        (1e-12, (0.0, 0.0, 0.0)),  # tiny
        (2.0**60, (2.0**61, 0.0, 0.0)),  # beyond trimesh's own merging range
    ],
)
def test_spot_is_framed_at_any_scale_and_position(spot, scale, offset):
    mesh = _moved(spot, scale, offset)
    camera = jaxnorm.Camera.framing(mesh, width=64, height=64)
    _check_framed(camera, mesh)
    centre, radius = bounding_sphere(mesh)
    np.testing.assert_allclose(np.asarray(camera.target, np.float64), centre, rtol=1e-6)
    # The planes hold the sphere: every vertex lies between near and far.
    depth = np.linalg.norm(np.asarray(mesh.vertices, np.float64) - np.asarray(camera.eye), axis=1)
    assert float(camera.near) < depth.min() and depth.max() < float(camera.far)
    assert float(camera.near) > 0.1 * radius  # not wastefully close (depth precision)


@pytest.mark.parametrize(
    "width, height, kwargs",
    [
        (128, 32, {}),
        (32, 128, {}),
        (64, 64, dict(fov_y=10.0)),
        (64, 64, dict(fov_y=150.0)),
        (96, 48, dict(orthographic=True)),
        (64, 64, dict(direction=(1.0, 1.0, 1.0))),
        (64, 64, dict(direction=(0.0, -5.0, 0.0))),  # from below: `up` is replaced
    ],
)
def test_framing_for_other_images_lenses_and_directions(spot, width, height, kwargs):
    mesh = _moved(spot, 3.0, (10.0, 0.0, -4.0))
    camera = jaxnorm.Camera.framing(mesh, width=width, height=height, **kwargs)
    # Wide and tall images: the smaller half-angle holds the sphere, so the mesh fills less.
    _check_framed(camera, mesh, largest_at_least=0.2)
    if "direction" in kwargs:
        forward = np.asarray(camera.eye) - np.asarray(camera.target)
        d = np.asarray(kwargs["direction"]) / np.linalg.norm(kwargs["direction"])
        np.testing.assert_allclose(forward / np.linalg.norm(forward), d, atol=1e-6)
    assert camera.orthographic == kwargs.get("orthographic", False)


def test_an_elongated_mesh_of_our_own(spot):
    # A long thin bar (20 x 1 x 1) seen from its side: framed by its length.
    bar = trimesh.creation.box(extents=(20.0, 1.0, 1.0))
    bar.apply_translation((100.0, 50.0, -7.0))
    mesh = jaxnorm.Mesh(np.asarray(bar.vertices), np.asarray(bar.faces))
    camera = jaxnorm.Camera.framing(mesh, width=64, height=64)
    _check_framed(camera, mesh, largest_at_least=0.6)


def _grid(axis: int, size=(3.0, 2.0), offset=(0.0, 0.0, 0.0)) -> jaxnorm.Mesh:
    """A flat 4 x 4 grid of squares, 0 thick along `axis`."""
    u, v = np.meshgrid(np.linspace(0, size[0], 5), np.linspace(0, size[1], 5), indexing="ij")
    others = [i for i in range(3) if i != axis]
    points = np.zeros((25, 3))
    points[:, others[0]], points[:, others[1]] = u.ravel(), v.ravel()
    faces = []
    for i in range(4):
        for j in range(4):
            a, b, c, d = 5 * i + j, 5 * (i + 1) + j, 5 * (i + 1) + j + 1, 5 * i + j + 1
            faces += [(a, b, c), (a, c, d)]
    return jaxnorm.Mesh(points + np.asarray(offset), np.asarray(faces))


@pytest.mark.parametrize(
    "axis, direction, up",
    [
        (2, (0, 0, 1), (0, 1, 0)),  # flat in z: the default +z sees it face-on
        (1, (0, 1, 0), (0, 0, -1)),  # flat in y (ground): seen from above, -z up (a map)
        (0, (1, 0, 0), (0, 1, 0)),  # flat in x (a wall): seen from +x
    ],
)
def test_flat_meshes_are_seen_face_on(axis, direction, up):
    mesh = _grid(axis, offset=(4.0, -2.0, 9.0))
    np.testing.assert_allclose(framing_direction(mesh), direction, atol=1e-12)
    camera = jaxnorm.Camera.framing(mesh, width=64, height=64)
    forward = np.asarray(camera.eye) - np.asarray(camera.target)
    np.testing.assert_allclose(forward / np.linalg.norm(forward), direction, atol=1e-6)
    np.testing.assert_allclose(np.asarray(camera.up), up, atol=1e-12)
    _check_framed(camera, mesh, largest_at_least=0.4)
    # An explicit direction is honoured, even edge-on.
    side = jaxnorm.Camera.framing(mesh, width=64, height=64, direction=(1.0, 1.0, 0.0))
    forward = np.asarray(side.eye) - np.asarray(side.target)
    np.testing.assert_allclose(forward / np.linalg.norm(forward), np.r_[1, 1, 0] / 2**0.5)


def test_a_plane_tilted_away_from_edge_on_keeps_the_default():
    # Flat, its normal 30 degrees from +z's perpendicular plane: +z sees it obliquely, fine.
    mesh = _grid(1)
    angle = np.deg2rad(30)
    rotation = np.array(
        [[1, 0, 0], [0, np.cos(angle), -np.sin(angle)], [0, np.sin(angle), np.cos(angle)]]
    )
    tilted = jaxnorm.Mesh(np.asarray(mesh.vertices) @ rotation.T, np.asarray(mesh.faces))
    np.testing.assert_array_equal(framing_direction(tilted), [0.0, 0.0, 1.0])


@pytest.mark.parametrize(
    "vertices, faces, message",
    [
        (np.zeros((3, 3)), [[0, 1, 2]], "same point"),
        (np.full((4, 3), 7.5), [[0, 1, 2], [1, 2, 3]], "same point (7.5, 7.5, 7.5)"),
        ([[0, 0, 0], [1, 1, 1], [2, 2, 2]], [[0, 1, 2]], "zero area"),
        (np.zeros((3, 3)), np.zeros((0, 3), int), "no faces"),
        ([[1e7, 0, 0], [1e7 + 1e-3, 0, 0], [1e7, 1e-3, 0]], [[0, 1, 2]], "too small for its"),
    ],
)
def test_framing_refuses_meshes_with_nothing_to_see(vertices, faces, message):
    mesh = jaxnorm.Mesh(np.asarray(vertices, np.float64), np.asarray(faces))
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        jaxnorm.Camera.framing(mesh, width=8, height=8)


def test_framing_refuses_bad_options_and_traced_meshes():
    mesh = _grid(2)
    for kwargs, message in (
        (dict(direction=(0, 0, 0)), "`direction`"),
        (dict(direction=(0, np.nan, 1)), "`direction`"),
        (dict(margin=0.5), "`margin`"),
        (dict(fov_y=180.0), "`fov_y`"),
        (dict(width=0), "at least 1x1"),
    ):
        with pytest.raises(ValueError, match=message):
            jaxnorm.Camera.framing(mesh, **{"width": 8, "height": 8, **kwargs})
    with pytest.raises(ValueError, match="traced"):
        jax.jit(lambda v: jaxnorm.Camera.framing(mesh.with_vertices(v), width=8, height=8).eye)(
            mesh.vertices
        )
    with pytest.raises(ValueError, match="jaxnorm.Mesh"):
        jaxnorm.Camera.framing(np.zeros((3, 3)), width=8, height=8)


def test_bounding_sphere_ignores_unused_vertices():
    mesh = jaxnorm.Mesh([[0, 0, 0], [2, 0, 0], [0, 2, 0], [1e6, 1e6, 1e6]], [[0, 1, 2]])
    centre, radius = bounding_sphere(mesh)
    np.testing.assert_allclose(centre, [1, 1, 0])
    np.testing.assert_allclose(radius, 2**0.5)


def test_light_following_is_above_right_of_the_eye():
    camera = jaxnorm.Camera([0.0, 0.0, 3.0], [0.0, 0.0, 0.0], width=8, height=8)
    light = jaxnorm.Light.following(camera)
    np.testing.assert_allclose(np.asarray(light.position), [2, 2, 3], atol=1e-12)
    assert not light.directional
    directional = jaxnorm.Light.following(camera, directional=True)
    np.testing.assert_allclose(np.asarray(directional.position), [2 / 3, 2 / 3, 1], atol=1e-12)
    assert directional.directional
    # Scale-free, and moving with the camera: scaled and turned scenes scale and turn it.
    far = jaxnorm.Camera([0.0, 0.0, 3e20], [0.0, 0.0, 0.0], width=8, height=8)
    np.testing.assert_allclose(
        np.asarray(jaxnorm.Light.following(far).position), [2e20, 2e20, 3e20], rtol=1e-6
    )
    side = jaxnorm.Camera([5.0, 1.0, 0.0], [2.0, 1.0, 0.0], width=8, height=8)
    # Looking down -x with +y up: right is -z, and the eye is 3 from the target.
    np.testing.assert_allclose(
        np.asarray(jaxnorm.Light.following(side).position), [5, 3, -2], atol=1e-12
    )
