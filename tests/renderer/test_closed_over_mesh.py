"""A mesh a caller closes over inside `jit` (a loss that moves only the vertices, a
rasterization under a moving camera): its faces and normals are constants of the program,
and XLA would evaluate the work on them at compile time, element by element (seconds for
an 81920-face mesh). The renderer keeps that work for run time (`jaxnorm._xla_cpu.unfolded`);
these tests read the compiled program and check the numbers are unchanged."""

import re

import jax
import jax.numpy as jnp
import numpy as np

import jaxnorm
from jaxnorm.renderer._buckets import padded_mesh

MESH = jaxnorm.load_mesh("icosphere:2")
CAMERA = jaxnorm.Camera([0.0, 0.0, 3.0], [0.0, 0.0, 0.0], width=32, height=32)
LIGHT = jaxnorm.Light([2.0, 2.0, 3.0])


def large_constants(compiled) -> set[str]:
    """The shapes of the compiled program's constants with more than 64 elements."""
    shapes = set()
    for dtype, dims in re.findall(r"= (\w+)\[([\d,]+)\]\{[^}]*\} constant\(", compiled.as_text()):
        if np.prod([int(d) for d in dims.split(",")]) > 64:
            shapes.add(f"{dtype}[{dims}]")
    return shapes


def mesh_array_shapes(mesh) -> set[str]:
    """The shapes of the padded mesh's own arrays, as XLA writes them."""
    padded = padded_mesh(mesh)
    names = {np.dtype(np.int32): "s32", np.dtype(np.float32): "f32"}
    arrays = (padded.vertices, padded.faces, padded.normals, padded.opposite)
    return {f"{names[np.asarray(a).dtype]}[{','.join(map(str, a.shape))}]" for a in arrays}


def loss_of(mesh, vertices):
    return jaxnorm.render(mesh.with_vertices(vertices), CAMERA, LIGHT).image.mean()


def test_a_gradient_closing_over_the_mesh_folds_nothing_of_it():
    grad = jax.jit(jax.grad(lambda v: loss_of(MESH, v)))
    compiled = grad.lower(MESH.vertices).compile()
    # Only the mesh's own arrays are constants: nothing computed from them at compile time
    # (the normals' finiteness flags, their transposes, the faces' corner indices).
    assert large_constants(compiled) <= mesh_array_shapes(MESH)
    moved = jnp.asarray(MESH.vertices) * 1.01
    passed = jax.jit(jax.grad(loss_of, argnums=1))(MESH, moved)
    np.testing.assert_allclose(np.asarray(grad(moved)), np.asarray(passed), rtol=1e-5, atol=1e-9)


def test_a_rasterization_closing_over_the_mesh_folds_nothing_of_it():
    def depth(eye):
        camera = jaxnorm.Camera(eye, [0.0, 0.0, 0.0], width=32, height=32)
        return jaxnorm.rasterize(MESH, camera).depth

    def depth_of(mesh, eye):
        camera = jaxnorm.Camera(eye, [0.0, 0.0, 0.0], width=32, height=32)
        return jaxnorm.rasterize(mesh, camera).depth

    eye = jnp.asarray([0.1, 0.0, 3.0])
    compiled = jax.jit(depth).lower(eye).compile()
    assert large_constants(compiled) <= mesh_array_shapes(MESH)
    passed = np.asarray(jax.jit(depth_of)(MESH, eye))
    assert (passed < 1).sum() > 100  # the mesh covers pixels
    np.testing.assert_allclose(np.asarray(compiled(eye)), passed, rtol=1e-12)
