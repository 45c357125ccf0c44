"""The differentiable renderer as composable primitives (after nvdiffrast's `rasterize`,
`interpolate`, `antialias`), each a pure, jit-able function with a clear input and output
buffer, and `render`, their composition:

```python
gbuffer = rasterize(mesh, camera, capacities)            # z-buffer resolved first
normal = pixel_normals(gbuffer, jaxnorm.Dichotomy(jaxnorm.EQ9))  # the paper's method
colour = shade(normal, gbuffer.position, camera.eye, lights, material, Phong())
colour = jnp.where(gbuffer.coverage, colour, 0)
image = antialias(colour, gbuffer, mesh, camera)         # silhouette gradients
```

Textures follow nvdiffrast's `interpolate` + `texture`:

```python
uv = interpolate_attributes(mesh.uvs, gbuffer, mesh.faces, derivatives=True)
albedo = sample_texture(Texture(texels, Trilinear()), uv.value, uv.derivatives)
```

Buffers between stages are channels first, `(C, H, W)`; `render` returns `(H, W, 3)`. The
camera's matrices follow OpenGL (`look_at`, `perspective`, `orthographic`, `viewport`).
"""

from .._camera import look_at as look_at
from .._camera import orthographic as orthographic
from .._camera import perspective as perspective
from .._camera import viewport as viewport
from .._io import opposite_vertices as opposite_vertices
from .._xla_cpu import release_freed_memory as release_freed_memory
from .._xla_cpu import retain_freed_memory
from ._antialias import AbstractSilhouetteRule as AbstractSilhouetteRule
from ._antialias import CentreTriangle as CentreTriangle
from ._antialias import SilhouetteWalk as SilhouetteWalk
from ._antialias import antialias as antialias
from ._antialias import count_crossings as count_crossings
from ._appearance import SurfaceInputs as SurfaceInputs
from ._appearance import corner_colours as corner_colours
from ._appearance import surface_inputs as surface_inputs
from ._capacities import capacities as capacities
from ._interpolate_attributes import PixelAttributes as PixelAttributes
from ._interpolate_attributes import interpolate_attributes as interpolate_attributes
from ._normal_map import NormalMap as NormalMap
from ._normal_map import corner_tangents as corner_tangents
from ._normal_map import perturbed_normals as perturbed_normals
from ._pixel_colours import pixel_colours as pixel_colours
from ._pixel_normals import pixel_normals as pixel_normals
from ._rasterize import Capacities as Capacities
from ._rasterize import GBuffer as GBuffer
from ._rasterizers import AbstractRasterizer as AbstractRasterizer
from ._rasterizers import NativeRasterizer as NativeRasterizer
from ._rasterizers import ScanlineRasterizer as ScanlineRasterizer
from ._rasterizers import native_status as native_status
from ._rasterizers import rasterize as rasterize
from ._render import RenderResult as RenderResult
from ._render import render as render
from ._render import render_views as render_views
from ._render import views_mesh as views_mesh
from ._shade import AbstractShadingModel as AbstractShadingModel
from ._shade import BlinnPhong as BlinnPhong
from ._shade import Light as Light
from ._shade import Material as Material
from ._shade import Phong as Phong
from ._shade import shade as shade
from ._span_stats import SpanStatistics as SpanStatistics
from ._span_stats import span_statistics as span_statistics
from ._texture import AbstractBoundary as AbstractBoundary
from ._texture import AbstractFilter as AbstractFilter
from ._texture import Bilinear as Bilinear
from ._texture import Clamp as Clamp
from ._texture import Nearest as Nearest
from ._texture import Texture as Texture
from ._texture import Trilinear as Trilinear
from ._texture import Wrap as Wrap
from ._texture import sample_texture as sample_texture

# Before the first program runs (and before XLA starts its threads): XLA's CPU runtime
# allocates each execution's temporaries afresh, which glibc would otherwise map, and
# page-fault through, every time.
retain_freed_memory()

# One home per name: the primitives, their buffers and `render` (`rasterize`, `GBuffer`,
# `pixel_normals`, `shade`, `antialias`, the shading models, `Capacities`, ...) are exported at
# the top level, `jaxnorm`, and `SpanStatistics` by `jaxnorm.paper`; importing them from here
# keeps working. This module's own exports are the camera matrices, the silhouette rules of
# `antialias` and the secondary types.
__all__ = [
    "look_at",
    "orthographic",
    "perspective",
    "viewport",
    "opposite_vertices",
    "AbstractSilhouetteRule",
    "CentreTriangle",
    "SilhouetteWalk",
    "AbstractRasterizer",
    "NativeRasterizer",
    "ScanlineRasterizer",
    "native_status",
    "count_crossings",
    "pixel_colours",
    "RenderResult",
    "views_mesh",
    "AbstractShadingModel",
    "PixelAttributes",
    "AbstractFilter",
    "AbstractBoundary",
    "corner_tangents",
    "perturbed_normals",
    "surface_inputs",
    "SurfaceInputs",
    "corner_colours",
    "retain_freed_memory",
    "release_freed_memory",
]
