"""The antialiasing blend under `jit` without capacities (the native walk's whole list, its
blending pairs counted only at run time): the blend runs over the shortest prefix of the list
that holds them, chosen at run time, and must give what the eager render gives, which blends
over a list cut to the pairs it found, in value, reverse and forward derivatives and under
`vmap`, whichever prefix is chosen."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxnorm
from jaxnorm.renderer import _antialias
from jaxnorm.testing import spiked_sphere

pytestmark = pytest.mark.skipif(
    not jaxnorm.renderer.native_status()[0], reason="the whole list is the native walk's"
)

LIGHT = jaxnorm.Light([2.0, 2.0, 3.0])


def test_prefix_lengths():
    assert _antialias._blend_lengths(1000) == (1000,)
    assert _antialias._blend_lengths(4 * 256 * 256) == (8192, 4 * 256 * 256)
    assert _antialias._blend_lengths(4 * 512 * 512) == (8192, 131072, 4 * 512 * 512)


# (first prefix length, factor, image width): each case its own image size, so that no
# program traced with other lengths is reused. The scene blends a few hundred pairs.
CASES = {
    "first prefix": (512, 4, 48),  # more corners than its slots: shaded per slot
    "first prefix, corner table": (4096, 4, 64),  # fewer: every corner shaded once
    "middle prefix": (64, 4, 49),
    "deep prefix": (8, 2, 50),
    "whole list": (16, 1000, 51),
}


@pytest.mark.parametrize("case", list(CASES))
def test_jit_without_capacities_equals_the_eager_render(case, monkeypatch):
    first, factor, width = CASES[case]
    monkeypatch.setattr(_antialias, "_FIRST_BLEND_LENGTH", first)
    monkeypatch.setattr(_antialias, "_BLEND_LENGTH_FACTOR", factor)
    # Cones narrower than a pixel: blends of sub-pixel parts, coloured by their corners.
    mesh, camera = spiked_sphere(width, level=2)
    eager = jaxnorm.render(mesh, camera, LIGHT)
    blends = int(eager.num_antialias_pairs)
    lengths = _antialias._blend_lengths(4 * width * width)
    chosen = next(i for i, n in enumerate(lengths) if n >= blends)
    expected = {"first prefix": 0, "first prefix, corner table": 0,
                "whole list": len(lengths) - 1}
    corners = 3 * jaxnorm.renderer._buckets.face_bucket(mesh.num_faces)
    assert (corners <= 2 * first) == (case == "first prefix, corner table")
    if case in expected:
        assert chosen == expected[case], (lengths, blends)
    else:
        assert 0 < chosen < len(lengths) - 1, (lengths, blends)

    def image(vertices):
        return jaxnorm.render(mesh.with_vertices(vertices), camera, LIGHT).image

    np.testing.assert_allclose(jax.jit(image)(mesh.vertices), eager.image, rtol=0, atol=2e-7)
    assert np.any(np.asarray(eager.image) != np.asarray(
        jaxnorm.render(mesh, camera, LIGHT, antialias=False).image))

    # Batched, the count differs per view: every prefix is evaluated and each view's kept.
    moved = mesh.vertices + jnp.asarray([[0.3, 0.0, 0.0]])
    batch = jax.jit(jax.vmap(image))(jnp.stack([mesh.vertices, moved]))
    np.testing.assert_allclose(batch[0], eager.image, rtol=0, atol=2e-7)
    np.testing.assert_allclose(
        batch[1], jaxnorm.render(mesh.with_vertices(moved), camera, LIGHT).image,
        rtol=0, atol=2e-7,
    )
    if case not in ("middle prefix", "whole list"):
        return  # the derivatives: for two of the cases (each compiles four programs)

    weights = jnp.asarray(np.random.default_rng(0).random((width, width, 3)), jnp.float32)

    def loss(vertices):
        return jnp.sum(weights * image(vertices))

    caps = jaxnorm.capacities(mesh, camera)

    def loss_with_capacities(vertices):
        return jnp.sum(weights * jaxnorm.render(
            mesh.with_vertices(vertices), camera, LIGHT, capacities=caps).image)

    grad = jax.jit(jax.grad(loss))(mesh.vertices)
    truth = jax.jit(jax.grad(loss_with_capacities))(mesh.vertices)
    assert float(jnp.abs(truth).max()) > 1e-3
    np.testing.assert_allclose(grad, truth, rtol=1e-5, atol=1e-6)
    direction = jnp.asarray(np.random.default_rng(1).normal(size=mesh.vertices.shape),
                            jnp.float32)
    _, tangent = jax.jit(lambda v: jax.jvp(loss, (v,), (direction,)))(mesh.vertices)
    np.testing.assert_allclose(float(tangent), float(jnp.sum(truth * direction)), rtol=1e-4)


def test_public_antialias_under_jit_without_capacity_equals_eager(monkeypatch):
    monkeypatch.setattr(_antialias, "_FIRST_BLEND_LENGTH", 64)
    monkeypatch.setattr(_antialias, "_BLEND_LENGTH_FACTOR", 4)
    mesh = jaxnorm.load_mesh("icosphere:2")
    camera = jaxnorm.Camera([0.2, 0.1, 3.0], [0, 0, 0], width=52, height=40, fov_y=45.0)

    def composed(mesh):
        gbuffer = jaxnorm.rasterize(mesh, camera)
        normal = jaxnorm.pixel_normals(gbuffer, jaxnorm.Linear())
        colour = jaxnorm.shade(normal, gbuffer.position, camera.eye, LIGHT, jaxnorm.Material(),
                               jaxnorm.Phong())
        colour = jnp.where(gbuffer.coverage[None], colour, 0)
        return colour, jaxnorm.antialias(colour, gbuffer, mesh, camera)

    colour, eager = composed(mesh)
    _, jitted = jax.jit(composed)(mesh)
    assert np.any(np.asarray(eager) != np.asarray(colour))
    np.testing.assert_allclose(jitted, eager, rtol=0, atol=2e-7)
