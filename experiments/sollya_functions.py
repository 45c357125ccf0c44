"""Reference numbers from Sollya's `remez` for the functions of the formula language.

The companion of `experiments/sollya_remez.py` (the fitter's hard cases) for the functions,
aliases and syntax beyond its first eleven functions: `acos`, `asin`, `tanh`, `sinh`, `cosh`,
`asinh`, `acosh`, `atanh`, `exp2`, `log2`, `log10`, `log1p`, `expm1`, `cbrt`, `pow` with a
constant exponent, `erfc`, `min` / `max`, `^`, `ln`, another variable name, rational powers
and a removable singularity (`sin(x)/x` at 0). Runs the Sollya interpreter (Debian package
`sollya`) on one generated script and writes Sollya's minimax error for each case
(`dirtyinfnorm` of its polynomial's error at 300-bit precision) and its time to
`tests/fitting/data/sollya_functions.json`, with the Sollya version and the exact script.
`tests/fitting/test_functions_sollya.py` reads it: `fitting.remez` must match Sollya's error
to 1e-4 relative or beat it.

    python experiments/sollya_functions.py [--out PATH]
"""

import argparse
import pathlib

from sollya_fpminimax import run_sollya, write_reference
from sollya_remez import reference_cases

# name, formula (jaxnorm syntax, as a user writes it), the same in Sollya's syntax, a and b
# (formulas valid in both syntaxes), degree, weight ("absolute" or "relative").
CASES = [
    ("acos_degree_8", "acos(z)", "acos(x)", "-1/2", "1/2", 8, "absolute"),
    ("arcsin_relative", "arcsin(x)", "asin(x)", "1/10", "9/10", 8, "relative"),
    ("tanh_degree_10", "tanh(z)", "tanh(x)", "-2", "2", 10, "absolute"),
    ("sinh_relative", "sinh(z)", "sinh(x)", "1/2", "2", 6, "relative"),
    ("cosh_degree_6", "cosh(z)", "cosh(x)", "-1", "1", 6, "absolute"),
    ("asinh_degree_7", "asinh(z)", "asinh(x)", "-1", "1", 7, "absolute"),
    ("acosh_relative", "arccosh(1 + z)", "acosh(1 + x)", "1/2", "2", 7, "relative"),
    ("atanh_degree_9", "atanh(z)", "atanh(x)", "-1/2", "1/2", 9, "absolute"),
    ("exp2_relative", "exp2(z)", "2^x", "0", "1", 6, "relative"),
    ("log2_degree_6", "log2(z)", "log2(x)", "1", "2", 6, "absolute"),
    ("log10_degree_8", "log10(z)", "log10(x)", "1", "10", 8, "absolute"),
    ("log1p_degree_8", "log1p(z)", "log1p(x)", "0", "1", 8, "absolute"),
    ("expm1_relative", "expm1(z)", "expm1(x)", "1/8", "1", 7, "relative"),
    ("cbrt_relative", "cbrt(z)", "x^(1/3)", "1", "8", 6, "relative"),
    ("pow_constant_exponent", "pow(t, 2.5)", "x^(5/2)", "0", "1", 5, "absolute"),
    ("rational_power", "z^(2/3) + 1", "x^(2/3) + 1", "1/4", "4", 6, "relative"),
    ("erfc_relative", "erfc(z)", "erfc(x)", "0", "3", 12, "relative"),
    # Sollya has no min / max of functions: written with abs (Sollya's remez did not finish
    # in a minute on max(sin(x), 1/2) on [0, 2] written so).
    ("max_kink", "max(z, 0)", "(x + abs(x))/2", "-1", "1", 6, "absolute"),
    ("min_kink", "min(z, 1/2)", "(x + 1/2 - abs(x - 1/2))/2", "-1", "1", 6, "absolute"),
    ("ln_power_caret", "ln(1 + x^2)", "log(1 + x^2)", "-1", "1", 10, "absolute"),
    ("inverse_sqrt_in_x", "1/sqrt(x)", "1/sqrt(x)", "1", "4", 5, "relative"),
    ("sinc_removable", "sin(z)/z", "sin(x)/x", "0", "1", 6, "absolute"),
]


def _sollya(text: str) -> str:
    return text.replace("**", "^")


def script() -> str:
    lines = ["prec = 300!;", "display = decimal!;"]
    for name, _, f, a, b, degree, weight in CASES:
        lines.append(f"f = {f}; I = [{_sollya(a)}; {_sollya(b)}];")
        if weight == "relative":
            # Sollya's remez(g, n, I, w) minimises |p w - g|: g = 1, w = 1/f is |p/f - 1|.
            lines.append(f"t = time(p = remez(1, {degree}, I, 1/f));")
            error = "dirtyinfnorm(p/f - 1, I)"
        else:
            lines.append(f"t = time(p = remez(f, {degree}, I));")
            error = "dirtyinfnorm(p - f, I)"
        lines.append(f'write("CASE {name};", {error}, ";", t, "\\n");')
    lines.append("quit;")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out",
        type=pathlib.Path,
        default=pathlib.Path(__file__).parents[1] / "tests/fitting/data/sollya_functions.json",
    )
    args = parser.parse_args()
    text = script()
    version, output = run_sollya(text)
    cases = reference_cases(CASES, output)
    write_reference(
        args.out,
        "experiments/sollya_functions.py",
        version,
        text,
        cases,
        error_measure="dirtyinfnorm of Sollya's remez polynomial's error, 300-bit precision",
    )


if __name__ == "__main__":
    main()
