"""`jaxnorm fit`: minimax polynomial of a formula on an interval (Remez exchange)."""

import argparse

from . import CommandError
from .formats import DegreeTable, add_fit_options, run_fit


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "fit",
        help="minimax (Remez) polynomial fit of a formula in z on [A, B]",
        description=(
            "Minimax polynomial of degree N for a formula in z on [A, B] (Remez exchange, "
            "float64). Prints ascending coefficients, the maximum absolute and relative error "
            "and the equioscillation points."
        ),
    )
    parser.add_argument("--function", required=True, metavar="EXPR", help="e.g. '1/sqrt(2+z)'")
    parser.add_argument(
        "--domain",
        required=True,
        metavar="A,B",
        help="interval, formulas allowed: 'sqrt(2),2', '-pi/4,pi/4' or '[1,4]'",
    )
    parser.add_argument(
        "--degree",
        type=int,
        metavar="N",
        help="polynomial degree (required unless --monomials or --max-error; with --max-error "
        "the highest degree tried)",
    )
    parser.add_argument(
        "--max-error",
        type=float,
        metavar="E",
        help="find the smallest degree whose max error (absolute, --relative, or in the "
        "--format the shader computes in) is at most E; prints the table of degree against "
        "error as it goes (stderr, with a progress bar on a terminal)",
    )
    parser.add_argument(
        "--rational",
        metavar="M,N",
        help="best rational approximation p/q of type (M, N), deg p <= M, deg q <= N (rational "
        "Remez exchange, Newton on the levelled equations); prints p, q, the equioscillation, "
        "the GLSL/C line with one division and its error in --evaluate (default float32)",
    )
    parser.add_argument(
        "--relative",
        action="store_true",
        help="minimise the relative instead of the absolute error",
    )
    parser.add_argument(
        "--max-steps",
        type=int,
        default=64,
        metavar="N",
        help="Remez iterations allowed before giving up (default 64)",
    )
    parser.add_argument(
        "--json",
        action="store_true",
        help="print strict JSON (an infinite or undefined value is null, explained under "
        "'null_reasons')",
    )
    add_fit_options(parser)
    parser.set_defaults(func=run)


def parse_domain(text: str) -> tuple[float, float]:
    """`"A,B"` (or the closed interval written `"[A,B]"`) with constant formulas `A`, `B` ->
    floats."""
    import fitting

    inner = text.strip()
    if inner.startswith("[") and inner.endswith("]"):
        inner = inner[1:-1]
    elif inner[:1] in "[(" or inner[-1:] in ")]" and inner.count("(") < inner.count(")"):
        raise ValueError(
            f"--domain takes a closed interval 'A,B' or '[A,B]'; got {text!r} (an open "
            "bracket is not supported: the fit covers both ends)."
        )
    parts = inner.split(",")
    if len(parts) != 2:
        raise ValueError(
            f"--domain must be 'A,B' (two formulas separated by a comma); got {text!r}."
        )
    return fitting.parse_constant(parts[0]), fitting.parse_constant(parts[1])


def _checked_domain(a: float, b: float) -> tuple[float, float]:
    import math

    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"--domain must be finite; got [{a}, {b}].")
    if a == b:
        raise ValueError(f"--domain [{a!r}, {b!r}] is a single point; give A < B.")
    if a > b:
        raise ValueError(f"--domain needs A < B; got A = {a!r}, B = {b!r} (swap them).")
    return a, b


def infinite_relative_note(max_rel: float, where: float | None) -> str | None:
    """Why a relative error is infinite (`None` if it is finite)."""
    if max_rel < float("inf"):
        return None
    at = f" at z = {where!r}" if where is not None else ""
    return (
        f"the relative error is infinite because f vanishes{at} on the domain while p does "
        "not, so |f - p| / |f| is unbounded there (fit --relative only where f != 0)"
    )


def zero_of(expr, a: float, b: float) -> float | None:
    """A point of `[a, b]` where `expr` is 0 (the dense sample's smallest |f|)."""
    import numpy as np

    z = np.linspace(a, b, 65537)
    f = np.abs(np.asarray(expr(z), np.float64))
    k = int(np.argmin(f))
    return float(z[k]) if f[k] == 0 or k in (0, z.shape[0] - 1) or f[k] < 1e-12 else None


# The printed monomial coefficients may be this much worse than the fit (in its Chebyshev
# form) before a note offers the Chebyshev basis, and this much before they are refused.
_NOTE_RATIO = 1.01
_REFUSE_RATIO = 2.0


def _chebyshev_errors(expr, q, a, b):
    """Found max abs and rel error of the Chebyshev form `sum q_k T_k(t)` (dense check)."""
    import numpy as np

    import fitting

    z = np.linspace(a, b, 65537)
    p = fitting.polynomial_values(q, z, basis=fitting.ChebyshevBasis(), domain=(a, b))
    e, rel = fitting.pointwise_errors(np.asarray(expr(z), np.float64), p)
    return float(e.max()), float(rel.max())


def _dense_monomial_errors(expr, c, a, b):
    """Max abs and rel error of float64 Horner on `c` at 2**20 + 1 points (numpy: no FMA)."""
    import numpy as np

    import fitting

    z = np.linspace(a, b, 2**20 + 1)
    # Horner's rule in float64, each multiply and add rounded (fitting's one home for it).
    p = fitting.polynomial_values(c, z, format=fitting.Float64())
    e, rel = fitting.pointwise_errors(np.asarray(expr(z), np.float64), p)
    return float(e.max()), float(rel.max())


def _monomial_errors(expr, fit, weight, a, b, degree):
    """`(max_abs, max_rel, note)` of the printed monomial coefficients; refuses coefficients
    that cannot represent the fit, and notes ill-conditioned ones (offering the Chebyshev
    basis)."""
    import math

    import numpy as np

    import fitting

    c = np.asarray(fit.coefficients, np.float64)
    alternative = "--basis chebyshev prints the fit in the Chebyshev basis, which stays accurate"
    if not np.all(np.isfinite(c)):
        raise CommandError(
            f"At degree {degree} on [{a!r}, {b!r}] the monomial coefficients exceed the "
            f"float64 range (|c_k| > {np.finfo(np.float64).max:.3g}), so they cannot be "
            f"printed; {alternative}, or lower --degree."
        )
    found = fitting.error_bounds(expr, c, a, b)
    max_abs, max_rel = float(found.max_abs_error), float(found.max_rel_error)
    # At rounding level the fit's error is noise: judge the printed coefficients against the
    # rounding level instead (their own rounding is of that size too).
    target = max(float(fit.max_error), float(fit.rounding_level))

    def ratio():
        printed = max_rel if weight == "relative" else max_abs
        if target > 0:
            return printed / target, printed
        return (1.0 if printed == 0 else math.inf), printed

    if ratio()[0] <= _NOTE_RATIO:
        return max_abs, max_rel, None
    # Ill-conditioned: the error is dominated by rounding and is spiky, so refinement of a
    # sampled maximum under-reports it; check densely and bound it from above as well.
    dense_abs, dense_rel = _dense_monomial_errors(expr, c, a, b)
    max_abs, max_rel = max(max_abs, dense_abs), max(max_rel, dense_rel)
    size = float(np.max(np.abs(c)))
    with np.errstate(over="ignore"):
        rounding = fitting.horner_rounding_bound(c, a, b, fitting.Float64())
    excess, printed = ratio()
    if excess > _REFUSE_RATIO:
        raise CommandError(
            f"At degree {degree} on [{a!r}, {b!r}] the monomial coefficients cannot "
            f"represent the fit: rounded to float64 (|c_k| up to {size:.3g}) they give a max "
            f"{weight} error of {printed:.3g} against {target:.3g} for the fit itself (they are "
            f"refused beyond {_REFUSE_RATIO:g}x; float64 Horner rounding alone may reach "
            f"{rounding:.3g}); {alternative}, or lower --degree."
        )
    note = (
        f"the monomial coefficients are ill-conditioned here: their max {weight} error "
        f"{printed:.6g} (dense check) is {100 * (excess - 1):.3g}% above the fit's {target:.6g}; "
        f"|c_k| up to {size:.3g}, so float64 Horner rounding may add up to {rounding:.3g} "
        f"(worst case); {alternative}"
    )
    return max_abs, max_rel, note


def run(args: argparse.Namespace) -> int:
    import jax

    jax.config.update("jax_enable_x64", True)
    import numpy as np

    import fitting

    expr = fitting.Expr(args.function)
    a, b = parse_domain(args.domain)
    # Removable singularities (sin(z)/z at 0) by their limit, with a note; poles refused.
    expr = fitting.on_domain(expr, *_checked_domain(a, b))
    if args.rational is not None:
        return run_rational(args, expr, a, b)
    if args.format is not None:
        return run_fit(args, expr, a, b)
    if args.monomials is not None or args.fix or args.weight is not None:
        raise CommandError(
            "--monomials, --fix and --weight choose coefficients in a number format: add "
            "--format (e.g. --format float32, or float64 for unrounded coefficients)."
        )
    # Without --format, --basis chebyshev prints the Remez fit's own Chebyshev coefficients
    # q_k of T_k(t), t = (2z - A - B) / (B - A): accurate at any degree.
    if args.degree is None and args.max_error is None:
        raise CommandError(
            "--degree N is required (or --max-error E, or --format with --monomials)."
        )
    weight = "relative" if args.relative else "absolute"
    if args.max_steps < 1:
        raise CommandError(f"--max-steps must be >= 1; got {args.max_steps}.")
    if args.max_error is not None:
        table = DegreeTable(args.max_error, f"max {weight} error")
        top = args.degree if args.degree is not None else fitting.SEARCH_MAX_DEGREE
        try:
            fit = fitting.remez(
                expr,
                a,
                b,
                args.degree,
                weight=weight,
                max_steps=args.max_steps,
                throw=False,
                max_error=args.max_error,
                progress=lambda d, e, how: table.row(d, e, how, (d + 1) / (top + 1)),
            )
        finally:
            table.close()
        args.degree = fit.degree
    else:
        fit = fitting.remez(
            expr, a, b, args.degree, weight=weight, max_steps=args.max_steps, throw=False
        )
    if fit.status != "successful":
        unrelative = " or the absolute error (no --relative)" if args.relative else ""
        advice = {
            "nonlinear_max_steps_reached": f"try --max-steps {2 * args.max_steps}, a lower "
            f"--degree, a shorter --domain{unrelative}",
            "worse_than_zero": f"a shorter --domain, a lower --degree{unrelative}",
        }.get(fit.status, "try a lower --degree or a --domain on which the function is finite")
        raise CommandError(f"{fit.status_message} On the command line: {advice}.")
    note = None
    if args.basis == "monomial":
        printed = np.asarray(fit.coefficients).tolist()
        max_abs, max_rel, note = _monomial_errors(expr, fit, weight, a, b, args.degree)
    else:
        printed = np.asarray(fit.chebyshev_coefficients).tolist()
        max_abs, max_rel = _chebyshev_errors(expr, printed, a, b)
        # The fit's own (refined) maximum is the better estimate of the weighted error.
        if weight == "relative":
            max_rel = max(max_rel, float(fit.max_error))
        else:
            max_abs = max(max_abs, float(fit.max_error))
    out = {
        "function": args.function,
        "domain": [a, b],
        "degree": args.degree,
        "weight": weight,
        "basis": args.basis,
        "coefficients": np.asarray(fit.coefficients).tolist(),
        "chebyshev_coefficients": np.asarray(fit.chebyshev_coefficients).tolist(),
        "max_abs_error": max_abs,
        "max_rel_error": max_rel,
        "fit_max_error": float(fit.max_error),
        "levelled_error": float(fit.levelled_error),
        "extrema": np.asarray(fit.extrema).tolist(),
        "extrema_errors": np.asarray(fit.extrema_errors).tolist(),
        "iterations": int(fit.iterations),
        "status": fit.status,
        "rounding_level": float(fit.rounding_level),
        "at_rounding_level": fit.at_rounding_level,
        "note": note,
        "notes": list(expr.notes),
    }
    if fit.search:
        out["degree_search"] = [{"degree": d, "error": e, "how": how} for d, e, how in fit.search]
    if args.json:
        reasons = {
            "max_rel_error": "infinite: f vanishes on the domain, so the relative error is "
            "unbounded",
        }
        print(fitting.to_json(out, reasons, indent=2))
        return 0
    print(f"minimax ({weight} error) of {args.function} on [{a!r}, {b!r}], degree {args.degree}")
    print(f"  iterations       {out['iterations']}")
    if args.basis == "chebyshev":
        print(f"  p(z) = sum_k q_k T_k(t),  t = (2 z - ({a!r}) - ({b!r})) / ({b - a!r})")
        for k, c in enumerate(printed):
            print(f"  q{k:<15} {c: .17g}")
    else:
        for k, c in enumerate(printed):
            print(f"  c{k:<15} {c: .17g}")
    print(f"  max abs error    {out['max_abs_error']:.6g}   (of the coefficients printed)")
    print(f"  max rel error    {out['max_rel_error']:.6g}")
    reason = infinite_relative_note(out["max_rel_error"], zero_of(expr, a, b))
    if reason:
        print(f"  note: {reason}")
    if note:
        print(f"  note: {note}")
    for line in expr.notes:
        print(f"  note: {line}")
    if fit.at_rounding_level:
        print(f"  note: {fit.rounding_message}")
    print("  equioscillation points and weighted errors:")
    for x, e in zip(out["extrema"], out["extrema_errors"]):
        print(f"    z = {x: .12f}   {e: .6e}")
    return 0


def parse_type(text: str) -> tuple[int, int]:
    """`"M,N"` -> `(M, N)`."""
    parts = text.split(",")
    try:
        m, n = (int(p) for p in parts)
    except ValueError:
        raise CommandError(f"--rational must be 'M,N' (two integers); got {text!r}.") from None
    if m < 0 or n < 1:
        raise CommandError(
            f"--rational M,N needs M >= 0 and N >= 1 (N = 0 is --degree M); got {text!r}."
        )
    return m, n


def run_rational(args: argparse.Namespace, expr, a: float, b: float) -> int:
    """`jaxnorm fit --rational M,N`."""
    import numpy as np

    import fitting

    from .formats import parse_format, scheme_of

    if args.format is not None or args.degree is not None or args.max_error is not None:
        raise CommandError("--rational M,N gives the type: drop --degree, --max-error, --format.")
    m, n = parse_type(args.rational)
    weight = "relative" if args.relative else "absolute"
    fit = fitting.rational_minimax(expr, a, b, m, n, weight=weight, max_steps=args.max_steps)
    if fit.status != "successful":
        raise CommandError(fit.message)
    fmt = parse_format(args.evaluate) if args.evaluate else fitting.Float32()
    if not isinstance(fmt, fitting.AbstractFloatingFormat) or isinstance(fmt, fitting.Float64):
        raise CommandError("--evaluate must be float32, float16 or bfloat16 for --rational.")
    scheme = scheme_of(args.scheme)
    shader = {}
    for fma, key in ((False, "plain"), (True, "fma")):
        code = fit.shader_code(fmt, scheme=scheme, fma=fma)
        error = fit.format_error(
            expr,
            fmt,
            scheme=scheme,
            fma=fma,
            max_count=args.exhaustive_limit,
            samples_per_binade=args.samples_per_binade,
        )
        shader[key] = {
            "glsl": code.glsl,
            "c": code.c,
            "operations": {
                "multiplies": code.multiplies,
                "adds": code.adds,
                "fmas": code.fmas,
                "divisions": code.divisions,
                "depth": code.depth,
            },
            "max_abs_error": error.max_abs_error,
            "max_rel_error": error.max_rel_error,
            "method": error.method,
            "note": error.note,
        }
    out = {
        "function": args.function,
        "domain": [a, b],
        "type": [m, n],
        "weight": weight,
        "numerator": np.asarray(fit.numerator).tolist(),
        "denominator": np.asarray(fit.denominator).tolist(),
        "max_error": fit.max_error,
        "levelled_error": fit.levelled_error,
        "extrema": np.asarray(fit.extrema).tolist(),
        "extrema_errors": np.asarray(fit.extrema_errors).tolist(),
        "iterations": fit.iterations,
        "status": fit.status,
        "at_rounding_level": fit.at_rounding_level,
        "evaluation_format": fmt.label,
        "shader": shader,
        "notes": list(expr.notes),
    }
    if args.json:
        print(fitting.to_json(out, {}, indent=2))
        return 0
    print(
        f"best rational ({weight} error) of {args.function} on [{a!r}, {b!r}], type ({m}, {n})"
    )
    print(f"  iterations       {fit.iterations}")
    for k, c in enumerate(out["numerator"]):
        print(f"  p{k:<15} {c: .17g}")
    for k, c in enumerate(out["denominator"]):
        print(f"  q{k:<15} {c: .17g}")
    print(f"  max {weight} error {fit.max_error:.6g}   (levelled {fit.levelled_error:.6g})")
    if fit.at_rounding_level:
        print("  note: the error is float64 rounding: f is a rational function of this type")
    for line in expr.notes:
        print(f"  note: {line}")
    for key, label in (("plain", ""), ("fma", " with fma")):
        row = shader[key]
        ops = row["operations"]
        print(f"  GLSL{label}: {row['glsl']}")
        print(
            f"    {ops['multiplies']} mul + {ops['adds']} add + {ops['fmas']} fma + "
            f"{ops['divisions']} div (depth {ops['depth']}); {fmt.label} max abs error "
            f"{row['max_abs_error']:.4g}, rel {row['max_rel_error']:.4g} ({row['method']})"
        )
    print(f"  {fmt.label} values: {shader['plain']['note']}")
    print(f"  equioscillation ({m + n + 2} alternating extrema of equal modulus):")
    for x, e in zip(out["extrema"], out["extrema_errors"]):
        print(f"    z = {x: .12f}   {e: .6e}")
    return 0
