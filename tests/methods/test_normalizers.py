"""Per-vector normalizers (eqs. 2, 4, 5) against closed forms, the erratum of eq. 4, gradients."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from compiled_checks import check_grads

import jaxnorm
import jaxnorm.paper
from jaxnorm._methods.normalizers import TAYLOR_COEFFICIENTS
from jaxnorm.testing import assert_finite_gradients, assert_unit_normals

NAMES = ("exact", "newton", "newton_printed", "taylor")
METHODS = {m.label: m for m in jaxnorm.paper.NORMALIZERS}


def test_variant_list_has_every_normalizer():
    assert set(METHODS) == set(NAMES)
    assert {type(m) for m in METHODS.values()} == {
        jaxnorm.Exact, jaxnorm.Newton, jaxnorm.paper.NewtonPrinted, jaxnorm.Taylor
    }


# Compiled once per (method, shape, dtype): eager calls would compile each operation.
normalize = eqx.filter_jit(jaxnorm.normalize)
RNG_SEED = 20061234


def test_exact_against_numpy():
    v = np.random.default_rng(RNG_SEED).normal(size=(7, 3))
    expected = v / np.linalg.norm(v, axis=-1, keepdims=True)
    np.testing.assert_allclose(normalize(v), expected, rtol=1e-14, atol=0)


@pytest.mark.parametrize("e", [1e-2, 1e-3, -1e-3])
def test_newton_and_taylor_length_error_closed_forms(e):
    # |v|^2 = 1 + e: Newton gives length sqrt(1+e)(3-(1+e))/2, Taylor sqrt(1+e)(1-e/2+3e^2/8).
    v = jnp.array([np.sqrt(1 + e), 0.0, 0.0])
    newton = float(np.linalg.norm(normalize(v, METHODS["newton"])))
    taylor = float(np.linalg.norm(normalize(v, METHODS["taylor"])))
    np.testing.assert_allclose(newton, np.sqrt(1 + e) * (2 - e) / 2, rtol=1e-14)
    np.testing.assert_allclose(taylor, np.sqrt(1 + e) * (1 - e / 2 + 3 * e * e / 8), rtol=1e-14)
    # Leading error terms: Newton -3e^2/8, Taylor +5e^3/16 (asymptotic; 10 % slack for O(e^3/e^4)).
    np.testing.assert_allclose(newton - 1, -3 * e * e / 8, rtol=0.1)
    np.testing.assert_allclose(taylor - 1, 5 * e**3 / 16, rtol=0.1)


def test_taylor_coefficients_are_the_series_of_inverse_sqrt():
    f = lambda x: x**-0.5  # noqa: E731
    d1 = jax.grad(f)(1.0)
    d2 = jax.grad(jax.grad(f))(1.0)
    np.testing.assert_allclose(
        TAYLOR_COEFFICIENTS, [f(1.0), d1, d2 / 2], rtol=1e-15
    )


def test_newton_erratum_printed_form_does_not_fix_unit_vectors():
    u = jnp.array([0.6, 0.0, 0.8])
    np.testing.assert_allclose(jaxnorm.normalize(u, METHODS["newton"]), u, rtol=1e-15)
    printed = jaxnorm.normalize(u, METHODS["newton_printed"])
    np.testing.assert_allclose(printed, 2 / 3 * u, rtol=1e-15)
    # The corrected step is stationary at unit length (Newton's quadratic convergence).
    newton = METHODS["newton"]
    length = lambda r: jnp.linalg.norm(jaxnorm.normalize(jnp.array([r, 0.0, 0.0]), newton))  # noqa: E731
    assert abs(float(jax.grad(length)(1.0))) < 1e-14
    # The printed map l -> l (3 - l^2) / 3 has no positive fixed point: iterating it shrinks.
    v = u
    for _ in range(5):
        v = jaxnorm.normalize(v, METHODS["newton_printed"])
    assert float(jnp.linalg.norm(v)) < 0.5


@pytest.mark.parametrize("name", NAMES)
def test_zero_and_nan_inputs(name):
    zero = jnp.zeros(3)
    np.testing.assert_array_equal(jaxnorm.normalize(zero, METHODS[name]), np.zeros(3))
    # forward and reverse mode at the zero vector; tangents of 3 per component too (a power
    # of two scale at zero once carried them into overflow and inf * 0 = NaN)
    for stretch in (1.0, 3.0):
        check = assert_finite_gradients(
            lambda v: jaxnorm.normalize(stretch * v, METHODS[name]), zero, jit=False
        )
        np.testing.assert_array_equal(check.value, 0.0)
    out = jaxnorm.normalize(jnp.array([jnp.nan, 0.0, 1.0]), METHODS[name])
    assert np.all(np.isnan(np.asarray(out)[:1]))


@eqx.filter_jit
def both_layouts(v, method):
    """`normalize` ((..., 3) layout) and the method called component-first, one program."""
    return jaxnorm.normalize(v, method), method(jnp.moveaxis(v, -1, 0))


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("batch", [(), (1,), (3, 1, 2)])
@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
def test_dtype_and_batch_shapes(name, batch, dtype):
    rng = np.random.default_rng(RNG_SEED)
    v = jnp.asarray(1 + 0.05 * rng.normal(size=batch + (3,)), dtype)
    method = METHODS[name]
    out, component_first = both_layouts(v, method)
    assert out.shape == batch + (3,) and out.dtype == dtype
    if method.unit_output:
        assert_unit_normals(out)  # within 16 ulps of the dtype
    assert component_first.dtype == dtype
    np.testing.assert_allclose(jnp.moveaxis(component_first, 0, -1), out, rtol=1e-6)


@pytest.mark.parametrize("name", NAMES)
def test_jit_vmap_grad_and_check_grads(name):
    # (3, 2) inside, as the interpolator tests
    v = jnp.asarray(1 + 0.1 * np.random.default_rng(RNG_SEED).normal(size=(2, 3)))
    f = lambda v: jaxnorm.normalize(v, METHODS[name])  # noqa: E731
    np.testing.assert_allclose(jax.jit(f)(v), f(v), rtol=1e-14)
    np.testing.assert_allclose(jax.vmap(f)(v), f(v), rtol=1e-14)
    assert_finite_gradients(lambda v: jnp.sum(f(v) ** 2), v, jit=False)
    check_grads(f, (v,), order=2, modes=("fwd", "rev"))


def test_unit_output_flags():
    assert jaxnorm.Exact().unit_output
    for name in ("newton", "newton_printed", "taylor"):
        assert not METHODS[name].unit_output


def test_unknown_method_raises():
    with pytest.raises(ValueError, match="normalizer object"):
        jaxnorm.normalize(jnp.ones(3), "newton")


def test_unscaled_linear_is_eq2_as_printed_and_equals_the_robust_one_on_unit_ends():
    # The speed claims time `Linear(scaled=False)` as the paper's classic; it must compute the
    # same normals as the robust default wherever eq. 2 as printed is valid (unit ends), and
    # fail where only the scaling helps (squared length overflows float32).
    ends = np.random.default_rng(7).normal(size=(2, 64, 3)).astype(np.float32)
    na, nb = (jnp.asarray(e / np.linalg.norm(e, axis=-1, keepdims=True)) for e in ends)
    t = jnp.linspace(0.0, 1.0, 64, dtype=jnp.float32)
    interpolate = eqx.filter_jit(jaxnorm.interpolate)
    robust = interpolate(na, nb, t, jaxnorm.Linear())
    classic = interpolate(na, nb, t, jaxnorm.Linear(scaled=False))
    np.testing.assert_allclose(np.asarray(classic), np.asarray(robust), atol=2e-7)
    assert jaxnorm.Linear(scaled=False).label == "linear[unscaled]"
    assert jaxnorm.Linear().label == "linear"
    big = jnp.float32([[1e30, 0.0, 0.0]])
    other = jnp.float32([[0.0, 1e30, 0.0]])
    half = jnp.float32([0.5])
    assert_unit_normals(interpolate(big, other, half, jaxnorm.Linear()), atol=1e-6)
    unscaled = interpolate(big, other, half, jaxnorm.Linear(scaled=False))
    assert not np.isclose(np.linalg.norm(np.asarray(unscaled)), 1.0)
