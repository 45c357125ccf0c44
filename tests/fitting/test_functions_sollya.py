"""The functions of the formula language against Sollya 8.0's `remez`.

`tests/fitting/data/sollya_functions.json` holds Sollya's minimax error for each case (made by
`experiments/sollya_functions.py`, which records the Sollya version and the exact script):
`acos`, `asin`, the hyperbolic functions and their inverses, `exp2`, `log2`, `log10`,
`log1p`, `expm1`, `cbrt`, `pow` with a constant exponent, a rational power, `erfc`, `min` /
`max` (written with `abs` for Sollya), `^`, `ln`, other variable names and the removable
singularity of `sin(z)/z` at 0. `fitting.remez`, given the formula as a string, must succeed
with an error within 1e-4 relative of Sollya's or below it, and a dense numpy check of its
polynomial must not find more.
"""

import json
import pathlib

import numpy as np
import pytest
import scipy.special

import fitting

DATA = json.loads((pathlib.Path(__file__).parent / "data/sollya_functions.json").read_text())

# The same functions written with numpy, the independent reference of the dense check.
NUMPY = {
    "acos(z)": np.arccos,
    "arcsin(x)": np.arcsin,
    "tanh(z)": np.tanh,
    "sinh(z)": np.sinh,
    "cosh(z)": np.cosh,
    "asinh(z)": np.arcsinh,
    "arccosh(1 + z)": lambda z: np.arccosh(1 + z),
    "atanh(z)": np.arctanh,
    "exp2(z)": np.exp2,
    "log2(z)": np.log2,
    "log10(z)": np.log10,
    "log1p(z)": np.log1p,
    "expm1(z)": np.expm1,
    "cbrt(z)": np.cbrt,
    "pow(t, 2.5)": lambda z: z**2.5,
    "z^(2/3) + 1": lambda z: z ** (2 / 3) + 1,
    "erfc(z)": scipy.special.erfc,
    "max(z, 0)": lambda z: np.maximum(z, 0.0),
    "min(z, 1/2)": lambda z: np.minimum(z, 0.5),
    "ln(1 + x^2)": lambda z: np.log(1 + z**2),
    "1/sqrt(x)": lambda z: 1 / np.sqrt(z),
    "sin(z)/z": lambda z: np.sinc(z / np.pi),
}


def test_reference_data_records_its_provenance():
    assert DATA["generator"] == "experiments/sollya_functions.py"
    assert DATA["sollya_version"].startswith("8.")
    assert "remez(" in DATA["script"] and len(DATA["cases"]) >= 20
    assert {c["function"] for c in DATA["cases"]} == set(NUMPY)


@pytest.mark.parametrize("case", DATA["cases"], ids=[c["name"] for c in DATA["cases"]])
def test_matches_or_beats_sollya_remez(case):
    a, b = (fitting.parse_constant(end) for end in case["domain"])
    fit = fitting.remez(case["function"], a, b, case["degree"], weight=case["weight"])
    assert fit.status == "successful" and not fit.at_rounding_level
    error = float(fit.max_error)
    assert error <= case["sollya_error"] * (1 + 1e-4)
    level = float(fit.rounding_level)
    assert float(fit.levelled_error) <= case["sollya_error"] * (1 + 1e-9) + level
    x = np.linspace(a, b, 200001)
    t = (2 * x - a - b) / (b - a)
    with np.errstate(divide="ignore", invalid="ignore"):
        fx = NUMPY[case["function"]](x)
        e = fx - np.polynomial.chebyshev.chebval(t, np.asarray(fit.chebyshev_coefficients))
        e = e / np.abs(fx) if case["weight"] == "relative" else e
    assert np.all(np.isfinite(e))
    # Loosened where the largest error sits on a kink of f (min(z, 1/2) at 1/2): the
    # refinement of a maximum at a kink stops a few 1e-7 short of it, so the reported error
    # is up to about 1e-5 relative below the polynomial's true maximum there (a known
    # limitation; Sollya's own error for the case is still above the true one).
    kink = case["name"] in ("max_kink", "min_kink")
    assert np.max(np.abs(e)) <= error * (1 + (1e-4 if kink else 1e-6)) + level
