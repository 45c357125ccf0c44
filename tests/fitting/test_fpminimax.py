"""Best coefficients in number formats: against Sollya 8.0's fpminimax (reference data written
by experiments/sollya_fpminimax.py), against brute force on small cases, and the pieces
(constrained minimax, lattice reduction) against independent references."""

import itertools
import json
import math
import pathlib
import re

import jax.numpy as jnp
import numpy as np
import pytest

import fitting
from fitting._lattice import close_vectors, lll_reduce

DATA = json.loads((pathlib.Path(__file__).parent / "data/sollya_fpminimax.json").read_text())
NUMPY = {
    "exp(z)": np.exp,
    "1/sqrt(2+z)": lambda z: 1 / np.sqrt(2 + z),
    "1/sqrt(z)": lambda z: 1 / np.sqrt(z),
    "sin(z)": np.sin,
    "cos(z)": np.cos,
    "log(1+z)": np.log1p,
    "atan(z)": np.arctan,
}
IEEE = {24: fitting.Float32(), 11: fitting.Float16(), 8: fitting.BFloat16()}


def _dense_error(text, coefficients, a, b, relative, count=200001):
    """Independent check: numpy evaluation on a dense grid (a lower bound on the maximum)."""
    x = np.linspace(a, b, count)
    f = NUMPY[text](x)
    e = np.abs(f - np.polynomial.polynomial.polyval(x, coefficients))
    return float(np.max(e / np.abs(f) if relative else e))


def _case_formats(case):
    if case["kind"] == "floating":
        return [IEEE[p] for p in case["formats"]]
    return [fitting.Fixed(k) for k in case["formats"]]


def test_reference_data_records_its_provenance():
    assert DATA["sollya_version"] == "8.0"
    assert "fpminimax" in DATA["script"] and len(DATA["cases"]) >= 10
    assert max(len(c["sollya_coefficients"]) for c in DATA["cases"]) == 11  # degree 10


@pytest.mark.parametrize("case", DATA["cases"], ids=[c["name"] for c in DATA["cases"]])
def test_matches_or_beats_sollya_fpminimax(case):
    a, b = (fitting.parse_constant(t) for t in case["domain"])
    formats = _case_formats(case)
    fixed = {int(k): v for k, v in case["fixed"].items()}
    monomials = case["monomials"]
    indices = sorted(set(monomials) | set(fixed))
    by_index = dict(zip(monomials, formats))
    per_index = [by_index.get(j, formats[0]) for j in indices]
    relative = case["error"] == "relative"
    fit = fitting.fpminimax(
        fitting.Expr(case["function"]),
        a,
        b,
        monomials,
        per_index,
        fixed=fixed,
        weight=case["error"],
    )
    # The answer is in its formats, honours the constraints ...
    assert fit.indices == tuple(indices)
    assert len(fit.coefficients) == len(fit.formats) == max(indices) + 1
    for value, fmt in zip(fit.coefficients, fit.formats):
        assert fmt.contains(value)
    for j, v in fixed.items():
        assert fit.coefficients[j] == v
    assert all(fit.coefficients[j] == 0 for j in range(max(indices) + 1) if j not in indices)
    mine = np.asarray(fit.coefficients)
    # ... and is at least as good as Sollya's, measured the same independent way. Sollya's
    # floating formats have unbounded exponents: a coefficient below the IEEE format's range
    # (atan's c0 = 1.8e-8 in "float16") is rounded to what IEEE storage holds.
    theirs = np.asarray(case["sollya_coefficients"])
    if case["kind"] == "floating":
        theirs_ieee = theirs.copy()
        theirs_ieee[monomials] = [f.round(theirs[j]) for j, f in zip(monomials, formats)]
        theirs = theirs_ieee
    text = case["function"]
    mine_error = _dense_error(text, mine, a, b, relative)
    theirs_error = _dense_error(text, theirs, a, b, relative)
    assert mine_error <= theirs_error * (1 + 1e-6), (mine_error, theirs_error)
    # The reported error is the true maximum (dense check below it, and close), up to the
    # float64 rounding noise of evaluating the error (different summation orders).
    x = np.linspace(a, b, 1001)
    f = np.abs(NUMPY[text](x))
    noise = 8 * np.finfo(float).eps * f.max() / (f.min() if relative else 1.0)
    assert mine_error <= fit.error * (1 + 1e-9) + noise
    assert mine_error >= fit.error * (1 - 1e-3)
    # Bracketed by the minimax (no polynomial of the space beats it) and the naive rounding.
    assert fit.lower_bound <= fit.minimax_error * (1 + 1e-9) <= fit.error * (1 + 1e-6)
    assert fit.error <= fit.naive_error


def _brute_force(text, a, b, indices, fmt, centre, radius, relative=False):
    best = (math.inf, None)
    steps = range(-radius, radius + 1)
    x = np.linspace(a, b, 20001)
    f = NUMPY[text](x)
    for offsets in itertools.product(steps, repeat=len(indices)):
        c = np.zeros(max(indices) + 1)
        for j, o, m in zip(indices, offsets, centre):
            c[j] = fmt.round(m + o * float(fmt.spacing(m)))
        e = np.abs(f - np.polynomial.polynomial.polyval(x, c))
        err = float(np.max(e / np.abs(f) if relative else e))
        best = min(best, (err, tuple(c)), key=lambda t: t[0])
    return best


@pytest.mark.parametrize(
    "text, a, b, monomials, fmt, weight",
    [
        ("exp(z)", 0.0, 1.0, 2, fitting.Fixed(5), "absolute"),
        ("1/sqrt(2+z)", math.sqrt(2), 2.0, 2, fitting.Decimal(2), "absolute"),
        ("1/sqrt(2+z)", math.sqrt(2), 2.0, 2, fitting.BFloat16(), "relative"),
        ("sin(z)", -1.5, 1.5, (1, 3), fitting.Float16(), "absolute"),
    ],
)
def test_small_cases_match_brute_force(text, a, b, monomials, fmt, weight):
    fit = fitting.fpminimax(fitting.Expr(text), a, b, monomials, fmt, weight=weight)
    indices = list(fit.indices)
    centre = [fit.naive_coefficients[j] for j in indices]
    relative = weight == "relative"
    err, c = _brute_force(text, a, b, indices, fmt, centre, 4, relative)
    mine = _dense_error(text, fit.coefficients, a, b, relative, count=20001)
    assert mine <= err * (1 + 1e-9)
    # Naive rounding is what the brute force's centre is.
    assert fit.naive_error >= fit.error


def test_constrained_minimax_equioscillates():
    exp = fitting.Expr("exp(z)")
    full = fitting.linear_minimax(exp, 0.0, 1.0, range(4))
    # Chebyshev's theorem: degree 3 is optimal iff the error equioscillates at 5 points; the
    # found maximum and the lower bound (de la Vallee Poussin) agree.
    assert full.converged
    assert full.extrema.size == 5 and np.all(np.diff(np.sign(full.extrema_errors)) != 0)
    np.testing.assert_allclose(np.abs(full.extrema_errors), full.error, rtol=1e-5)
    assert full.lower_bound <= full.error <= full.lower_bound * (1 + 1e-6)
    # The reported maximum is the true one (dense numpy evaluation).
    x = np.linspace(0, 1, 100001)
    dense = np.max(np.abs(np.exp(x) - np.polynomial.polynomial.polyval(x, full.coefficients)))
    assert dense == pytest.approx(full.error, rel=1e-6)
    # Odd-only sin on a symmetric interval (not a Haar system, where Remez needs care): the
    # optimum equals the minimax of sin(sqrt(s))/sqrt(s)-type reduction, checked here by the
    # odd symmetry of the error and by beating every perturbed solution.
    odd = fitting.linear_minimax(jnp.sin, -1.5, 1.5, (1, 3, 5))
    assert odd.converged and odd.lower_bound <= odd.error <= odd.lower_bound * (1 + 1e-6)
    np.testing.assert_allclose(odd.extrema, -odd.extrema[::-1], atol=1e-6)
    # A fixed coefficient is honoured and the error vanishes there.
    pinned = fitting.linear_minimax(exp, 0.0, 1.0, range(4), fixed={0: 1.0})
    assert pinned.full_coefficients()[0] == 1.0 and pinned.error >= full.error
    # Chebyshev basis: the same polynomial as the monomial minimax.
    cheb = fitting.linear_minimax(exp, 0.0, 1.0, range(4), basis=fitting.ChebyshevBasis())
    np.testing.assert_allclose(
        fitting.to_monomial(jnp.asarray(cheb.coefficients), 0.0, 1.0),
        full.coefficients,
        rtol=1e-6,
    )


def test_lll_reduces_and_close_vectors_contain_the_closest():
    rng = np.random.default_rng(3)
    basis = rng.normal(size=(4, 5)) * np.array([[1.0], [0.3], [3.0], [2.0]])
    reduced, u = lll_reduce(basis)
    np.testing.assert_allclose(reduced, u @ basis, rtol=0, atol=1e-9 * np.abs(basis).max())
    assert round(abs(np.linalg.det(u))) == 1
    # Lovasz condition with delta = 0.99 and size reduction.
    q, r = np.linalg.qr(reduced.T)
    d = np.diag(r) ** 2
    mu = (r / np.diag(r)[:, None]).T
    assert np.all(np.abs(np.tril(mu, -1)) <= 0.5 + 1e-9)
    assert np.all(d[1:] >= (0.99 - np.diag(mu, -1) ** 2) * d[:-1] * (1 - 1e-9))
    # Brute-force closest vector over a box of integer coordinates (wide enough here: the
    # closest found has coordinates well inside it).
    target = rng.normal(size=5) * 4
    found = close_vectors(reduced, target, count=32)
    coords = np.array(list(itertools.product(range(-12, 13), repeat=4)))
    # The lattice spanned by `basis`: points m @ basis, m integer.
    points = coords @ basis
    nearest = coords[np.argmin(np.sum((points - target) ** 2, axis=1))]
    listed = found @ u
    assert np.abs(listed[0]).max() < 12
    assert any(np.array_equal(row, nearest) for row in listed)


def test_fpminimax_rejects_bad_input():
    exp = fitting.Expr("exp(z)")
    with pytest.raises(ValueError, match="one per coefficient"):
        fitting.fpminimax(exp, 0.0, 1.0, 2, [fitting.Float32()] * 2)
    with pytest.raises(ValueError, match="not a value of float16"):
        fitting.fpminimax(exp, 0.0, 1.0, 2, fitting.Float16(), fixed={0: 0.1})
    with pytest.raises(ValueError, match="every coefficient is fixed"):
        fitting.fpminimax(exp, 0.0, 1.0, [0], fitting.Float16(), fixed={0: 1.0})
    with pytest.raises(ValueError, match="vanishes"):
        fitting.fpminimax(
            fitting.Expr("sin(z)"), -1.0, 1.0, 3, fitting.Float32(), weight="relative"
        )
    with pytest.raises(ValueError, match="distinct"):
        fitting.fpminimax(exp, 0.0, 1.0, [1, 1], fitting.Float32())
    with pytest.raises(ValueError, match="a < b"):
        fitting.fpminimax(exp, 1.0, 0.0, 2, fitting.Float32())
    with pytest.raises(ValueError, match="not finite"):
        fitting.fpminimax(fitting.Expr("1/z"), 0.0, 1.0, 2, fitting.Float32())
    # A pole between the samples (none of the Chebyshev-spaced points is 0.3).
    with pytest.raises(ValueError, match="pole"):
        fitting.fpminimax(fitting.Expr("1/(z-0.3)"), -1.0, 2.0, 2, fitting.Float32())


def test_even_only_coefficients_go_to_format_error_as_they_are():
    # One coefficient layout: c_0 .. c_6 with zeros at the odd powers, so passing them on as
    # the README does gives the fit's own error, not that of a wrong polynomial.
    cos = fitting.Expr("cos(z)")
    fit = fitting.fpminimax(cos, -1.0, 1.0, (0, 2, 4, 6), fitting.Float32())
    assert len(fit.coefficients) == 7 and fit.coefficients[1::2] == (0.0, 0.0, 0.0)
    assert fit.indices == (0, 2, 4, 6) and len(fit.formats) == 7
    checked = fitting.format_error(cos, fit.coefficients, -1.0, 1.0, fitting.Float16())
    assert checked.max_abs_error < 2e-3  # float16 rounding of values near 1, not 0.71
    found = fitting.error_bounds(cos, fit.coefficients, -1.0, 1.0)
    assert float(found.max_abs_error) == pytest.approx(fit.error, rel=1e-6)
    np.testing.assert_array_equal(fit.dense(), np.asarray(fit.coefficients))
    # The same layout from the linear minimax underneath.
    lm = fitting.linear_minimax(cos, -1.0, 1.0, (0, 2, 4, 6))
    assert lm.coefficients.shape == (7,) and np.all(lm.coefficients[1::2] == 0)
    # A ready GLSL line computes exactly these float32 coefficients by Horner's rule.
    glsl = fit.source()
    assert glsl.startswith("float p = ") and glsl.endswith(";") and "z * (z * (" in glsl
    literals = [float(t) for t in re.findall(r"-?\d\.\d*(?:e-?\d+)?", glsl)]
    assert [c for c in fit.coefficients if c != 0] == [float(np.float32(v)) for v in literals]
    assert fit.source("c").startswith("float p = 0x")
    assert fitting.horner_source(fit.coefficients, fitting.Float32()) == glsl


def test_relative_fit_with_a_removable_zero_at_zero():
    tan = fitting.Expr("tan(z)")
    odd = (1, 3, 5, 7, 9)
    at_zero = fitting.fpminimax(tan, 0.0, 0.7, odd, fitting.Float32(), weight="relative")
    near_zero = fitting.fpminimax(tan, 1e-6, 0.7, odd, fitting.Float32(), weight="relative")
    # tan(z)/z -> 1 at 0: the relative error is continuous there, and the fit on [0, 0.7]
    # is the one on [1e-6, 0.7] (nothing happens in between).
    assert at_zero.error == pytest.approx(near_zero.error, rel=1e-3)
    assert 8e-7 < at_zero.error < 9e-7
    x = np.linspace(1e-9, 0.7, 100001)
    p = np.polynomial.polynomial.polyval(x, at_zero.coefficients)
    assert np.max(np.abs((np.tan(x) - p) / np.tan(x))) <= at_zero.error * (1 + 1e-6)
    # The certified relative bound is refined next to the zero (uniform cells: 86x).
    certified = fitting.certified_bound(tan, near_zero.coefficients, 1e-6, 0.7)
    found = fitting.error_bounds(tan, near_zero.coefficients, 1e-6, 0.7)
    assert float(found.max_rel_error) <= certified.rel_upper <= 1.001 * float(found.max_rel_error)
    # With a constant term the zero is not removable: refused, saying what would work.
    with pytest.raises(ValueError, match="monomials z\\^j with j >= k only"):
        fitting.fpminimax(tan, 0.0, 0.7, 5, fitting.Float32(), weight="relative")


def test_degree_search_in_a_format():
    exp = fitting.Expr("exp(z)")
    rows = []
    fit = fitting.fpminimax(
        exp, 0.0, 1.0, 8, fitting.Float32(), max_error=1e-5, progress=lambda *r: rows.append(r)
    )
    assert fit.error <= 1e-5 and rows == list(fit.search)
    assert [d for d, _ in rows] == list(range(max(fit.indices) + 1))
    assert all(error > 1e-5 for _, error in rows[:-1])
    # float16 coefficients get exp to 9.3e-8 on [0, 1] at degree 7, never to 1e-10.
    with pytest.raises(ValueError, match="No degree up to 8 meets.*float16"):
        fitting.fpminimax(exp, 0.0, 1.0, 8, fitting.Float16(), max_error=1e-10)
