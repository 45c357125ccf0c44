"""Where a first frame's compile time goes: the renderer's programs, their kernels and seconds.

For a smooth `icosphere:4` (5120 faces) at 512^2 (the first-frame benchmark's scene), each
program of a first `render` and of its first gradient is lowered once and compiled by XLA
with its default options and with `xla_backend_optimization_level=0` (LLVM without
optimisation), each compile repeated `--repeats` times in this process (fresh functions,
so nothing comes from a cache; medians). Per program: the kernels of the optimized program
(the fusions and other thunks of its entry computation: XLA's CPU backend compiles each
fusion as an LLVM module of its own), compile seconds, and the warm run time of each
executable (median of 9), which is what the quick options cost.

The programs: `_count` (the capacity pre-pass with its silhouette-crossing count),
`_resolve` (the discrete program: z-buffer and silhouette pairs), `_render` (the continuous
program), and the gradient's continuous program, `jax.value_and_grad` of the mean image
with respect to the vertices through `_render` alone, in one program (`_resolve`'s outputs
passed in as arguments without gradient, as a gradient of `render` reruns the forward's
`_resolve`; an un-jitted `jax.grad` compiles the same work as two programs, the linearized
`_render` and its transpose).

Usage:

    python experiments/bench_compile.py              # about 5 minutes on 2 busy cores
    python experiments/bench_compile.py --smoke      # 64^2, icosphere:2

Writes bench_compile.json and .md (`--smoke`: bench_compile_smoke.*) to `--out`.
"""

import os
import re
import statistics
import time

import equinox as eqx
import jax
import jax.numpy as jnp
from _common import markdown_table, parser, prepare_out, write_json, write_markdown
from _timing import machine_info

import jaxnorm
from jaxnorm.renderer import _rasterize
from jaxnorm.renderer import _render as render_module
from jaxnorm.renderer._antialias import check_rule, count_crossings
from jaxnorm.renderer._buckets import padded_mesh
from jaxnorm.renderer._pixel_normals import resolve_methods
from jaxnorm.renderer._rasterize import exact_counts, span_guess

QUICK = {"xla_backend_optimization_level": 0}


def kernels(compiled) -> int:
    """The thunks of an optimized program's entry computation that XLA compiles as code."""
    text = compiled.as_text()
    entry = text[text.index("ENTRY") :]
    kinds = ("fusion", "scatter", "sort", "while", "reduce-window", "dot", "custom-call")
    return len(re.findall(r"= \S+ (?:" + "|".join(kinds) + r")\(", entry))


def programs(level: int, size: int) -> dict:
    """`name -> (function, arguments)` of the programs of a first render and gradient."""
    mesh = jaxnorm.load_mesh(f"icosphere:{level}")
    camera = jaxnorm.Camera((0, 0, 3), (0, 0, 0), width=size, height=size)
    light = (jaxnorm.Light((2, 2, 3)),)
    caps = jaxnorm.capacities(mesh, camera)._replace(span_length=1)
    padded = padded_mesh(mesh)
    rule = check_rule(True)
    methods, _ = resolve_methods(jaxnorm.Linear(), None, None, mesh.num_faces)
    guess = span_guess(padded, camera)
    dtype = jnp.result_type(float)
    visibility, pairs = render_module._resolve(padded, camera, caps, "none", rule, dtype)

    def count(m, c):
        return _rasterize._count.__wrapped__(m, c, "none", guess, count_crossings)

    def resolve(m, c):
        return render_module._resolve.__wrapped__(m, c, caps, "none", rule, dtype)

    def image(m, visibility, pairs):
        return render_module._render.__wrapped__(
            m, camera, light, jaxnorm.Material(), methods, None, jaxnorm.Phong(), "none", caps,
            rule, visibility, pairs,
        )[0].image

    def loss(vertices, visibility, pairs):
        moved = eqx.tree_at(lambda m: m.vertices, padded, vertices)
        return jnp.mean(image(moved, visibility, pairs))

    assert exact_counts(padded, camera, "none")[0] <= guess
    return {
        "_count (pre-pass)": (count, (padded, camera)),
        "_resolve (discrete)": (resolve, (padded, camera)),
        "_render (continuous)": (image, (padded, visibility, pairs)),
        "gradient of _render": (jax.value_and_grad(loss), (padded.vertices, visibility, pairs)),
    }


def measure(function, args, options: dict, repeats: int) -> dict:
    seconds, compiled = [], None
    for _ in range(repeats):
        fresh = jax.jit(lambda *a: function(*a))  # a new function: no cache
        lowered = fresh.lower(*args)
        start = time.perf_counter()
        compiled = lowered.compile(compiler_options=options) if options else lowered.compile()
        seconds.append(time.perf_counter() - start)
    jax.block_until_ready(compiled(*args))
    runs = []
    for _ in range(9):
        start = time.perf_counter()
        jax.block_until_ready(compiled(*args))
        runs.append(time.perf_counter() - start)
    return {
        "kernels": kernels(compiled),
        "compile_s": statistics.median(seconds),
        "run_ms": 1e3 * statistics.median(runs),
    }


def main(argv=None):
    p = parser(__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=3, help="compiles per program and options")
    args = p.parse_args(argv)
    level, size = (2, 64) if args.smoke else (4, 512)
    repeats = 1 if args.smoke else args.repeats
    out = prepare_out(args.out)
    rows = []
    for name, (function, arguments) in programs(level, size).items():
        default = measure(function, arguments, {}, repeats)
        quick = measure(function, arguments, QUICK, repeats)
        rows.append({
            "program": name,
            "kernels": default["kernels"],
            "compile_s": round(default["compile_s"], 3),
            "compile_s_per_kernel_ms": round(1e3 * default["compile_s"] / default["kernels"], 1),
            "run_ms": round(default["run_ms"], 2),
            "quick_compile_s": round(quick["compile_s"], 3),
            "quick_run_ms": round(quick["run_ms"], 2),
        })
        print(rows[-1], flush=True)
    stem = os.path.join(out, "bench_compile_smoke" if args.smoke else "bench_compile")
    result = {"machine": machine_info(), "level": level, "size": size, "repeats": repeats,
              "quick_options": QUICK, "programs": rows}
    write_json(f"{stem}.json", result)
    write_markdown(
        f"{stem}.md",
        "The renderer's programs: kernels and compile seconds",
        [(f"icosphere:{level} at {size}^2, medians of {repeats} compiles, quick = {QUICK}",
          markdown_table(rows))],
    )
    print(f"wrote {stem}.json and .md")


if __name__ == "__main__":
    main()
