"""The native silhouette walk (`SilhouetteWalk`'s discrete half in C++) against the pure-JAX
walk: the same blending pairs, slot for slot, on scenes with outlines over the background,
outlines over the same mesh (T-junctions), open boundaries and near-plane crossings."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import trimesh

import jaxnorm
from jaxnorm.renderer import NativeRasterizer, ScanlineRasterizer
from jaxnorm.renderer._antialias import (
    GAP,
    PART,
    SilhouetteWalk,
    pair_slots,
    silhouette_pairs,
)
from jaxnorm.renderer._buckets import padded_mesh
from jaxnorm.renderer._rasterizers import resolve_visibility
from jaxnorm.testing import parallax_slit, spiked_sphere

pytestmark = pytest.mark.skipif(
    not jaxnorm.renderer.native_status()[0],
    reason=f"native rasterizer unavailable: {jaxnorm.renderer.native_status()[1]}",
)

FIELDS = ("pair", "edge", "inner_high", "kind", "usable")
SLOT_FIELDS = ("inner", "outer", "start", "end", "line", "rows", "inner_index")


def two_spheres():
    near = trimesh.creation.icosphere(subdivisions=3, radius=0.5)
    far = trimesh.creation.icosphere(subdivisions=3, radius=0.8)
    near.apply_translation([0.45, 0.2, 0.6])
    return jaxnorm.Mesh.from_trimesh(trimesh.util.concatenate([far, near]))


def open_plate():
    # Two quads of an open sheet, tilted: boundary edges are silhouettes wherever seen.
    plane = trimesh.creation.box(extents=[1.6, 1.2, 0.4])
    plane.update_faces(plane.face_normals[:, 2] > 0.5)  # the top face only: an open shell
    plane.remove_unreferenced_vertices()
    plane.apply_transform(trimesh.transformations.rotation_matrix(0.5, [1, 0.3, 0]))
    return jaxnorm.Mesh.from_trimesh(plane, "face")


SCENES = {
    "icosphere": (lambda: jaxnorm.load_mesh("icosphere:3"), (0.3, 0.4, 2.6), 64),
    "torus": (lambda: jaxnorm.load_mesh("torus:24"), (0.5, 2.0, 2.5), 72),
    "two spheres": (two_spheres, (0.2, 0.1, 3.0), 80),
    "open plate": (open_plate, (0.0, 0.0, 2.5), 56),
    # The camera near the sphere, its near plane cutting into it: faces cross the plane.
    "near crossing": (lambda: jaxnorm.load_mesh("icosphere:3"), (0.0, 0.3, 1.15), 48),
    # Parts narrower than a pixel (cones tapering to a point) and a sub-pixel gap.
    "spiked sphere": (lambda: spiked_sphere(64)[0], (0.0, 0.0, 3.0), 64),
    "slit": (lambda: parallax_slit(96)[0], (-0.03, 0.0, 3.0), 96),
}


def pairs_of(mesh, camera, dtype, native):
    padded = padded_mesh(mesh)
    caps = jaxnorm.capacities(mesh, camera)
    visibility = resolve_visibility(padded, camera, caps, "none", ScanlineRasterizer())
    walk = eqx.filter_jit(silhouette_pairs)
    pairs = walk(
        visibility.triangle, visibility.depth.astype(dtype), padded,
        visibility.clip.astype(dtype), 4 * camera.width * camera.height, SilhouetteWalk(),
        native,
    )
    return pairs, pair_slots(pairs, padded, camera.width)


@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
@pytest.mark.parametrize("scene", SCENES)
def test_the_native_walk_finds_the_pure_jax_walk_s_pairs(scene, dtype):
    make, eye, size = SCENES[scene]
    mesh = make()
    near = {"near": 0.3, "fov_y": 90.0} if scene == "near crossing" else {"fov_y": 50.0}
    target = [0.8, 0, 0] if scene == "near crossing" else [0, 0, 0]  # the sphere's side
    camera = jaxnorm.Camera(eye, target, [0, 1, 0], width=size, height=size, **near)
    if scene == "near crossing":  # the premise
        assert int(jaxnorm.render(mesh, camera, jaxnorm.Light([2, 2, 3])).num_crossing) > 10
    reference, reference_slots = pairs_of(mesh, camera, dtype, False)
    native, slots = pairs_of(mesh, camera, dtype, True)
    n = int(reference.num_blends)
    assert n > 20, n
    assert int(native.num_blends) == n
    assert int(native.count) == int(reference.count)
    for field in FIELDS:
        np.testing.assert_array_equal(
            np.asarray(getattr(native, field))[:n], np.asarray(getattr(reference, field))[:n],
            err_msg=field,
        )
    for field in SLOT_FIELDS:
        np.testing.assert_array_equal(
            np.asarray(getattr(slots, field))[:n],
            np.asarray(getattr(reference_slots, field))[:n], err_msg=field,
        )
    assert np.all(np.asarray(native.usable)[:n]) and not np.any(np.asarray(native.usable)[n:])
    # The slots are in pair order (the order in which the blends are added), at most two a
    # pair (its outline, then the other side of a part or gap: both of one kind), and each
    # pair's pixels are neighbours along its axis.
    pair = np.asarray(native.pair)[:n]
    assert np.all(np.diff(pair) >= 0)
    assert not np.any(pair[2:] == pair[:-2])
    repeated = np.flatnonzero(pair[1:] == pair[:-1])
    kind = np.asarray(native.kind)[:n]
    np.testing.assert_array_equal(kind[repeated], kind[repeated + 1])
    assert np.all(kind[repeated] > 0)
    # The premises: sub-pixel parts on the cones, a sub-pixel gap in the slit.
    if scene == "spiked sphere":
        assert np.any(kind == PART)
    if scene == "slit":
        assert np.any(kind == GAP)
    inner, outer = np.asarray(slots.inner)[:n], np.asarray(slots.outer)[:n]
    step = np.where(np.asarray(slots.rows)[:n], 1, camera.width)
    np.testing.assert_array_equal(np.abs(inner - outer), step)
    np.testing.assert_array_equal(2 * np.minimum(inner, outer) + np.asarray(slots.rows)[:n],
                                  pair)


def test_antialiased_images_and_gradients_are_equal_on_both_rasterizers():
    mesh = two_spheres()
    camera = jaxnorm.Camera([0.2, 0.1, 3.0], [0, 0, 0], width=64, height=64, fov_y=50.0)
    light = jaxnorm.Light([2.0, 2.0, 3.0])

    caps = jaxnorm.capacities(mesh, camera)

    def loss(vertices, rasterizer):
        moved = mesh.with_vertices(vertices)
        return jaxnorm.render(moved, camera, light, capacities=caps,
                              rasterizer=rasterizer).image.sum()

    images = [
        np.asarray(jaxnorm.render(mesh, camera, light, capacities=caps, rasterizer=r).image)
        for r in (NativeRasterizer(), ScanlineRasterizer())
    ]
    np.testing.assert_array_equal(images[0], images[1])
    grads = [np.asarray(jax.grad(loss)(mesh.vertices, r))
             for r in (NativeRasterizer(), ScanlineRasterizer())]
    np.testing.assert_array_equal(grads[0], grads[1])
    assert np.abs(grads[0]).max() > 0


def test_the_native_walk_works_under_vmap_and_needs_no_capacity():
    mesh = jaxnorm.load_mesh("icosphere:2")
    cams = [jaxnorm.Camera([3 * np.sin(a), 0.4, 3 * np.cos(a)], [0.0, 0, 0], width=40,
                           height=40) for a in (0.0, 1.0, 2.0)]
    stacked = jax.tree.map(lambda *v: jnp.stack(v), *cams)
    light = jaxnorm.Light([2.0, 2.0, 3.0])
    batched = jax.vmap(lambda c: jaxnorm.render(mesh, c, light).image)(stacked)
    for k, cam in enumerate(cams):
        one = jaxnorm.render(mesh, cam, light, rasterizer=ScanlineRasterizer()).image
        np.testing.assert_allclose(np.asarray(batched[k]), np.asarray(one), atol=1e-6)
