"""Reference numbers from Sollya's `fpminimax` for the coefficient-format search.

Runs the Sollya interpreter (Debian package `sollya`; `apt-get install sollya`) on one
generated script covering every case in `CASES`, and writes what it printed (coefficients in
exact hexadecimal, and the upper end of Sollya's certified `supnorm` enclosure of the error) to
`tests/fitting/data/sollya_fpminimax.json`, together with the Sollya version and the exact
script text. `tests/fitting/test_fpminimax.py` reads that file: `fitting.fpminimax` must match
or beat every case.

    python experiments/sollya_fpminimax.py [--out PATH]
"""

import argparse
import json
import pathlib
import re
import subprocess

# name, formula in z (jaxnorm syntax), formula in x (Sollya syntax), [a, b] in Sollya syntax,
# monomials, formats as Sollya precisions (or fractional bits for "fixed"), kind, error mode,
# constrained part (Sollya polynomial, or None) and its fixed coefficients {index: value}.
CASES = [
    (
        "exp_fixed16_deg4",
        "exp(z)",
        "exp(x)",
        "0;1",
        list(range(5)),
        [16] * 5,
        "fixed",
        "absolute",
        None,
    ),
    (
        "exp_fixed16_deg6",
        "exp(z)",
        "exp(x)",
        "0;1",
        list(range(7)),
        [16] * 7,
        "fixed",
        "absolute",
        None,
    ),
    (
        "exp_fixed24_deg8",
        "exp(z)",
        "exp(x)",
        "0;1",
        list(range(9)),
        [24] * 9,
        "fixed",
        "absolute",
        None,
    ),
    (
        "eq9_float16",
        "1/sqrt(2+z)",
        "1/sqrt(2+x)",
        "sqrt(2);2",
        [0, 1, 2],
        [11] * 3,
        "floating",
        "absolute",
        None,
    ),
    (
        "eq9_float16_relative",
        "1/sqrt(2+z)",
        "1/sqrt(2+x)",
        "sqrt(2);2",
        [0, 1, 2],
        [11] * 3,
        "floating",
        "relative",
        None,
    ),
    (
        "eq9_fixed12",
        "1/sqrt(2+z)",
        "1/sqrt(2+x)",
        "sqrt(2);2",
        [0, 1, 2],
        [12] * 3,
        "fixed",
        "absolute",
        None,
    ),
    (
        "rsqrt_float32_deg6_relative",
        "1/sqrt(z)",
        "1/sqrt(x)",
        "1;4",
        list(range(7)),
        [24] * 7,
        "floating",
        "relative",
        None,
    ),
    (
        "sin_odd_float32",
        "sin(z)",
        "sin(x)",
        "-pi/2;pi/2",
        [1, 3, 5, 7],
        [24] * 4,
        "floating",
        "absolute",
        None,
    ),
    (
        "cos_even_bfloat16",
        "cos(z)",
        "cos(x)",
        "0;pi/4",
        [0, 2, 4, 6],
        [8] * 4,
        "floating",
        "absolute",
        None,
    ),
    (
        "exp_c1_fixed_float32",
        "exp(z)",
        "exp(x)",
        "0;1",
        [0, 2, 3, 4, 5],
        [24] * 5,
        "floating",
        "absolute",
        "x",
    ),
    (
        "exp_float32_deg10_relative",
        "exp(z)",
        "exp(x)",
        "-1;1",
        list(range(11)),
        [24] * 11,
        "floating",
        "relative",
        None,
    ),
    (
        "log1p_float32_deg7",
        "log(1+z)",
        "log(1+x)",
        "0;1",
        list(range(8)),
        [24] * 8,
        "floating",
        "absolute",
        None,
    ),
    (
        "atan_float16_deg9",
        "atan(z)",
        "atan(x)",
        "0;1",
        list(range(10)),
        [11] * 10,
        "floating",
        "absolute",
        None,
    ),
    (
        "exp_mixed_float32_float16",
        "exp(z)",
        "exp(x)",
        "0;1",
        list(range(6)),
        [24, 24, 11, 11, 11, 11],
        "floating",
        "absolute",
        None,
    ),
]

FIXED_PART = {None: {}, "x": {1: 1.0}}


def script() -> str:
    lines = ["prec = 300!;", "display = hexadecimal!;"]
    for name, _, f, domain, monomials, formats, kind, mode, constrained in CASES:
        mono = "[|" + ", ".join(map(str, monomials)) + "|]"
        fmts = "[|" + ", ".join(map(str, formats)) + "|]"
        extra = f", {constrained}" if constrained else ""
        lines += [
            f"f = {f}; I = [{domain}];",
            f"p = fpminimax(f, {mono}, {fmts}, I, {kind}, {mode}{extra});",
            f'write("CASE {name}");',
            'for i from 0 to degree(p) do { write(";", coeff(p, i)); };',
            f'write(";", sup(supnorm(p, f, I, {mode}, 2^-30)));',
            'write("\\n");',
        ]
    lines.append("quit;")
    return "\n".join(lines) + "\n"


def run_sollya(text: str) -> tuple[str, str]:
    version = subprocess.run(
        ["sollya", "--version"], capture_output=True, text=True, stdin=subprocess.DEVNULL
    ).stdout
    version = re.search(r"sollya (\S+)", version).group(1)
    out = subprocess.run(
        ["sollya", "--warnonstderr"],
        input=text,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return version, out


def parse(output: str) -> dict:
    results = {}
    for line in output.splitlines():
        if not line.startswith("CASE "):
            continue
        name, *fields = line[5:].split(";")
        values = [float.fromhex(v.strip()) if "0x" in v else float(v) for v in fields]
        results[name] = {"coefficients": values[:-1], "supnorm_upper": values[-1]}
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out",
        type=pathlib.Path,
        default=pathlib.Path(__file__).parents[1] / "tests/fitting/data/sollya_fpminimax.json",
    )
    args = parser.parse_args()
    text = script()
    version, output = run_sollya(text)
    results = parse(output)
    cases = []
    for name, fz, fx, domain, monomials, formats, kind, mode, constrained in CASES:
        if name not in results:
            raise SystemExit(f"Sollya printed nothing for {name}; its output:\n{output}")
        cases.append(
            {
                "name": name,
                "function": fz,
                "sollya_function": fx,
                "domain": domain.split(";"),
                "monomials": monomials,
                "formats": formats,
                "kind": kind,
                "error": mode,
                "fixed": {str(k): v for k, v in FIXED_PART[constrained].items()},
                # Sollya's coefficients of x^0 .. x^degree (zeros for absent monomials).
                "sollya_coefficients": results[name]["coefficients"],
                "sollya_supnorm_upper": results[name]["supnorm_upper"],
            }
        )
    write_reference(args.out, "experiments/sollya_fpminimax.py", version, text, cases)


def write_reference(
    path: pathlib.Path, generator: str, version: str, text: str, cases: list, **notes
) -> None:
    """Write a reference file of Sollya's answers: the generating script's name, Sollya's
    version and command line, `notes` (more top-level fields), the exact script and the
    cases."""
    data = {
        "generator": generator,
        "sollya_version": version,
        "sollya_command": "sollya --warnonstderr < script",
        **notes,
        "script": text,
        "cases": cases,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {path} ({len(cases)} cases, Sollya {version})")


if __name__ == "__main__":
    main()
