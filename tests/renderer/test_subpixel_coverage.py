"""Silhouette gradients that conserve coverage where a part or a gap is narrower than a
pixel (`SilhouetteWalk`'s `PART` and `GAP` crossings), against the supersampled truth
(`jaxnorm.testing.silhouette_gradient_ratios`): thin cones tapering to a point on a sphere,
a see-through slit that parallax opens between two plates, the image sum of d(coverage)/ds
against the true change of area, a lit outline over the same mesh, and the forward image
against the supersampled one."""

import jax.numpy as jnp
import numpy as np
import pytest

import jaxnorm
from jaxnorm.renderer import ScanlineRasterizer, corner_colours
from jaxnorm.testing import (
    Motion,
    parallax_slit,
    pixel_length,
    ramp_weights,
    silhouette_gradient_ratios,
    spiked_sphere,
    translated_vertices,
)

FLAT = jaxnorm.Material(ka=1.0, kd=0.0, ks=0.0, albedo=(1.0, 1.0, 1.0))
LIGHT = jaxnorm.Light([0.0, 0.0, 1.0])


def placed(mesh, offset):
    """`mesh` moved by `offset` world units, `(x, y, 0)`."""
    return mesh.with_vertices(jnp.asarray(mesh.vertices) + jnp.asarray([[*offset, 0.0]]))


# Sub-pixel placements of a scene, in pixels along (0.3, 1): the line samples' rounding at
# the ends of edges (corners, T-junctions) moves a single placement's ratio by up to 0.1.
OFFSETS = (0.0, 0.25, 0.5, 0.75)


def placed_ratios(make, distance, supersample, mask=None, weights=None):
    """`(per placement, over the placements)`: the x motion's ratio (of the vertices in
    `mask`, one pixel at `distance`) at each sub-pixel placement, and the mean gradient over
    the mean truth."""
    checks = []
    for offset in OFFSETS:
        mesh, camera = make()
        step = pixel_length(camera, distance)
        mesh = placed(mesh, (0.3 * offset * step, offset * step))
        (check,) = silhouette_gradient_ratios(
            translated_vertices(mesh, camera, mask), jnp.zeros(2),
            [Motion(np.array([1.0, 0.0]), step, weights=weights)],
            supersample=supersample, samples=4,
        )
        checks.append(check)
    per = np.array([c.ratio for c in checks])
    return per, sum(c.gradient for c in checks) / sum(c.truth for c in checks)


@pytest.mark.parametrize("size,tolerance", [(128, 0.05), (64, 0.10)])
def test_cones_tapering_to_a_point(size, tolerance):
    """Three cones, 2 px wide at the sphere, tapering to a point over 23 px (at 128 px): the
    blend of two background centres missed most of them (0.71 at 128 px, 0.31 at 64)."""
    per, mean = placed_ratios(lambda: spiked_sphere(size), 3.0, 8)
    assert abs(mean - 1) < tolerance, (mean, per)
    np.testing.assert_allclose(per, 1, atol=0.15)


@pytest.mark.parametrize("size,tolerance", [(128, 0.05), (64, 0.10)])
def test_slit_opened_by_parallax(size, tolerance):
    """A near and a far plate abutting in the picture; the motion opens a slit between them
    by parallax (before: 1.63 at 128 px)."""
    per, mean = placed_ratios(lambda: parallax_slit(size), 2.5, 24)
    assert abs(mean - 1) < tolerance, (mean, per)
    np.testing.assert_allclose(per, 1, atol=0.15)


@pytest.mark.parametrize("scene", ["cones", "slit"])
def test_vertical_motion(scene):
    size = 128
    mesh, camera = spiked_sphere(size) if scene == "cones" else parallax_slit(size)
    step = pixel_length(camera, 3.0 if scene == "cones" else 2.5)
    (check,) = silhouette_gradient_ratios(
        translated_vertices(mesh, camera), jnp.zeros(2),
        [Motion(np.array([0.0, 1.0]), step, weights=ramp_weights(size, size, (0.25, 2.0)))],
        supersample=8 if scene == "cones" else 24, samples=4,
    )
    assert abs(check.ratio - 1) < 0.05, check


@pytest.mark.parametrize("size", [128, 64])
def test_growing_cones_conserve_coverage(size):
    """The image sum of d(coverage)/ds against the true change of area, the cones' apexes
    moved outwards: every gained pixel lies on a part thinner than a pixel, which the blend
    of two background centres never saw (before: 0.48 of the truth at 128 px)."""
    mesh, camera = spiked_sphere(size)
    # 10 pixels of the 128-pixel picture the scene is laid out in, inside the sphere's outline.
    apexes = np.asarray(mesh.vertices)[:, 0] > 0.4 + 10 * pixel_length(camera, 3.0) * size / 128
    assert apexes.sum() == 3
    per, mean = placed_ratios(lambda: spiked_sphere(size), 3.0, 8, mask=apexes,
                              weights=np.ones((size, size)))
    assert abs(mean - 1) < 0.05, (mean, per)
    np.testing.assert_allclose(per, 1, atol=0.15)


@pytest.mark.parametrize("size", [128, 64])
def test_opening_slit_conserves_coverage(size):
    """The same for the near plate alone moved (its far edge beyond the frame): the area
    lost is the slit's, narrower than a pixel throughout (before: 0.51 of the truth)."""
    near = np.arange(8) < 4
    per, mean = placed_ratios(lambda: parallax_slit(size, near_width=2.0), 2.5, 24, mask=near,
                              weights=np.ones((size, size)))
    assert abs(mean - 1) < 0.05, (mean, per)
    np.testing.assert_allclose(per, 1, atol=0.15)


def test_lit_outline_over_the_same_mesh():
    """A small sphere in front of a larger one, both shaded (smooth normals, a point light):
    the outline blends towards the lit surface behind it."""
    size = 128
    unit = np.asarray(jaxnorm.load_mesh("icosphere:4").vertices)
    faces = np.asarray(jaxnorm.load_mesh("icosphere:4").faces)
    vertices = np.concatenate([0.6 * unit + [0.1, 0.0, -0.3], 0.25 * unit + [-0.1, 0.05, 0.6]])
    mesh = jaxnorm.Mesh(vertices.astype(np.float32), np.concatenate([faces, faces + len(unit)]),
                        np.concatenate([unit, unit]).astype(np.float32))
    camera = jaxnorm.Camera((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), width=size, height=size, fov_y=45.0)
    front = np.arange(len(vertices)) >= len(unit)
    (check,) = silhouette_gradient_ratios(
        translated_vertices(mesh, camera, front), jnp.zeros(2),
        [Motion(np.array([1.0, 0.0]), pixel_length(camera, 2.4))],
        supersample=8, samples=4, material=jaxnorm.Material(), light=jaxnorm.Light([2.0, 2.0, 3.0]),
    )
    assert check.conditioning > 0.2  # a well-conditioned measure
    assert abs(check.ratio - 1) < 0.15, check


def supersampled(mesh, camera, factor=16):
    fine = jaxnorm.Camera(camera.eye, camera.target, camera.up, width=camera.width * factor,
                          height=camera.height * factor, fov_y=45.0)
    image = np.asarray(jaxnorm.render(mesh, fine, LIGHT, FLAT, antialias=False).image[..., 0])
    return image.reshape(camera.height, factor, camera.width, factor).mean(axis=(1, 3))


@pytest.mark.parametrize("scene", ["cones", "slit"])
def test_forward_image_is_closer_to_the_supersampled_one(scene):
    """The parts and gaps now show in the antialiased image: closer to the box-filtered
    coverage than the blend without them (`corner_colour=None` and a gap showing the
    surfaces beside it) and than no antialiasing."""
    size = 128
    mesh, camera = spiked_sphere(size) if scene == "cones" else parallax_slit(size, slit_px=0.3)
    truth = supersampled(mesh, camera)
    now = np.asarray(jaxnorm.render(mesh, camera, LIGHT, FLAT).image[..., 0])
    aliased = np.asarray(jaxnorm.render(mesh, camera, LIGHT, FLAT, antialias=False).image[..., 0])
    gbuffer = jaxnorm.rasterize(mesh, camera)
    colour = jnp.broadcast_to(jnp.asarray(aliased)[None], (1, size, size))
    without = np.asarray(jaxnorm.antialias(colour, gbuffer, mesh, camera,
                                           background=1.0 if scene == "slit" else 0.0))[0]
    error = {name: np.abs(image - truth).sum() for name, image in
             [("now", now), ("without", without), ("aliased", aliased)]}
    assert error["now"] < 0.85 * error["without"], error
    assert error["now"] < error["aliased"], error


@pytest.mark.parametrize("rasterizer", [None, ScanlineRasterizer()])
def test_render_is_the_composition_with_corner_colours(rasterizer):
    """`render` equals rasterize -> shade -> antialias given `corner_colours`, on both walks;
    without corner colours the parts blend nothing (the image differs on the cones)."""
    size = 64
    mesh, camera = spiked_sphere(size)
    light, material = jaxnorm.Light([2.0, 2.0, 3.0]), jaxnorm.Material()
    result = jaxnorm.render(mesh, camera, light, material, rasterizer=rasterizer)
    gbuffer = jaxnorm.rasterize(mesh, camera, rasterizer=rasterizer)
    normal = jaxnorm.pixel_normals(gbuffer)
    colour = jaxnorm.shade(normal, gbuffer.position, camera.eye, light, material)
    colour = jnp.where(gbuffer.coverage[None], colour, 0)
    corners = corner_colours(mesh, camera.eye, light, material)
    assert corners.shape == (3, mesh.num_faces, 3)
    composed = jaxnorm.antialias(colour, gbuffer, mesh, camera, rasterizer=rasterizer,
                                 corner_colour=corners)
    np.testing.assert_allclose(np.moveaxis(np.asarray(composed), 0, -1),
                               np.asarray(result.image), atol=2e-6)
    plain = jaxnorm.antialias(colour, gbuffer, mesh, camera, rasterizer=rasterizer)
    assert np.abs(np.asarray(plain) - np.asarray(composed)).max() > 0.05


def test_corner_colour_of_the_wrong_shape_is_refused():
    mesh, camera = spiked_sphere(32)
    gbuffer = jaxnorm.rasterize(mesh, camera)
    colour = jnp.zeros((3, 32, 32))
    with pytest.raises(ValueError, match=r"`corner_colour` must have shape \(C, F, 3\)"):
        jaxnorm.antialias(colour, gbuffer, mesh, camera, corner_colour=jnp.zeros((3, 5, 3)))
