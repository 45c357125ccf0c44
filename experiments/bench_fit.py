"""Time `fitting.remez` (first fit of a new function, repeated fits) on the hard cases of
`experiments/sollya_remez.py`, side by side with Sollya's `remez` in the same run, and the
`jaxnorm fit` / `jaxnorm bounds` commands end to end against `python -c "import jax"`. Not a
test.

Usage: python experiments/bench_fit.py [--repeats 5] [--sollya-repeats 3] [--cases NAME ...]

Writes experiments/results/bench_fit.json (every timing, the machine and versions) and prints
the table. Sollya (Debian package `sollya`) is skipped with a note where it is missing.

What is timed, as a user meets it:

- **first fit**: `fitting.remez` of a function this process has not fitted before, after one
  warm-up fit of another function; split by JAX's own monitoring events into tracing,
  lowering to MLIR and XLA compilation (of every program it compiles), the rest being the
  host-side checks and the run;
- **repeated**: the median of `--repeats` further calls with the same arguments;
- **Sollya**: the median of `--sollya-repeats` `remez` calls inside one Sollya session (its
  `time(...)`, without the interpreter's start-up), degree and weight as ours;
- **fpminimax**: `fitting.fpminimax` in float32 / float16 on the cases of
  `experiments/sollya_fpminimax.py` up to degree 8 (first call of each case in this process,
  and the median of `--repeats` more), beside Sollya's `fpminimax` (median of its `time`);
- **commands**: `jaxnorm fit` (plain and `--format float32`) and `jaxnorm bounds` in a fresh
  process, first with an empty compilation cache, then with it (medians of 3), against a
  fresh `python -c "import jax"` (median of 3).
"""

import argparse
import os
import pathlib
import platform
import shutil
import statistics
import subprocess
import sys
import time

import jax

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from sollya_fpminimax import CASES as FORMAT_CASES  # noqa: E402
from sollya_fpminimax import run_sollya  # noqa: E402
from sollya_remez import CASES, _sollya  # noqa: E402

# Sollya precision -> fitting format, for the fpminimax cases in float32 / float16.
FLOAT_FORMATS = {24: "Float32", 11: "Float16"}


def sollya_medians(lines: list[str]) -> dict:
    """Run a Sollya script whose lines write `T name;seconds` and return the median seconds
    per name."""
    _, output = run_sollya("\n".join([*lines, "quit;"]) + "\n")
    times: dict[str, list[float]] = {}
    for line in output.splitlines():
        if line.startswith("T "):
            name, seconds = line[2:].split(";")
            times.setdefault(name, []).append(float(seconds))
    return {name: statistics.median(values) for name, values in times.items()}


def sollya_times(cases, repeats: int) -> dict | None:
    """Median seconds of Sollya's `remez` per case name (`None` without Sollya)."""
    if shutil.which("sollya") is None:
        return None
    lines = ["prec = 165!;"]
    for name, _, f, a, b, degree, weight in cases:
        lines.append(f"f = {f}; I = [{_sollya(a)}; {_sollya(b)}];")
        call = f"remez(1, {degree}, I, 1/f)" if weight == "relative" else f"remez(f, {degree}, I)"
        for _ in range(repeats):
            lines.append(f'write("T {name};", time(p = {call}), "\\n");')
    return sollya_medians(lines)


class CompileClock:
    """Seconds JAX spends tracing, lowering and compiling, from its monitoring events (summed
    over every program compiled while `measure` runs)."""

    EVENTS = {
        "/jax/core/compile/jaxpr_trace_duration": "trace_s",
        "/jax/core/compile/jaxpr_to_mlir_module_duration": "lower_s",
        "/jax/core/compile/backend_compile_duration": "compile_s",
    }

    def __init__(self):
        self.totals = dict.fromkeys(self.EVENTS.values(), 0.0)
        jax.monitoring.register_event_duration_secs_listener(self._listen)

    def _listen(self, event, duration, **_):
        if event in self.EVENTS:
            self.totals[self.EVENTS[event]] += duration

    def measure(self, call):
        before = dict(self.totals)
        start = time.perf_counter()
        jax.block_until_ready(call())
        total = time.perf_counter() - start
        parts = {k: self.totals[k] - before[k] for k in self.totals}
        parts["other_s"] = total - sum(parts.values())  # checks on the host and the run
        return total, parts


def format_cases() -> list:
    """The cases of `experiments/sollya_fpminimax.py` in float32 or float16 (one format for
    every coefficient), degree at most 8, without fixed coefficients."""
    return [
        case
        for case in FORMAT_CASES
        if case[6] == "floating"
        and len(set(case[5])) == 1
        and case[5][0] in FLOAT_FORMATS
        and max(case[4]) <= 8
        and case[8] is None
    ]


def sollya_format_times(cases, repeats: int) -> dict | None:
    """Median seconds of Sollya's `fpminimax` per case name (`None` without Sollya)."""
    if shutil.which("sollya") is None:
        return None
    lines = ["prec = 165!;"]
    for name, _, f, domain, monomials, formats, kind, mode, _ in cases:
        mono = "[|" + ", ".join(map(str, monomials)) + "|]"
        fmts = "[|" + ", ".join(map(str, formats)) + "|]"
        lines.append(f"f = {f}; I = [{domain}];")
        call = f"fpminimax(f, {mono}, {fmts}, I, {kind}, {mode})"
        for _ in range(repeats):
            lines.append(f'write("T {name};", time(p = {call}), "\\n");')
    return sollya_medians(lines)


def format_rows(fitting, cases, sollya, repeats: int) -> list[dict]:
    """`fitting.fpminimax` on each case: the first call in this process and the median of
    `repeats` more, beside Sollya's time."""
    rows = []
    for name, text, _, domain, monomials, formats, _, mode, _ in cases:
        a, b = (fitting.parse_constant(part) for part in domain.split(";"))
        fmt = getattr(fitting, FLOAT_FORMATS[formats[0]])()

        def call():
            return fitting.fpminimax(fitting.Expr(text), a, b, monomials, fmt, weight=mode)

        start = time.perf_counter()
        fit = call()
        first = time.perf_counter() - start
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            call()
            times.append(time.perf_counter() - start)
        theirs = None if sollya is None else sollya.get(name)
        rows.append(
            {
                "case": name,
                "format": fmt.label,
                "degree": max(monomials),
                "weight": mode,
                "first_s": first,
                "repeated_median_s": statistics.median(times),
                "sollya_median_s": theirs,
                "first_over_sollya": None if theirs is None else first / theirs,
                "repeated_over_sollya": None
                if theirs is None
                else statistics.median(times) / theirs,
                "max_error": float(fit.max_error),
            }
        )
        print(
            f"fpminimax {name:<28} first {1e3 * first:8.1f} ms  repeated "
            f"{1e3 * statistics.median(times):8.1f} ms  Sollya "
            + ("-" if theirs is None else f"{1e3 * theirs:8.1f} ms"),
            flush=True,
        )
    return rows


def command_times(repeats: int = 3) -> dict:
    """Seconds of each command in a fresh process: once with an empty compilation cache
    (`cold`), then the median of `repeats` runs with that cache (`warm`, as every run after
    a user's first), interleaved round by round with `python -c "import jax"`."""
    import tempfile

    python = sys.executable
    root = HERE.parent

    def seconds(argv, env):
        start = time.perf_counter()
        subprocess.run(argv, cwd=root, check=True, capture_output=True, env=env)
        return time.perf_counter() - start

    cli = [python, "-c", "import sys; from jaxnorm._cli import main; sys.exit(main(sys.argv[1:]))"]
    eq9 = ["--function", "1/sqrt(2+z)", "--domain", "sqrt(2),2"]
    commands = {
        "jaxnorm_fit": [*cli, "fit", *eq9, "--degree", "2"],
        "jaxnorm_fit_float32": [*cli, "fit", *eq9, "--degree", "2", "--format", "float32"],
        "jaxnorm_bounds": [*cli, "bounds", *eq9, "--coeffs", "0.681,-0.119,0.014"],
    }
    import_jax = [python, "-c", "import jax"]
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "JAXNORM_CACHE_DIR": cache}
        out = {f"{name}_cold_s": seconds(argv, env) for name, argv in commands.items()}
        # Round by round, each command beside `import jax`: the machine's load moves all alike.
        runs: dict[str, list[float]] = {"import_jax": []}
        for _ in range(repeats):
            runs["import_jax"].append(seconds(import_jax, None))
            for name, argv in commands.items():
                runs.setdefault(name, []).append(seconds(argv, env))
    out.update({f"{name}_s": statistics.median(times) for name, times in runs.items()})
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--sollya-repeats", type=int, default=3)
    parser.add_argument("--cases", nargs="*", help="case names (default: all)")
    parser.add_argument("--no-commands", action="store_true", help="skip the command timings")
    parser.add_argument("--out", default="experiments/results")
    args = parser.parse_args()
    jax.config.update("jax_enable_x64", True)
    import fitting

    cases = [c for c in CASES if not args.cases or c[0] in args.cases]
    sollya = sollya_times(cases, args.sollya_repeats)
    # One warm-up fit, so that "first fit" is the first of a *new* function in a running
    # process (the process-wide start-up of jax is not counted).
    fitting.remez(fitting.Expr("cos(z) + z"), 0.0, 1.0, 3)
    clock = CompileClock()
    rows = []
    for name, text, _, a_text, b_text, degree, weight in cases:
        a, b = fitting.parse_constant(a_text), fitting.parse_constant(b_text)
        fn = fitting.Expr(text)
        fit = None

        def call():
            nonlocal fit
            fit = fitting.remez(fn, a, b, degree, weight=weight)
            return fit

        first, parts = clock.measure(call)
        times = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            jax.block_until_ready(fitting.remez(fn, a, b, degree, weight=weight))
            times.append(time.perf_counter() - start)
        repeated = statistics.median(times)
        theirs = None if sollya is None else sollya.get(name)
        rows.append(
            {
                "case": name,
                "degree": degree,
                "weight": weight,
                "first_fit_s": first,
                "repeated_median_s": repeated,
                **parts,
                "sollya_median_s": theirs,
                "first_over_sollya": None if theirs is None else first / theirs,
                "repeated_over_sollya": None if theirs is None else repeated / theirs,
                "max_error": float(fit.max_error),
            }
        )
        print(
            f"{name:<24} first {first:6.2f} s (trace {parts['trace_s']:.2f}, lower "
            f"{parts['lower_s']:.2f}, compile {parts['compile_s']:.2f}, other "
            f"{parts['other_s']:.2f})"
            f"  repeated {1e3 * repeated:8.2f} ms  Sollya "
            + ("-" if theirs is None else f"{1e3 * theirs:8.2f} ms"),
            flush=True,
        )
    summary = {}
    if sollya is not None:
        summary = {
            "median_first_over_sollya": statistics.median(r["first_over_sollya"] for r in rows),
            "median_repeated_over_sollya": statistics.median(
                r["repeated_over_sollya"] for r in rows
            ),
        }
    chosen = format_cases()
    format_sollya = sollya_format_times(chosen, args.sollya_repeats)
    formats = format_rows(fitting, chosen, format_sollya, args.repeats)
    if format_sollya is not None and formats:
        summary["fpminimax_median_first_over_sollya"] = statistics.median(
            r["first_over_sollya"] for r in formats
        )
        summary["fpminimax_median_repeated_over_sollya"] = statistics.median(
            r["repeated_over_sollya"] for r in formats
        )
    commands = None if args.no_commands else command_times()
    result = {
        "rows": rows,
        "fpminimax_rows": formats,
        "summary": summary,
        "commands": commands,
        "sollya": "Sollya remez, median of its own time()" if sollya else "skipped: no sollya",
        "repeats": args.repeats,
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor(),
            "python": platform.python_version(),
            "jax": jax.__version__,
            "backend": jax.default_backend(),
            "devices": [str(d) for d in jax.devices()],
        },
    }
    if sollya is None:
        print("note: sollya not found (Debian: apt-get install sollya); its column is skipped")
    else:
        print(
            f"median first fit / Sollya {summary['median_first_over_sollya']:.1f}x (target 10x); "
            f"median repeated / Sollya {summary['median_repeated_over_sollya']:.2f}x (target 1x)"
        )
    if "fpminimax_median_first_over_sollya" in summary:
        print(
            f"fpminimax: median first / Sollya {summary['fpminimax_median_first_over_sollya']:.1f}x"
            f" (target 10x); median repeated / Sollya "
            f"{summary['fpminimax_median_repeated_over_sollya']:.2f}x (target 1x)"
        )
    if commands:
        extra = commands["jaxnorm_fit_s"] - commands["import_jax_s"]
        print(
            f"python -c 'import jax' {commands['import_jax_s']:.2f} s; with a warm cache: "
            f"jaxnorm fit {commands['jaxnorm_fit_s']:.2f} s (+{extra:.2f} s, target +1 s), "
            f"--format float32 {commands['jaxnorm_fit_float32_s']:.2f} s, jaxnorm bounds "
            f"{commands['jaxnorm_bounds_s']:.2f} s; first run (empty cache): fit "
            f"{commands['jaxnorm_fit_cold_s']:.2f} s, --format float32 "
            f"{commands['jaxnorm_fit_float32_cold_s']:.2f} s, bounds "
            f"{commands['jaxnorm_bounds_cold_s']:.2f} s"
        )
    out_dir = pathlib.Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "bench_fit.json").write_text(fitting.to_json(result, indent=2))


if __name__ == "__main__":
    main()
