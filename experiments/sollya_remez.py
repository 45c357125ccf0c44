"""Reference numbers from Sollya's `remez` for the hard cases of the minimax fitter.

Runs the Sollya interpreter (Debian package `sollya`; `apt-get install sollya`) on one
generated script covering every case in `CASES`, and writes what it printed (Sollya's
minimax error for each case, `dirtyinfnorm` of its polynomial's error at 300-bit precision,
and Sollya's own time for the `remez` call) to `tests/fitting/data/sollya_remez.json`,
together with the Sollya version and the exact script text. `tests/fitting/test_hard_cases.py`
reads that file: `fitting.remez` must match Sollya's error to 1e-4 relative or beat it;
`experiments/bench_fit.py` times the same cases against Sollya.

`dirtyinfnorm` rather than the certified `supnorm`: `supnorm` finds no Taylor form for the
cases with an endpoint singularity (`sqrt`, `x log x`), and the cases need one measure.

    python experiments/sollya_remez.py [--out PATH]
"""

import argparse
import pathlib

from sollya_fpminimax import run_sollya, write_reference

# name, formula in z (jaxnorm syntax), formula in x (Sollya syntax), a and b (formulas valid
# in both syntaxes), degree, weight ("absolute" or "relative").
CASES = [
    ("sin_relative_near_zero", "sin(z)", "sin(x)", "0.001", "pi/4", 7, "relative"),
    ("log_relative_near_one", "log(z)", "log(x)", "1.001", "2", 6, "relative"),
    ("sqrt_endpoint", "sqrt(z)", "sqrt(x)", "0", "1", 8, "absolute"),
    ("xlogx_endpoint", "z*log(z)", "x*log(x)", "2**-20", "1", 8, "absolute"),
    ("abs_degree_30", "abs(z)", "abs(x)", "-1", "1", 30, "absolute"),
    ("runge_degree_50", "1/(1+25*z**2)", "1/(1+25*x^2)", "-1", "1", 50, "absolute"),
    ("erf_degree_14", "erf(z)", "erf(x)", "-2", "2", 14, "absolute"),
    ("atan_degree_16", "atan(z)", "atan(x)", "-1", "1", 16, "absolute"),
    ("exp_relative_degree_8", "exp(z)", "exp(x)", "-1", "1", 8, "relative"),
    ("log_far_from_zero", "log(z)", "log(x)", "1000", "1001", 2, "absolute"),
    ("exp_narrow", "exp(z)", "exp(x)", "1", "1+2**-10", 2, "absolute"),
    ("eq9_degree_2", "1/sqrt(2+z)", "1/sqrt(2+x)", "sqrt(2)", "2", 2, "absolute"),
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


def parse(output: str) -> dict:
    results = {}
    for line in output.splitlines():
        if line.startswith("CASE "):
            name, error, seconds = line[5:].split(";")
            results[name] = {"error": float(error), "seconds": float(seconds)}
    return results


def reference_cases(cases, output: str) -> list[dict]:
    """The stored record of each case `(name, f(z), f(x), a, b, degree, weight)` of `cases`
    from Sollya's `output` (`parse`), or an exit naming the case Sollya printed nothing for."""
    results = parse(output)
    records = []
    for name, fz, fx, a, b, degree, weight in cases:
        if name not in results:
            raise SystemExit(f"Sollya printed nothing for {name}; its output:\n{output}")
        records.append(
            {
                "name": name,
                "function": fz,
                "sollya_function": fx,
                "domain": [a, b],
                "degree": degree,
                "weight": weight,
                "sollya_error": results[name]["error"],
                "sollya_seconds": results[name]["seconds"],
            }
        )
    return records


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out",
        type=pathlib.Path,
        default=pathlib.Path(__file__).parents[1] / "tests/fitting/data/sollya_remez.json",
    )
    args = parser.parse_args()
    text = script()
    version, output = run_sollya(text)
    cases = reference_cases(CASES, output)
    write_reference(
        args.out, "experiments/sollya_remez.py", version, text, cases,
        error_measure="dirtyinfnorm of Sollya's remez polynomial's error, 300-bit precision",
    )

if __name__ == "__main__":
    main()
