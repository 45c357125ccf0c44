"""Rational minimax (`fitting.rational_minimax`) against the equioscillation theorem and
identities of best approximation.

The truths: Achieser's theorem (a non-degenerate best approximation of type (m, n) has
m + n + 2 alternating extrema of equal modulus), checked with an independent dense numpy
evaluation of p/q; polynomials are rationals (E_{m,n} <= E_{m,0}, `fitting.remez`); the
substitution s = z^2 (the best even (2k, 2k) approximation of |z| on [-1, 1] is that of
sqrt(s) on [0, 1] of type (k, k), Trefethen, ATAP ch. 25); a rational f of the type is fitted to
rounding; de la Vallee Poussin (levelled <= best <= max error)."""

import numpy as np
import pytest

import fitting

CASES = [
    ("exp(z)", -1.0, 1.0, 1, 1),
    ("exp(z)", -1.0, 1.0, 2, 2),
    ("exp(z)", -1.0, 1.0, 3, 3),
    ("sqrt(z)", 0.0, 1.0, 2, 2),
    ("tanh(5*z)", -1.0, 1.0, 5, 4),
    ("atan(z)", -1.0, 1.0, 3, 2),
]
NUMPY = {
    "exp(z)": np.exp,
    "sqrt(z)": np.sqrt,
    "tanh(5*z)": lambda z: np.tanh(5 * z),
    "atan(z)": np.arctan,
    "abs(z)": np.abs,
}


def _dense_error(fit, f, a, b):
    x = np.linspace(a, b, 200001)
    p = np.polynomial.polynomial.polyval(x, np.asarray(fit.numerator))
    q = np.polynomial.polynomial.polyval(x, np.asarray(fit.denominator))
    assert np.all(q > 0) or np.all(q < 0)  # no pole in [a, b]
    return np.max(np.abs(f(x) - p / q))


@pytest.mark.parametrize("text, a, b, m, n", CASES, ids=[f"{c[0]}-{c[3]}-{c[4]}" for c in CASES])
def test_best_rational_equioscillates(text, a, b, m, n):
    fit = fitting.rational_minimax(text, a, b, m, n)
    assert fit.status == "successful" and fit.message == "" and not fit.at_rounding_level
    e = np.asarray(fit.extrema_errors)
    assert e.shape == (m + n + 2,)
    assert np.all(np.sign(e[1:]) == -np.sign(e[:-1]))  # alternating
    assert np.ptp(np.abs(e)) <= 1e-8 * np.max(np.abs(e))  # equal levels
    assert np.all(np.diff(np.asarray(fit.extrema)) > 0)
    dense = _dense_error(fit, NUMPY[text], a, b)
    assert dense <= fit.max_error * (1 + 1e-6)
    assert fit.levelled_error <= fit.max_error * (1 + 1e-9)
    assert fit.max_error <= np.max(np.abs(e)) * (1 + 1e-8)
    # Polynomials are rationals: no worse than the best polynomial of degree m.
    assert fit.max_error <= float(fitting.remez(text, a, b, m).max_error) * (1 + 1e-9)


def test_abs_by_the_substitution_s_equals_z_squared():
    even = fitting.rational_minimax("abs(z)", -1.0, 1.0, 4, 4)
    root = fitting.rational_minimax("sqrt(z)", 0.0, 1.0, 2, 2)
    assert even.status == root.status == "successful"
    assert even.max_error == pytest.approx(root.max_error, rel=1e-8)
    assert len(even.extrema) == 10


def test_rational_function_of_the_type_is_fitted_to_rounding():
    fit = fitting.rational_minimax("1/(1+25*z^2)", -1.0, 1.0, 0, 2)
    assert fit.status == "successful" and fit.at_rounding_level and fit.max_error < 1e-14
    q = np.asarray(fit.denominator) / np.asarray(fit.numerator)[0]
    np.testing.assert_allclose(q, [1.0, 0.0, 25.0], atol=1e-9)


def test_more_freedom_never_hurts():
    errors = [fitting.rational_minimax("exp(z)", -1.0, 1.0, 2, n).max_error for n in (1, 2, 3)]
    assert errors[0] > errors[1] > errors[2]


def test_defective_types_are_refused_with_the_reason():
    fit = fitting.rational_minimax("abs(z)", -1.0, 1.0, 8, 8)
    assert fit.status in ("defective", "pole", "max_steps")
    assert "stopped with status" in fit.message and "try another type" in fit.message
    with pytest.raises(ValueError, match="`n` must be an integer >= 1"):
        fitting.rational_minimax("exp(z)", -1.0, 1.0, 2, 0)
    with pytest.raises(ValueError, match="weight='relative' needs f != 0"):
        fitting.rational_minimax("sin(z)", -1.0, 1.0, 2, 2, weight="relative")


def test_emitted_quotient_has_one_division_and_its_float32_error():
    fit = fitting.rational_minimax("exp(z)", -1.0, 1.0, 2, 2)
    for fma in (False, True):
        code = fit.shader_code(fitting.Float32(), fma=fma)
        assert code.divisions == 1 and code.glsl.count("/") == 1
    # The program emitted, evaluated in float32, against a hand-written numpy float32 p/q.
    x = np.linspace(-1, 1, 10001).astype(np.float32)
    p = [np.float32(c) for c in np.asarray(fit.numerator)]
    q = [np.float32(c) for c in np.asarray(fit.denominator)]
    hand = ((p[2] * x + p[1]) * x + p[0]) / ((q[2] * x + q[1]) * x + q[0])
    program = fit.quotient(None).program(fit.numerator)
    got = fitting.evaluate_in_format(program, fitting.Float32(), x.astype(np.float64))
    np.testing.assert_array_equal(got, hand.astype(np.float64))
    error = fit.format_error("exp(z)", fitting.Float16())
    assert error.exhaustive
    z16 = fitting.Float16().values(-1.0, 1.0)
    p16 = fitting.evaluate_in_format(program, fitting.Float16(), z16)
    assert error.max_abs_error == np.max(np.abs(p16 - np.exp(z16)))
    assert error.max_abs_error >= fit.max_error  # float16 rounding on top of the best error
