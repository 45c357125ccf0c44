"""jaxnorm: fast unit normals for Phong shading in JAX.

Implements every normal-computation and normalization/interpolation method of Voitko & Romanyuk,
"Analysis of methods of normalizing normal vectors for forming three-dimensional images", as
jit-compiled, vmap-able, differentiable JAX code, and a differentiable scanline Phong renderer in
which the method is pluggable.

The paper's reproduction (claims, worked example, accuracy tables, operation counts) lives in
`jaxnorm.paper`, which this package does not import.
"""

from importlib.metadata import version as _version

from ._camera import Camera as Camera
from ._io import Mesh as Mesh
from ._io import load_mesh as load_mesh
from ._materials import MeshMaterials as MeshMaterials
from ._materials import SurfaceMaterial as SurfaceMaterial
from ._materials import load_materials as load_materials
from ._methods.api import domain_violation as domain_violation
from ._methods.api import interpolate as interpolate
from ._methods.api import normalize as normalize
from ._methods.base import AbstractInterpolator as AbstractInterpolator
from ._methods.base import AbstractNormalizer as AbstractNormalizer
from ._methods.bisector import Dichotomy as Dichotomy
from ._methods.bisector import Quadratic as Quadratic
from ._methods.factor import EQ8 as EQ8
from ._methods.factor import EQ9 as EQ9
from ._methods.factor import Z_DOMAIN as Z_DOMAIN
from ._methods.factor import AbstractFactor as AbstractFactor
from ._methods.factor import ExactFactor as ExactFactor
from ._methods.factor import PolynomialFactor as PolynomialFactor
from ._methods.linear import Linear as Linear
from ._methods.normalizers import Exact as Exact
from ._methods.normalizers import Newton as Newton
from ._methods.normalizers import Taylor as Taylor
from ._methods.slerp import Slerp as Slerp
from ._methods.spherical import Spherical as Spherical
from ._methods.spherical import SphericalRecurrence as SphericalRecurrence
from ._normals import corner_normals as corner_normals
from ._normals import face_normals as face_normals
from ._normals import split_normals as split_normals
from ._normals import surface_normal as surface_normal
from ._normals import vertex_normals as vertex_normals
from .renderer import Bilinear as Bilinear
from .renderer import BlinnPhong as BlinnPhong
from .renderer import Capacities as Capacities
from .renderer import Clamp as Clamp
from .renderer import GBuffer as GBuffer
from .renderer import Light as Light
from .renderer import Material as Material
from .renderer import Nearest as Nearest
from .renderer import NormalMap as NormalMap
from .renderer import Phong as Phong
from .renderer import Texture as Texture
from .renderer import Trilinear as Trilinear
from .renderer import Wrap as Wrap
from .renderer import antialias as antialias
from .renderer import capacities as capacities
from .renderer import interpolate_attributes as interpolate_attributes
from .renderer import pixel_normals as pixel_normals
from .renderer import rasterize as rasterize
from .renderer import render as render
from .renderer import render_views as render_views
from .renderer import sample_texture as sample_texture
from .renderer import shade as shade

__version__ = _version("jaxnorm")

__all__ = [
    "__version__",
    "Camera",
    "Mesh",
    "load_mesh",
    "load_materials",
    "MeshMaterials",
    "SurfaceMaterial",
    "domain_violation",
    "interpolate",
    "normalize",
    "AbstractInterpolator",
    "AbstractNormalizer",
    "Dichotomy",
    "Quadratic",
    "EQ8",
    "EQ9",
    "Z_DOMAIN",
    "AbstractFactor",
    "ExactFactor",
    "PolynomialFactor",
    "Linear",
    "Exact",
    "Newton",
    "Taylor",
    "Slerp",
    "Spherical",
    "SphericalRecurrence",
    "corner_normals",
    "face_normals",
    "split_normals",
    "surface_normal",
    "vertex_normals",
    "BlinnPhong",
    "Capacities",
    "GBuffer",
    "Light",
    "Material",
    "Phong",
    "antialias",
    "capacities",
    "pixel_normals",
    "rasterize",
    "render",
    "render_views",
    "shade",
    "interpolate_attributes",
    "sample_texture",
    "Texture",
    "Nearest",
    "Bilinear",
    "Trilinear",
    "Wrap",
    "Clamp",
    "NormalMap",
]
