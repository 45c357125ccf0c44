"""What `import jaxnorm` costs and exposes: no POSIX-only, plotting or progress-bar module, not
the paper's reproduction, and the public surface of each package, name by name (`__all__`),
with one home per name."""

import subprocess
import sys
import types

import pytest

import fitting
import jaxnorm
import jaxnorm.paper
import jaxnorm.renderer

HEAVY = ("resource", "tqdm", "matplotlib", "jaxnorm.paper", "PIL")

JAXNORM = [
    "__version__", "Camera", "Mesh", "load_mesh", "load_materials", "MeshMaterials",
    "SurfaceMaterial", "domain_violation", "interpolate",
    "normalize", "AbstractInterpolator", "AbstractNormalizer", "Dichotomy", "Quadratic", "EQ8",
    "EQ9", "Z_DOMAIN", "AbstractFactor", "ExactFactor", "PolynomialFactor", "Linear", "Exact",
    "Newton", "Taylor", "Slerp", "Spherical", "SphericalRecurrence", "corner_normals",
    "face_normals", "split_normals", "surface_normal", "vertex_normals", "BlinnPhong",
    "Capacities", "GBuffer", "Light", "Material", "Phong", "antialias", "capacities",
    "pixel_normals", "rasterize", "render", "render_views", "shade",
    "interpolate_attributes", "sample_texture", "Texture", "Nearest", "Bilinear", "Trilinear",
    "Wrap", "Clamp", "NormalMap",
]
RENDERER = [
    "look_at", "orthographic", "perspective", "viewport", "opposite_vertices",
    "AbstractSilhouetteRule", "CentreTriangle", "SilhouetteWalk", "AbstractRasterizer",
    "NativeRasterizer", "ScanlineRasterizer", "native_status", "count_crossings",
    "pixel_colours", "RenderResult", "views_mesh", "AbstractShadingModel",
    "PixelAttributes", "AbstractFilter", "AbstractBoundary", "corner_tangents",
    "perturbed_normals", "surface_inputs", "SurfaceInputs", "corner_colours",
    "retain_freed_memory", "release_freed_memory",
]
PAPER = [
    "NewtonPrinted", "SpanStatistics", "span_statistics", "AccuracyRow", "accuracy_table",
    "format_table", "DEFAULT_SPEED_EVIDENCE", "ClaimsTable", "claims_table", "CORE_2",
    "CPU_TABLES", "PENTIUM_4", "SKYLAKE_AVX2", "SKYLAKE_X_AVX512", "CpuCostTable",
    "InstructionCost", "SpanCost", "point_cost", "predicted_speedup", "price", "span_cost",
    "worked_example", "worked_example_surface", "PRINTED_BOUNDS", "claims_c5_c6", "judge",
    "recovered_domain", "computed_claims", "speed_claims", "angle_degrees", "psnr",
    "PAPER_OP_COUNTS", "OpCounts", "count_ops", "method_op_counts", "paper_classic_normalize",
    "ClaimRow", "Verdict", "judge_speedup", "POINT_BASELINE", "SPAN_BASELINE",
    "SPEED_COMPARISONS", "SPEED_ROWS", "SpeedComparison", "SpeedFigure", "SpeedRow",
    "claim_labels", "default_speed_evidence", "speed_comparisons",
    "speed_methods", "INTERPOLATORS", "NORMALIZERS", "variant",
]
FITTING = [
    "CertifiedBound", "ErrorBounds", "Float32Error", "certified_bound", "error_bounds",
    "float32_error", "float32_grid", "ChebyshevFit", "chebyshev_interpolant",
    "chebyshev_series", "from_monomial", "to_monomial", "RECOVERY_METHODS",
    "DegreeSearch", "search_degree", "DomainRecovery",
    "recover_domain", "Expr", "parse_constant", "FormatEvaluation", "clenshaw_in_format",
    "format_error", "horner_in_format", "horner_rounding_bound", "AbstractFloatingFormat",
    "AbstractFormat", "BFloat16", "Decimal", "Fixed", "Float16", "Float32", "Float64",
    "FormatFit", "fpminimax", "AbstractBasis", "ChebyshevBasis", "LinearMinimax",
    "MonomialBasis", "found_error", "linear_minimax", "to_json", "to_python", "horner",
    "pointwise_errors", "polynomial_values",
    "QuantizedFit", "best_quantized", "MinimaxResult", "RationalMinimax", "rational_minimax",
    "remez", "remez_batch", "AbstractResult", "AbstractScheme", "Estrin", "Horner", "Quotient",
    "evaluate_in_format", "ShaderCode", "shader_code", "Singularity", "find_singularity",
    "on_domain", "RESULTS", "status_names", "evaluation_format", "horner_source",
    "SEARCH_MAX_DEGREE",
]
SURFACES = {
    "jaxnorm": (jaxnorm, JAXNORM),
    "jaxnorm.renderer": (jaxnorm.renderer, RENDERER),
    "jaxnorm.paper": (jaxnorm.paper, PAPER),
    "fitting": (fitting, FITTING),
}


def test_import_pulls_in_no_posix_plotting_or_progress_module():
    code = (
        "import sys, jaxnorm, fitting; "
        f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"import jaxnorm imported {out.stdout.strip()}"


@pytest.mark.parametrize("name", list(SURFACES))
def test_all_is_the_documented_list_and_every_name_resolves(name):
    module, expected = SURFACES[name]
    assert list(module.__all__) == expected
    assert len(set(expected)) == len(expected), "a name listed twice"
    for attr in expected:
        assert hasattr(module, attr), f"{name}.{attr} is listed but missing"


def _public(module) -> set[str]:
    # subpackages (jaxnorm.paper once imported) are namespaces, not names of the library
    return {
        n for n, v in vars(module).items()
        if not n.startswith("_") and not isinstance(v, types.ModuleType)
    }


def test_no_name_is_exported_twice():
    exported: dict[str, str] = {}
    for name, (module, _) in SURFACES.items():
        for attr in module.__all__:
            assert attr not in exported, f"{attr} is exported by {exported[attr]} and {name}"
            exported[attr] = name


def test_top_level_exports_exactly_its_list_and_gbuffer_beside_rasterize():
    assert _public(jaxnorm) - {"paper", "renderer", "testing"} == set(JAXNORM) - {"__version__"}
    assert jaxnorm.GBuffer is jaxnorm.renderer.GBuffer
    assert {"rasterize", "GBuffer"} <= set(jaxnorm.__all__)


def test_every_public_renderer_name_has_one_home():
    # the renderer module still holds the primitives it defines; each is exported by one
    # package only (the top level or jaxnorm.paper), so the star-imports never collide
    homes = set(JAXNORM) | set(RENDERER) | set(PAPER)
    assert _public(jaxnorm.renderer) <= homes


# A command's first image waits for what it imports: rendering an OBJ file reads it with
# jaxnorm's own reader, and a method without a polynomial factor needs no fitting (nor
# optimistix, which fitting's statuses extend) and not the paper's reproduction.
RENDER_OBJ = """
import sys
from jaxnorm._cli import main
code = main(["render", sys.argv[1], "-o", sys.argv[2], "--width", "8", "--height", "8"])
print("RESULT", code, ",".join(m for m in sys.argv[3:] if m in sys.modules))
"""


def test_rendering_an_obj_file_imports_neither_fitting_trimesh_nor_the_paper(tmp_path):
    path = tmp_path / "triangle.obj"
    path.write_text("v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n")
    unused = ["fitting", "optimistix", "trimesh", "jaxnorm.paper", "jaxnorm.testing"]
    done = subprocess.run(
        [sys.executable, "-c", RENDER_OBJ, str(path), str(tmp_path / "out.png"), *unused],
        capture_output=True, text=True, timeout=300,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.split("RESULT")[-1].split() == ["0"], done.stdout
