"""Relative fits whose weight spans tens of orders of magnitude: never a polynomial worse than
p = 0 presented as a result.

The truth: p = 0 has relative error exactly 1 (and absolute error max |f|), so a minimax
polynomial's error is at most that; Sollya 8's `remez` for exp on [0, 100] at degree 8 gives
a relative error of 1.00000004. Before, `fitting.remez` returned one of about 1e26 and called
it "at float64 rounding level"."""

import equinox as eqx
import numpy as np
import pytest

import fitting


@pytest.mark.parametrize("a, b, degree", [(0.0, 100.0, 8), (-30.0, 30.0, 4)])
def test_relative_fit_beyond_float64_is_refused(a, b, degree):
    fit = fitting.remez("exp(z)", a, b, degree, weight="relative", throw=False)
    assert fit.status == "worse_than_zero"
    assert float(fit.max_error) > 1 and not fit.at_rounding_level
    assert "error of p = 0" in fit.status_message and "shorten the domain" in fit.status_message
    with pytest.raises(eqx.EquinoxRuntimeError, match="error of p = 0"):
        fitting.remez("exp(z)", a, b, degree, weight="relative")


def test_wide_but_resolvable_weights_still_fit():
    # exp(z^2) on [-5, 5]: the weight spans 1e11 and the fit is (just) better than p = 0;
    # its error is the polynomial's own (a dense numpy check).
    fit = fitting.remez("exp(z^2)", -5.0, 5.0, 8, weight="relative")
    assert fit.status == "successful" and float(fit.max_error) < 1
    x = np.linspace(-5, 5, 200001)
    p = np.polynomial.chebyshev.chebval(x / 5, np.asarray(fit.chebyshev_coefficients))
    dense = np.max(np.abs(np.exp(x**2) - p) / np.exp(x**2))
    assert dense <= float(fit.max_error) * (1 + 1e-9) < 1
