"""Number formats on the command line: `jaxnorm fit --format ...` (best coefficients in a
format, `fitting.fpminimax`) and `jaxnorm bounds --format ...` (given coefficients checked in
a format), and the shader-side error report both print.

All string parsing of formats, monomial lists and fixed coefficients lives here.
"""

import argparse
import math
import re

from . import CommandError

FORMAT_HELP = (
    "coefficient format: float32, float16, bfloat16, fixed:K (K fractional bits), decimal:D "
    "(D digits after the point), or a comma-separated list with one per coefficient"
)
DEFAULT_EXHAUSTIVE_LIMIT = 2**23


def parse_format(text: str):
    """One format name -> a `fitting` format object."""
    import fitting

    name = text.strip().lower()
    simple = {
        "float32": fitting.Float32,
        "single": fitting.Float32,
        "float16": fitting.Float16,
        "half": fitting.Float16,
        "bfloat16": fitting.BFloat16,
        "float64": fitting.Float64,
        "double": fitting.Float64,
    }
    if name in simple:
        return simple[name]()
    match = re.fullmatch(r"(fixed|decimal):(\d{1,3})", name)
    if match:
        kind, digits = match.group(1), int(match.group(2))
        return fitting.Fixed(digits) if kind == "fixed" else fitting.Decimal(digits)
    raise CommandError(
        f"unknown format {text!r}; use float32, float16, bfloat16, fixed:K or decimal:D."
    )


def parse_formats(text: str) -> list:
    parts = text.split(",")
    if any(not p.strip() for p in parts):
        raise CommandError(f"--format must be a format or a comma-separated list; got {text!r}.")
    return [parse_format(p) for p in parts]


def parse_monomials(text: str | None, degree: int | None) -> list[int]:
    """`"1,3,5,7"`, `"odd"`, `"even"`, `"all"` or a plain degree `"5"` -> exponents."""
    if text is None:
        if degree is None:
            raise CommandError("give --degree N or --monomials LIST.")
        return list(range(degree + 1))
    name = text.strip().lower()
    if name in ("odd", "even", "all"):
        if degree is None:
            raise CommandError(f"--monomials {name} needs --degree N.")
        start = {"odd": 1, "even": 0, "all": 0}[name]
        return list(range(start, degree + 1, 1 if name == "all" else 2))
    try:
        values = [int(p) for p in name.split(",")]
    except ValueError:
        raise CommandError(
            f"--monomials must be exponents '1,3,5', 'odd', 'even' or a degree; got {text!r}."
        ) from None
    if len(values) == 1 and "," not in name:
        return list(range(values[0] + 1))
    if any(v < 0 for v in values) or len(set(values)) != len(values):
        raise CommandError(f"--monomials must be distinct exponents >= 0; got {text!r}.")
    if degree is not None and max(values) > degree:
        raise CommandError(f"--monomials {text} has an exponent above --degree {degree}.")
    return sorted(values)


def parse_fixed(items: list[str] | None) -> dict[int, float]:
    """`["c0=1", "c1=0.5"]` -> `{0: 1.0, 1: 0.5}` (values are constant formulas)."""
    import fitting

    out: dict[int, float] = {}
    for item in items or []:
        match = re.fullmatch(r"\s*c(\d{1,2})\s*=\s*(.+)", item)
        if not match:
            raise CommandError(f"--fix must look like c0=1 (cK=VALUE); got {item!r}.")
        k = int(match.group(1))
        if k in out:
            raise CommandError(f"--fix gives c{k} twice.")
        out[k] = fitting.parse_constant(match.group(2))
    return out


def add_fit_options(parser: argparse.ArgumentParser) -> None:
    """The format options of `jaxnorm fit`."""
    group = parser.add_argument_group("coefficients in a number format (lattice search)")
    group.add_argument("--format", metavar="FORMAT", help=FORMAT_HELP)
    group.add_argument(
        "--monomials",
        metavar="LIST",
        help="exponents allowed: '1,3,5,7', 'odd', 'even' (up to --degree) or a degree",
    )
    group.add_argument(
        "--fix",
        action="append",
        metavar="cK=V",
        help="hold coefficient K at V (repeatable), e.g. --fix c0=1",
    )
    group.add_argument(
        "--weight",
        metavar="EXPR",
        help="minimise max |w(z) (f - p)| for this positive weight formula in z, e.g. "
        "'1/sqrt(z)' (instead of the absolute error; --relative is w = 1/|f|)",
    )
    group.add_argument(
        "--basis",
        choices=("monomial", "chebyshev"),
        default="monomial",
        help="coefficients of z^k (default) or of T_k on the domain",
    )
    add_evaluation_options(group)


SCHEMES = ("horner", "horner-powers", "estrin")


def add_evaluation_options(group) -> None:
    group.add_argument(
        "--scheme",
        choices=SCHEMES,
        default="horner",
        help="the form the shader evaluates: horner (default; in w = z*z for a polynomial of "
        "only odd or only even powers), horner-powers (Horner over every power), estrin "
        "(Estrin's tree, in z*z likewise: shorter dependency chains); the code printed and "
        "the errors in the format are of this form",
    )
    group.add_argument(
        "--forms",
        action="store_true",
        help="also compare every form, with and without fused multiply-adds: operation "
        "counts and errors in the format, each measured on the code as emitted",
    )
    group.add_argument(
        "--evaluate",
        metavar="FORMAT",
        help="floating format the shader computes in (default: the coefficients' format if "
        "it is floating, else float32)",
    )
    group.add_argument(
        "--exhaustive-limit",
        type=int,
        default=DEFAULT_EXHAUSTIVE_LIMIT,
        metavar="N",
        help="check every value of the evaluation format in [A, B] when there are at most N "
        f"of them (default {DEFAULT_EXHAUSTIVE_LIMIT}; float16 and bfloat16 always are), "
        "else every binade sampled",
    )
    group.add_argument(
        "--samples-per-binade",
        type=int,
        default=2**12,
        metavar="N",
        help="values per binade when sampling (default 4096)",
    )


def scheme_of(name: str):
    """A `--scheme` name -> a `fitting` scheme object."""
    import fitting

    return {
        "horner": fitting.Horner(),
        "horner-powers": fitting.Horner(square=False),
        "estrin": fitting.Estrin(),
    }[name]


def scheme_label(scheme, coefficients) -> str:
    """The form as evaluated, in words: "Horner in z^2", "Estrin", ..."""
    import fitting

    code = fitting.shader_code(coefficients, fitting.Float32(), scheme=scheme)
    return scheme.label + (" in z^2" if code.square else "")


def evaluation_format(args, formats):
    import fitting

    if args.evaluate is not None:
        fmt = parse_format(args.evaluate)
        if not isinstance(fmt, fitting.AbstractFloatingFormat):
            raise CommandError("--evaluate must be a floating format (float32, float16, ...).")
        return fmt
    return fitting.evaluation_format(formats)


def shader_errors(expr, coefficients, a, b, fmt, args, basis=None, quick=False) -> dict:
    """Errors of `coefficients` as a shader computes them: over the reals (found and, for
    monomials, certified) and in `fmt` (Horner's rule, or Clenshaw's for the Chebyshev basis;
    separate and fused multiply-add; exhaustive or sampled per binade), with a certified upper
    bound for the monomial evaluation in the format."""
    import fitting

    if args.exhaustive_limit < 1 or args.samples_per_binade < 2:
        raise CommandError("--exhaustive-limit must be >= 1 and --samples-per-binade >= 2.")
    basis = basis or fitting.MonomialBasis()
    monomial = basis.label == "monomial"
    scheme = scheme_of(getattr(args, "scheme", "horner")) if monomial else None
    found_abs, argmax_abs = fitting.found_error(expr, coefficients, a, b, basis=basis)
    found_rel, _ = fitting.found_error(expr, coefficients, a, b, weight="relative", basis=basis)
    out = {
        "reals_found_abs": found_abs,
        "reals_found_rel": found_rel,
        "reals_argmax_abs": argmax_abs,
        "evaluation_format": fmt.label,
        "evaluation": scheme_label(scheme, coefficients) if monomial else "Clenshaw",
    }
    if monomial and not quick:
        certified = fitting.certified_bound(expr, coefficients, a, b)
        out["reals_certified_abs"] = certified.abs_upper
        out["reals_certified_rel"] = certified.rel_upper
        out["certified_assumes_libm"] = list(certified.libm_functions)
    if isinstance(fmt, fitting.Float64):
        return out
    for fma, key in ((False, "horner"), (True, "horner_fma")):
        result = fitting.format_error(
            expr,
            coefficients,
            a,
            b,
            fmt,
            fma=fma,
            basis=None if monomial else basis,
            scheme=scheme,
            max_count=args.exhaustive_limit,
            samples_per_binade=args.samples_per_binade,
        )
        out[f"{key}_abs"] = result.max_abs_error
        out[f"{key}_rel"] = result.max_rel_error
        out[f"{key}_argmax_abs"] = result.argmax_abs
        out[f"{key}_method"] = result.method
        out[f"{key}_checked"] = result.count
        out[f"{key}_values_in_domain"] = result.total
        out[f"{key}_note"] = result.note
    if monomial and not quick:
        # |p_fmt - f| <= |p - f| + |p_fmt - p|: certified over the reals plus the rounding of
        # the evaluation. `horner_rounding_bound` (gamma_2n sum |c_j| r^j + underflow) holds
        # for each `--scheme`: in each, every term c_j z^j is formed by at most 2n rounded
        # operations, so its computed value is c_j z^j prod (1 + d_i) with at most 2n factors
        # (Higham, Accuracy and Stability of Numerical Algorithms, Lemma 3.1).
        rounding = fitting.horner_rounding_bound(coefficients, a, b, fmt)
        upper = out["reals_certified_abs"] + rounding
        out["horner_certified_abs"] = float(math.nextafter(upper, math.inf))
    return out


NULL_REASONS = {
    "reals_found_rel": "infinite: f vanishes on the domain",
    "reals_certified_rel": "no finite certified bound: f may vanish on the domain",
    "horner_rel": "infinite: f is 0 at a value of the format in the domain",
    "horner_fma_rel": "infinite: f is 0 at a value of the format in the domain",
    "horner_certified_abs": "no finite bound: the evaluation may overflow or the certified "
    "bound over the reals is infinite",
}


def print_errors(rows: list[tuple[str, dict]]) -> None:
    """One table: a column per polynomial (`rows` = [(label, shader_errors dict)])."""
    names = [label for label, _ in rows]
    width = max(14, *(len(n) for n in names))
    how_text = rows[0][1].get("evaluation", "Horner")
    title_width = max(34, len(f"max abs error, float32 {how_text} + FMA"))
    print("  " + " " * title_width + "".join(f"{n:>{width + 2}}" for n in names))

    def line(title, key, fmt="{:.4g}"):
        cells = []
        for _, errors in rows:
            value = errors.get(key)
            cells.append("-" if value is None else fmt.format(value))
        print(f"  {title:{title_width}}" + "".join(f"{c:>{width + 2}}" for c in cells))

    line("max abs error, reals (found)", "reals_found_abs")
    line("max abs error, reals (certified)", "reals_certified_abs")
    line("max rel error, reals (found)", "reals_found_rel")
    line("max rel error, reals (certified)", "reals_certified_rel")
    if any(errors.get("reals_certified_rel") == math.inf for _, errors in rows):
        print(
            "  (certified rel inf: f vanishes or may vanish on the domain, where interval "
            "arithmetic cannot bound |f - p| / |f|, even when its limit is finite)"
        )
    fmt = rows[0][1].get("evaluation_format")
    how = rows[0][1].get("evaluation", "Horner")
    if "horner_abs" in rows[0][1]:
        line(f"max abs error, {fmt} {how}", "horner_abs")
        line(f"max abs error, {fmt} {how} + FMA", "horner_fma_abs")
        line(f"max rel error, {fmt} {how}", "horner_rel")
        line(f"max rel error, {fmt} {how} + FMA", "horner_fma_rel")
        if "horner_certified_abs" in rows[0][1]:
            line(f"certified abs, {fmt} {how}", "horner_certified_abs")
        first = rows[0][1]
        print(f"  {fmt} values checked: {first['horner_method']} ({first['horner_note']})")


def literal_rows(fmt_list, coefficients) -> list[dict]:
    return [f.literal(c) for f, c in zip(fmt_list, coefficients)]


def source_lines(coefficients, fmt, scheme_name: str = "horner") -> dict:
    """The code for C and GLSL computing in the floating format `fmt` in the `--scheme` form,
    without and with fused multiply-adds, and the operation counts
    (`fitting.shader_code`)."""
    import fitting

    scheme = scheme_of(scheme_name)
    out = {}
    for fma, suffix in ((False, ""), (True, "_fma")):
        code = fitting.shader_code(coefficients, fmt, scheme=scheme, fma=fma)
        out[f"c{suffix}"] = code.c
        out[f"glsl{suffix}"] = code.glsl
        out[f"operations{suffix}"] = {
            "multiplies": code.multiplies,
            "adds": code.adds,
            "fmas": code.fmas,
            "depth": code.depth,
        }
    return out


def forms_table(expr, coefficients, a, b, fmt, args, kind: str) -> list[dict]:
    """Every form (`SCHEMES`) with and without fused multiply-adds: its operation count and
    its max `kind` error in `fmt`, measured on its own program (`fitting.format_error`)."""
    import fitting

    rows = []
    for name in SCHEMES:
        scheme = scheme_of(name)
        for fma in (False, True):
            code = fitting.shader_code(coefficients, fmt, scheme=scheme, fma=fma)
            row = {
                "scheme": name,
                "form": scheme_label(scheme, coefficients),
                "fma": fma,
                "multiplies": code.multiplies,
                "adds": code.adds,
                "fmas": code.fmas,
                "depth": code.depth,
            }
            if not isinstance(fmt, fitting.Float64):
                result = fitting.format_error(
                    expr,
                    coefficients,
                    a,
                    b,
                    fmt,
                    fma=fma,
                    scheme=scheme,
                    max_count=args.exhaustive_limit,
                    samples_per_binade=args.samples_per_binade,
                )
                row["error"] = result.max_rel_error if kind == "rel" else result.max_abs_error
                row["method"] = result.method
            rows.append(row)
    return rows


def print_forms(rows: list[dict], fmt, kind: str) -> None:
    print(f"  evaluation forms ({fmt.label}, max {kind} error on the code as emitted):")
    print(f"    {'form':18} {'fma':4} {'mul':>4} {'add':>4} {'fma':>4} {'depth':>6} {'error':>12}")
    for r in rows:
        error = f"{r['error']:12.4g}" if "error" in r else f"{'-':>12}"
        print(
            f"    {r['form']:18} {'yes' if r['fma'] else 'no':4} {r['multiplies']:4d} "
            f"{r['adds']:4d} {r['fmas']:4d} {r['depth']:6d} {error}"
        )


# The error in the shader's format is called far above the error over the reals past this
# ratio: then the headline warns and names the degree that does best in that format.
_FAR_ABOVE = 4.0


def _headline(errors: dict, fmt, kind: str, reals: float) -> dict:
    """The error the shader computes: the best coefficients by Horner's rule in `fmt`, the
    worse of separate and fused multiply-adds."""
    if "horner_abs" not in errors:  # float64: the error over the reals is the shader's
        return {
            "format": fmt.label,
            "kind": kind,
            "error": reals,
            "reals": reals,
            "far_above_reals": False,
        }
    error = max(errors[f"horner_{kind}"], errors[f"horner_fma_{kind}"])
    return {
        "format": fmt.label,
        "kind": kind,
        "error": error,
        "reals": reals,
        "far_above_reals": bool(error > _FAR_ABOVE * reals),
    }


def _best_degree_in_format(monomials, fixed, fit_of, in_format) -> dict:
    """Refit with each shorter prefix of the allowed monomials; the degree whose error in the
    shader's format is lowest."""
    import fitting

    free = [j for j in monomials if j not in fixed]
    search = fitting.search_degree(
        [free[:count] for count in range(1, len(free) + 1)],
        fit_of,
        error=in_format,
        degree=lambda _, candidate: max(candidate.indices),
    )
    rows = [(d, e) for d, e, _ in search.rows]
    degree, error = min(rows, key=lambda row: (row[1], row[0]))
    return {"best_degree": degree, "best_degree_error": error, "by_degree": rows}


def _format_degree_search(args, monomials, fixed, fit_of, in_format, search: list):
    """`--max-error` with `--format`: the fewest allowed monomials (lowest degree) whose
    error in the shader's format meets it; the table goes to stderr as it goes."""
    import fitting

    free = [j for j in monomials if j not in fixed]
    progress = DegreeTable(args.max_error, "error in the format")

    def row(degree, error, how, done):
        search.append({"degree": degree, "error": error, "how": how})
        progress.row(degree, error, how, done)

    try:
        found = fitting.search_degree(
            [free[:count] for count in range(1, len(free) + 1)],
            fit_of,
            error=in_format,
            degree=lambda _, candidate: max(candidate.indices),
            max_error=args.max_error,
            progress=row,
        )
    finally:
        progress.close()
    if found.met is not None:
        return found.met
    raise CommandError(
        f"no degree up to {max(monomials)} meets --max-error {args.max_error:g} in the shader's "
        f"format: the best is {found.best_error:.4g} at degree {max(found.best.indices)}; the "
        "format's rounding limits what any degree can reach: use a wider --format or "
        "--evaluate, or a larger --max-error."
    )


class DegreeTable:
    """The degree search's table, printed to stderr as it goes: one row per degree, and on a
    terminal a progress bar redrawn under the rows."""

    def __init__(self, target: float, what: str):
        import sys

        self.stream = sys.stderr
        self.tty = self.stream.isatty()
        self.target = target
        self.title = f"degree search for max error {target:g} ({what}):"
        self.started = False

    def row(self, degree: int, error: float, how: str, done: float | None = None) -> None:
        if not self.started:  # the title only once there is a row (not before an error)
            print(self.title, file=self.stream)
            print(f"  {'degree':>6}  {'error':>12}  how", file=self.stream)
            self.started = True
        mark = "meets" if error <= self.target else ""
        text = "lower bound, no fit" if how == "lower bound" else "fit"
        if self.tty:
            self.stream.write("\r\033[K")
        print(f"  {degree:>6}  {error:>12.4g}  {text}  {mark}".rstrip(), file=self.stream)
        if self.tty and done is not None:
            width = 30
            filled = int(round(width * min(max(done, 0.0), 1.0)))
            self.stream.write(f"  [{'#' * filled}{'.' * (width - filled)}] degree {degree}")
            self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\r\033[K")
            self.stream.flush()


def _print_headline(headline: dict, weight: str) -> None:
    name = "relative" if headline["kind"] == "rel" else "absolute"
    print(
        f"  max {name} error as the shader computes it ({headline['format']} Horner, with or "
        f"without FMA): {headline['error']:.4g}"
    )
    if headline["far_above_reals"]:
        print(
            f"  warning: evaluating in {headline['format']} costs "
            f"{headline['error'] / headline['reals']:.3g}x the error over the reals "
            f"({headline['reals']:.4g}); the format's rounding, not the degree, limits it"
        )
        if "best_degree" in headline:
            print(
                f"  warning: degree {headline['best_degree']} does best in "
                f"{headline['format']}: {headline['best_degree_error']:.4g}"
            )


def run_fit(args: argparse.Namespace, expr, a: float, b: float) -> int:
    """`jaxnorm fit --format ...`."""
    import fitting
    from fitting import to_json

    monomials = parse_monomials(args.monomials, args.degree)
    fixed = parse_fixed(args.fix)
    indices = sorted(set(monomials) | set(fixed))
    formats = parse_formats(args.format)
    if len(formats) == 1:
        formats = formats * len(indices)
    elif len(formats) != len(indices):
        raise CommandError(
            f"--format lists {len(formats)} formats for {len(indices)} coefficients "
            f"(c{', c'.join(map(str, indices))}); give one, or one per coefficient."
        )
    basis = fitting.ChebyshevBasis() if args.basis == "chebyshev" else fitting.MonomialBasis()
    weight = "relative" if args.relative else "absolute"
    if args.weight is not None:
        if args.relative:
            raise CommandError("give --relative or --weight, not both.")
        weight = fitting.Expr(args.weight)
    fmt = evaluation_format(args, formats)
    kind = "rel" if weight == "relative" else "abs"

    one_format = len(set(formats)) == 1

    def fit_of(allowed):
        # Fewer monomials (the degree search) need a single format for every coefficient.
        chosen = formats[0] if one_format else formats
        return fitting.fpminimax(
            expr, a, b, allowed, chosen, fixed=fixed, weight=weight, basis=basis
        )

    def in_format(candidate):
        # The error the shader sees: the coefficients evaluated in `fmt`, with or without
        # fused multiply-adds (the compiler decides), in the fit's weight (abs for --weight).
        if isinstance(fmt, fitting.Float64):
            return candidate.max_error
        errors = shader_errors(expr, candidate.dense(), a, b, fmt, args, basis, quick=True)
        return max(errors[f"horner_{kind}"], errors[f"horner_fma_{kind}"])

    search = []
    if getattr(args, "max_error", None) is not None and not one_format:
        raise CommandError(
            "--max-error searches the degree with one --format for every coefficient."
        )
    if getattr(args, "max_error", None) is not None:
        fit = _format_degree_search(args, monomials, fixed, fit_of, in_format, search)
    else:
        fit = fit_of(monomials)
    top = max(fit.indices)
    labels = [f"c{j}" for j in range(top + 1)]
    full_formats = list(fit.formats)
    best, naive, minimax = fit.dense("best"), fit.dense("naive"), fit.dense("minimax")
    literals = literal_rows(full_formats, best)
    out = {
        "function": args.function,
        "domain": [a, b],
        "basis": fit.basis,
        "weight": fit.weight if args.weight is None else f"weighted by {args.weight}",
        "monomials": list(fit.indices),
        "fixed": {f"c{j}": best[j] for j in fit.fixed},
        "formats": [f.label for f in full_formats],
        "coefficients": best.tolist(),
        "literals": dict(zip(labels, literals)),
        "naive_coefficients": naive.tolist(),
        "minimax_coefficients": minimax.tolist(),
        "objective": {
            "best": fit.max_error,
            "naive": fit.naive_error,
            "minimax": fit.minimax_error,
            "lower_bound": fit.lower_bound,
        },
        "candidates_scored": fit.candidates,
        "notes": list(getattr(expr, "notes", ())),
    }
    if fit.basis == "monomial":
        out["source"] = source_lines(best, fmt, args.scheme)
        if args.forms:
            out["forms"] = forms_table(expr, best, a, b, fmt, args, kind)
    else:
        out["errors_note"] = (
            "Chebyshev coefficients of T_k(t), t = alpha z + beta on the domain: errors over "
            "the reals found (not certified), evaluation in the format by Clenshaw's recurrence"
        )
    out["errors"] = {
        "best": shader_errors(expr, best, a, b, fmt, args, basis),
        "naive": shader_errors(expr, naive, a, b, fmt, args, basis),
        "minimax_float64": shader_errors(expr, minimax, a, b, fitting.Float64(), args, basis),
    }
    headline = _headline(out["errors"]["best"], fmt, kind, fit.max_error)
    if headline["far_above_reals"] and not search and one_format:
        headline.update(_best_degree_in_format(monomials, fixed, fit_of, in_format))
    out["headline"] = headline
    if search:
        out["degree_search"] = search
    if args.json:
        reasons = {
            f"errors.{k}.{name}": why
            for k in ("best", "naive", "minimax_float64")
            for name, why in NULL_REASONS.items()
        }
        print(to_json(out, reasons, indent=2))
        return 0
    shape = "T_k(t)" if fit.basis == "chebyshev" else "z^k"
    print(
        f"best coefficients of {shape} in {', '.join(sorted(set(out['formats'])))} for "
        f"{args.function} on [{a!r}, {b!r}] ({out['weight']} error; lattice search + "
        f"polish, {fit.candidates} candidates)"
    )
    hex_width = max(len(lit["c"]) for lit in literals) + 1
    print(f"  {'':5} {'C / hex':{hex_width}} {'GLSL':24} {'naive':>24} {'float64 minimax':>24}")
    for j in range(top + 1):
        lit = literals[j]
        print(
            f"  {labels[j]:5} {lit['c']:{hex_width}} {lit['glsl']:24} {naive[j]:24.17g} "
            f"{minimax[j]:24.17g}"
        )
    _print_headline(headline, out["weight"])
    print(
        f"  {out['weight']} error over the reals: best {fit.max_error:.4g}, naive rounding "
        f"{fit.naive_error:.4g}, float64 minimax {fit.minimax_error:.4g} (lower bound for "
        f"any coefficients {fit.lower_bound:.4g})"
    )
    if fit.basis == "monomial":
        ops = out["source"]["operations"]
        ops_fma = out["source"]["operations_fma"]
        print(f"  C:    {out['source']['c']}")
        print(f"  GLSL: {out['source']['glsl']}")
        print(f"  GLSL with fma: {out['source']['glsl_fma']}")
        print(
            f"  operations: {ops['multiplies']} mul + {ops['adds']} add (depth {ops['depth']}); "
            f"with fma {ops_fma['multiplies']} mul + {ops_fma['fmas']} fma (depth "
            f"{ops_fma['depth']})"
        )
        if "forms" in out:
            print_forms(out["forms"], fmt, kind)
    else:
        print(f"  {out['errors_note']}.")
    for note in out["notes"]:
        print(f"  note: {note}")
    print_errors(
        [
            ("best", out["errors"]["best"]),
            ("naive", out["errors"]["naive"]),
            ("float64 minimax", out["errors"]["minimax_float64"]),
        ]
    )
    return 0


def add_bounds_options(parser: argparse.ArgumentParser) -> None:
    """The format options of `jaxnorm bounds`."""
    group = parser.add_argument_group("number formats and the shader's evaluation")
    group.add_argument(
        "--format",
        metavar="FORMAT",
        help=FORMAT_HELP + "; coefficients that are not values of it are reported and rounded",
    )
    add_evaluation_options(group)


def run_bounds(args: argparse.Namespace, expr, a: float, b: float, coefficients) -> dict:
    """The format part of `jaxnorm bounds`: representability and the shader's errors."""
    import fitting

    if args.format is None:
        formats = [fitting.Float32()] * len(coefficients)
        given = None
    else:
        formats = parse_formats(args.format)
        if len(formats) == 1:
            formats = formats * len(coefficients)
        elif len(formats) != len(coefficients):
            raise CommandError(
                f"--format lists {len(formats)} formats for {len(coefficients)} coefficients."
            )
        given = [f.label for f in formats]
    stored = [float(f.round(c)) for f, c in zip(formats, coefficients)]
    if not all(math.isfinite(c) for c in stored):
        raise CommandError("a coefficient overflows its format; use a wider format.")
    fmt = evaluation_format(args, formats)
    out = {
        "formats": given,
        "stored_coefficients": stored,
        "not_representable": [
            f"c{k}" for k, (c, s) in enumerate(zip(coefficients, stored)) if c != s
        ],
        # A decimal such as 0.119 is how GLSL writes the float32 nearest to it (the shortest
        # decimal that rounds to it, what `fmt.literal` prints, and what `jaxnorm fit`
        # prints): such a coefficient is the format's value written as a literal.
        "format_literals": [
            f"c{k}"
            for k, (f, c, s) in enumerate(zip(formats, coefficients, stored))
            if c != s and float(f.literal(s)["decimal"]) == c
        ],
        "literals": {f"c{k}": f.literal(s) for k, (f, s) in enumerate(zip(formats, stored))},
        "shader": shader_errors(expr, stored, a, b, fmt, args),
    }
    return out
