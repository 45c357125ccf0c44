"""The native discrete pass against the pure-JAX one, side by side in one run.

For each scene (icosphere, camera (0, 0, 3), fov 45, no culling), through the public API
(`jaxnorm.rasterize`, `jaxnorm.render` with `rasterizer=`), four compiled programs timed in
alternating rounds (medians, and the median of the per-round ratios):

- `visibility, pure JAX` / `visibility, native`: `jax.jit` of `rasterize(...).triangle`,
  which keeps only the discrete pass (XLA drops the rest, whose results are not used):
  triangle setup, then spans, fragments and the z-buffer (`ScanlineRasterizer`) or the C++
  kernel (`NativeRasterizer`);
- `render, pure JAX` / `render, native`: a whole antialiased `render` (both programs).

The compile time of each program (lower + compile) is recorded too, whether the two
rasterizers gave the same triangle ids at every pixel, and how far apart their images are.
The native kernel uses every thread of XLA's pool (`JAXNORM_NATIVE_THREADS` caps them).

Usage:

    python experiments/bench_native.py            # a few minutes on 2 busy cores
    python experiments/bench_native.py --smoke    # icosphere:2 at 64^2

Writes bench_native.json and .md (`--smoke`: bench_native_smoke.*) to `--out`.
"""

import os
import statistics
import time

import jax
import numpy as np
from _common import markdown_table, parser, prepare_out, write_json, write_markdown
from _timing import machine_info

import jaxnorm
from jaxnorm.renderer import NativeRasterizer, ScanlineRasterizer, native_status

SCENES = [("icosphere:5", 512), ("icosphere:5", 1024), ("icosphere:3", 256)]
SMOKE_SCENES = [("icosphere:2", 64)]
NOTES = (
    "Measured on a shared 2-core CPU (other processes ran at the same time: see the load "
    "average above), so absolute times are noisy; the rounds alternate between the programs, "
    "and the speed-up is the median of the per-round ratios. `equal`: the two rasterizers "
    "gave the same triangle ids at every pixel; `image max diff`: the largest difference of "
    "the two antialiased images (each whole render is one jitted program here, and XLA "
    "compiles the continuous half differently beside each discrete half: rounding)."
)


def compiled(fn, *args):
    """`(compiled program, seconds to lower and compile it)`."""
    start = time.perf_counter()
    program = jax.jit(fn).lower(*args).compile()
    return program, time.perf_counter() - start


def measure(name: str, size: int, rounds: int) -> dict:
    mesh = jaxnorm.load_mesh(name)
    camera = jaxnorm.Camera((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), width=size, height=size)
    light = jaxnorm.Light((2.0, 2.0, 3.0))
    caps = jaxnorm.capacities(mesh, camera)  # what the pure-JAX rasterizer needs
    rasterizers = {"pure JAX": ScanlineRasterizer(), "native": NativeRasterizer()}
    programs = {}
    for label, rasterizer in rasterizers.items():
        def visibility(vertices, rasterizer=rasterizer):
            moved = mesh.with_vertices(vertices)
            return jaxnorm.rasterize(moved, camera, caps, rasterizer=rasterizer).triangle

        def image(vertices, rasterizer=rasterizer):
            moved = mesh.with_vertices(vertices)
            return jaxnorm.render(moved, camera, light, capacities=caps,
                                  rasterizer=rasterizer).image

        programs[f"visibility, {label}"] = compiled(visibility, mesh.vertices)
        programs[f"render, {label}"] = compiled(image, mesh.vertices)
    run = {key: (lambda key=key: programs[key][0](mesh.vertices)) for key in programs}
    same = np.array_equal(*(np.asarray(run[f"visibility, {label}"]()) for label in rasterizers))
    images = [np.asarray(run[f"render, {label}"]()) for label in rasterizers]
    image_difference = float(np.max(np.abs(images[0] - images[1])))
    for key in run:  # warm up
        jax.block_until_ready(run[key]())
    samples = {key: [] for key in run}
    for _ in range(rounds):
        for key in run:
            start = time.perf_counter()
            jax.block_until_ready(run[key]())
            samples[key].append(time.perf_counter() - start)

    def speedup(stage):
        pairs = zip(samples[f"{stage}, pure JAX"], samples[f"{stage}, native"])
        return statistics.median(a / b for a, b in pairs)

    return {
        "mesh": name,
        "faces": int(mesh.num_faces),
        "pixels": size,
        "fragments": int(caps.fragments),
        "equal": same,
        "image_max_difference": image_difference,
        "median_ms": {key: 1e3 * statistics.median(v) for key, v in samples.items()},
        "compile_s": {key: programs[key][1] for key in programs},
        "speedup": {stage: speedup(stage) for stage in ("visibility", "render")},
        "rounds": rounds,
    }


def main() -> None:
    args = parser(__doc__.splitlines()[0]).parse_args()
    out = prepare_out(args.out)
    available, reason = native_status()
    if not available:
        raise SystemExit(f"bench_native: error: the native pass is unavailable: {reason}")
    scenes, rounds = (SMOKE_SCENES, 3) if args.smoke else (SCENES, 15)
    results = [measure(name, size, rounds) for name, size in scenes]
    rows = [
        {
            "mesh": r["mesh"],
            "faces": r["faces"],
            "px": f"{r['pixels']}²",
            **{f"{key} ms": value for key, value in r["median_ms"].items()},
            "visibility speed-up": r["speedup"]["visibility"],
            "render speed-up": r["speedup"]["render"],
            "compile s, render (JAX / native)": (
                f"{r['compile_s']['render, pure JAX']:.2f} / "
                f"{r['compile_s']['render, native']:.2f}"
            ),
            "equal": r["equal"],
            "image max diff": r["image_max_difference"],
        }
        for r in results
    ]
    machine = machine_info()
    machine["native"] = reason
    machine["native_threads"] = os.environ.get("JAXNORM_NATIVE_THREADS", "0 (all of XLA's)")
    stem = "bench_native_smoke" if args.smoke else "bench_native"
    write_json(os.path.join(out, f"{stem}.json"), {"machine": machine, "results": results})
    table = markdown_table(rows, digits=3)
    write_markdown(
        os.path.join(out, f"{stem}.md"),
        "The native discrete pass vs the pure-JAX one",
        [
            ("Results (medians of alternating rounds; speed-up = median per-round ratio "
             "pure JAX / native)", table),
            ("Machine", "\n".join(f"- {k}: {v}" for k, v in machine.items())),
            ("Notes", NOTES),
        ],
    )
    print(table)


if __name__ == "__main__":
    main()
