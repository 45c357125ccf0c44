"""Coefficients in shader number formats: the README's worked examples and the comparison with
Sollya's fpminimax.

1. Worked examples (`fitting.fpminimax`, lattice search + polish), each beside the float64
   minimax and the naive rounding, with every error: over the reals (found, certified) and
   by Horner in the format (separate and fused multiply-add; exhaustive, or sampled per
   binade where the format has too many values in the domain, as stated):
   - the paper's eq. 9, `1/sqrt(2+z)` on `[sqrt 2, 2]`, degree 2, in float16;
   - `1/sqrt(z)` on `[1, 2]` (after range reduction), degree 5, relative error, float32;
   - odd-only `sin(z)` on `[-pi/2, pi/2]`, `z, z^3, z^5, z^7`, float32.
2. Every case of `tests/fitting/data/sollya_fpminimax.json` (Sollya 8.0's fpminimax output,
   made by `experiments/sollya_fpminimax.py`): our error and Sollya's, both measured by
   `fitting.found_error`.

Writes `format_examples.json` and `format_examples.md` to `experiments/results/` (`--out`).
`--smoke` runs the first example only, with sampled evaluation.
"""

import argparse
import json
import pathlib
import platform
import time

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

import fitting  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
EXAMPLES = [
    ("eq. 9 in float16", "1/sqrt(2+z)", "sqrt(2)", "2", 2, fitting.Float16(), "absolute"),
    ("1/sqrt in a float32 shader", "1/sqrt(z)", "1", "2", 5, fitting.Float32(), "relative"),
    (
        "odd-only sin in float32",
        "sin(z)",
        "-pi/2",
        "pi/2",
        (1, 3, 5, 7),
        fitting.Float32(),
        "absolute",
    ),
]


def errors(expr, coefficients, a, b, fmt, max_count, samples_per_binade):
    found_abs, _ = fitting.found_error(expr, coefficients, a, b)
    found_rel, _ = fitting.found_error(expr, coefficients, a, b, weight="relative")
    certified = fitting.certified_bound(expr, coefficients, a, b)
    row = {
        "reals_found_abs": found_abs,
        "reals_found_rel": found_rel,
        "reals_certified_abs": certified.abs_upper,
        "reals_certified_rel": certified.rel_upper,
    }
    if fmt is None:
        return row
    for fma, key in ((False, "horner"), (True, "horner_fma")):
        result = fitting.format_error(
            expr,
            coefficients,
            a,
            b,
            fmt,
            fma=fma,
            max_count=max_count,
            samples_per_binade=samples_per_binade,
        )
        row[f"{key}_abs"] = result.max_abs_error
        row[f"{key}_rel"] = result.max_rel_error
        row[f"{key}_method"] = result.method
        row[f"{key}_note"] = result.note
    row["horner_certified_abs"] = certified.abs_upper + fitting.horner_rounding_bound(
        coefficients, a, b, fmt
    )
    return row


def example(name, text, a_text, b_text, monomials, fmt, weight, max_count, samples):
    expr = fitting.Expr(text)
    a, b = fitting.parse_constant(a_text), fitting.parse_constant(b_text)
    start = time.perf_counter()
    fit = fitting.fpminimax(expr, a, b, monomials, fmt, weight=weight)
    seconds = time.perf_counter() - start
    best = fit.dense("best")
    return {
        "name": name,
        "function": text,
        "domain": [a_text, b_text],
        "monomials": list(fit.indices),
        "format": fmt.label,
        "weight": weight,
        "coefficients": best.tolist(),
        "literals": [fmt.literal(c) for c in best],
        "naive_coefficients": fit.dense("naive").tolist(),
        "minimax_coefficients": fit.dense("minimax").tolist(),
        "search_seconds": seconds,
        "candidates": fit.candidates,
        "errors": {
            "minimax_float64": errors(expr, fit.dense("minimax"), a, b, None, 0, 0),
            "naive": errors(expr, fit.dense("naive"), a, b, fmt, max_count, samples),
            "best": errors(expr, best, a, b, fmt, max_count, samples),
        },
    }


def sollya_comparison():
    data = json.loads((ROOT / "tests/fitting/data/sollya_fpminimax.json").read_text())
    ieee = {24: fitting.Float32(), 11: fitting.Float16(), 8: fitting.BFloat16()}
    rows = []
    for case in data["cases"]:
        a, b = (fitting.parse_constant(t) for t in case["domain"])
        if case["kind"] == "floating":
            formats = [ieee[p] for p in case["formats"]]
        else:
            formats = [fitting.Fixed(k) for k in case["formats"]]
        fixed = {int(k): v for k, v in case["fixed"].items()}
        indices = sorted(set(case["monomials"]) | set(fixed))
        by_index = dict(zip(case["monomials"], formats))
        expr = fitting.Expr(case["function"])
        fit = fitting.fpminimax(
            expr,
            a,
            b,
            case["monomials"],
            [by_index.get(j, formats[0]) for j in indices],
            fixed=fixed,
            weight=case["error"],
        )
        theirs = np.asarray(case["sollya_coefficients"])
        theirs_ieee = theirs.copy()
        if case["kind"] == "floating":
            for j, f in zip(case["monomials"], formats):
                theirs_ieee[j] = f.round(theirs[j])

        def measure(c, expr=expr, a=a, b=b, weight=case["error"]):
            return fitting.found_error(expr, c, a, b, weight=weight)[0]

        rows.append(
            {
                "name": case["name"],
                "function": case["function"],
                "domain": case["domain"],
                "monomials": case["monomials"],
                "formats": [f.label for f in formats],
                "error": case["error"],
                "fixed": case["fixed"],
                "ours": measure(fit.dense()),
                "sollya": measure(theirs),
                "sollya_ieee": measure(theirs_ieee),
                "sollya_ieee_differs": bool(np.any(theirs_ieee != theirs)),
                "naive": fit.naive_error,
                "minimax": fit.minimax_error,
            }
        )
    return data["sollya_version"], rows


def markdown(examples, version, comparison) -> str:
    lines = ["# Coefficients in shader number formats", ""]
    for ex in examples:
        lines += [
            f"## {ex['name']}: `{ex['function']}` on [{', '.join(ex['domain'])}], "
            f"monomials {ex['monomials']}, {ex['format']}, {ex['weight']} error",
            "",
            "| coefficient | C | GLSL | naive | float64 minimax |",
            "|---|---|---|---|---|",
        ]
        for j, lit in enumerate(ex["literals"]):
            lines.append(
                f"| c{j} | `{lit['c']}` | `{lit['glsl']}` | {ex['naive_coefficients'][j]:.9g} | "
                f"{ex['minimax_coefficients'][j]:.9g} |"
            )
        lines += [
            "",
            "| polynomial | abs (reals, found) | abs (reals, certified) | rel (reals, found) | "
            f"abs, {ex['format']} Horner | abs, Horner + FMA | rel, Horner | "
            "certified abs, Horner |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for key, label in (
            ("minimax_float64", "float64 minimax"),
            ("naive", "naive rounding"),
            ("best", "best (lattice)"),
        ):
            e = ex["errors"][key]

            def g(k, e=e):
                return f"{e[k]:.3g}" if k in e else "-"

            lines.append(
                f"| {label} | {g('reals_found_abs')} | {g('reals_certified_abs')} | "
                f"{g('reals_found_rel')} | {g('horner_abs')} | {g('horner_fma_abs')} | "
                f"{g('horner_rel')} | {g('horner_certified_abs')} |"
            )
        lines += ["", f"{ex['format']} values: {ex['errors']['best']['horner_note']}.", ""]
    if comparison:
        lines += [
            f"## Against Sollya {version} fpminimax",
            "",
            "| case | function | domain | monomials | formats | error | ours | Sollya | "
            "Sollya, IEEE-stored | ours / Sollya | naive | float64 minimax |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in comparison:
            fmts = sorted(set(r["formats"]))
            fixed = f" + fixed {r['fixed']}" if r["fixed"] else ""
            ratio = r["ours"] / r["sollya_ieee"]
            lines.append(
                f"| {r['name']} | `{r['function']}` | [{', '.join(r['domain'])}] | "
                f"{r['monomials']}{fixed} | {', '.join(fmts)} | {r['error']} | {r['ours']:.4g} | "
                f"{r['sollya']:.4g} | {r['sollya_ieee']:.4g}"
                f"{' *' if r['sollya_ieee_differs'] else ''} | {ratio:.3f} | {r['naive']:.3g} | "
                f"{r['minimax']:.3g} |"
            )
        lines += [
            "",
            "Both columns measured the same way (`fitting.found_error`). * Sollya's floating "
            "formats have unbounded exponents: its coefficient below the IEEE format's range is "
            "rounded as IEEE storage holds it.",
            "",
        ]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, default=ROOT / "experiments/results")
    parser.add_argument("--smoke", action="store_true")
    args = parser.parse_args()
    if args.smoke:
        examples = [example(*EXAMPLES[0], max_count=2**10, samples=64)]
        version, comparison = None, []
    else:
        examples = [example(*e, max_count=2**24, samples=2**14) for e in EXAMPLES]
        version, comparison = sollya_comparison()
    out = {
        "machine": f"{platform.processor() or platform.machine()}, {platform.platform()}",
        "jax": jax.__version__,
        "examples": examples,
        "sollya_version": version,
        "sollya_comparison": comparison,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "format_examples.json").write_text(
        fitting.to_json(out, indent=1) + "\n"
    )
    (args.out / "format_examples.md").write_text(markdown(examples, version, comparison))
    print(f"wrote {args.out / 'format_examples.json'} and format_examples.md")


if __name__ == "__main__":
    main()
