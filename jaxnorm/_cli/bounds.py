"""`jaxnorm bounds`: how large is the error of given coefficients on an interval?"""

import argparse

from .formats import NULL_REASONS, add_bounds_options, run_bounds


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "bounds",
        help="error of given polynomial coefficients against a formula on [A, B]",
        description=(
            "Maximum absolute and relative error of the polynomial c0 + c1 z + ... against a "
            "formula on [A, B]: found by dense sampling and refinement, a rigorous upper bound "
            "over the reals (outward-rounded interval arithmetic, mean-value form), and the "
            "maximum over every value of the shader's format (float32 unless --format or "
            "--evaluate say otherwise) in [A, B] with Horner evaluation in that format, with "
            "and without fused multiply-adds: exhaustive when there are at most "
            "--exhaustive-limit values, otherwise every binade sampled (stated in the output), "
            "beside a certified upper bound for the evaluation in the format."
        ),
    )
    parser.add_argument("--function", required=True, metavar="EXPR", help="e.g. '1/sqrt(2+z)'")
    parser.add_argument("--domain", required=True, metavar="A,B", help="e.g. 'sqrt(2),2'")
    parser.add_argument(
        "--coeffs", required=True, metavar="c0,c1,...", help="ascending powers, e.g. '0.64,-0.07'"
    )
    parser.add_argument(
        "--json",
        action="store_true",
        help="print strict JSON (an infinite or undefined value is null, explained under "
        "'null_reasons')",
    )
    add_bounds_options(parser)
    parser.set_defaults(func=run)


def parse_coefficients(text: str) -> list[float]:
    import fitting

    parts = [p for p in text.split(",")]
    if not parts or any(not p.strip() for p in parts):
        raise ValueError(
            f"--coeffs must be comma-separated numbers (ascending powers); got {text!r}."
        )
    return [fitting.parse_constant(p) for p in parts]


def run(args: argparse.Namespace) -> int:
    import jax

    jax.config.update("jax_enable_x64", True)
    import fitting

    from .fit import _checked_domain, infinite_relative_note, parse_domain

    expr = fitting.Expr(args.function)
    a, b = parse_domain(args.domain)
    # Removable singularities (sin(z)/z at 0) by their limit, with a note; poles refused.
    expr = fitting.on_domain(expr, *_checked_domain(a, b))
    coefficients = parse_coefficients(args.coeffs)
    found = fitting.error_bounds(expr, coefficients, a, b)
    certified = fitting.certified_bound(expr, coefficients, a, b)
    formatted = run_bounds(args, expr, a, b, coefficients)
    shader = formatted["shader"]
    fmt = shader["evaluation_format"]
    out = {
        "function": args.function,
        "domain": [a, b],
        "coefficients": coefficients,
        "max_abs_error": float(found.max_abs_error),
        "argmax_abs": float(found.argmax_abs),
        "max_rel_error": float(found.max_rel_error),
        "argmax_rel": float(found.argmax_rel),
        "certified_abs_upper": certified.abs_upper,
        "certified_rel_upper": certified.rel_upper,
        "certified_method": "outward-rounded interval arithmetic, mean-value form",
        "certified_assumes_libm": list(certified.libm_functions),
        "evaluation_format": fmt,
        **formatted,
        "notes": list(expr.notes),
    }
    if "horner_abs" in shader:
        out.update(
            {
                f"{fmt}_max_abs_error": shader["horner_abs"],
                f"{fmt}_argmax_abs": shader["horner_argmax_abs"],
                f"{fmt}_max_rel_error": shader["horner_rel"],
                f"{fmt}_fma_max_abs_error": shader["horner_fma_abs"],
                f"{fmt}_fma_max_rel_error": shader["horner_fma_rel"],
                f"{fmt}_count": shader["horner_checked"],
                f"{fmt}_method": shader["horner_method"],
            }
        )
    if args.json:
        reasons = {
            "max_rel_error": "infinite: f vanishes on the domain, so the relative error is "
            "unbounded",
            "certified_rel_upper": "no finite certified bound: f may vanish on the domain, "
            "so the relative error cannot be bounded",
            f"{fmt}_max_rel_error": f"infinite: f is 0 at a {fmt} value of the domain",
            f"{fmt}_fma_max_rel_error": f"infinite: f is 0 at a {fmt} value of the domain",
            **{f"shader.{k}": v for k, v in NULL_REASONS.items()},
        }
        print(fitting.to_json(out, reasons, indent=2))
        return 0
    print(f"p(z) = {' + '.join(f'{c:g} z^{k}' for k, c in enumerate(coefficients))}")
    print(f"against {args.function} on [{a!r}, {b!r}]")
    print(f"  {'':32} {'abs error':>12} {'rel error':>12}")
    print(f"  {'found max (reals)':32} {out['max_abs_error']:12.6g} {out['max_rel_error']:12.6g}")
    print(
        f"  {'certified upper (reals)':32} {out['certified_abs_upper']:12.6g} "
        f"{out['certified_rel_upper']:12.6g}"
    )
    if "horner_abs" in shader:
        exhaustive = shader["horner_method"] == "exhaustive"
        what = "exact max" if exhaustive else "sampled max"
        how = shader.get("evaluation", "Horner")
        for key, label in (("horner", f"{fmt} {how}"), ("horner_fma", f"{fmt} {how}+FMA")):
            print(
                f"  {what + ', ' + label:32} {shader[key + '_abs']:12.6g} "
                f"{shader[key + '_rel']:12.6g}"
            )
        print(f"  {'certified, ' + fmt + ' ' + how:32} {shader['horner_certified_abs']:12.6g}")
        print(f"  {fmt} values: {shader['horner_method']}, {shader['horner_note']}")
    literals = formatted["format_literals"]
    rounded = [c for c in formatted["not_representable"] if c not in literals]
    if literals:
        print(
            f"  {', '.join(literals)}: decimal literals of values of the format (the shortest "
            "decimals that round to them, as GLSL writes them), checked as the shader stores them"
        )
    if rounded:
        print(
            f"  {', '.join(rounded)}: not values of the format, rounded to the nearest as a "
            "shader stores them"
        )
    note = infinite_relative_note(out["max_rel_error"], out["argmax_rel"])
    if note:
        print(f"  note: {note}")
    for line in expr.notes:
        print(f"  note: {line}")
    return 0
