"""Mesh colours as the albedo: interpolated over each triangle at the shaded point, against
the closed form of a triangle seen face-on by an orthographic camera."""

import numpy as np

import jaxnorm


def test_vertex_colours_are_interpolated_barycentrically():
    vertices = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    colours = np.eye(3)  # red, green, blue corners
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
