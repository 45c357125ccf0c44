"""Where a first frame's compile time goes: the renderer's programs, their kernels and seconds.

For a smooth `icosphere:4` (5120 faces) at 512^2 (the first-frame benchmark's scene), the
programs of a first `render` and of its first gradient, through the public API alone:

- `render`, `jax.jit` of the whole render (its discrete and continuous programs inlined into
  one) and `gradient`, `jax.jit(jax.value_and_grad)` of the mean image with respect to the
  vertices: each lowered once and compiled by XLA with its default options and with
  `xla_backend_optimization_level=0` (LLVM without optimisation), each compile repeated
  `--repeats` times (fresh functions, so nothing comes from a cache; medians). Per
  program: the kernels of the optimized program (the fusions and other thunks of its entry
  computation: XLA's CPU backend compiles each fusion as an LLVM module of its own), compile
  seconds, and the warm run time of the executable (median of 9), which is what the quick
  options cost.
- `eager first render` and `eager first gradient`: what an un-jitted first `render` and
  `jax.grad` compile, program by program (JAX's own compile log, `jax_log_compiles`).

Both rasterizers are measured (`NativeRasterizer`, `ScanlineRasterizer`; the first where it
is available).

Usage:

    python experiments/bench_compile.py              # about 5 minutes on 2 busy cores
    python experiments/bench_compile.py --smoke      # 64^2, icosphere:2

Writes bench_compile.json and .md (`--smoke`: bench_compile_smoke.*) to `--out`.
"""

import contextlib
import logging
import os
import re
import statistics
import time

import jax
import jax.numpy as jnp
from _common import markdown_table, parser, prepare_out, write_json, write_markdown
from _timing import machine_info

import jaxnorm

QUICK = {"xla_backend_optimization_level": 0}


def kernels(compiled) -> int:
    """The thunks of an optimized program's entry computation that XLA compiles as code."""
    text = compiled.as_text()
    entry = text[text.index("ENTRY") :]
    kinds = ("fusion", "scatter", "sort", "while", "reduce-window", "dot", "custom-call")
    return len(re.findall(r"= \S+ (?:" + "|".join(kinds) + r")\(", entry))


def scene(level: int, size: int):
    mesh = jaxnorm.load_mesh(f"icosphere:{level}")
    camera = jaxnorm.Camera((0, 0, 3), (0, 0, 0), width=size, height=size)
    return mesh, camera, jaxnorm.Light((2, 2, 3))


def programs(level: int, size: int, rasterizer) -> dict:
    """`name -> (function, arguments)`: a whole render and its gradient, each one program."""
    mesh, camera, light = scene(level, size)
    caps = jaxnorm.capacities(mesh, camera)

    def image(vertices):
        moved = mesh.with_vertices(vertices)
        return jaxnorm.render(moved, camera, light, capacities=caps,
                              rasterizer=rasterizer).image

    def loss(vertices):
        return jnp.mean(image(vertices))

    return {
        "render": (image, (mesh.vertices,)),
        "gradient": (jax.value_and_grad(loss), (mesh.vertices,)),
    }


@contextlib.contextmanager
def compile_log():
    """`(program, seconds)` of each XLA compilation inside the block (JAX's compile log)."""
    found = []

    class Handler(logging.Handler):
        def emit(self, record):
            match = re.search(r"Finished XLA compilation of (\S+) in ([0-9.e-]+) sec",
                              record.getMessage())
            if match:
                found.append((match.group(1), float(match.group(2))))

    handler = Handler(logging.DEBUG)
    names = ("jax._src.dispatch", "jax._src.interpreters.pxla")
    loggers = [logging.getLogger(name) for name in names]
    previous = jax.config.read("jax_log_compiles")
    jax.config.update("jax_log_compiles", True)
    for logger in loggers:
        logger.addHandler(handler)
    try:
        yield found
    finally:
        for logger in loggers:
            logger.removeHandler(handler)
        jax.config.update("jax_log_compiles", previous)


def eager_first(level: int, size: int, rasterizer) -> list[dict]:
    """What an un-jitted first render and first gradient compile, program by program (a
    new image size, so that no earlier program serves)."""
    mesh, camera, light = scene(level, size + 1)
    rows = []
    with compile_log() as forward:
        jax.block_until_ready(jaxnorm.render(mesh, camera, light, rasterizer=rasterizer).image)

    def loss(vertices):
        moved = mesh.with_vertices(vertices)
        return jnp.mean(jaxnorm.render(moved, camera, light, rasterizer=rasterizer).image)

    with compile_log() as gradient:
        jax.block_until_ready(jax.grad(loss)(mesh.vertices))
    for stage, log in (("eager first render", forward), ("eager first gradient", gradient)):
        rows.append({"stage": stage, "programs": len(log),
                     "compile_s": round(sum(seconds for _, seconds in log), 3),
                     "slowest": ", ".join(f"{name} {seconds:.2f}s" for name, seconds
                                          in sorted(log, key=lambda e: -e[1])[:3])})
    return rows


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
    rasterizers = [jaxnorm.renderer.ScanlineRasterizer()]
    if jaxnorm.renderer.native_status()[0]:
        rasterizers.insert(0, jaxnorm.renderer.NativeRasterizer())
    rows, first = [], []
    for rasterizer in rasterizers:
        label = type(rasterizer).__name__
        for name, (function, arguments) in programs(level, size, rasterizer).items():
            default = measure(function, arguments, {}, repeats)
            quick = measure(function, arguments, QUICK, repeats)
            rows.append({
                "rasterizer": label,
                "program": name,
                "kernels": default["kernels"],
                "compile_s": round(default["compile_s"], 3),
                "compile_s_per_kernel_ms": round(
                    1e3 * default["compile_s"] / max(default["kernels"], 1), 1),
                "run_ms": round(default["run_ms"], 2),
                "quick_compile_s": round(quick["compile_s"], 3),
                "quick_run_ms": round(quick["run_ms"], 2),
            })
            print(rows[-1], flush=True)
        first += [{"rasterizer": label, **row} for row in eager_first(level, size, rasterizer)]
        print(first[-2:], flush=True)
    stem = os.path.join(out, "bench_compile_smoke" if args.smoke else "bench_compile")
    result = {"machine": machine_info(), "level": level, "size": size, "repeats": repeats,
              "quick_options": QUICK, "programs": rows, "eager_first": first}
    write_json(f"{stem}.json", result)
    write_markdown(
        f"{stem}.md",
        "The renderer's programs: kernels and compile seconds",
        [(f"icosphere:{level} at {size}^2, medians of {repeats} compiles, quick = {QUICK}",
          markdown_table(rows)),
         (f"An un-jitted first render and first gradient at {size + 1}^2 (JAX's compile log)",
          markdown_table(first))],
    )
    print(f"wrote {stem}.json and .md")


if __name__ == "__main__":
    main()
