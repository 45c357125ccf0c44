"""The native visibility pass against the pure-JAX discrete program, side by side in one run.

For each scene (icosphere, camera (0, 0, 3), fov 45, no culling), three compiled programs,
timed in alternating rounds (medians, and the median of the per-round ratios):

- `pure JAX`: `jaxnorm.renderer._rasterize.resolve_visibility`, the renderer's discrete
  program (triangle setup, spans, fragments, the z-buffer) at the scene's exact capacities;
- `native`: triangle setup and `_native.visible_halves` in one program (the same inputs, the
  same winners to the bit);
- `kernel`: `_native.visible_halves` alone, on precomputed triangle halves (and with
  `threads=1`, the calling thread only).

The compile time of each program (lower + compile) is recorded too. The native kernel uses
every thread of XLA's pool (`JAXNORM_NATIVE_THREADS` caps them).

Usage:

    python experiments/bench_native.py            # a few minutes on 2 busy cores
    python experiments/bench_native.py --smoke    # icosphere:2 at 64^2

Writes bench_native.json and .md (`--smoke`: bench_native_smoke.*) to `--out`.
"""

import os
import statistics
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from _common import markdown_table, parser, prepare_out, write_json, write_markdown
from _timing import machine_info

import jaxnorm
from jaxnorm.renderer import _native, _rasterize
from jaxnorm.renderer._buckets import padded_mesh

SCENES = [("icosphere:5", 512), ("icosphere:5", 1024), ("icosphere:3", 256)]
SMOKE_SCENES = [("icosphere:2", 64)]
NOTES = (
    "Measured on a shared 2-core CPU (other processes ran at the same time: see the load "
    "average above), so absolute times are noisy; the rounds alternate between the programs, "
    "and the speed-up is the median of the per-round ratios. `equal`: the native pass gave "
    "the pure-JAX program's triangle ids and depths at every pixel, bit for bit. With both "
    "cores busy, the kernel's second thread waits for a core: `kernel, 1 thread` can be the "
    "faster (the thread count never changes the result)."
)


@eqx.filter_jit
def native_visibility(mesh, camera, near_clipping: bool):
    """Triangle setup and the native pass: `(half, depth)`."""
    prims, _, _, _ = _rasterize.setup(
        mesh, camera, "none", _rasterize.float_dtype(mesh, camera), near_clipping,
        attributes=False,
    )
    return _native.visible_halves(
        prims.edges, prims.row_start, prims.num_rows, camera.width, camera.height
    )


def compiled(fn, *args):
    """`(compiled program, seconds to lower and compile it)`."""
    start = time.perf_counter()
    program = eqx.filter_jit(fn).lower(*args).compile()
    return program, time.perf_counter() - start


def measure(name: str, size: int, rounds: int) -> dict:
    mesh = padded_mesh(jaxnorm.load_mesh(name))
    camera = jaxnorm.Camera((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), width=size, height=size)
    caps = jaxnorm.capacities(mesh, camera)
    prims, face, _, _ = _rasterize.setup(
        mesh, camera, "none", _rasterize.float_dtype(mesh, camera), caps.near_clipping,
        attributes=False,
    )
    halves = (prims.edges, prims.row_start, prims.num_rows)
    programs = {
        "pure JAX": compiled(
            lambda m, c: _rasterize.resolve_visibility(m, c, caps, "none"), mesh, camera
        ),
        "native": compiled(lambda m, c: native_visibility(m, c, caps.near_clipping), mesh, camera),
        "kernel": compiled(
            lambda e, r, n: _native.visible_halves(e, r, n, size, size), *halves
        ),
        "kernel, 1 thread": compiled(
            lambda e, r, n: _native.visible_halves(e, r, n, size, size, threads=1), *halves
        ),
    }
    arguments = {
        "pure JAX": (mesh, camera), "native": (mesh, camera), "kernel": halves,
        "kernel, 1 thread": halves,
    }
    run = {key: (lambda key=key: programs[key][0](*arguments[key])) for key in programs}
    # The same picture: the native triangle ids are the pure-JAX program's.
    visibility = run["pure JAX"]()
    half, depth = run["native"]()
    half = np.asarray(half)
    triangle = np.where(half >= 0, np.asarray(face)[np.maximum(half, 0) // 2], -1)
    same = bool(
        np.array_equal(triangle, np.asarray(visibility.triangle))
        and np.array_equal(np.asarray(depth), np.asarray(visibility.depth))
    )
    for key in run:  # warm up
        jax.block_until_ready(run[key]())
    samples = {key: [] for key in run}
    for _ in range(rounds):
        for key in run:
            start = time.perf_counter()
            jax.block_until_ready(run[key]())
            samples[key].append(time.perf_counter() - start)
    ratios = [a / b for a, b in zip(samples["pure JAX"], samples["native"])]
    return {
        "mesh": name,
        "faces": int(jaxnorm.load_mesh(name).num_faces),
        "padded_faces": int(mesh.num_faces),
        "pixels": size,
        "fragments": int(caps.fragments),
        "equal": same,
        "median_ms": {key: 1e3 * statistics.median(v) for key, v in samples.items()},
        "compile_s": {key: programs[key][1] for key in programs},
        "speedup": statistics.median(ratios),
        "rounds": rounds,
    }


def main() -> None:
    args = parser(__doc__.splitlines()[0]).parse_args()
    out = prepare_out(args.out)
    available, reason = _native.native_status()
    if not available:
        raise SystemExit(f"bench_native: error: the native pass is unavailable: {reason}")
    scenes, rounds = (SMOKE_SCENES, 3) if args.smoke else (SCENES, 15)
    results = [measure(name, size, rounds) for name, size in scenes]
    rows = [
        {
            "mesh": r["mesh"],
            "faces": r["faces"],
            "px": f"{r['pixels']}²",
            "pure JAX ms": r["median_ms"]["pure JAX"],
            "native ms": r["median_ms"]["native"],
            "kernel ms": r["median_ms"]["kernel"],
            "kernel 1-thread ms": r["median_ms"]["kernel, 1 thread"],
            "speed-up": r["speedup"],
            "compile s (JAX / native)": (
                f"{r['compile_s']['pure JAX']:.2f} / {r['compile_s']['native']:.2f}"
            ),
            "equal": r["equal"],
        }
        for r in results
    ]
    machine = machine_info()
    machine["native"] = reason
    machine["native_threads"] = os.environ.get("JAXNORM_NATIVE_THREADS", "0 (all of XLA's)")
    dtype = jnp.result_type(float)
    machine["dtype"] = str(jnp.dtype(dtype))
    machine["xla_fuses_multiply_add"] = bool(_native.xla_fuses(dtype))
    stem = "bench_native_smoke" if args.smoke else "bench_native"
    write_json(os.path.join(out, f"{stem}.json"), {"machine": machine, "results": results})
    table = markdown_table(rows, digits=3)
    write_markdown(
        os.path.join(out, f"{stem}.md"),
        "Native visibility pass vs the pure-JAX discrete program",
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
