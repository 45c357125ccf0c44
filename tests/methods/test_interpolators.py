"""Span interpolators (eqs. 6-13) against an independent float64 SLERP, the identities C4 and
C9, edge cases, gradients, transformations and properties."""

import functools
import math

import equinox as eqx
import hypothesis.strategies as st
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from compiled_checks import check_grads, compiled
from hypothesis import given, settings

import jaxnorm
from fitting import horner
from jaxnorm._methods.slerp import any_perpendicular
from jaxnorm._numerics import dot
from jaxnorm.testing import (
    angle_degrees,
    assert_close_to_slerp,
    assert_finite_gradients,
    assert_unit_normals,
    end_normals_at,
    reference_slerp,
    strategies,
)

# (id, method object); the ids are the methods' canonical labels
CONFIGS = [
    (m.label, m)
    for m in (
        jaxnorm.Linear(),
        jaxnorm.Slerp(),
        jaxnorm.Dichotomy(),
        jaxnorm.Dichotomy(renormalize=True),
        jaxnorm.Dichotomy(jaxnorm.EQ8),
        jaxnorm.Dichotomy(jaxnorm.EQ9),
        jaxnorm.Quadratic(),
        jaxnorm.Quadratic(jaxnorm.EQ9),
        jaxnorm.Spherical(),
        jaxnorm.SphericalRecurrence(m=8),
    )
]
IDS = [c[0] for c in CONFIGS]
BY_ID = dict(CONFIGS)

# Compiled once per (method, shapes) and shared by the tests below: eager op-by-op calls would
# compile a tiny XLA program per primitive and shape.
interpolate = eqx.filter_jit(lambda na, nb, t, method: jaxnorm.interpolate(na, nb, t, method))
domain_violation = eqx.filter_jit(jaxnorm.domain_violation)


@eqx.filter_jit
def both_layouts(na, nb, t, method):
    """`interpolate` ((..., 3) layout) and the method called component-first, one program."""
    out = jaxnorm.interpolate(na, nb, t, method)
    return out, method(jnp.moveaxis(na, -1, 0), jnp.moveaxis(nb, -1, 0), t)


@eqx.filter_jit
def along_span(method, na, nb, t0, dt, length: int):
    return method.along_span(na, nb, t0, dt, length)


def unit(v):
    """numpy vectors `(..., 3)` to unit length, as a jax array (no eager jax op)."""
    return jnp.asarray(v / np.linalg.norm(v, axis=-1, keepdims=True))


EXACT_ARC = {"slerp", "spherical", "spherical_recurrence[m=8]", "dichotomy[renormalize]"}


# Measured worst angular errors (degrees) against float64 SLERP on psi in [0, 45] / [0, 90]
# (see jaxnorm demo); the bounds below sit just above them, so a regression fails.
BOUNDS = {
    "linear": (0.46, 4.08),
    "slerp": (1e-12, 1e-12),
    "dichotomy": (2e-6, 1.5e-5),
    "dichotomy[renormalize]": (2e-6, 1.5e-5),
    "dichotomy[eq8]": (1e-2, 1.2),
    "dichotomy[eq9]": (9e-3, 0.46),
    "quadratic": (0.22, 1.65),
    "quadratic[eq9]": (0.22, 1.05),
    "spherical": (1e-12, 1e-12),
    "spherical_recurrence[m=8]": (1e-11, 1e-11),
}


@pytest.mark.parametrize("cid,method", CONFIGS, ids=IDS)
def test_against_float64_slerp_sweep(cid, method):
    bound_45, bound_90 = BOUNDS[cid]
    # psi every 3 deg in [0, 90]; the recurrence is compared at its m + 1 pixels
    result = assert_close_to_slerp(method, max_angle_deg=bound_90, num_psi=31, num_t=37)
    error_45 = result.angle_error_deg[result.psi_deg <= 45].max()
    print(f"{cid}: max angle error {error_45:.3e} deg (psi<=45), {result.max_angle_deg:.3e} (<=90)")
    assert error_45 <= bound_45
    if method.recurrent:  # the sweep ran the scanline loop; the pointwise call too, at its pixels
        na, nb = (e[:, None] for e in end_normals_at(result.psi_deg))
        t = np.arange(method.m + 1) / method.m
        out = interpolate(na, nb, np.broadcast_to(t, (31, t.size)), method)
        error = angle_degrees(out, reference_slerp(na, nb, t))
        assert error.max() <= bound_90 and error[result.psi_deg <= 45].max() <= bound_45


def test_linear_error_closed_form():
    # lerp direction is at atan2(t sin psi, 1 - t + t cos psi) from na; slerp at t psi.
    psi = np.radians(np.linspace(1, 170, 40))[:, None]
    t = np.linspace(0, 1, 21)[None]
    na, nb = end_normals_at(np.degrees(psi[:, 0]))
    t_grid = np.broadcast_to(t, (40, 21))
    out = np.asarray(interpolate(na[:, None], nb[:, None], t_grid, BY_ID["linear"]))
    expected = np.degrees(np.abs(np.arctan2(t * np.sin(psi), 1 - t + t * np.cos(psi)) - t * psi))
    np.testing.assert_allclose(
        angle_degrees(out, reference_slerp(na[:, None], nb[:, None], t)), expected, atol=1e-9
    )


# ---- identities the paper relies on ---------------------------------------------------------


@pytest.mark.parametrize("psi_degrees", [1.0, 30.0, 45.0, 89.0, 120.0])
def test_c4_z_recurrence_of_eq7(psi_degrees):
    psi = math.radians(psi_degrees)
    z = 2 * math.cos(psi)  # z_1 = 2 Na.Nb
    for n in range(1, 12):
        printed = math.sqrt(2 * (1 + math.cos(psi / 2 ** (n - 1))))  # the paper's z_(2^n)
        assert abs(printed - 2 * math.cos(psi / 2**n)) < 1e-14
        z = math.sqrt(2 + z)  # the denominator is the next z
        assert abs(z - printed) < 1e-14


def test_c4_dichotomy_nodes_are_exact_bisectors():
    psi = np.linspace(5, 175, 18)
    na, nb = end_normals_at(psi)
    t = np.arange(65) / 64  # dyadic points: binary nodes at depth 6
    out = np.asarray(
        interpolate(na[:, None], nb[:, None], np.broadcast_to(t, (18, 65)), jaxnorm.Dichotomy())
    )
    reference = reference_slerp(na[:, None], nb[:, None], t)
    np.testing.assert_allclose(out, reference, atol=1e-13)


def test_c9_cosine_identity_and_recurrence_reproduces_eq12():
    phi = np.linspace(0.01, 0.3, 7)[:, None]
    k = np.arange(1, 40)[None]
    np.testing.assert_allclose(
        np.cos((k + 1) * phi) + np.cos((k - 1) * phi), 2 * np.cos(phi) * np.cos(k * phi), atol=1e-14
    )
    np.testing.assert_allclose(
        np.sin((k + 1) * phi) + np.sin((k - 1) * phi), 2 * np.cos(phi) * np.sin(k * phi), atol=1e-14
    )
    na, nb = end_normals_at(np.array([10.0, 60.0, 90.0]))
    na_c, nb_c = jnp.asarray(na.T), jnp.asarray(nb.T)
    t0 = jnp.array([0.0, 0.1, 0.25])
    dt = jnp.array([1 / 16, 1 / 40, 0.03])
    recurrence = along_span(jaxnorm.SphericalRecurrence(), na_c, nb_c, t0, dt, 25)
    direct = along_span(jaxnorm.Spherical(), na_c, nb_c, t0, dt, 25)
    assert recurrence.shape == (3, 25, 3)
    np.testing.assert_allclose(recurrence, direct, atol=1e-13)


def test_spherical_recurrence_float32_drift_is_bounded_and_grows():
    na, nb = end_normals_at(np.array([90.0]))
    na_c, nb_c = jnp.asarray(na.T, jnp.float32), jnp.asarray(nb.T, jnp.float32)
    method = jaxnorm.SphericalRecurrence()
    errors = []
    for m in (16, 1024):
        out = along_span(
            method, na_c, nb_c, jnp.zeros(1, jnp.float32), jnp.full(1, 1 / m, jnp.float32), m + 1
        )
        assert out.dtype == jnp.float32
        ref = reference_slerp(na, nb, np.arange(m + 1)[:, None] / m)
        errors.append(angle_degrees(np.moveaxis(np.asarray(out), 0, -1), ref).max())
    print(f"float32 eq. 13 drift at 90 deg: m=16 {errors[0]:.2e} deg, m=1024 {errors[1]:.2e} deg")
    assert errors[0] < 1e-3 and errors[1] > errors[0]


def test_quadratic_passes_through_its_three_points():
    na, nb = end_normals_at(np.array([20.0, 70.0, 150.0]))
    for t, expected in ((0.0, na), (1.0, nb)):
        np.testing.assert_allclose(
            interpolate(na, nb, t, jaxnorm.Quadratic()), expected, atol=1e-15
        )
    bisector = (na + nb) / np.linalg.norm(na + nb, axis=-1, keepdims=True)
    midpoint = interpolate(na, nb, 0.5, jaxnorm.Quadratic())
    np.testing.assert_allclose(midpoint, bisector, atol=1e-15)


def test_eq8_eq9_errors_on_the_documented_domain():
    low, high = jaxnorm.Z_DOMAIN
    assert (low, high) == (math.sqrt(2), 2.0)
    z = np.linspace(low, high, 20001)
    exact = 1 / np.sqrt(2 + z)
    # Evidence for the domain: the best (minimax) line of the convex 1/sqrt(2 + z) has the
    # secant slope and equioscillates; on [sqrt 2, 2] it is 0.6400 - 0.0703 z with relative
    # error 0.12 %, the paper's figure for eq. 8, and rounds to the printed 0.64 - 0.07 z.
    slope = (exact[-1] - exact[0]) / (high - low)
    residual = exact - slope * z
    intercept = (residual.max() + residual.min()) / 2
    best = intercept + slope * z
    relative = np.abs(best / exact - 1).max()
    print(f"minimax line on Z_DOMAIN: {intercept:.4f} {slope:+.4f} z, rel. error {relative:.3%}")
    assert round(intercept, 2) == 0.64 and round(slope, 2) == -0.07
    assert 0.0011 < relative < 0.0013
    jit_horner = jax.jit(horner)
    eq8 = np.abs(np.asarray(jit_horner(jnp.asarray(jaxnorm.EQ8.coefficients), z)) - exact).max()
    eq9 = np.abs(np.asarray(jit_horner(jnp.asarray(jaxnorm.EQ9.coefficients), z)) - exact).max()
    print(f"printed eq. 8 max abs error on Z_DOMAIN: {eq8:.3e}; eq. 9: {eq9:.3e}")
    # As printed (2-digit coefficients) neither meets its stated bound (5e-4, 2e-5) there:
    # eq. 8 errs 1.13e-3 near z = 1.65, eq. 9 1.0e-3 at z = 2. Recorded here; the fitting
    # package settles claims C5-C6.
    assert 1.0e-3 < eq8 < 1.2e-3
    assert 0.9e-3 < eq9 < 1.1e-3


@pytest.mark.parametrize(
    "method",
    [jaxnorm.Dichotomy(jaxnorm.EQ9), jaxnorm.Quadratic(jaxnorm.EQ8)],
    ids=lambda m: m.label,
)
def test_out_of_domain_flags(method):
    na, nb = end_normals_at(np.array([0.0, 30.0, 45.0 - 1e-6, 46.0, 90.0, 180.0]))
    flags = np.asarray(domain_violation(na, nb, method))
    np.testing.assert_array_equal(flags, [False, False, False, True, True, True])
    nan = np.asarray(domain_violation(np.array([np.nan, 0, 1.0]), nb[0], method))
    assert nan.item()
    exact = np.asarray(domain_violation(na, nb, type(method)()))
    assert exact.shape == (6,) and not exact.any()


# ---- edge cases -----------------------------------------------------------------------------


@pytest.mark.parametrize("cid,method", CONFIGS, ids=IDS)
def test_edge_cases(cid, method):
    """na == nb, na == -nb, zero and non-unit ends in one batch (one gradient evaluation)."""
    n = jnp.array([0.0, 0.6, 0.8])
    m = jnp.array([0.48, 0.6, 0.64])
    zero = jnp.zeros(3)
    pairs = [(m, m), (n, -n), (zero, n), (n, zero), (zero, zero), (2 * n, 0.5 * m)]
    na = jnp.stack([a for a, _ in pairs])[:, None]  # (6, 1, 3)
    nb = jnp.stack([b for _, b in pairs])[:, None]
    t = jnp.broadcast_to(jnp.array([0.0, 0.25, 0.5, 0.75, 1.0]), (6, 5))
    # eager (jit=False): these derivative programs compile slower than the op-by-op kernels
    check = assert_finite_gradients(
        lambda na, nb, t: jaxnorm.interpolate(na, nb, t, method), na, nb, t, jit=False
    )
    out = np.asarray(check.value)
    equal, opposite = out[0], out[1]
    # na == nb: the end normal itself. Loose for eqs. 8-9: their factor errors (1e-3 at
    # z = 2) compound over the 6 halvings.
    np.testing.assert_allclose(equal, jnp.broadcast_to(m, (5, 3)), atol=5e-3)
    if cid in EXACT_ARC | {"linear", "dichotomy", "quadratic"}:
        np.testing.assert_allclose(equal, jnp.broadcast_to(m, (5, 3)), atol=1e-15)
    # na == -nb: linear gives the zero vector at t = 1/2; every other method passes through
    # the documented perpendicular there, and the exact-arc methods make a unit half turn.
    if cid == "linear":
        np.testing.assert_array_equal(opposite[2], 0)
    else:
        perpendicular = np.asarray(any_perpendicular(n))
        np.testing.assert_allclose(abs(perpendicular @ n), 0, atol=1e-15)
        middle = opposite[2]
        np.testing.assert_allclose(middle / np.linalg.norm(middle), perpendicular, atol=1e-12)
    if cid in EXACT_ARC:
        assert_unit_normals(opposite, atol=1e-12)
        np.testing.assert_allclose(opposite @ np.asarray(n), np.cos(np.pi * t[1]), atol=1e-12)
    # NaN input gives NaN output (no exception, no silent number).
    nan = np.asarray(interpolate(jnp.array([jnp.nan, 0.0, 1.0]), n, 0.3, method))
    assert np.isnan(nan).any()


# ---- transformations, dtypes, shapes, gradients ----------------------------------------------


@pytest.mark.parametrize("cid,method", CONFIGS, ids=IDS)
def test_dtype_and_batch(cid, method):
    # a scalar, several batch axes with a singleton, and float64 at the (3, 2) component-first
    # shape of test_check_grads; random ends from numpy (the property does not depend on them)
    rng = np.random.default_rng(20061234)
    cases = [((), jnp.float32), ((3, 1, 2), jnp.float32), ((2,), jnp.float64)]
    for batch, dtype in cases:
        na = unit(rng.normal(size=batch + (3,)))
        nb = unit(np.asarray(na) + 0.5 * rng.normal(size=batch + (3,)))
        na, nb = na.astype(dtype), nb.astype(dtype)
        t = jnp.asarray(rng.uniform(size=batch), dtype)
        out, component_first = both_layouts(na, nb, t, method)
        assert out.shape == batch + (3,) and out.dtype == dtype
        assert component_first.shape == (3,) + batch and component_first.dtype == dtype
        np.testing.assert_allclose(jnp.moveaxis(component_first, 0, -1), out, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("cid,method", CONFIGS, ids=IDS)
def test_jit_vmap_and_renderer_layout(cid, method):
    rng = np.random.default_rng(20061234)
    # N = 2: the shapes of test_check_grads
    na = unit(rng.normal(size=(2, 3)))
    nb = unit(np.asarray(na) + 0.4 * rng.normal(size=(2, 3)))
    t = jnp.asarray(rng.uniform(size=2))
    eager = method(na.T, nb.T, t)  # (3, N) arrays, t (N,): the renderer's layout
    assert eager.shape == (3, 2)
    np.testing.assert_allclose(eqx.filter_jit(method)(na.T, nb.T, t), eager, rtol=1e-13, atol=1e-15)
    vmapped = jax.vmap(method, in_axes=(1, 1, 0), out_axes=1)(na.T, nb.T, t)
    np.testing.assert_allclose(vmapped, eager, rtol=1e-13, atol=1e-15)


# Every registered method (the dichotomy's eq. 8 and renormalized variants differ from these
# only by the polynomial and normalize_exact, both differentiated in other configurations).
GRAD_CONFIGS = [c for c in CONFIGS if c[0] not in ("dichotomy[eq8]", "dichotomy[renormalize]")]


@pytest.mark.parametrize("cid,method", GRAD_CONFIGS, ids=[c[0] for c in GRAD_CONFIGS])
def test_check_grads(cid, method):
    na = unit(np.array([[0.3, 0.5, 0.8], [0.1, -0.2, 0.95]]))
    nb = unit(np.array([[0.6, 0.2, 0.7], [0.4, 0.1, 0.9]]))
    # Away from the kinks: dichotomy's t = k/64 breakpoints, the recurrence's pixel rounding.
    t = jnp.array([0.3109, 0.7193])
    # check_grads of tests/compiled_checks.py: jax's, with each evaluated function compiled.
    if method.recurrent:  # piecewise constant in t: differentiate with respect to the ends only
        f = lambda a, b: method(a, b, t)  # noqa: E731
        check_grads(f, (na.T, nb.T), order=2, modes=("fwd", "rev"))
    else:
        check_grads(method, (na.T, nb.T, t), order=2, modes=("fwd", "rev"))


@pytest.mark.parametrize("method", [jaxnorm.Slerp(), jaxnorm.Spherical()], ids=lambda m: m.label)
def test_check_grads_at_equal_ends(method):
    # The series branch makes values and first and second derivatives correct at psi = 0.
    n = unit(np.array([0.3, 0.5, 0.8]))
    pair = jnp.stack([n, n], axis=1)  # (3, 2): the shapes of test_check_grads (cached kernels)
    t = jnp.array([0.3, 0.3])
    check_grads(method, (pair, pair, t), order=2, modes=("fwd", "rev"), eps=1e-4)
    # At na == nb, along the sphere (tangent plane P) both move like the lerp: d/dnb P = t P.
    # (Off the sphere they differ: eq. 12 removes the na component of nb.)
    jac = compiled(jax.jacfwd(method, argnums=1))(n, n, jnp.array(0.3))
    tangent = np.eye(3) - np.outer(n, n)
    np.testing.assert_allclose(jac @ tangent, 0.3 * tangent, atol=1e-12)


@pytest.mark.parametrize("family", [jaxnorm.Dichotomy, jaxnorm.Quadratic], ids=lambda c: c.name)
def test_coefficients_are_differentiable(family):
    # traced coefficients (a jax array), as a user training them passes them
    coefficients = jnp.asarray(jaxnorm.EQ9.coefficients)
    method = family(jaxnorm.PolynomialFactor(coefficients, jaxnorm.Z_DOMAIN))
    na, nb = (jnp.asarray(x.T) for x in end_normals_at(np.array([30.0])))

    def loss(method):
        out = method(na, nb, jnp.array([0.37]))
        return jnp.sum((dot(out, out) - 1) ** 2)

    grads = assert_finite_gradients(loss, method, modes="rev").gradient[0]
    assert grads.factor.coefficients.shape == (3,) and np.any(grads.factor.coefficients != 0)


# ---- hypothesis properties --------------------------------------------------------------------

@functools.cache
def _jitted(cid):
    return jax.jit(lambda na, nb, t: jaxnorm.interpolate(na, nb, t, BY_ID[cid]))


SETTINGS = settings(max_examples=15, deadline=None, derandomize=True)


@pytest.mark.parametrize("cid,method", CONFIGS, ids=IDS)
@SETTINGS
@given(pair=strategies.normal_pairs(), t=st.floats(0, 1), rotation=strategies.rotations())
def test_properties(cid, method, pair, t, rotation):
    na, nb = pair
    interpolate = _jitted(cid)
    out = np.asarray(interpolate(na, nb, t))
    assert np.all(np.isfinite(out))
    antiparallel = na @ nb < -1 + 1e-12
    if method.unit_output and not (cid == "linear" and antiparallel):
        assert_unit_normals(out, atol=1e-12)
    if not antiparallel:  # the perpendicular chosen at psi = pi is not rotation equivariant
        rotated = np.asarray(interpolate(rotation @ na, rotation @ nb, t))
        np.testing.assert_allclose(rotated, rotation @ out, atol=1e-11)
        if not method.recurrent:  # the recurrence runs from na: no na <-> nb symmetry
            swapped = np.asarray(interpolate(nb, na, 1 - t))
            np.testing.assert_allclose(swapped, out, atol=1e-11)


def test_unit_output_flags():
    assert jaxnorm.Linear().unit_output and jaxnorm.Slerp().unit_output
    assert jaxnorm.Spherical().unit_output and jaxnorm.SphericalRecurrence().unit_output
    assert not jaxnorm.Dichotomy().unit_output
    assert jaxnorm.Dichotomy(renormalize=True).unit_output
    assert not jaxnorm.Dichotomy(jaxnorm.EQ9, renormalize=True).unit_output
    assert not jaxnorm.Quadratic().unit_output


def test_bad_options_raise():
    with pytest.raises(ValueError, match="factor object"):
        jaxnorm.Dichotomy("eq9")  # names are the command line's; the library takes objects
    with pytest.raises(ValueError, match="1-D"):
        jaxnorm.PolynomialFactor(jnp.ones((2, 2)), jaxnorm.Z_DOMAIN)
    with pytest.raises(ValueError, match="domain"):
        jaxnorm.PolynomialFactor([0.6, -0.1], (2.0, 1.0))
    with pytest.raises(ValueError, match="finite"):
        jaxnorm.PolynomialFactor([0.6, float("nan")], jaxnorm.Z_DOMAIN)
    with pytest.raises(ValueError, match="interpolator object"):
        jaxnorm.interpolate(jnp.ones(3), jnp.ones(3), 0.5, "slerp")
    with pytest.raises(ValueError, match="depth"):
        jaxnorm.Dichotomy(depth=-1)
    with pytest.raises(ValueError, match="span length"):
        jaxnorm.SphericalRecurrence(m=0)
    with pytest.raises(ValueError, match="interpolator object"):
        jaxnorm.interpolate(jnp.ones(3), jnp.ones(3), 0.5, jaxnorm.Exact())  # a normalizer
