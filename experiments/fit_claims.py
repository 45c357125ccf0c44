"""Claims C5-C6 (eqs. 8-9): recover the fitting interval, re-derive the coefficients and judge
every stated error bound; writes experiments/results/claims_c5_c6.json and a Markdown table.

Usage: python experiments/fit_claims.py [--coarse]
"""

import argparse
import pathlib
import platform

import jax


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--coarse", action="store_true", help="coarser domain scan (faster)")
    parser.add_argument("--out", default="experiments/results", help="output folder")
    args = parser.parse_args()
    jax.config.update("jax_enable_x64", True)
    import fitting
    import jaxnorm.paper

    rows, domain = jaxnorm.paper.claims_c5_c6(fine=not args.coarse)
    table = {"rows": [row.to_dict() for row in rows], "recovered_domain": domain}
    table["machine"] = {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "backend": jax.default_backend(),
    }
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "claims_c5_c6.json").write_text(fitting.to_json(table, indent=2))
    lines = [
        "| claim | coefficients | abs error | rel error | stated abs / rel "
        "| abs / rel bound | claim |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in table["rows"]:
        m = row["measured"]
        stated = f"{row['paper']['max_abs_error']:g} / {100 * row['paper']['max_rel_error']:g} %"
        for name in ("printed", "minimax_absolute", "minimax_relative", "best_decimal"):
            e = m[name]
            coefficients = ", ".join(f"{c:.6g}" for c in e["coefficients"])
            spec = jaxnorm.paper.PRINTED_BOUNDS[row["id"]]
            abs_v = jaxnorm.paper.judge(e["max_abs_error"], spec["abs_bound"], spec["abs_text"])
            rel_v = jaxnorm.paper.judge(e["max_rel_error"], spec["rel_bound"], spec["rel_text"])
            lines.append(
                f"| {row['id']} {name} | {coefficients} | {e['max_abs_error']:.4g} | "
                f"{100 * e['max_rel_error']:.4g} % | {stated} | "
                f"{abs_v['at_printed_precision']} / {rel_v['at_printed_precision']} | "
                f"{row['verdict']} |"
            )
    domain = table["recovered_domain"]
    lines += ["", f"Recovered domain: {domain['interval_text']}; {domain['sharpness']}."]
    (out / "claims_c5_c6.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
