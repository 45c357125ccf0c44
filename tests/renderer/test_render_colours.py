"""Mesh colours as the albedo: interpolated over each triangle at the shaded point, against
the closed form of a triangle seen face-on by an orthographic camera."""

import os

import numpy as np

import jaxnorm


def test_vertex_colours_are_interpolated_barycentrically():
    # float32, as mesh files load.
    vertices = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], np.float32)
    colours = np.eye(3, dtype=np.float32)  # red, green, blue corners
    mesh = jaxnorm.Mesh(vertices, [[0, 1, 2]], colours=colours)
    size = 16
    # The view covers exactly the unit square [0, 1]^2 of the plane z = 0.
    camera = jaxnorm.Camera(
        [0.5, 0.5, 2.0], [0.5, 0.5, 0.0], width=size, height=size, ortho_scale=0.5
    )
    # Ambient only: the colour is the albedo itself.
    material = jaxnorm.Material(ka=1.0, kd=0.0, ks=0.0)
    result = jaxnorm.render(
        mesh, camera, jaxnorm.Light([0.0, 0.0, 5.0]), material, antialias=False
    )
    image, covered = np.asarray(result.image), np.asarray(result.coverage)
    j, i = np.meshgrid(np.arange(size), np.arange(size))
    x, y = (j + 0.5) / size, 1 - (i + 0.5) / size  # pixel centres in world units
    expected = np.stack([1 - x - y, x, y], axis=-1)  # barycentric weights = (r, g, b)
    assert covered.sum() > 100 and not covered[0, -1]
    np.testing.assert_allclose(image[covered], expected[covered], atol=1e-6)
    np.testing.assert_array_equal(image[~covered], 0)


def test_colours_keep_their_channels_on_a_real_mesh():
    # spot.obj, colours r = s, g = 0, b = 1 - s for a per-vertex s in [0, 1]: every covered
    # pixel of the ambient-only image (no antialiasing) has g = 0 and r + b = 1, whatever
    # the interpolation weights. (XLA's CPU backend once gave every channel the red one
    # here, under jit, from about 128x128 pixels.)
    path = os.path.join(os.path.dirname(__file__), "..", "data", "meshes", "spot.obj")
    loaded = jaxnorm.load_mesh(path)
    vertices = np.asarray(loaded.vertices)
    s = (vertices[:, 1] - vertices[:, 1].min()) / np.ptp(vertices[:, 1])
    colours = np.stack([s, np.zeros_like(s), 1 - s], axis=-1).astype(np.float32)
    mesh = jaxnorm.Mesh(vertices, loaded.faces, loaded.normals, colours=colours)
    camera = jaxnorm.Camera.framing(mesh, width=128, height=128)
    material = jaxnorm.Material(ka=1.0, kd=0.0, ks=0.0)
    result = jaxnorm.render(
        mesh, camera, jaxnorm.Light.following(camera), material, antialias=False
    )
    image, covered = np.asarray(result.image), np.asarray(result.coverage)
    assert covered.sum() > 2000
    np.testing.assert_allclose(image[covered][:, 1], 0, atol=1e-6)
    np.testing.assert_allclose(image[covered][:, 0] + image[covered][:, 2], 1, atol=1e-5)
    assert np.ptp(image[covered][:, 0]) > 0.5  # the colours vary over the mesh
