"""`jaxnorm.capacities`: the static work-list sizes a scene needs, by an eager pre-pass."""

import jax

from .._camera import Camera
from .._io import Mesh
from .._memory import check_memory, render_memory
from ._antialias import count_crossings
from ._buckets import crossing_bucket, fragment_bucket, padded_mesh, round_up, span_bucket
from ._rasterize import Capacities, check_scene, exact_counts

# Silhouette crossings get twice the count (they are cheap each): silhouettes that move
# during an optimisation change their crossing count more than their fragment count.
PAIR_HEADROOM = 2


def capacities(mesh: Mesh, camera: Camera, *, cull: str = "none") -> Capacities:
    """Capacities large enough for `mesh` seen by `camera` (a cheap eager pre-pass).

    **Arguments:**

    - `mesh`, `camera`: concrete (not traced). A batched camera (leaves with a leading batch
      axis, as for `jax.vmap`) gives capacities covering every view.
    - `cull`: as in `render`.

    **Returns:**

    `Capacities`, rounded up to coarse buckets (powers of two for spans, of four for the
    others) so that scenes of similar sizes reuse the compilation, with `near_clipping` on
    only if some triangle crosses the near plane.
    `antialias_pairs` is twice the crossings of silhouette edges with pixel centre lines
    that antialiasing examines in this view (an optimisation that moves the silhouettes
    keeps working), or `None` when the mesh has no edge topology.

    **Errors:** a `ValueError` with the estimate when the render these capacities describe
    would need more memory than the machine has available (an estimate from measured bytes
    per pixel, span and fragment).

    **Example:**

    ```python
    caps = jaxnorm.capacities(mesh, camera)
    image = jax.jit(lambda m: jaxnorm.render(m, camera, light, capacities=caps).image)(mesh)
    ```
    """
    check_scene(
        mesh, camera, concrete="capacities",
        advice=" and pass the result to render(..., capacities=...)",
    )
    # Inside an outer `jit` with a concrete (closed-over) mesh and camera, evaluate the
    # pre-pass now instead of staging it into the outer trace.
    with jax.ensure_compile_time_eval():
        # The counting programs, like the render's, see the mesh padded to its size bucket.
        num_faces, mesh = mesh.num_faces, padded_mesh(mesh)
        # The silhouette crossings (antialiasing's work list) in the same program.
        walk = count_crossings if mesh.opposite is not None else None
        spans, fragments, longest, crossing, crossings = exact_counts(mesh, camera, cull, walk)
        caps = Capacities(
            span_bucket(spans),
            fragment_bucket(fragments, camera.width * camera.height),
            round_up(longest, 8),
            crossing > 0,
        )
        check_memory(
            f"A {camera.width}x{camera.height} render of {num_faces} faces "
            f"({fragments} fragments)",
            render_memory(camera.width, camera.height, mesh.num_faces, caps.spans, caps.fragments),
            "lower the image size or use a coarser mesh",
        )
        if walk is not None and mesh.num_faces > 0:
            caps = caps._replace(antialias_pairs=crossing_bucket(PAIR_HEADROOM * crossings))
    return caps
