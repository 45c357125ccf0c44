"""`jaxnorm claims`: the paper's claims with verdicts and evidence."""

import argparse
import json
import os


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "claims",
        help="the paper's claims, each with a verdict (holds / fails / cannot be decided)",
        description="Re-check the paper's claims and print a verdict and the evidence for each.",
    )
    parser.add_argument(
        "claims",
        nargs="*",
        metavar="CLAIM",
        help="only these claims (C1 ... C10), computing only their evidence (default: all)",
    )
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.add_argument("--fine", action="store_true", help="finer scans (slower)")
    parser.add_argument(
        "--speed-evidence",
        metavar="PATH",
        default=None,
        help="the folder with the JSON files experiments/speed_claims.py wrote (speed_c7.json "
        "... speed_c10.json), judged for C7-C10: your own run (default: the evidence shipped "
        "with jaxnorm, or experiments/results of the source checkout jaxnorm runs from)",
    )
    parser.set_defaults(func=run)


def _print_domain(domain: dict) -> None:
    print(f"Recovered domain of eqs. 8-9 ({domain['function']}): {domain['interval_text']}")
    print(f"  {domain['meaning']}")
    print(f"  {domain['sharpness']}")
    print(f"  {'method':<18} {'a (b = 2)':>20} {'theta_max deg':>16} {'[sqrt2, 2] consistent':>22}")
    for name, m in domain["methods"].items():
        left = m["left_range"]
        theta = m["theta_max_deg"]
        left_text = f"{left[0]:.4f}-{left[1]:.4f}" if left else "none"
        theta_text = f"{theta[0]:.1f}-{theta[1]:.1f}" if theta else "-"
        print(
            f"  {name:<18} {left_text:>20} {theta_text:>16} "
            f"{str(m['contains']['[sqrt(2), 2]']):>22}"
        )


def _print_fit_row(row: dict) -> None:
    m = row["measured"]
    print(f"  {'coefficients':<34} {'abs error':>11} {'rel error':>11}")
    entries = [
        ("printed", m["printed"]),
        ("minimax (abs), re-derived", m["minimax_absolute"]),
        ("minimax (rel), re-derived", m["minimax_relative"]),
        ("Chebyshev interpolant", m["chebyshev_interpolant"]),
        ("Chebyshev series", m["chebyshev_series"]),
        (f"best {m['best_decimal']['format']}", m["best_decimal"]),
        (
            f"naive {m['best_decimal']['format']}",
            {
                "coefficients": m["best_decimal"]["naive_coefficients"],
                "max_abs_error": m["best_decimal"]["naive_max_abs_error"],
                "max_rel_error": m["best_decimal"]["naive_max_rel_error"],
            },
        ),
        (f"best {m['best_decimal_one_more_digit']['format']}", m["best_decimal_one_more_digit"]),
        (f"best {m['best_fixed_point_16_bits']['format']}", m["best_fixed_point_16_bits"]),
    ]
    for name, e in entries:
        coefficients = ", ".join(f"{c:.6g}" for c in e["coefficients"])
        print(
            f"  {name:<34} {e['max_abs_error']:11.4g} {e['max_rel_error']:11.4g}   [{coefficients}]"
        )
    for key, v in m["verdicts"].items():
        print(
            f"    {key:<18} measured {v['measured']:.4g} vs stated {v['stated']:.3g}: "
            f"{v['at_printed_precision']} at printed precision, {v['strict']} strictly"
        )


def run(args: argparse.Namespace) -> int:
    import jax

    jax.config.update("jax_enable_x64", True)
    from jaxnorm.paper import DEFAULT_SPEED_EVIDENCE, claims_table

    evidence = DEFAULT_SPEED_EVIDENCE if args.speed_evidence is None else args.speed_evidence
    if args.speed_evidence is not None and not os.path.isdir(args.speed_evidence):
        raise ValueError(f"--speed-evidence {args.speed_evidence!r} is not a folder")
    table = claims_table(
        speed_evidence=evidence, fine=args.fine, claims=args.claims or None
    ).to_dict()
    if args.json:
        from fitting import to_json

        print(to_json(table, indent=2))
        return 0
    if table["recovered_domain"] is not None:
        _print_domain(table["recovered_domain"])
        print()
    for row in table["rows"]:
        print(f"{row['id']}: {row['verdict'].upper()}  {row['statement']}")
        if row["id"] in ("C5", "C6"):
            _print_fit_row(row)
        else:
            measured = row["measured"]
            if isinstance(measured, dict) and "summary" in measured:
                measured = measured["summary"]
            if not isinstance(measured, str):
                measured = json.dumps(measured)[:400]
            print(f"  measured: {measured}")
        print(f"  evidence: {row['evidence']}")
        print(f"  machine: {row['machine']}")
        print()
    return 0
