"""What the span methods actually get: the lengths of a rendered scene's spans and the angles
between their end normals (the data behind the paper's "average triangle").

The paper's speed claims for quadratic (2.8x) and spherical-angular (1.7x) interpolation are
stated "per average triangle" without defining one. `span_statistics` measures it from a real
scene: the same triangle setup and span enumeration `jaxnorm.render` uses, stopped before the
fragments, so the numbers describe exactly the spans the renderer would fill.
"""

import dataclasses

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._camera import Camera
from .._io import Mesh
from .._memory import check_memory, render_memory
from .._numerics import cross, dot, norm, normalize_exact
from . import _raster
from ._buckets import span_bucket
from ._rasterize import NORMAL, check_scene, exact_span_count, float_dtype, setup


@dataclasses.dataclass(frozen=True)
class SpanStatistics:
    """Spans of one rendered view (numpy, one entry per span covering at least one pixel).

    - `length`: `(S,)` int, covered pixels of each span (fragments before the depth test).
    - `psi_degrees`: `(S,)` float, angle between the span's two exactly normalized end normals.
    - `face`: `(S,)` int, the mesh face each span belongs to.
    - `num_fragments`: total covered pixels, `length.sum()`.

    `summary()` gives the means and quantiles; weight by `length` for per-pixel averages.
    """

    length: np.ndarray
    psi_degrees: np.ndarray
    face: np.ndarray
    num_fragments: int

    def summary(self) -> dict[str, float]:
        """Span-weighted and pixel-weighted means and quantiles of length and angle."""
        if self.length.size == 0:
            return {"spans": 0, "fragments": 0}
        w = self.length / self.length.sum()
        q = (0.1, 0.5, 0.9, 0.99)
        out = {
            "spans": int(self.length.size),
            "fragments": int(self.num_fragments),
            "mean_length": float(self.length.mean()),
            "pixel_weighted_mean_length": float(np.sum(w * self.length)),
            "mean_psi_degrees": float(self.psi_degrees.mean()),
            "pixel_weighted_mean_psi_degrees": float(np.sum(w * self.psi_degrees)),
            "max_length": int(self.length.max()),
            "max_psi_degrees": float(self.psi_degrees.max()),
        }
        for p in q:
            out[f"length_q{int(p * 100)}"] = float(np.quantile(self.length, p))
            out[f"psi_degrees_q{int(p * 100)}"] = float(np.quantile(self.psi_degrees, p))
        return out


@eqx.filter_jit
def _spans(mesh: Mesh, camera: Camera, cull: str, span_capacity: int):
    prims, face, _, _ = setup(mesh, camera, cull, float_dtype(mesh, camera))
    spans, total = _raster.make_spans(prims, span_capacity, camera.width)
    na = normalize_exact(spans.left[NORMAL])
    nb = normalize_exact(spans.right[NORMAL])
    psi = jnp.degrees(jnp.arctan2(norm(cross(na, nb)), dot(na, nb)))
    keep = spans.valid & (spans.num_columns > 0)
    return spans.num_columns, psi, face[spans.primitive], keep, total


def span_statistics(mesh: Mesh, camera: Camera, *, cull: str = "none") -> SpanStatistics:
    """Span lengths and end-normal angles of `mesh` rendered by `camera`.

    **Arguments:**

    - `mesh`: a `jaxnorm.Mesh` (for example `jaxnorm.load_mesh("icosphere:4")`).
    - `camera`: a `jaxnorm.Camera`; its `width` and `height` set the pixel grid.
    - `cull`: as in `jaxnorm.render`.

    **Returns:**

    A `SpanStatistics` of every span that covers at least one pixel, before the depth test
    (hidden spans count: the renderer fills them too).

    **Example:**

    ```python
    mesh = jaxnorm.load_mesh("icosphere:3")
    camera = jaxnorm.Camera([0, 0, 3], [0, 0, 0], width=256, height=256)
    jaxnorm.span_statistics(mesh, camera).summary()["pixel_weighted_mean_length"]
    ```
    """
    check_scene(mesh, camera, concrete="span_statistics")
    if mesh.num_faces == 0:
        empty = np.zeros(0)
        return SpanStatistics(empty.astype(int), empty, empty.astype(int), 0)
    # Only the span count is needed (the capacity `jaxnorm.capacities` would give the spans):
    # no fragment or antialiasing pre-pass.
    num_spans = exact_span_count(mesh, camera, cull)
    span_capacity = span_bucket(num_spans)
    check_memory(
        f"The span statistics of a {camera.width}x{camera.height} view of {mesh.num_faces} "
        f"faces ({num_spans} spans)",
        render_memory(camera.width, camera.height, mesh.num_faces, span_capacity),
        "lower the image size or use a coarser mesh",
    )
    length, psi, face, keep, total = _spans(mesh, camera, cull, span_capacity)
    if int(total) > span_capacity:  # counted by the same setup: a bug if hit
        raise ValueError(f"Span capacity {span_capacity} is below the {int(total)} spans needed.")
    keep = np.asarray(keep)
    length = np.asarray(length)[keep]
    return SpanStatistics(
        length=length,
        psi_degrees=np.asarray(psi, dtype=np.float64)[keep],
        face=np.asarray(face)[keep],
        num_fragments=int(length.sum()),
    )
