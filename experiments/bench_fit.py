"""Time degree-2 and degree-8 Remez fits after compilation (medians), not a test.

Usage: python experiments/bench_fit.py [--repeats 20]
Writes experiments/results/bench_fit.json with machine and versions.
"""

import argparse
import math
import pathlib
import platform
import statistics
import time

import jax


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--out", default="experiments/results")
    args = parser.parse_args()
    jax.config.update("jax_enable_x64", True)
    import fitting

    cases = [
        ("1/sqrt(2+z) on [sqrt2, 2]", fitting.Expr("1/sqrt(2+z)"), math.sqrt(2), 2.0, 2),
        # On [sqrt2, 2] degree 8 is below rounding; a wider interval makes it a real fit.
        ("1/sqrt(2+z) on [-1.5, 2]", fitting.Expr("1/sqrt(2+z)"), -1.5, 2.0, 8),
        ("exp on [-1, 1]", fitting.Expr("exp(z)"), -1.0, 1.0, 2),
        ("exp on [-1, 1]", fitting.Expr("exp(z)"), -1.0, 1.0, 8),
    ]
    rows = []
    for name, fn, a, b, degree in cases:
        # The public entry point, as a user calls it: each timed call includes its host-side
        # argument checks; the exchange loop is compiled on the first call and reused.
        start = time.perf_counter()
        out = fitting.remez(fn, a, b, degree)
        jax.block_until_ready(out)
        first_call = time.perf_counter() - start
        times = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            jax.block_until_ready(fitting.remez(fn, a, b, degree))
            times.append(time.perf_counter() - start)
        rows.append(
            {
                "case": name,
                "degree": degree,
                "median_s": statistics.median(times),
                "min_s": min(times),
                "first_call_s": first_call,
                "iterations": int(out.iterations),
                "max_error": float(out.max_error),
            }
        )
        print(
            f"{name:<28} degree {degree}: median {1e3 * rows[-1]['median_s']:.2f} ms "
            f"(first call incl. compile {first_call:.2f} s, {rows[-1]['iterations']} iterations)"
        )
    result = {
        "rows": rows,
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
    out_dir = pathlib.Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "bench_fit.json").write_text(fitting.to_json(result, indent=2))


if __name__ == "__main__":
    main()
