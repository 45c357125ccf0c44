"""Claims C5-C6: the error bounds the paper states for eqs. 8 and 9.

Eq. 8: `1/sqrt(2+z) ~ 0.64 - 0.07 z`, "max abs error <= 0.0005, relative 0.12 %".
Eq. 9: `1/sqrt(2+z) ~ 0.681 - 0.119 z + 0.014 z^2`, "max abs error <= 2e-5, relative 0.004 %".
The paper gives no interval of `z`; `recovered_domain` finds it from the printed digits, and
every error below is measured on it, for the printed coefficients, the re-derived (unrounded)
minimax coefficients, the Chebyshev interpolant and series, and the best coefficients with the
printed number of decimals.

Verdict rule: a stated bound `<= X` (X printed with `s` significant digits) *holds* when the
measured maximum, rounded to `s` significant digits, is `<= X` (the paper's own precision);
the strict comparison is reported beside it.
"""

import math

import numpy as np

from fitting import (
    RECOVERY_METHODS,
    Expr,
    best_quantized,
    certified_bound,
    chebyshev_interpolant,
    chebyshev_series,
    error_bounds,
    float32_error,
    recover_domain,
    remez,
)

from ._rows import ClaimRow, Verdict, this_machine

FUNCTION = "1/sqrt(2+z)"
PRINTED_BOUNDS = {
    "C5": dict(
        equation="8",
        coefficients=(0.64, -0.07),
        decimals=2,
        abs_bound=5e-4,
        rel_bound=1.2e-3,
        abs_text="0.0005",
        rel_text="0.12 %",
    ),
    "C6": dict(
        equation="9",
        coefficients=(0.681, -0.119, 0.014),
        decimals=3,
        abs_bound=2e-5,
        rel_bound=4e-5,
        abs_text="2e-5",
        rel_text="0.004 %",
    ),
}
# z = 2 cos(theta); theta_max = 45 degrees gives [2 cos 45deg, 2] = [sqrt(2), 2].
DOMAIN = (math.sqrt(2.0), 2.0)
DOMAIN_TEXT = "[2 cos 45deg, 2] = [sqrt(2), 2]"
EVIDENCE = (
    "experiments/results/claims_c5_c6.json (experiments/fit_claims.py); "
    "tests/fitting/test_domain.py, tests/fitting/test_bounds.py, tests/cli/test_cli_fit.py"
)


def _significant(x: float, digits: int) -> float:
    if x == 0 or not math.isfinite(x):
        return x
    return round(x, digits - 1 - int(math.floor(math.log10(abs(x)))))


def _digits(text: str) -> int:
    mantissa = text.replace("%", "").strip().lower().split("e")[0].replace(".", "").lstrip("0")
    return max(1, len(mantissa))


def judge(measured: float, bound: float, text: str) -> dict:
    """Verdict of `measured <= bound` at the printed precision of `text` and strictly."""
    rounded = _significant(measured, _digits(text))
    return {
        "stated": bound,
        "measured": measured,
        "ratio": measured / bound,
        "at_printed_precision": "holds" if rounded <= bound * (1 + 1e-12) else "fails",
        "strict": "holds" if measured <= bound else "fails",
    }


def _errors(expr, coefficients, a, b, *, certify=False, exhaustive=False) -> dict:
    found = error_bounds(expr, coefficients, a, b)
    out = {
        "coefficients": [float(c) for c in coefficients],
        "max_abs_error": float(found.max_abs_error),
        "max_rel_error": float(found.max_rel_error),
    }
    if certify:
        bound = certified_bound(expr, coefficients, a, b)
        out["certified_abs_upper"] = bound.abs_upper
        out["certified_rel_upper"] = bound.rel_upper
    if exhaustive:
        f32 = float32_error(expr, coefficients, a, b)
        out["float32_max_abs_error"] = f32.max_abs_error
        out["float32_max_rel_error"] = f32.max_rel_error
        out["float32_jit_max_abs_error"] = f32.compiled_max_abs_error
    return out


def recovered_domain(*, fine: bool = False) -> dict:
    """The intervals `[a, b]` on which each fitting method reproduces both printed polynomials
    to their printed digits, and the interval used for the verdicts."""
    expr = Expr(FUNCTION)
    printed = [PRINTED_BOUNDS["C5"]["coefficients"], PRINTED_BOUNDS["C6"]["coefficients"]]
    decimals = [PRINTED_BOUNDS["C5"]["decimals"], PRINTED_BOUNDS["C6"]["decimals"]]
    options = dict(grid=(97, 67), left_step=0.0005) if fine else {}
    methods = {
        method: recover_domain(
            expr,
            printed,
            decimals,
            method=method,
            test_intervals={"[sqrt(2), 2]": DOMAIN},
            **options,
        ).to_dict()
        for method in RECOVERY_METHODS
    }
    line = methods["minimax"]["left_range"]
    theta = methods["minimax"]["theta_max_deg"]
    centre = methods["minimax"]["centre_range"]
    return {
        "interval_consistent": {
            m: methods[m]["contains"]["[sqrt(2), 2]"] for m in RECOVERY_METHODS
        },
        "function": FUNCTION,
        "printed": {"eq. 8": list(printed[0]), "eq. 9": list(printed[1])},
        "interval": list(DOMAIN),
        "interval_text": DOMAIN_TEXT,
        "theta_max_deg": 45.0,
        "meaning": (
            "z = 2 cos(theta), theta the angle between the two unit normals averaged "
            "(|Na + N|^2 = 2 + 2 Na.N); the interval [2 cos(theta_max), 2] covers every pair at "
            "most theta_max apart, so the fit is for normals up to 45 degrees apart."
        ),
        "sharpness": (
            f"with b = 2 (theta = 0 included), minimax reproduces both printed polynomials exactly "
            f"for a in [{line[0]:.4g}, {line[1]:.4g}] (theta_max "
            f"{theta[0]:.1f}-{theta[1]:.1f} "
            "deg); with b free, the consistent intervals form a thin band with centre "
            f"{centre[0]:.3g}-{centre[1]:.3g}"
            if line is not None
            else "no interval with b = 2 reproduces the printed digits by minimax"
        ),
        "methods": methods,
    }


def _row(claim: str, domain: dict) -> dict:
    spec = PRINTED_BOUNDS[claim]
    expr = Expr(FUNCTION)
    a, b = DOMAIN
    degree = len(spec["coefficients"]) - 1
    printed = _errors(expr, spec["coefficients"], a, b, certify=True, exhaustive=True)
    absolute = remez(expr, a, b, degree)
    relative = remez(expr, a, b, degree, weight="relative")
    minimax_abs = _errors(
        expr, np.asarray(absolute.coefficients), a, b, certify=True, exhaustive=True
    )
    minimax_abs["extrema"] = np.asarray(absolute.extrema).tolist()
    minimax_abs["iterations"] = int(absolute.iterations)
    minimax_rel = _errors(expr, np.asarray(relative.coefficients), a, b, certify=True)
    interpolant = _errors(
        expr, np.asarray(chebyshev_interpolant(expr, a, b, degree).coefficients), a, b
    )
    series = _errors(expr, np.asarray(chebyshev_series(expr, a, b, degree).coefficients), a, b)
    best_decimal = best_quantized(
        expr, absolute.coefficients, a, b, decimals=spec["decimals"]
    ).to_dict()
    best_decimal_more = best_quantized(
        expr, absolute.coefficients, a, b, decimals=spec["decimals"] + 1
    ).to_dict()
    best_fixed = best_quantized(expr, absolute.coefficients, a, b, fraction_bits=16).to_dict()
    # Sensitivity: the ends of the consistent range of a (with b = 2).
    ends = {}
    line = domain["methods"]["minimax"]["left_range"]
    if line is not None:
        for end in line:
            ends[f"[{end:.4g}, 2]"] = {
                "printed": _errors(expr, spec["coefficients"], end, 2.0),
                "minimax_abs_error": float(remez(expr, end, 2.0, degree).max_error),
                "minimax_rel_error": float(
                    remez(expr, end, 2.0, degree, weight="relative").max_error
                ),
            }
    verdicts = {
        "printed_abs": judge(printed["max_abs_error"], spec["abs_bound"], spec["abs_text"]),
        "printed_rel": judge(printed["max_rel_error"], spec["rel_bound"], spec["rel_text"]),
        "rederived_abs": judge(minimax_abs["max_abs_error"], spec["abs_bound"], spec["abs_text"]),
        "rederived_rel": judge(minimax_rel["max_rel_error"], spec["rel_bound"], spec["rel_text"]),
        "best_rounded_abs": judge(
            best_decimal["max_abs_error"], spec["abs_bound"], spec["abs_text"]
        ),
        "best_rounded_rel": judge(
            best_decimal["max_rel_error"], spec["rel_bound"], spec["rel_text"]
        ),
    }
    printed_holds = all(
        verdicts[k]["at_printed_precision"] == "holds" for k in ("printed_abs", "printed_rel")
    )
    summary = (
        f"On {DOMAIN_TEXT}: printed coefficients abs {printed['max_abs_error']:.3g} "
        f"(stated {spec['abs_text']}), rel {100 * printed['max_rel_error']:.3g} % (stated "
        f"{spec['rel_text']}); re-derived minimax abs {minimax_abs['max_abs_error']:.3g} "
        f"({verdicts['rederived_abs']['at_printed_precision']}), relative-minimax rel "
        f"{100 * minimax_rel['max_rel_error']:.3g} % "
        f"({verdicts['rederived_rel']['at_printed_precision']}); "
        f"best {spec['decimals']}-decimal coefficients abs {best_decimal['max_abs_error']:.3g}."
    )
    coefficients_text = " + ".join(f"{c:g} z^{k}" for k, c in enumerate(spec["coefficients"]))
    return ClaimRow(
        id=claim,
        statement=(
            f"eq. {spec['equation']}: 1/sqrt(2+z) ~ {coefficients_text} with max abs error <= "
            f"{spec['abs_text']} and relative error {spec['rel_text']} (interval not stated)"
        ),
        paper={
            "equation": spec["equation"],
            "coefficients": list(spec["coefficients"]),
            "max_abs_error": spec["abs_bound"],
            "max_rel_error": spec["rel_bound"],
        },
        measured={
            "domain": list(DOMAIN),
            "domain_text": DOMAIN_TEXT,
            "summary": summary,
            "printed": printed,
            "minimax_absolute": minimax_abs,
            "minimax_relative": minimax_rel,
            "chebyshev_interpolant": interpolant,
            "chebyshev_series": series,
            "best_decimal": best_decimal,
            "best_decimal_one_more_digit": best_decimal_more,
            "best_fixed_point_16_bits": best_fixed,
            "verdicts": verdicts,
            "consistent_domain_ends": ends,
        },
        verdict=(
            (Verdict.HOLDS if printed_holds else Verdict.FAILS)
            if domain["interval_consistent"]["minimax"]
            else Verdict.UNDECIDED
        ),
        evidence=EVIDENCE,
        machine=this_machine(),
    )


def claims_c5_c6(*, fine: bool = False) -> tuple[list[ClaimRow], dict]:
    """Rows for claims C5 (eq. 8) and C6 (eq. 9), and the recovered domain.

    **Returns:**

    `([row_C5, row_C6], recovered_domain)`: two `ClaimRow`s (their `measured` dicts are
    JSON-serialisable) and the dict of `recovered_domain(fine=fine)`.
    """
    domain = recovered_domain(fine=fine)
    return [_row("C5", domain), _row("C6", domain)], domain
