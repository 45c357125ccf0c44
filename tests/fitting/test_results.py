"""`fitting` has one result convention: every result is a final `fitting.AbstractResult`, read
by attribute, with `to_dict()` giving JSON-ready values."""

import ast
import json
import math
import pathlib

import equinox as eqx

import fitting
import fitting.testing

RESULTS = (
    fitting.MinimaxResult,
    fitting.ChebyshevFit,
    fitting.ErrorBounds,
    fitting.CertifiedBound,
    fitting.QuantizedFit,
    fitting.DomainRecovery,
    fitting.FormatEvaluation,
    fitting.FormatFit,
    fitting.LinearMinimax,
    fitting.testing.ErrorBoundCheck,
)


def test_every_result_type_is_a_final_abstract_result():
    for cls in RESULTS:
        assert issubclass(cls, fitting.AbstractResult) and issubclass(cls, eqx.Module)
        assert not cls.__subclasses__(), f"{cls.__name__} is concrete, so final"
        assert "to_dict" not in vars(cls), f"{cls.__name__} overrides to_dict"


def test_to_dict_is_plain_json():
    f = fitting.Expr("1/sqrt(2+z)")
    fit = fitting.chebyshev_series(f, math.sqrt(2), 2.0, 2)
    found = fitting.error_bounds(f, fit.coefficients, math.sqrt(2), 2.0)
    for result in (fit, found):
        data = result.to_dict()
        assert json.loads(json.dumps(data)) == data
    assert fit.to_dict()["kind"] == "series" and len(fit.to_dict()["coefficients"]) == 3
    assert math.isclose(found.to_dict()["max_abs_error"], float(found.max_abs_error))


def test_fitting_modules_import_each_other_without_cycles():
    # Every relative import, at module level or inside a function, is an edge.
    root = pathlib.Path(fitting.__file__).parent
    edges = {}
    for path in root.glob("*.py"):
        tree = ast.parse(path.read_text())
        edges[path.stem] = {
            node.module.split(".")[0]
            for node in ast.walk(tree)
            if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module
        }
    assert "_remez" not in edges["_result"] and "_result" in edges["_remez"]

    def visit(module, trail):
        assert module not in trail, f"import cycle: {' -> '.join([*trail, module])}"
        for other in edges.get(module, ()):
            visit(other, (*trail, module))

    for module in edges:
        visit(module, ())
