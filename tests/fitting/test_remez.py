"""Remez exchange against closed forms, an LP reference and the equioscillation theorem."""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
import optimistix as optx
import pytest
from compiled_checks import compiles_recorded
from scipy.optimize import brentq, linprog

import fitting

SUCCESS = fitting.RESULTS.successful


class Trig(eqx.Module):
    """A random smooth function sum_k amp_k cos(freq_k x + phase_k); arrays are pytree leaves,
    so new random draws do not recompile."""

    amp: jax.Array
    freq: jax.Array
    phase: jax.Array

    def __call__(self, x):
        x = jnp.asarray(x)
        flat = jnp.reshape(x, (1, -1))
        terms = self.amp[:, None] * jnp.cos(self.freq[:, None] * flat + self.phase[:, None])
        return jnp.reshape(jnp.sum(terms, axis=0), x.shape)


def _assert_equioscillates(fit, degree, rtol):
    errors = np.asarray(fit.extrema_errors)
    assert errors.shape == (degree + 2,) and np.all(np.isfinite(errors))
    assert np.all(np.sign(errors[1:]) == -np.sign(errors[:-1])), errors
    assert np.all(np.diff(np.asarray(fit.extrema)) > 0)
    level = np.abs(errors)
    assert level.max() - level.min() <= rtol * level.max()
    assert float(fit.max_error) == pytest.approx(level.max(), rel=rtol)


@pytest.mark.parametrize(
    "name, f, df, a, b",
    [
        ("exp", np.exp, np.exp, 0.0, 1.0),
        (
            "1/sqrt(2+z)",
            lambda z: 1 / np.sqrt(2 + z),
            lambda z: -0.5 * (2 + z) ** -1.5,
            math.sqrt(2),
            2.0,
        ),
        ("-log", lambda z: -np.log(z), lambda z: -1 / z, 1.0, 3.0),
    ],
)
def test_degree_one_closed_form(name, f, df, a, b):
    # Convex f: slope = secant slope m; f'(xi) = m; intercept midway between the chord and the
    # tangent at xi; error = half the gap.
    m = (f(b) - f(a)) / (b - a)
    xi = brentq(lambda x: df(x) - m, a, b, xtol=1e-15)
    chord = f(a) - m * a
    tangent = f(xi) - m * xi
    intercept = 0.5 * (chord + tangent)
    error = 0.5 * abs(chord - tangent)
    fn = fitting.Expr({"exp": "exp(z)", "-log": "-log(z)"}.get(name, name))
    fit = fitting.remez(fn, a, b, 1)
    assert fit.result == SUCCESS
    np.testing.assert_allclose(fit.coefficients, [intercept, m], rtol=1e-12)
    assert float(fit.max_error) == pytest.approx(error, rel=1e-11)
    np.testing.assert_allclose(fit.extrema, [a, xi, b], rtol=1e-7)  # xi: flat extremum
    _assert_equioscillates(fit, 1, 1e-12)


def test_abs_degree_two():
    fit = fitting.remez(jnp.abs, -1.0, 1.0, 2)
    np.testing.assert_allclose(fit.coefficients, [0.125, 0.0, 1.0], atol=1e-13)
    assert float(fit.max_error) == pytest.approx(0.125, rel=1e-13)
    _assert_equioscillates(fit, 2, 1e-12)


def _lp_minimax(f, a, b, degree, num=4001):
    """Discrete minimax on a dense grid by linear programming (independent of Remez)."""
    x = np.linspace(a, b, num)
    v = np.vander(x, degree + 1, increasing=True)
    y = f(x)
    ones = np.ones((num, 1))
    a_ub = np.block([[v, -ones], [-v, -ones]])
    b_ub = np.concatenate([y, -y])
    cost = np.zeros(degree + 2)
    cost[-1] = 1
    out = linprog(
        cost,
        A_ub=a_ub,
        b_ub=b_ub,
        bounds=[(None, None)] * (degree + 2),
        method="highs",
        options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10},
    )
    assert out.status == 0
    return out.x[:-1], out.x[-1]


@pytest.mark.parametrize("degree", [4])
def test_exp_against_linear_programming(degree):
    coefficients, level = _lp_minimax(np.exp, -1.0, 1.0, degree)
    fit = fitting.remez(jnp.exp, -1.0, 1.0, degree)
    # The LP optimum on a grid is a lower bound on the true minimax error; the true error of
    # the LP polynomial over the reals is an upper bound. Grid spacing 5e-4 makes both within
    # ~1e-6 relative of E*.
    lp_true = float(fitting.error_bounds(jnp.exp, coefficients, -1.0, 1.0).max_abs_error)
    assert level * (1 - 1e-12) <= float(fit.max_error) <= lp_true * (1 + 1e-12)
    assert float(fit.max_error) == pytest.approx(level, rel=1e-5)
    np.testing.assert_allclose(fit.coefficients, coefficients, rtol=1e-4, atol=1e-8)


@pytest.mark.parametrize("degree", [2, 6])
def test_equioscillation_on_random_smooth_functions(degree):
    rng = np.random.default_rng(100 + degree)
    for _ in range(3):
        f = Trig(
            jnp.asarray(rng.normal(size=4)),
            jnp.asarray(rng.uniform(0.5, 4.0, size=4)),
            jnp.asarray(rng.uniform(0.0, 2 * np.pi, size=4)),
        )
        fit = fitting.remez(f, -1.0, 1.0, degree)
        assert fit.result == SUCCESS
        # Levelled to rtol = 1e-13 or to the rounding floor 8 eps max|f| of evaluating the
        # error, whichever is larger: 1e-12 relative whenever E >= ~2e-3 max|f|.
        scale = float(jnp.max(jnp.abs(f(jnp.linspace(-1.0, 1.0, 101)))))
        floor = 8 * np.finfo(float).eps * scale / float(fit.max_error)
        _assert_equioscillates(fit, degree, max(1e-12, 1.01 * floor))
        # No point of [-1, 1] has a larger error than the equioscillation level.
        x = np.linspace(-1.0, 1.0, 20001)
        dense = np.abs(np.asarray(f(jnp.asarray(x)) - fit(jnp.asarray(x))))
        assert dense.max() <= float(fit.max_error) * (1 + 1e-12)


def test_relative_and_custom_weight():
    f = fitting.Expr("1/sqrt(2+z)")
    a, b = math.sqrt(2), 2.0
    fit = fitting.remez(f, a, b, 2, weight="relative")
    x = np.asarray(fit.extrema)
    fx = 1 / np.sqrt(2 + x)
    relative = (fx - np.polyval(np.asarray(fit.coefficients)[::-1], x)) / fx
    np.testing.assert_allclose(relative, fit.extrema_errors, rtol=1e-9)
    # Relative weight: the rounding floor is 8 eps (w f = 1), i.e. 5e-11 relative to E=4e-5.
    _assert_equioscillates(fit, 2, 1.01 * 8 * np.finfo(float).eps / float(fit.max_error))
    # A custom weight equal to 1/f gives the same polynomial.
    custom = fitting.remez(f, a, b, 2, weight=lambda z: jnp.sqrt(2 + z))
    np.testing.assert_allclose(custom.coefficients, fit.coefficients, rtol=1e-12)
    # The relative minimax has a smaller relative error than the absolute one, and vice versa.
    absolute = fitting.remez(f, a, b, 2)
    rel_of_abs = fitting.error_bounds(f, absolute.coefficients, a, b).max_rel_error
    assert float(fit.max_error) < float(rel_of_abs)


def test_chebyshev_fits_are_not_better_than_minimax():
    f = fitting.Expr("1/sqrt(2+z)")
    a, b = math.sqrt(2), 2.0
    for degree in (1, 2):
        best = float(fitting.remez(f, a, b, degree).max_error)
        for fit in (
            fitting.chebyshev_interpolant(f, a, b, degree),
            fitting.chebyshev_series(f, a, b, degree),
        ):
            error = float(fitting.error_bounds(f, fit.coefficients, a, b).max_abs_error)
            assert best <= error <= 1.2 * best


def test_a_new_function_compiles_only_its_own_evaluation():
    # The exchange's steps do not depend on the function, the domain, the degree (up to a
    # capacity), the weight or the tolerances: a first fit of a new function compiles only the
    # small program that evaluates it.
    fitting.remez(fitting.Expr("exp(z)"), 0.0, 1.0, 3)
    steps = [fitting._remez._step_jit]
    before = [step.compiled["cpu"]._cache_size() for step in steps]
    with compiles_recorded() as compiled:
        fit = fitting.remez(fitting.Expr("cos(z/3) + z/7"), -0.5, 2.0, 9, weight="relative")
        fitting.remez(fitting.Expr("exp(z)"), 0.5, 2.0, 5, rtol=1e-12, max_steps=40)
    assert fit.status == "successful"
    assert [step.compiled["cpu"]._cache_size() for step in steps] == before
    assert len(compiled) <= 2, compiled  # cos(z/3) + z/7 at its two chunk lengths


def test_errors():
    f = fitting.Expr("1/sqrt(2+z)")
    with pytest.raises(ValueError, match="not finite at z"):
        fitting.remez(f, -3.0, 0.0, 2)
    with pytest.raises(ValueError, match="not finite at z = -2"):
        fitting.remez(f, -2.0, 0.0, 2)
    with pytest.raises(ValueError, match="a < b"):
        fitting.remez(f, 2.0, 1.0, 2)
    with pytest.raises(ValueError, match="f != 0"):
        fitting.remez(jnp.sin, -1.0, 1.0, 2, weight="relative")
    with pytest.raises(ValueError, match="weight"):
        fitting.remez(f, 0.0, 1.0, 2, weight="uniform")
    with pytest.raises(ValueError, match="non-negative integer"):
        fitting.remez(f, 0.0, 1.0, 1.5)


def test_non_convergence_status_and_throw():
    fit = fitting.remez(jnp.exp, -1.0, 1.0, 6, max_steps=1, throw=False)
    assert fit.result == fitting.RESULTS.nonlinear_max_steps_reached
    assert int(fit.iterations) == 1
    assert fit.status == "nonlinear_max_steps_reached" and "max_steps" in fit.status_message
    # The status's own message, raised from inside the compiled exchange.
    with pytest.raises(eqx.EquinoxRuntimeError, match="did not level the error.*raise max_steps"):
        fitting.remez(jnp.exp, -1.0, 1.0, 6, max_steps=1)
    assert fit.to_dict()["result"] == "nonlinear_max_steps_reached"


def test_remez_batch_statuses_and_throw():
    a, b = np.array([-1.0, 0.0, 1.0]), np.array([1.0, 0.5, 3.0])
    fits = fitting.remez_batch(jnp.exp, a, b, 6)
    assert list(fitting.status_names(fits.result)) == ["successful"] * 3
    for k in range(3):
        one = fitting.remez(jnp.exp, float(a[k]), float(b[k]), 6)
        # The same minimax: the error equal to 1e-9, the coefficients (flat directions of the
        # error) to 1e-7.
        assert float(fits.max_error[k]) == pytest.approx(float(one.max_error), rel=1e-9)
        np.testing.assert_allclose(fits.coefficients[k], one.coefficients, rtol=1e-7)
    stopped = fitting.remez_batch(jnp.exp, a, b, 6, max_steps=1, throw=False)
    assert fitting.status_names(stopped.result).tolist() == ["nonlinear_max_steps_reached"] * 3
    assert stopped.to_dict()["result"] == ["nonlinear_max_steps_reached"] * 3
    with pytest.raises(eqx.EquinoxRuntimeError, match="did not level the error"):
        fitting.remez_batch(jnp.exp, a, b, 6, max_steps=1)


def test_statuses_are_one_enumeration_with_their_messages():
    assert issubclass(fitting.RESULTS, optx.RESULTS)
    assert fitting.RESULTS[fitting.RESULTS.successful] == ""
    for name in ("nonlinear_max_steps_reached", "nonfinite", "unbounded_between_samples"):
        message = fitting.RESULTS[getattr(fitting.RESULTS, name)]
        assert "; " in message and len(message) > 60, name  # what happened; what to try
    # A status of lineax's linear solve becomes one of fitting's, with lineax's message.
    singular = fitting.RESULTS.promote(lx.RESULTS.singular)
    assert fitting.status_names(singular) == "singular"


def test_float64_is_required_in_one_place():
    with jax.enable_x64(False):
        for call in (
            lambda: fitting.remez(jnp.exp, -1.0, 1.0, 3),
            lambda: fitting.remez_batch(jnp.exp, [0.0], [1.0], 3),
            lambda: fitting.error_bounds(jnp.exp, [1.0, 1.0], 0.0, 1.0),
            lambda: fitting.chebyshev_interpolant(jnp.exp, 0.0, 1.0, 3),
            lambda: fitting.fpminimax(jnp.exp, 0.0, 1.0, 2, fitting.Float32()),
            lambda: fitting.format_error(jnp.exp, [1.0, 1.0], 0.0, 1.0, fitting.Float16()),
        ):
            with pytest.raises(ValueError, match="fitting computes in float64.*jax_enable_x64"):
                call()


def test_high_degree_returns_the_polynomial_at_rounding_level():
    # exp on [-1, 1] at degree 20: float64 cannot tell the minimax error (~1e-27) from the
    # rounding of evaluating it; the polynomial is returned and says so, with the level.
    fit = fitting.remez(jnp.exp, -1.0, 1.0, 20)
    assert fit.status == "successful" and fit.at_rounding_level
    # 8 max |w| (eps (|f| + sum |q_k|) + noise): exp's Chebyshev coefficients are positive
    # and sum to exp(1) (T_k(1) = 1), and jnp.exp is accurate to an ulp or two.
    eps = np.finfo(np.float64).eps
    level = float(fit.rounding_level)
    assert 16 * eps * math.e <= level <= 1.5 * 16 * eps * math.e
    assert "rounding level" in fit.rounding_message and f"{level:.3g}" in fit.rounding_message
    x = np.linspace(-1.0, 1.0, 10001)
    assert np.max(np.abs(np.exp(x) - np.asarray(fit(jnp.asarray(x))))) < 1e-14
    assert not fitting.remez(jnp.exp, -1.0, 1.0, 4).at_rounding_level


def test_degree_search_finds_the_smallest_degree():
    rows = []
    fit = fitting.remez(jnp.exp, -1.0, 1.0, max_error=1e-4, progress=lambda *r: rows.append(r))
    # exp's minimax errors on [-1, 1]: 5.5e-4 at degree 4 (test above), 4.5e-5 at degree 5.
    assert fit.degree == 5 and float(fit.max_error) <= 1e-4
    assert rows == list(fit.search) and rows[-1][0] == 5 and rows[-1][2] == "fit"
    for degree, error, how in rows[:-1]:
        assert error > 1e-4 and degree < 5
    # A lower bound is never above the degree's minimax error (degree 4, fitted above).
    degree4 = float(fitting.remez(jnp.exp, -1.0, 1.0, 4).max_error)
    assert rows[4][1] <= degree4 and (rows[4][2] == "fit" or rows[4][1] > 0.3 * degree4)
    assert [r[0] for r in rows] == list(range(6))
    with pytest.raises(ValueError, match="below what float64 can reach.*rounding noise"):
        fitting.remez(jnp.exp, -1.0, 1.0, max_error=1e-20)
    with pytest.raises(ValueError, match="No degree up to 3 meets.*lower bound is above it"):
        fitting.remez(jnp.exp, -1.0, 1.0, 3, max_error=1e-6)
    with pytest.raises(ValueError, match="`max_error` must be a positive"):
        fitting.remez(jnp.exp, -1.0, 1.0, max_error=-1.0)
    with pytest.raises(ValueError, match="Give `degree`"):
        fitting.remez(jnp.exp, -1.0, 1.0)


def test_bad_functions_name_the_problem():
    with pytest.raises(ValueError, match="must be real"):
        fitting.remez(lambda z: jnp.sqrt(z.astype(jnp.complex128)), -1.0, 1.0, 2)
    with pytest.raises(ValueError, match=r"whole stretch z in \[-1.0, 0.0\]"):
        fitting.remez(fitting.Expr("log(z)"), -1.0, 1.0, 2)
    with pytest.raises(ValueError, match="not finite at z"):
        fitting.remez(lambda z: jnp.where(z > 0.5, jnp.nan, z), 0.0, 1.0, 2)
    with pytest.raises(ValueError, match="Did you mean 'sqrt'"):
        fitting.Expr("sqr(z)")


def test_exported_steps_are_kept_and_loaded(tmp_path, monkeypatch):
    # Where a compilation cache is configured, the traced step is kept (jax.export) so that
    # a new process loads it instead of tracing it; a damaged file is exported anew.
    monkeypatch.setattr(fitting._compile, "_exports_folder", lambda: tmp_path)
    traced = []

    def counted_step(*args):
        traced.append(True)
        return fitting._exchange.step(*args)

    def fit_with_a_new_process_wrapper():
        monkeypatch.setattr(fitting._remez, "_step_jit", fitting._compile.state_jit(counted_step))
        return fitting.remez(fitting.Expr("exp(z)"), 0.0, 1.0, 4)

    first = fit_with_a_new_process_wrapper()
    (kept,) = tmp_path.glob("*.jaxexport")
    assert len(traced) == 1
    loaded = fit_with_a_new_process_wrapper()
    assert len(traced) == 1  # loaded, not traced
    np.testing.assert_array_equal(loaded.coefficients, first.coefficients)
    kept.write_bytes(b"not an exported program")
    again = fit_with_a_new_process_wrapper()
    assert len(traced) == 2
    np.testing.assert_array_equal(again.coefficients, first.coefficients)
