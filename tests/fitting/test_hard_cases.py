"""The hard cases of the minimax fitter against Sollya 8.0's `remez`.

`tests/fitting/data/sollya_remez.json` holds Sollya's minimax error for each case (made by
`experiments/sollya_remez.py`, which records the Sollya version and the exact script):
relative fits next to a zero of f with every monomial, endpoint singularities (`sqrt`,
`x log x`), `|x|` and Runge's function at high degree, `erf` and `atan`, an interval far from
0 and a narrow one. `fitting.remez` must succeed with an error within 1e-4 relative of
Sollya's, or below it, and its reported error must be the true maximum of its polynomial
(an independent dense numpy check cannot find more).
"""

import json
import pathlib

import numpy as np
import pytest

import fitting

DATA = json.loads((pathlib.Path(__file__).parent / "data/sollya_remez.json").read_text())


def test_reference_data_records_its_provenance():
    assert DATA["generator"] == "experiments/sollya_remez.py"
    assert DATA["sollya_version"].startswith("8.")
    assert "remez(" in DATA["script"] and len(DATA["cases"]) >= 12


@pytest.mark.parametrize("case", DATA["cases"], ids=[c["name"] for c in DATA["cases"]])
def test_matches_or_beats_sollya_remez(case):
    f = fitting.Expr(case["function"])
    a, b = (fitting.parse_constant(end) for end in case["domain"])
    fit = fitting.remez(f, a, b, case["degree"], weight=case["weight"])
    assert fit.status == "successful" and not fit.at_rounding_level
    error = float(fit.max_error)
    assert error <= case["sollya_error"] * (1 + 1e-4)
    # de la Vallee Poussin: the levelled error is a lower bound on the optimum, so no
    # polynomial (Sollya's included) can beat it.
    # (up to float64's rounding of the levelled error itself).
    level = float(fit.rounding_level)
    assert float(fit.levelled_error) <= case["sollya_error"] * (1 + 1e-9) + level
    # The reported error is the polynomial's: a dense numpy check of the Chebyshev form.
    x = np.linspace(a, b, 200001)
    t = (2 * x - a - b) / (b - a)
    with np.errstate(divide="ignore", invalid="ignore"):
        fx = np.asarray(f(x), np.float64)
        e = fx - np.polynomial.chebyshev.chebval(t, np.asarray(fit.chebyshev_coefficients))
        e = e / np.abs(fx) if case["weight"] == "relative" else e
    assert np.max(np.abs(e)) <= error * (1 + 1e-6) + level
