"""The renderer end to end: "linear" against the per-pixel numpy reference, every method
against "linear", method selection, capacities, bad input, vmap, sharding, meshes, CLI."""

import json
import os
import re
import subprocess
import sys
import textwrap

import equinox as eqx
import jax
import jax.extend
import jax.numpy as jnp
import numpy as np
import pytest
import render_reference as ref
import trimesh
from compiled_checks import compiles_recorded

import jaxnorm
import jaxnorm.paper

WIDTH = HEIGHT = 32
CAPS = jaxnorm.Capacities(spans=1024, fragments=4096, span_length=64)
needs_native = pytest.mark.skipif(
    not jaxnorm.renderer.native_status()[0],
    reason=f"native rasterizer unavailable: {jaxnorm.renderer.native_status()[1]}",
)
LIGHTS = [((2.0, 1.5, 4.0), (1.0, 0.9, 0.8), False), ((-1.0, 2.0, 0.5), (0.3, 0.3, 0.5), True)]
MATERIAL = (0.1, 0.7, 0.5, 12.0, (0.9, 0.6, 0.3))


def padded(mesh, faces=80, vertices=42):
    """Append zero-area faces and unused vertices so the small scenes share compilations
    (the shapes of icosphere:1, which other test files render at this size too)."""
    extra, unused = faces - mesh.num_faces, vertices - mesh.vertices.shape[0]
    assert extra >= 0 and unused >= 0, "the test scene is larger than the padding"
    return jaxnorm.Mesh(
        np.concatenate([np.asarray(mesh.vertices, np.float64), np.zeros((unused, 3))]),
        np.concatenate([np.asarray(mesh.faces), np.zeros((extra, 3), int)]),
        np.concatenate([np.asarray(mesh.normals, np.float64), np.zeros((extra, 3, 3))]),
    )


def sphere(subdivisions=1, pad=True):
    mesh = trimesh.creation.icosphere(subdivisions=subdivisions)
    mesh = jaxnorm.Mesh(
        np.asarray(mesh.vertices), mesh.faces, np.asarray(mesh.vertex_normals)[mesh.faces]
    )
    return padded(mesh) if pad else mesh


def camera(eye=(0.4, 0.6, 3.2), **kwargs):
    kwargs = {"width": WIDTH, "height": HEIGHT, "fov_y": 40.0, **kwargs}
    eye = (1.5, 1.2, 2.0) if eye is None else eye
    return jaxnorm.Camera(eye, [0.0, 0.0, 0.0], [0.0, 1.0, 0.0], **kwargs)


def lights():
    return [jaxnorm.Light(p, c, directional=d) for p, c, d in LIGHTS]


def render(mesh, cam, method=jaxnorm.Linear(), **kwargs):
    """The aliased render (antialias=False), which the per-pixel reference reproduces."""
    kwargs.setdefault("capacities", CAPS)
    kwargs.setdefault("antialias", False)
    return jaxnorm.render(mesh, cam, lights(), jaxnorm.Material(*MATERIAL), method, **kwargs)


def reference(mesh, cam, model="phong"):
    return ref.render(
        np.asarray(mesh.vertices), np.asarray(mesh.faces), np.asarray(mesh.normals),
        np.asarray(cam.matrix()), cam.width, cam.height, np.asarray(cam.eye), LIGHTS, MATERIAL,
        model,
    )


@pytest.fixture(scope="module")
def smooth_sphere():
    return sphere(1)


@pytest.mark.parametrize(
    "model, shading", [("phong", jaxnorm.Phong()), ("blinn-phong", jaxnorm.BlinnPhong())]
)
def test_linear_matches_reference_pixel_for_pixel(smooth_sphere, model, shading):
    cam = camera()
    result = render(smooth_sphere, cam, shading=shading)
    expected = reference(smooth_sphere, cam, model)
    covered = expected["coverage"]
    assert covered.sum() > 200
    np.testing.assert_array_equal(np.asarray(result.coverage), covered)
    np.testing.assert_array_equal(np.asarray(result.triangle), expected["triangle"])
    # float64 on both sides; the two compute the same quantities in different orders.
    np.testing.assert_allclose(np.asarray(result.image), expected["image"], rtol=0, atol=1e-10)
    np.testing.assert_allclose(np.asarray(result.normal), expected["normal"], rtol=0, atol=1e-10)
    assert np.all(np.asarray(result.image)[~covered] == 0)


def test_linear_with_crease_split_normals_matches_reference():
    mesh = padded(jaxnorm.load_mesh("box", normals=30.0))
    cam = camera(eye=None)
    result = render(mesh, cam)
    expected = reference(mesh, cam)
    np.testing.assert_array_equal(np.asarray(result.coverage), expected["coverage"])
    np.testing.assert_allclose(np.asarray(result.image), expected["image"], atol=1e-10)
    # Three faces are visible with three distinct flat normals (the creases are kept).
    normals = np.round(np.asarray(result.normal)[np.asarray(result.coverage)], 6)
    assert len(np.unique(normals, axis=0)) == 3


def test_span_end_normalization_is_what_linear_means():
    # The classic scanline normalizes the span's end normals before interpolating along the
    # span; that differs (slightly) from normalizing the barycentric normal per pixel.
    mesh = sphere(0)  # 20 faces (padded): wide spans make the difference visible
    result = render(mesh, camera())
    covered = np.asarray(result.coverage)
    per_pixel = []
    expected = reference(mesh, camera())
    np.testing.assert_allclose(np.asarray(result.normal), expected["normal"], atol=1e-10)
    # on the host: the loop indexes plain numpy arrays (a jax array would dispatch per pixel)
    triangle = np.asarray(result.triangle)
    vertices, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    corner_normals, matrix = np.asarray(mesh.normals), np.asarray(camera().matrix())
    for i, j in zip(*np.nonzero(covered)):
        f = int(triangle[i, j])
        assert f < 20
        # barycentric normal of the pixel, normalized once
        corners = vertices[faces[f]]
        clip = np.concatenate([corners, np.ones((3, 1))], 1) @ matrix.T
        xy = np.stack([(clip[:, 0] / clip[:, 3] + 1) * 16, (1 - clip[:, 1] / clip[:, 3]) * 16], 1)
        m = np.array([[xy[0, 0], xy[1, 0], xy[2, 0]], [xy[0, 1], xy[1, 1], xy[2, 1]], [1, 1, 1]])
        weights = np.linalg.solve(m, [j + 0.5, i + 0.5, 1])
        n = weights @ corner_normals[f]
        per_pixel.append(n / np.linalg.norm(n))
    difference = np.linalg.norm(np.asarray(result.normal)[covered] - np.array(per_pixel), axis=1)
    # Measured: up to 0.039 (2.2 degrees) on this 20-face sphere, whose spans are ~60 degrees.
    assert 1e-6 < difference.max() < 0.1


@pytest.fixture(scope="module")
def sphere_64():
    mesh = sphere(3, pad=False)
    cam = jaxnorm.Camera([0.0, 0.0, 3.0], [0.0, 0.0, 0.0], width=64, height=64, fov_y=45.0)
    # Precomputed, with room (jaxnorm.capacities gives (4096, 5120, 8, False, 256) here; the
    # automatic ones are tested below): a render that needed more would raise.
    caps = jaxnorm.Capacities(spans=5120, fragments=6144, span_length=16, near_clipping=False,
                              antialias_pairs=512)
    light = jaxnorm.Light([2.0, 2.0, 3.0])
    baseline = jaxnorm.render(
        mesh, cam, light, jaxnorm.Material(), jaxnorm.Linear(), capacities=caps
    )
    return mesh, cam, caps, light, baseline


# Every variant of the paper, by its canonical label.
SPECS = [m.label for m in jaxnorm.paper.INTERPOLATORS]
method_of = jaxnorm.paper.variant


@pytest.fixture(scope="module")
def every_method_run(sphere_64):
    """`triangle_method -> render` of the sphere with every method in one tuple (compiled
    once, for `every_method` and the mixed choice of `test_method_tuple_with_triangle_choice`)."""
    mesh, cam, caps, light, _ = sphere_64
    methods = tuple(method_of(spec) for spec in SPECS)
    return eqx.filter_jit(
        lambda choice: jaxnorm.render(mesh, cam, light, jaxnorm.Material(), methods,
                                      capacities=caps, triangle_method=choice)
    )


@pytest.fixture(scope="module")
def every_method(sphere_64, every_method_run):
    """Each method's render of the sphere, from one compilation: all methods in a tuple and
    `triangle_method` (a traced array) choosing one for every triangle."""
    mesh = sphere_64[0]
    return {spec: every_method_run(jnp.full(mesh.num_faces, k, jnp.int32))
            for k, spec in enumerate(SPECS)}


@pytest.mark.parametrize("spec", SPECS)
def test_each_method_is_close_to_linear_on_a_smooth_sphere(sphere_64, every_method, spec):
    mesh, cam, caps, light, baseline = sphere_64
    result = every_method[spec]
    covered = np.asarray(baseline.coverage)
    np.testing.assert_array_equal(np.asarray(result.coverage), covered)
    a, b = np.asarray(result.normal)[covered], np.asarray(baseline.normal)[covered]
    angle = np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.sum(a * b, 1)))
    mse = np.mean((np.asarray(result.image) - np.asarray(baseline.image)) ** 2)
    psnr = np.inf if mse == 0 else 10 * np.log10(1 / mse)
    # Thresholds from the methods' accuracy on this sphere (1280 faces, spans of at most
    # ~10 degrees, float64): the exact methods (SLERP, spherical, exact-denominator dichotomy
    # and quadratic, the recurrence) differ from normalized lerp only by where along the arc
    # they put a pixel, at most ~psi^3/100 ~ 1e-4 rad here (measured: < 0.01 degree, PSNR
    # > 100 dB); 0.05 degree and 80 dB leave room. The printed polynomial denominators
    # (eqs. 8-9) leave length errors up to ~1 % (measured PSNR 40-75 dB on this scene), so
    # they get 30 dB, and their directions stay within 0.05 degree.
    assert angle.max() < 0.05, (spec, angle.max())
    assert psnr > (80 if method_of(spec).z_domain is None else 30), (spec, psnr)


def test_method_tuple_with_triangle_choice(sphere_64, every_method_run):
    mesh, cam, caps, light, baseline = sphere_64
    choice = np.arange(mesh.num_faces) % 2
    pair = (jaxnorm.Linear(), jaxnorm.Dichotomy())
    # The tuple of every method (one compilation with `every_method`), choosing linear or
    # dichotomy per triangle.
    index = np.array([SPECS.index(m.label) for m in pair])
    mixed = every_method_run(jnp.asarray(index[choice], jnp.int32))
    other = jaxnorm.render(mesh, cam, light, jaxnorm.Material(), pair[1], capacities=caps)
    triangle = np.asarray(baseline.triangle)
    use_linear = (triangle >= 0) & (choice[np.maximum(triangle, 0)] == 0)
    use_other = (triangle >= 0) & (choice[np.maximum(triangle, 0)] == 1)
    assert use_linear.any() and use_other.any()
    # Equal to the single-method renders up to the last bits: the tuple is another program,
    # which XLA may round differently (its cheap compile options do, by up to 1.4e-15); the two
    # methods themselves differ by far more on these pixels, so the choice is what is checked.
    mixed_normal, linear_normal = np.asarray(mixed.normal), np.asarray(baseline.normal)
    other_normal = np.asarray(other.normal)
    assert np.abs(other_normal - linear_normal)[use_other].max() > 1e-9
    np.testing.assert_allclose(
        mixed_normal[use_linear], linear_normal[use_linear], rtol=0, atol=1e-13
    )
    np.testing.assert_allclose(mixed_normal[use_other], other_normal[use_other], rtol=0, atol=1e-13)
    with pytest.raises(ValueError, match="triangle_method"):
        jaxnorm.render(mesh, cam, light, None, (jaxnorm.Linear(), jaxnorm.Slerp()),
                       capacities=caps)
    with pytest.raises(ValueError, match=r"\[0, 2\)"):
        jaxnorm.render(mesh, cam, light, None, (jaxnorm.Linear(), jaxnorm.Slerp()),
                       capacities=caps, triangle_method=np.full(mesh.num_faces, 2))
    with pytest.raises(ValueError, match="interpolator object"):
        jaxnorm.render(mesh, cam, light, None, "slerp", capacities=caps)


def test_fallback_outside_the_polynomial_domain():
    # icosphere:0 has spans up to ~63 degrees, beyond the eq. 9 domain (psi <= 45 degrees).
    mesh = sphere(0)
    cam = camera()
    method = jaxnorm.Dichotomy(jaxnorm.EQ9)
    plain = render(mesh, cam, method)
    guarded = render(mesh, cam, method, fallback=jaxnorm.Linear())
    linear = render(mesh, cam, jaxnorm.Linear())
    covered = np.asarray(linear.coverage)
    n_linear, n_guarded = np.asarray(linear.normal), np.asarray(guarded.normal)
    same_as_linear = np.all(n_guarded == n_linear, axis=-1) & covered
    assert same_as_linear.any() and (~same_as_linear & covered).any()
    assert not np.array_equal(np.asarray(plain.normal), n_guarded)


def test_capacity_overflow_raises_with_the_needed_counts(smooth_sphere):
    # The pure-JAX rasterizer's work lists: too small capacities are an error.
    cam = camera()
    tiny = jaxnorm.Capacities(10, 10, 1)
    scanline = jaxnorm.renderer.ScanlineRasterizer()
    with pytest.raises(ValueError, match=r"needs \d+ spans, \d+ fragments") as error:
        render(smooth_sphere, cam, capacities=tiny, rasterizer=scanline)
    # The message gives the exact counts (recounted even though the spans overflowed first).
    spans, fragments = (int(v) for v in re.findall(r"needs (\d+) spans, (\d+)", str(error))[0])
    full = render(smooth_sphere, cam, rasterizer=scanline)
    assert (spans, fragments) == (int(full.num_spans), int(full.num_fragments))
    # Traced: the same check as a runtime error.
    traced = eqx.filter_jit(
        lambda c: render(smooth_sphere, c, capacities=tiny, rasterizer=scanline).image
    )
    with pytest.raises(Exception, match="capacities"):
        traced(cam)


@needs_native
def test_the_native_rasterizer_has_no_work_lists_to_overflow(smooth_sphere):
    # Its outputs are per pixel: capacities' spans and fragments are not used, so the same
    # tiny capacities give the full image, equal to the pure-JAX one with enough room, and
    # the counts the scene needed come back just the same.
    cam = camera()
    tiny = jaxnorm.Capacities(10, 10, 1)  # near clipping on, as CAPS has it
    native = render(smooth_sphere, cam, capacities=tiny,
                    rasterizer=jaxnorm.renderer.NativeRasterizer())
    full = render(smooth_sphere, cam, rasterizer=jaxnorm.renderer.ScanlineRasterizer())
    for field in ("image", "triangle", "depth", "normal", "num_spans", "num_fragments",
                  "longest_span", "num_antialias_pairs"):
        np.testing.assert_array_equal(np.asarray(getattr(native, field)),
                                      np.asarray(getattr(full, field)), err_msg=field)
    assert int(full.num_fragments) > 10


def test_automatic_capacities_are_enough_and_not_much_more(smooth_sphere):
    cam = camera()
    result = jaxnorm.render(smooth_sphere, cam, lights())
    caps = jaxnorm.capacities(smooth_sphere, cam)
    # Coarse buckets (powers of four, shared by similar scenes): below 4x the need, or the
    # smallest bucket (1.5x the pixel count over a power of four, at least 1024 fragments;
    # 4096 spans).
    fragments, spans = int(result.num_fragments), int(result.num_spans)
    assert fragments <= caps.fragments < 4 * max(fragments, 1024)
    assert caps.fragments in [3 * WIDTH * HEIGHT // 2 * 4**k for k in range(-2, 3)] + [1024]
    assert spans <= caps.spans < 4 * max(spans, 4096)


def test_capacities_of_other_views_reuse_the_counting_programs():
    # The pre-pass compiles per mesh shape and image size, not per view: an optimisation
    # that moves the camera or the mesh gets its capacities without compiling again.
    source = trimesh.creation.uv_sphere(count=[6, 9])
    mesh = jaxnorm.Mesh(source.vertices, source.faces)
    eyes = [(0.4, 0.6, 3.2), (2.5, 0.3, 1.5), (-0.2, -2.8, 1.0), (0.0, 0.0, 6.0)]
    light = lights()
    for k, eye in enumerate(eyes):
        # An image size no earlier test renders (meshes are padded to shared size buckets).
        cam = camera(eye, width=40, height=40)
        with compiles_recorded() as compiled:
            caps = jaxnorm.capacities(mesh, cam)
        assert (len(compiled) > 0) == (k == 0), (eye, compiled)
        result = jaxnorm.render(mesh, cam, light, capacities=caps)  # raises on an overflow
        assert 0 < int(result.num_antialias_pairs) <= caps.antialias_pairs


def test_meshes_of_one_size_bucket_share_the_programs():
    # Meshes are padded to coarse face and vertex counts and capacities are rounded up
    # coarsely: a mesh of another size in the same buckets renders without compiling the
    # render or its capacity pre-pass again.
    cam = camera(width=40, height=40)
    meshes = [sphere_of(count) for count in ([12, 14], [13, 14])]
    assert meshes[0].num_faces != meshes[1].num_faces
    caps = [jaxnorm.capacities(mesh, cam) for mesh in meshes]
    assert caps[0] == caps[1], caps  # the premise: the scenes fall in the same buckets
    render(meshes[0], cam, capacities=caps[0])
    with compiles_recorded() as compiled:
        jaxnorm.capacities(meshes[1], cam)
        result = render(meshes[1], cam, capacities=caps[1])
    names = ("_render", "_resolve", "_count", "count_crossings")
    assert not any(name in message for message in compiled for name in names), compiled
    # The padding changes nothing: the per-pixel reference of the mesh as it is.
    expected = reference(meshes[1], cam)
    assert expected["coverage"].sum() > 200
    np.testing.assert_array_equal(np.asarray(result.triangle), expected["triangle"])
    np.testing.assert_allclose(np.asarray(result.image), expected["image"], rtol=0, atol=1e-10)


def test_meshes_of_one_to_two_thousand_faces_compile_one_forward_program():
    # Coarse buckets (powers of four): meshes of 896, 1344 and 1904 faces (face, vertex, span
    # and fragment counts all different) share one forward program and one counting program.
    # On a ladder of four steps per octave they compiled one each: 10 meshes of 1k-100k faces
    # took 10 forward programs, where the issue allows 4.
    cam = camera(width=36, height=36)  # an image size no other test renders
    meshes = [sphere_of(count) for count in ([10, 28], [14, 28], [16, 34])]
    assert [mesh.num_faces for mesh in meshes] == [896, 1344, 1904]
    scanline = jaxnorm.renderer.ScanlineRasterizer()
    with compiles_recorded() as compiled:
        for mesh in meshes:
            jaxnorm.render(mesh, cam, lights(), antialias=False, rasterizer=scanline)
    for name in ("_render", "_resolve", "_count"):
        assert sum(name in message for message in compiled) == 1, (name, compiled)
    if jaxnorm.renderer.native_status()[0]:
        # The native rasterizer needs no counting program at all.
        cam = camera(width=38, height=38)
        with compiles_recorded() as compiled:
            for mesh in meshes:
                jaxnorm.render(mesh, cam, lights(), antialias=False)
        for name, count in (("_render", 1), ("_resolve", 1), ("_count", 0)):
            assert sum(name in message for message in compiled) == count, (name, compiled)


def sphere_of(count):
    source = trimesh.creation.uv_sphere(count=count)
    return jaxnorm.Mesh(source.vertices, source.faces, source.vertex_normals[source.faces])


def test_a_gradient_reruns_the_forward_discrete_program(smooth_sphere):
    # The discrete work (the z-buffer's visibility, the silhouette pairs) is a program without
    # gradients: after a forward render, the first gradient compiles the continuous program
    # (linearized, transposed) and runs the forward's discrete program as it is. The public
    # stages keep the same split: rasterize's visibility and antialias's pairs.
    cam = camera(width=44, height=44)  # an image size no other test renders
    caps = jaxnorm.capacities(smooth_sphere, cam)
    light = lights()

    def loss(vertices):
        mesh = smooth_sphere.with_vertices(vertices)
        return jaxnorm.render(mesh, cam, light, capacities=caps).image.mean()

    def staged_loss(vertices):
        mesh = smooth_sphere.with_vertices(vertices)
        gbuffer = jaxnorm.rasterize(mesh, cam, caps)
        colour = jnp.broadcast_to(gbuffer.depth, (3, 44, 44))
        return jaxnorm.antialias(colour, gbuffer, mesh, cam, capacity=caps.antialias_pairs).mean()

    with compiles_recorded() as forward:
        loss(smooth_sphere.vertices)
        staged_loss(smooth_sphere.vertices)
    with compiles_recorded() as gradient:
        grad = jax.grad(loss)(smooth_sphere.vertices)
        staged = jax.grad(staged_loss)(smooth_sphere.vertices)
    for name in ("jit(_resolve)", "jit(_resolve_visibility)", "jit(silhouette_pairs)"):
        assert sum(name in message for message in forward) == 1, (name, forward)
        assert not any(name in message for message in gradient), (name, gradient)
    assert any("jit(_render)" in message for message in gradient), gradient
    # Silhouettes and shading both reach the vertices.
    assert np.all(np.isfinite(grad)) and np.abs(np.asarray(grad)).max() > 0
    assert np.all(np.isfinite(staged)) and np.abs(np.asarray(staged)).max() > 0


def test_render_programs_have_no_host_callbacks(smooth_sphere):
    # A host callback keeps a program out of JAX's persistent compilation cache: the render's
    # programs (forward and gradient) have none; a traced render checks its problem flags in
    # a small program of its own (`_checked`), which has the callback.
    cam = camera()
    caps = jaxnorm.capacities(smooth_sphere, cam)

    def loss(vertices):
        mesh = smooth_sphere.with_vertices(vertices)
        return jaxnorm.render(mesh, cam, lights(), capacities=caps).image.mean()

    found = {"render": 0, "checked": 0, "render callbacks": 0, "checked callbacks": 0}

    def callbacks(jaxpr) -> int:
        count = 0
        for eqn in jaxpr.eqns:
            count += "callback" in eqn.primitive.name
            for sub in jax.extend.core.jaxprs_in_params(eqn.params):
                count += callbacks(sub)
        return count

    def walk(jaxpr):
        for eqn in jaxpr.eqns:
            name = str(eqn.params.get("name", ""))
            for key in ("render", "checked"):
                if f"_{key}" in name:
                    found[key] += 1
                    found[f"{key} callbacks"] += sum(
                        callbacks(sub) for sub in jax.extend.core.jaxprs_in_params(eqn.params)
                    )
            for sub in jax.extend.core.jaxprs_in_params(eqn.params):
                walk(sub)

    walk(jax.make_jaxpr(jax.value_and_grad(loss))(smooth_sphere.vertices).jaxpr)
    assert found["render"] > 0 and found["checked"] > 0, found
    assert found["render callbacks"] == 0 and found["checked callbacks"] > 0, found


def test_bad_input():
    vertices = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    with pytest.raises(ValueError, match="finite"):
        jaxnorm.Mesh(np.where(np.eye(3) == 1, np.nan, vertices), [[0, 1, 2]])
    with pytest.raises(ValueError, match="finite"):
        jaxnorm.Mesh(np.where(np.eye(3) == 1, np.inf, vertices), [[0, 1, 2]])
    with pytest.raises(ValueError, match="range"):
        jaxnorm.Mesh(vertices, [[0, 1, 3]])
    with pytest.raises(ValueError, match="range"):
        jaxnorm.Mesh(vertices, [[0, -1, 2]])
    with pytest.raises(ValueError, match=r"\(F, 3\)"):
        jaxnorm.Mesh(vertices, [[0, 1, 2, 0]])
    with pytest.raises(ValueError, match=r"\(V, 3\)"):
        jaxnorm.Mesh(vertices[:, :2], [[0, 1, 2]])
    with pytest.raises(ValueError, match="normals"):
        jaxnorm.Mesh(vertices, [[0, 1, 2]], np.ones((2, 3)))
    with pytest.raises(ValueError, match="integer"):
        jaxnorm.Mesh(vertices, [[0.0, 1.0, 2.0]])
    mesh = jaxnorm.Mesh(vertices, [[0, 1, 2]])
    with pytest.raises(ValueError, match="interpolator object"):
        render(mesh, camera(), "nope")
    with pytest.raises(ValueError, match="cull"):
        render(mesh, camera(), cull="sideways")
    with pytest.raises(ValueError, match="BlinnPhong"):
        render(mesh, camera(), shading="blinn-phong")
    with pytest.raises(ValueError, match="Light"):
        jaxnorm.render(mesh, camera(), [], None)
    with pytest.raises(ValueError, match="shape"):
        jaxnorm.Light([1.0, 2.0])
    with pytest.raises(ValueError, match="neither"):
        jaxnorm.load_mesh("no-such-file.obj")


def test_traced_faces_out_of_range_raise():
    vertices = jnp.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    faces = jnp.array([[0, 1, 2]])

    @eqx.filter_jit
    def image(faces):
        return render(jaxnorm.Mesh(vertices, faces), camera()).image

    assert np.all(np.isfinite(np.asarray(image(faces))))
    with pytest.raises(Exception, match="out of range"):
        image(faces + 5)


def test_an_empty_mesh_is_refused_by_render_and_rasterizes_to_nothing():
    mesh = jaxnorm.Mesh(np.zeros((0, 3)), np.zeros((0, 3), int))
    with pytest.raises(ValueError, match="no faces: there is nothing to render"):
        jaxnorm.render(mesh, camera(), lights())
    gbuffer = jaxnorm.rasterize(mesh, camera())
    assert gbuffer.triangle.shape == (HEIGHT, WIDTH) and not np.asarray(gbuffer.coverage).any()
    assert np.all(np.asarray(gbuffer.depth) == 1)


def test_vmap_over_lights_materials_and_cameras(smooth_sphere):
    # Lights, materials and cameras batched together: one compilation for the batch and one
    # for the views one by one.
    positions = jnp.array([[2.0, 1.5, 4.0], [-2.0, 0.0, 3.0], [0.0, 3.0, 1.0]])
    kd = jnp.array([0.2, 0.9, 0.5])
    cams = [camera(), camera(eye=(-2.0, 1.0, 2.5)), camera(eye=(1.0, -0.5, 3.0))]
    stacked = jax.tree.map(lambda *v: jnp.stack(v), *cams)
    # The capacities of the batch cover every view (a traced render with CAPS would raise).
    caps = jaxnorm.capacities(smooth_sphere, stacked)
    for one in (jaxnorm.capacities(smooth_sphere, cam) for cam in cams):
        assert all(a >= b for a, b in zip(caps[:3], one[:3])), (caps, one)
    (_, colour, _), (direction, sky, _) = LIGHTS

    def view(p, kd, cam):
        scene_lights = [jaxnorm.Light(p, colour), jaxnorm.Light(direction, sky, directional=True)]
        m = jaxnorm.Material(0.1, kd, 0.3, 10.0, (1.0, 1.0, 1.0))
        return jaxnorm.render(smooth_sphere, cam, scene_lights, m, capacities=CAPS).image

    batched = jax.vmap(view)(positions, kd, stacked)
    for k in range(3):
        one = view(positions[k], kd[k], jax.tree.map(lambda v, k=k: v[k], stacked))
        np.testing.assert_allclose(np.asarray(batched[k]), np.asarray(one), atol=1e-12)
    assert not np.allclose(np.asarray(batched[0]), np.asarray(batched[1]))
    scanline = jaxnorm.renderer.ScanlineRasterizer()
    with pytest.raises(ValueError, match="traced"):
        jax.vmap(
            lambda c: jaxnorm.render(smooth_sphere, c, lights(), rasterizer=scanline).image
        )(stacked)
    if jaxnorm.renderer.native_status()[0]:
        # The native rasterizer needs no capacities under vmap: every view as rendered alone.
        free = jax.vmap(lambda c: jaxnorm.render(smooth_sphere, c, lights()).image)(stacked)
        for k, cam in enumerate(cams):
            one = jaxnorm.render(smooth_sphere, cam, lights()).image
            np.testing.assert_allclose(np.asarray(free[k]), np.asarray(one), atol=1e-12)


def test_views_sharded_over_four_host_devices():
    # float64: the per-view agreement is then checked at float64 rounding (in float32 the
    # batched and the single-view programs may round transcendental functions differently,
    # a few 1e-6 on these specular images under XLA's cheap compile options).
    script = textwrap.dedent(
        """
        import jax, jax.numpy as jnp, numpy as np, jaxnorm
        jax.config.update("jax_enable_x64", True)
        assert len(jax.devices()) == 4, jax.devices()
        mesh = jaxnorm.load_mesh("icosphere:1")
        cams = [jaxnorm.Camera([3 * np.sin(a), 0.5, 3 * np.cos(a)], [0.0, 0, 0], width=24,
                               height=24) for a in np.linspace(0, 3, 6)]
        stacked = jax.tree.map(lambda *v: jnp.stack(v), *cams)
        light = jaxnorm.Light([2.0, 2.0, 3.0])
        out = jaxnorm.render_views(mesh, stacked, light, method=jaxnorm.Slerp())
        assert out.image.shape == (6, 24, 24, 3) and out.image.dtype == jnp.float64
        assert len(out.image.sharding.device_set) == 4, out.image.sharding
        caps = jaxnorm.capacities(mesh, stacked)
        for k, cam in enumerate(cams):
            one = jaxnorm.render(mesh, cam, light, method=jaxnorm.Slerp(), capacities=caps)
            np.testing.assert_allclose(np.asarray(out.image[k]), np.asarray(one.image),
                                       rtol=0, atol=1e-12)
        print("ok")
        """
    )
    # The compile options of this run (tests/conftest.py), on four host devices.
    flags = os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=4"
    env = dict(os.environ, XLA_FLAGS=flags.strip(), JAX_PLATFORMS="cpu")
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0 and done.stdout.strip().endswith("ok"), done.stderr[-3000:]


def test_meshes_from_files_and_builtins(tmp_path):
    box = trimesh.creation.box()
    for suffix in ("obj", "ply", "stl"):
        path = tmp_path / f"box.{suffix}"
        box.export(path)
        mesh = jaxnorm.load_mesh(str(path), normals="face")
        assert mesh.num_faces == 12 and mesh.normals.shape == (12, 3, 3)
        area = np.abs(np.asarray(mesh.vertices)).max()
        assert np.isclose(area, 0.5)
    ico = jaxnorm.load_mesh("icosphere:2")
    assert ico.num_faces == 320
    # `icosphere:N` carries trimesh's vertex normals of icosphere(subdivisions=N).
    source = trimesh.creation.icosphere(subdivisions=2)
    np.testing.assert_allclose(
        np.asarray(ico.normals), source.vertex_normals[source.faces], atol=1e-6
    )
    for spec in ("torus:12", "capsule:8", "uv_sphere:8", "box"):
        assert jaxnorm.load_mesh(spec).num_faces > 0
    with pytest.raises(ValueError, match="neither an existing mesh file"):
        jaxnorm.load_mesh("teapot")
    with pytest.raises(ValueError, match="integer"):
        jaxnorm.load_mesh("icosphere:x")


def test_cli_render_npy_bench_and_compare(tmp_path, capsys):
    from jaxnorm._cli import main

    png, npy = tmp_path / "out.png", tmp_path / "out.npy"
    # 8x8, as in test_cli_render_bad_input: the same capacities and programs.
    common = ["render", "--builtin", "icosphere:1", "--width", "8", "--height", "8"]
    # dichotomy:eq9 is also on the comparison sheet below: one compilation for both renders.
    assert main(common + ["--method", "dichotomy:eq9", "-o", str(png), "--npy", str(npy),
                          "--bench", "1"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    timings = json.loads(lines[-1])
    assert set(timings) >= {"compile_s", "forward_ms_median", "grad_ms_median", "fragments",
                            "peak_rss_mb"}
    assert timings["fragments"] > 0
    image = np.load(npy)
    assert image.shape == (8, 8, 3) and image.max() > 0.2
    from PIL import Image

    with Image.open(png) as opened:
        assert opened.size == (8, 8)
    sheet = tmp_path / "sheet.png"
    assert main(common + ["--compare", "--methods", "linear,dichotomy:eq9",
                          "-o", str(sheet)]) == 0
    out = capsys.readouterr().out
    assert "dichotomy[eq9]" in out and "PSNR" in out and sheet.exists()
    assert main(["render", "--width", "8"]) == 2  # neither a file nor --builtin
    assert main(common + ["--method", "nope"]) == 2


def test_jit_with_closed_over_scene_computes_capacities(smooth_sphere):
    # With the mesh and camera closed over (concrete), render inside jit can still run its
    # capacity pre-pass; the result equals the eager render (the scene of
    # test_automatic_capacities_are_enough_and_not_much_more: one compilation for both).
    mesh, cam, light = smooth_sphere, camera(), lights()
    jitted = jax.jit(lambda: jaxnorm.render(mesh, cam, light).image)()
    eager = jaxnorm.render(mesh, cam, light).image
    assert np.asarray(eager).any()
    np.testing.assert_allclose(np.asarray(jitted), np.asarray(eager), rtol=1e-12, atol=1e-12)
