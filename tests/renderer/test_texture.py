"""`jaxnorm.Texture` / `jaxnorm.sample_texture` against OpenGL's sampling written out from the
specification (a loop per sample, numpy), on a textured quad, and against OpenGL itself
(llvmpipe) pixel by pixel on textured meshes; texel and UV gradients against finite
differences and against the exact image change over a texel of motion."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import trimesh
from jax.test_util import check_grads
from texture_reference import (
    SPOT,
    as_llvmpipe_derivatives,
    gl_render_mesh,
    gl_sample_grad,
    reference_levels,
    reference_sample,
)

import jaxnorm
from jaxnorm.renderer._texture import level_of_detail

FILTERS = {"nearest": jaxnorm.Nearest(), "bilinear": jaxnorm.Bilinear(),
           "trilinear": jaxnorm.Trilinear()}
BOUNDARIES = {"wrap": jaxnorm.Wrap(), "clamp": jaxnorm.Clamp()}


def _texels(h=16, w=32, c=3, seed=0):
    return np.random.default_rng(seed).random((h, w, c))


def _points(n=300, seed=1):
    """Texture coordinates over [-1.5, 2.5] and derivatives over lambda of about -3..7
    (magnified to past the top level)."""
    rng = np.random.default_rng(seed)
    uv = rng.uniform(-1.5, 2.5, size=(2, n))
    scale = 2.0 ** rng.uniform(-9, 2, size=n)
    d = rng.normal(size=(2, 2, n)) * scale
    return uv, d


def _reference(texels, filter_name, wrap, uv, d):
    return np.stack(
        [
            reference_sample(texels, filter_name, wrap, uv[0, k], uv[1, k], d[:, :, k])
            for k in range(uv.shape[1])
        ],
        axis=-1,
    )


@pytest.mark.parametrize("boundary", list(BOUNDARIES))
@pytest.mark.parametrize("filter_name", list(FILTERS))
def test_sampling_matches_the_specification(filter_name, boundary):
    texels = _texels()
    uv, d = _points()
    texture = jaxnorm.Texture(texels, FILTERS[filter_name], BOUNDARIES[boundary])
    ours = np.asarray(jaxnorm.sample_texture(texture, jnp.asarray(uv), jnp.asarray(d)))
    truth = _reference(texels, filter_name, boundary == "wrap", uv, d)
    assert ours.shape == (3, uv.shape[1])
    np.testing.assert_allclose(ours, truth, rtol=0, atol=1e-12)


def test_batch_shapes():
    texture = jaxnorm.Texture(_texels(4, 4, 2), jaxnorm.Trilinear())
    for batch in [(), (1,), (3, 1, 2)]:
        uv = jnp.full((2, *batch), 0.3)
        d = jnp.full((2, 2, *batch), 0.1)
        assert jaxnorm.sample_texture(texture, uv, d).shape == (2, *batch)


def test_textured_quad_matches_the_reference():
    """An orthographic view of a screen-aligned quad: the texture coordinates are affine in
    the window coordinates, so each pixel's `(u, v)` and derivatives are known in closed
    form; the rendered samples equal the specification's at them."""
    texels = _texels(16, 16)
    vertices = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float)
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    uvs = np.array([[0, 0], [3, 0], [3, 3], [0, 3]], float) - 0.2137
    mesh = jaxnorm.Mesh(vertices, faces, uvs=uvs)
    size = 20
    camera = jaxnorm.Camera([0, 0, 2], [0, 0, 0], [0, 1, 0], width=size, height=size,
                            ortho_scale=1.0)
    gbuffer = jaxnorm.rasterize(mesh, camera, jaxnorm.capacities(mesh, camera))
    uv = jaxnorm.interpolate_attributes(mesh.uvs, gbuffer, mesh.faces, derivatives=True)
    assert bool(jnp.all(gbuffer.coverage))
    # Window (x, y) -> world (2x/size - 1, 1 - 2y/size) -> uv = 3 (world + 1) / 2 - 0.3.
    j, i = np.meshgrid(np.arange(size) + 0.5, np.arange(size) + 0.5)
    exact_uv = np.stack([3 * j / size - 0.2137, 3 * (1 - i / size) - 0.2137])
    exact_d = np.zeros((2, 2, size, size))
    exact_d[0, 0], exact_d[1, 1] = 3 / size, -3 / size  # du/dx, dv/dy (rows go down)
    np.testing.assert_allclose(np.asarray(uv.value), exact_uv, atol=1e-12)
    np.testing.assert_allclose(np.asarray(uv.derivatives), exact_d, atol=1e-12)
    for name, filter_ in FILTERS.items():
        for boundary, rule in BOUNDARIES.items():
            image = jaxnorm.sample_texture(
                jaxnorm.Texture(texels, filter_, rule), uv.value, uv.derivatives
            )
            truth = _reference(texels, name, boundary == "wrap", exact_uv.reshape(2, -1),
                               exact_d.reshape(2, 2, -1))
            np.testing.assert_allclose(
                np.asarray(image).reshape(3, -1), truth, atol=1e-9, err_msg=f"{name} {boundary}"
            )


def test_mip_levels():
    texels = _texels(8, 32)
    levels = jaxnorm.Texture(texels, jaxnorm.Trilinear()).mip_levels()
    truth = reference_levels(texels)
    assert [lv.shape for lv in levels] == [t.shape for t in truth]  # 8x32 ... 1x1: 6 levels
    for ours, reference in zip(levels, truth):
        np.testing.assert_allclose(np.asarray(ours), reference, atol=1e-14)
    # Odd sides: box filter over each target cell's footprint (closed forms), mean preserved.
    odd = jaxnorm.Texture(np.arange(5.0).reshape(1, 5, 1)).mip_levels()
    assert [lv.shape for lv in odd] == [(1, 5, 1), (1, 2, 1), (1, 1, 1)]
    np.testing.assert_allclose(np.asarray(odd[1])[0, :, 0], [(0 + 1 + 0.5 * 2) / 2.5,
                                                             (0.5 * 2 + 3 + 4) / 2.5])
    np.testing.assert_allclose(np.asarray(odd[2]).ravel(), [2.0])
    three = jaxnorm.Texture(np.arange(9.0).reshape(3, 3, 1)).mip_levels()
    np.testing.assert_allclose(np.asarray(three[1]).ravel(), [4.0])


def test_one_texel_texture_is_constant_with_every_filter():
    uv, d = _points(50)
    for filter_ in FILTERS.values():
        for rule in BOUNDARIES.values():
            texture = jaxnorm.Texture([[[0.25, 0.5]]], filter_, rule)
            assert texture.num_levels == 1
            out = np.asarray(jaxnorm.sample_texture(texture, jnp.asarray(uv), jnp.asarray(d)))
            np.testing.assert_array_equal(out, np.broadcast_to([[0.25], [0.5]], out.shape))


def test_non_finite_coordinates_give_zero_with_finite_gradients():
    texture = jaxnorm.Texture(_texels(4, 4) + 1, jaxnorm.Trilinear())
    uv = jnp.asarray([[jnp.nan, 0.3, jnp.inf, 0.5], [0.2, jnp.nan, 0.1, 0.5]])
    d = jnp.asarray(np.full((2, 2, 4), 0.2)).at[0, 0, 3].set(jnp.nan)
    out = np.asarray(jaxnorm.sample_texture(texture, uv, d))
    np.testing.assert_array_equal(out[:, :3], 0)
    assert np.all(out[:, 3] > 0)  # NaN derivative: level 0, a finite sample
    grads = jax.grad(lambda t, uv, d: jnp.sum(jaxnorm.sample_texture(t, uv, d)), (0, 1, 2))(
        texture, uv, d
    )
    for g in jax.tree_util.tree_leaves(grads):
        assert np.all(np.isfinite(np.asarray(g)))
    assert np.asarray(level_of_detail(texture, jnp.zeros((2, 2)))) == -np.inf


@pytest.mark.parametrize("boundary", list(BOUNDARIES))
@pytest.mark.parametrize("filter_name", ["bilinear", "trilinear"])
def test_gradients_match_finite_differences(filter_name, boundary):
    # float64, points away from texel-centre lines and level boundaries (the filters' kinks).
    texels = jnp.asarray(_texels(8, 8, 2))
    uv = jnp.asarray([[0.13, 0.71, 0.52], [0.37, 0.08, 0.93]])
    d = jnp.asarray([[[0.3, 0.05, 0.02], [0.0, 0.2, 0.01]], [[0.05, 0.04, 0.03], [0.2, 0.3, 0.0]]])
    weights = jnp.asarray(np.random.default_rng(3).normal(size=(2, 3)))

    def loss(texels, uv, d):
        texture = jaxnorm.Texture(texels, FILTERS[filter_name], BOUNDARIES[boundary])
        return jnp.sum(weights * jaxnorm.sample_texture(texture, uv, d))

    check_grads(loss, (texels, uv, d), order=2, modes=("fwd", "rev"), eps=1e-6)


def test_uv_gradient_against_the_change_over_a_texel():
    """Bilinear is linear in `u` inside a texel cell: moving by a quarter texel changes the
    sample by exactly gradient x motion; moving by one whole texel samples the texels rolled
    by one column (an exact, filtering-independent truth). Nearest has no UV gradient, while
    the same one-texel motion changes its sample: the gradient does not see it."""
    texels = _texels(8, 8)
    w = texels.shape[1]
    uv = jnp.asarray([[0.2625], [0.55]])  # x = u w - 1/2 = 1.6: the cell [1, 2)
    bilinear = jaxnorm.Texture(texels, jaxnorm.Bilinear())
    grad = jax.jacfwd(lambda uv: jaxnorm.sample_texture(bilinear, uv))(uv)[:, 0, 0, 0]
    step = jnp.asarray([[0.25 / w], [0.0]])
    change = jaxnorm.sample_texture(bilinear, uv + step) - jaxnorm.sample_texture(bilinear, uv)
    np.testing.assert_allclose(np.asarray(change)[:, 0], np.asarray(grad) * 0.25 / w, atol=1e-12)
    shifted = jaxnorm.sample_texture(bilinear, uv + jnp.asarray([[1 / w], [0.0]]))
    rolled = jaxnorm.sample_texture(jaxnorm.Texture(np.roll(texels, -1, axis=1)), uv)
    np.testing.assert_allclose(np.asarray(shifted), np.asarray(rolled), atol=1e-12)
    nearest = jaxnorm.Texture(texels, jaxnorm.Nearest())
    assert np.all(np.asarray(jax.jacfwd(lambda uv: jaxnorm.sample_texture(nearest, uv))(uv)) == 0)
    moved = jaxnorm.sample_texture(nearest, uv + jnp.asarray([[1 / w], [0.0]]))
    assert np.any(np.asarray(moved) != np.asarray(jaxnorm.sample_texture(nearest, uv)))


def test_texel_gradient_is_the_sampling_weights():
    # The sample is linear in the texels: its gradient is the filter's weight of each texel,
    # which must sum to 1 (a partition of unity) and equal the reference's sample of one-hot
    # textures.
    texels = _texels(4, 8, 1)
    uv, d = _points(5, seed=4)
    for name, filter_ in FILTERS.items():
        def one(t, k):
            texture = jaxnorm.Texture(t, filter_, jaxnorm.Wrap())
            return jaxnorm.sample_texture(texture, jnp.asarray(uv[:, k:k + 1]),
                                          jnp.asarray(d[:, :, k:k + 1]))[0, 0]

        for k in range(uv.shape[1]):
            weights = np.asarray(jax.grad(one)(jnp.asarray(texels), k))
            assert abs(weights.sum() - 1) < 1e-12
            for index in np.argwhere(weights != 0)[:4]:
                hot = np.zeros_like(texels)
                hot[tuple(index)] = 1
                truth = reference_sample(hot, name, True, uv[0, k], uv[1, k], d[:, :, k])[0]
                assert abs(weights[tuple(index)] - truth) < 1e-12


def test_bad_input():
    with pytest.raises(ValueError, match=r"shape \(H, W, C\)"):
        jaxnorm.Texture(np.ones((4, 4)))
    with pytest.raises(ValueError, match=r"shape \(H, W, C\)"):
        jaxnorm.Texture(np.ones((0, 4, 3)))
    with pytest.raises(ValueError, match="floating point"):
        jaxnorm.Texture(np.ones((4, 4, 3), np.uint8))
    with pytest.raises(ValueError, match="NaN"):
        jaxnorm.Texture(np.full((2, 2, 3), np.nan))
    with pytest.raises(ValueError, match="filter"):
        jaxnorm.Texture(np.ones((2, 2, 3)), "linear")
    with pytest.raises(ValueError, match="boundary"):
        jaxnorm.Texture(np.ones((2, 2, 3)), jaxnorm.Bilinear(), "repeat")
    trilinear = jaxnorm.Texture(np.ones((2, 2, 3)), jaxnorm.Trilinear())
    with pytest.raises(ValueError, match="needs `uv_derivatives`"):
        jaxnorm.sample_texture(trilinear, jnp.zeros((2, 5)))
    with pytest.raises(ValueError, match=r"`uv_derivatives` must have shape"):
        jaxnorm.sample_texture(trilinear, jnp.zeros((2, 5)), jnp.zeros((2, 5)))
    with pytest.raises(ValueError, match=r"`uv` must have shape \(2, \*batch\)"):
        jaxnorm.sample_texture(trilinear, jnp.zeros((5, 2)))


# --- OpenGL ----------------------------------------------------------------------------------


def _spot_scene():
    spot = trimesh.load(SPOT, process=False)
    vertices = np.asarray(spot.vertices, np.float32)
    mesh = jaxnorm.Mesh(vertices, spot.faces, uvs=np.asarray(spot.visual.uv, np.float32))
    camera = jaxnorm.Camera([2.2, 0.8, 1.6], [0, 0, 0.3], [0, 1, 0], width=48, height=40,
                            fov_y=40.0)
    return mesh, camera


@pytest.mark.parametrize("boundary", list(BOUNDARIES))
@pytest.mark.parametrize("filter_name", list(FILTERS))
def test_sampling_matches_opengl_per_pixel_on_a_textured_mesh(filter_name, boundary):
    """OpenGL's `textureGrad` given each pixel's texture coordinates and derivatives (ours,
    so that the comparison is of the sampling alone) on Spot, plus random points."""
    mesh, camera = _spot_scene()
    gbuffer = jaxnorm.rasterize(mesh, camera, jaxnorm.capacities(mesh, camera))
    uv = jaxnorm.interpolate_attributes(mesh.uvs, gbuffer, mesh.faces, derivatives=True)
    covered = np.asarray(gbuffer.coverage)
    assert covered.sum() > 300
    # Spot's texture coordinates, scaled to sample across the edges and several levels.
    pixels_uv = np.asarray(uv.value)[:, covered] * 1.7 - 0.2
    pixels_d = np.asarray(uv.derivatives)[:, :, covered] * 1.7
    extra_uv, extra_d = _points(200, seed=5)
    points_uv = np.concatenate([pixels_uv, extra_uv], 1).astype(np.float32)
    points_d = np.concatenate([pixels_d, extra_d], 2).astype(np.float32)
    texels = _texels(32, 64).astype(np.float32)
    texture = jaxnorm.Texture(texels, FILTERS[filter_name], BOUNDARIES[boundary])
    # llvmpipe's level of detail is a piecewise-linear log2 (allowed by the specification);
    # ours is exact: give ours derivatives rescaled to llvmpipe's level (see
    # `as_llvmpipe_derivatives`), so that the rest of the filter is compared exactly.
    ours_d = as_llvmpipe_derivatives(texels.shape[:2], points_d)
    ours = np.asarray(jaxnorm.sample_texture(texture, jnp.asarray(points_uv),
                                             jnp.asarray(ours_d)))
    gl = gl_sample_grad(texels, filter_name, boundary == "wrap", points_uv, points_d)
    difference = np.abs(ours - gl).max(axis=0)
    if filter_name == "nearest":
        # A coordinate within rounding of a texel edge may pick either texel.
        assert np.mean(difference < 1e-6) > 0.99
    else:
        # float32 coordinates up to 2.5 carry 2.4e-7 of rounding, 1.5e-5 of a texel at 64
        # texels: blends of texels in [0, 1] agree to about that.
        assert difference.max() < 3e-5, difference.max()


@pytest.mark.parametrize("filter_name", ["bilinear", "trilinear"])
def test_textured_mesh_matches_opengl(filter_name):
    """The whole path, rasterize -> interpolate -> sample, against OpenGL texturing the same
    mesh with its own (screen-space difference) derivatives. For trilinear the view is an
    orthographic, screen-aligned quad, where the texture coordinates are affine and OpenGL's
    differences equal the analytic derivatives; bilinear uses none, and is compared on Spot."""
    texels = _texels(32, 32).astype(np.float32)
    if filter_name == "bilinear":
        mesh, camera = _spot_scene()
    else:
        vertices = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
        uvs = np.array([[0, 0], [2.5, 0], [2.5, 2.5], [0, 2.5]], np.float32) - 0.1
        mesh = jaxnorm.Mesh(vertices, np.array([[0, 1, 2], [0, 2, 3]]), uvs=uvs)
        camera = jaxnorm.Camera([0, 0, 2], [0, 0, 0], [0, 1, 0], width=24, height=24,
                                ortho_scale=1.0)
    gbuffer = jaxnorm.rasterize(mesh, camera, jaxnorm.capacities(mesh, camera))
    uv = jaxnorm.interpolate_attributes(mesh.uvs, gbuffer, mesh.faces, derivatives=True)
    texture = jaxnorm.Texture(texels, FILTERS[filter_name])
    # llvmpipe's approximate level of detail (see the test above): exact at the powers of
    # two, so the quad is sampled at an intermediate level.
    derivatives = as_llvmpipe_derivatives(
        texels.shape[:2], np.asarray(uv.derivatives).reshape(2, 2, -1)
    ).reshape(uv.derivatives.shape)
    ours = np.asarray(jaxnorm.sample_texture(texture, uv.value, jnp.asarray(derivatives)))
    ids = gl_render_mesh(camera, np.asarray(mesh.vertices), mesh.faces, mesh.uvs)[2]
    gl = gl_render_mesh(camera, np.asarray(mesh.vertices), mesh.faces, mesh.uvs, texels,
                        filter_name)
    same = (np.asarray(gbuffer.triangle) == ids) & (ids >= 0)
    assert same.sum() > 300
    difference = np.abs(ours - gl)[:, same].max(axis=0)
    assert difference.max() < 3e-5, difference.max()  # float32 rounding (see above)


def test_new_texels_and_coordinates_do_not_recompile():
    @eqx.debug.assert_max_traces(max_traces=1)
    def sample(texels, uv, d):
        return jaxnorm.sample_texture(jaxnorm.Texture(texels, jaxnorm.Trilinear()), uv, d)

    sample = jax.jit(sample)
    uv, d = _points(20)
    for seed in range(3):
        sample(jnp.asarray(_texels(8, 8, seed=seed)), jnp.asarray(uv + seed), jnp.asarray(d))
