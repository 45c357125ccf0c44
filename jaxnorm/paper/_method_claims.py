"""Claim rows C1-C4 and the C9 identity for the claims table (`jaxnorm.paper.claims_table`),
recomputed live (C1 worked example, C2 operation counts from jaxprs, C3 accuracy of eqs. 4-5,
C4 and C9 identities, in float64 where x64 is enabled), on the machine running them. The speed
claims C7-C10 come from `jaxnorm.paper._speed_claims` (`speed_claims` here types its rows).
"""


import jax
import jax.numpy as jnp
import numpy as np

from ._rows import ClaimRow, Verdict, this_machine


def _row(id, statement, paper, measured, verdict, evidence):
    return ClaimRow(id, statement, paper, measured, Verdict(verdict), evidence, this_machine())


def _float_dtype():
    return jnp.float64 if jax.config.jax_enable_x64 else jnp.float32


# ----------------------------------------------------------------------------------- C1
def _c1() -> dict:
    from ._example import worked_example

    ex = worked_example()
    c, p = ex["computed"], ex["printed"]
    exact_unit = np.asarray(c["unit_normal"])
    printed_unit = np.asarray(p["unit_normal"])
    point_ok = np.allclose(c["point"], p["point"], atol=1e-6)
    normal_ok = np.allclose(c["normal"], p["normal"], atol=1e-6)
    length_ok = round(c["length"], 1) == p["length"]
    unit_error = float(np.max(np.abs(exact_unit - printed_unit)))
    unit_ok = unit_error <= 5e-7  # six printed decimals
    measured = {
        "point": c["point"], "normal": c["normal"], "length": c["length"],
        "unit_normal": c["unit_normal"], "printed_unit_length": ex["printed_unit_length"],
        "unit_normal_max_abs_error": unit_error,
        "summary": (
            f"point {'matches' if point_ok else 'differs'}, normal "
            f"{'matches' if normal_ok else 'differs'}; length sqrt(96) = {c['length']:.6f} "
            f"(printed 9.8, {'correct' if length_ok else 'wrong'} to its 2 digits); the "
            f"printed unit normal is the normal / 9.8 (the rounded length), off by "
            f"{unit_error:.2g} per component at 6 printed decimals and of length "
            f"{ex['printed_unit_length']:.5f}; exact (-1, -2, 1)/sqrt(6)"
        ),
    }
    verdict = "holds" if (point_ok and normal_ok and length_ok and unit_ok) else "fails"
    return _row("C1", "worked example of eqs. 1-2: V = [2s, t^2, 4 + 2st] at s = 2, t = 1 gives "
                "the point (4, 1, 8), normal (-4, -8, 4), length 9.8, unit normal "
                "(-0.408163, -0.816326, 0.408163)", dict(p), measured, verdict,
                "jaxnorm.surface_normal (autodiff, float64); jaxnorm/paper/_example.py; tests")


# ----------------------------------------------------------------------------------- C2
def _c2() -> dict:
    from jaxnorm import Exact, Newton

    from ._opcount import PAPER_OP_COUNTS, count_ops, method_op_counts, paper_classic_normalize

    vector = jax.ShapeDtypeStruct((3,), jnp.float32)
    classic_form = count_ops(paper_classic_normalize, vector).arithmetic()
    newton = method_op_counts(Newton()).arithmetic()
    exact = method_op_counts(Exact(scaled=False)).arithmetic()
    classic_ok = classic_form == PAPER_OP_COUNTS["classic"]
    newton_ok = newton == PAPER_OP_COUNTS["newton"]
    measured = {
        "classic v / sqrt(v.v), counted from its jaxpr": classic_form,
        "eq. 4 (jaxnorm 'newton'), counted from its jaxpr": newton,
        "jaxnorm 'exact' unscaled (one reciprocal, three multiplies, zero guard)": exact,
        "summary": (
            f"classic form: {classic_form} ({'=' if classic_ok else '!='} paper); eq. 4: "
            f"{newton} ({'=' if newton_ok else '!='} paper). jaxnorm's exact normalizer "
            f"trades 2 of the 3 divisions for multiplications: {exact}"
        ),
    }
    return _row("C2", "classic normalization costs 3 divisions, 3 multiplications, 2 additions "
                "and a square root; eq. 4 costs 1 division, 6 multiplications, 3 additions",
                dict(PAPER_OP_COUNTS), measured,
                "holds" if classic_ok and newton_ok else "fails",
                "jaxnorm.count_ops / jaxnorm.method_op_counts (jaxprs); "
                "experiments/results/speed.json (operation_counts beside time per normal)")


# ----------------------------------------------------------------------------------- C3
def _c3() -> dict:
    from jaxnorm import Newton, Taylor

    from .._methods.normalizers import NewtonPrinted
    from .._numerics import norm

    dtype = _float_dtype()
    limit = 0.5 / 255  # half an 8-bit grey level of diffuse intensity
    psis = np.arange(0.0, 90.0 + 1e-9, 0.5)
    # the lerped normal's shortest length on a span of angle psi is cos(psi / 2) (mid-span)
    lengths = np.cos(np.radians(psis) / 2)
    v = jnp.asarray(np.stack([lengths, 0 * lengths, 0 * lengths]), dtype)
    table = {}
    for name, method in (("newton (eq. 4 corrected)", Newton()),
                         ("newton_printed (eq. 4 as printed)", NewtonPrinted()),
                         ("taylor (eq. 5)", Taylor())):
        # one compiled program per method (eagerly, every operation would compile on its own)
        err = np.abs(np.asarray(jax.jit(lambda v, m=method: norm(m(v)))(v), np.float64) - 1)
        bad = np.flatnonzero(err > limit)
        usable = float(psis[-1] if bad.size == 0 else (psis[bad[0] - 1] if bad[0] else 0.0))
        table[name] = {
            "length_error_at_psi_deg": {str(a): float(err[int(np.argmin(np.abs(psis - a)))])
                                        for a in (5, 15, 30, 45, 90)},
            "usable_up_to_psi_deg(error<0.5/255)": usable,
        }
    newton_usable = table["newton (eq. 4 corrected)"]["usable_up_to_psi_deg(error<0.5/255)"]
    taylor_usable = table["taylor (eq. 5)"]["usable_up_to_psi_deg(error<0.5/255)"]
    holds = newton_usable < 90 and taylor_usable < 90
    table["summary"] = (
        f"length error of one normalization of the lerped normal (length >= cos(psi/2)): "
        f"visible (> 0.5/255) beyond psi = {newton_usable:g} deg for eq. 4 and "
        f"{taylor_usable:g} deg for eq. 5, so neither serves the paper's 0-90 deg range; the "
        f"printed eq. 4 maps unit vectors to 2/3 of themselves (erratum). Within the measured "
        f"average triangle (pixel-weighted mean psi ~ 5 deg, see spans.json) both are fine."
    )
    return _row("C3", "eq. 4 (Newton step) has large absolute errors that limit it for shading; "
                "eq. 5 (Lyon's Taylor series) is hardware-friendly but not accurate enough",
                "qualitative", table, "holds" if holds else "fails",
                "jaxnorm.normalize methods 'newton', 'newton_printed', 'taylor' on lerped "
                "normals; experiments/results/accuracy.json (normalizers)")


# ----------------------------------------------------------------------------------- C4
def _c4() -> dict:
    from jaxnorm import Dichotomy, Slerp

    dtype = _float_dtype()
    psi = np.radians(np.linspace(1.0, 179.0, 179))
    n = np.arange(1, 11)[:, None]
    printed_z = np.sqrt(2 * (1 + np.cos(psi[None] / 2.0 ** (n - 1))))
    half_angle = 2 * np.cos(psi[None] / 2.0**n)
    identity_error = float(np.max(np.abs(printed_z - half_angle)))
    closed_n0 = np.sqrt(2 * (1 + np.cos(2 * psi)))  # printed form at n = 0
    n0_agrees = np.abs(closed_n0 - 2 * np.cos(psi)) < 1e-9
    n0_limit = float(np.degrees(psi[n0_agrees].max()))
    # the method built on the identity reproduces SLERP at t = 1/2^k
    na = jnp.asarray(np.stack([np.ones_like(psi), 0 * psi, 0 * psi]), dtype)
    nb = jnp.asarray(np.stack([np.cos(psi), np.sin(psi), 0 * psi]), dtype)
    worst = 0.0
    difference = jax.jit(lambda na, nb, t: Dichotomy(depth=6)(na, nb, t) - Slerp()(na, nb, t))
    for k in range(1, 7):
        t = jnp.full(psi.shape, 2.0**-k, dtype)
        d = np.asarray(difference(na, nb, t))
        worst = max(worst, float(np.max(np.abs(d))))
    # Six levels of rounding, ill-conditioned near psi = 180 deg (the bisector of nearly
    # opposite normals): a few hundred eps is rounding, not a failed identity.
    tol = 1e-10 if dtype == jnp.float64 else 1e-4
    holds = identity_error < 1e-12 and worst < tol
    measured = {
        "max |z_printed - 2 cos(psi / 2^n)|, n = 1..10, psi 1..179 deg": identity_error,
        "printed closed form at n = 0 equals 2 cos psi only up to psi (deg)": n0_limit,
        "max |dichotomy - SLERP| at t = 1/2^k, k = 1..6": worst,
        "summary": (
            "z_(2^n) = sqrt(2 (1 + cos(psi / 2^(n-1)))) = 2 cos(psi / 2^n) (half-angle formula), "
            "so |Na + N_(1/2^n)| = sqrt(2 + z_(2^n)) and eq. 7 gives the unit bisector; the "
            "recurrence z_(2^(n+1)) = sqrt(2 + z_(2^n)) starts from z_1 = 2 Na.Nb (the printed "
            f"closed form at n = 0 gives 2|cos psi|, right only up to {n0_limit:g} deg)"
        ),
    }
    return _row("C4", "the identity behind eq. 7: (Na + N_(1/2^n)) / sqrt(2 + z_(2^n)) with "
                "z_(2^n) = sqrt(2 (1 + cos(psi / 2^(n-1)))) is the next halving normal",
                "eq. 7", measured, "holds" if holds else "fails",
                "closed-form check and jaxnorm 'dichotomy' vs 'slerp' (float64 when x64 is on)")


# ----------------------------------------------------------------------------------- C9
def _c9_identity() -> dict:
    from jaxnorm import Spherical, SphericalRecurrence

    dtype = _float_dtype()
    psi = np.radians(np.array([1.0, 10.0, 45.0, 90.0, 150.0]))
    m = 64
    na = jnp.asarray(np.stack([np.ones_like(psi), 0 * psi, 0 * psi]), dtype)
    nb = jnp.asarray(np.stack([np.cos(psi), np.sin(psi), 0 * psi]), dtype)
    t0 = jnp.zeros(psi.shape, dtype)
    dt = jnp.full(psi.shape, 1.0 / m, dtype)
    rec, direct = (
        np.asarray(jax.jit(lambda *a, f=method: f.along_span(*a, m + 1))(na, nb, t0, dt))
        for method in (SphericalRecurrence(), Spherical())
    )
    err = float(np.max(np.abs(rec - direct)))
    # the trigonometric identity itself: N(k+1) + N(k-1) = 2 cos(phi) N(k)
    phi = psi / m
    k = np.arange(1, m)[:, None]
    lhs = np.cos((k + 1) * phi) + np.cos((k - 1) * phi)
    rhs = 2 * np.cos(phi) * np.cos(k * phi)
    trig = float(np.max(np.abs(lhs - rhs)))
    tol = 1e-9 if dtype == jnp.float64 else 1e-3
    return _row("C9 (identity)", "eq. 13, N(t+1) = 2 N(t) cos(phi) - N(t-1), follows from "
                "eq. 12, N(t) = Na cos(t phi) + Nk sin(t phi)", "eq. 12 -> eq. 13",
                {"max |cos((k+1)phi) + cos((k-1)phi) - 2 cos(phi) cos(k phi)|": trig,
                 f"max |recurrence - direct eq. 12| over m = {m} pixels, psi 1-150 deg": err,
                 "dtype": str(jnp.dtype(dtype)),
                 "summary": "cos(a + b) + cos(a - b) = 2 cos a cos b (and the same for sin) "
                            "gives eq. 13 exactly; numerically the recurrence tracks eq. 12 to "
                            f"{err:.1g} in {jnp.dtype(dtype)} (float32 drift: drift.json)"},
                "holds" if (trig < 1e-12 and err < tol) else "fails",
                "jaxnorm 'spherical_recurrence' vs 'spherical'; experiments/results/drift.json")


def computed_claims() -> list[ClaimRow]:
    """C1-C4 and the C9 identity, computed live (seconds) on this machine."""
    return [_c1(), _c2(), _c3(), _c4(), _c9_identity()]


def speed_claims(speed_evidence=None) -> list[ClaimRow]:
    """C7-C10 from the evidence `experiments/speed_claims.py` writes (`speed_c7.json` ...
    `speed_c10.json`) in the folder `speed_evidence` (default: the evidence shipped with the
    package, `jaxnorm.paper.default_speed_evidence()`), each row with the machine its
    evidence file recorded."""
    from ._speed_claims import speed_claim_rows

    rows = []
    for row in speed_claim_rows(speed_evidence):
        measured = row["measured"]
        machine = measured.get("hardware") if isinstance(measured, dict) else None
        rows.append(
            ClaimRow(
                row["id"], row["statement"], row["paper"], measured, Verdict(row["verdict"]),
                row["evidence"], machine or "not measured",
            )
        )
    return rows
