"""First-frame latency of the renderer: what a new process pays before its first image.

Each measurement runs in a fresh Python process (nothing compiled yet), so that it sees what a
user sees. Three kinds of process, each repeated `--repeats` times, medians reported:

- `api`: `jaxnorm.render` of a smooth `icosphere:4` (5120 faces) at 512^2, then the first
  gradient of the mean image with respect to the vertex positions (without capacities where
  the native rasterizer is available; else the capacities computed once, as an optimisation
  loop does); the wall time of each, and the programs XLA compiled
  during each with their compile seconds (from jax's compile log, `jax_log_compiles`); then
  the same render and gradient warm (medians of 3), against which the first ones are judged;
- `cli`: `jaxnorm render MESH -o out.png` (the console script's entry point,
  `jaxnorm._cli:main`, in-process) on a 5120-face sphere's OBJ file at the command's default
  256^2, timed from after `import jax` to the written file (importing jaxnorm included),
  plus the time of `import jax` itself; then once more, as a second run
  finds the command's persistent compilation cache (`JAXNORM_CACHE_DIR`, fresh per pair);
- `cli` once more with the command's cache turned off (`JAXNORM_CACHE_DIR=`): what writing
  the cache costs a first run;
- `api` again in two processes sharing a fresh persistent compilation cache
  (`jax_compilation_cache_dir`): the second process should compile nothing, every program a
  cache hit.

With `--baseline DIR`, every process is run for that source tree too, round by round
between the two, and the table shows them side by side.

Also: `--meshes` renders 10 meshes of 576-81920 faces in one process and counts the forward
programs compiled (the capacities' buckets decide how many), then times each warm (the
throughput cost of the buckets' padding, against a baseline with finer buckets).

The seconds of each first frame are also split into JAX's monitoring events: tracing to a
jaxpr, lowering to MLIR and XLA's compilation, summed over the programs.

Usage:

    python experiments/bench_first_frame.py --baseline OLD --repeats 2 --meshes
                                                         # about 30 minutes on 2 busy cores
    python experiments/bench_first_frame.py --smoke      # tiny sizes, one repeat

Writes bench_first_frame.json and .md (`--smoke`: bench_first_frame_smoke.*) to `--out`.
"""

import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

# JAX's monitoring events of a program's way to an executable: tracing to a jaxpr, lowering
# to MLIR, XLA's compilation.
_STAGES = {
    "/jax/core/compile/jaxpr_trace_duration": "trace",
    "/jax/core/compile/jaxpr_to_mlir_module_duration": "lower",
    "/jax/core/compile/backend_compile_duration": "compile",
}


def _mesh_file(folder: str) -> str:
    """An OBJ file of a smooth 5120-face sphere for the `cli` process (a user's mesh file)."""
    import trimesh

    path = os.path.join(folder, "sphere.obj")
    trimesh.creation.icosphere(subdivisions=4).export(path)
    return path


def _by_program(compiled: list[tuple[str, float]]) -> dict[str, float]:
    """Compile seconds summed per program name; the programs of under 50 ms together, as
    `"small programs"` (mostly eager operations, each compiled on first use), and their
    number as `"small programs: count"`."""
    out: dict[str, float] = {}
    small = [s for _, s in compiled if s < 0.05]
    for name, seconds in compiled:
        if seconds >= 0.05:
            out[name] = out.get(name, 0.0) + seconds
    out["small programs"] = sum(small)
    out["small programs: count"] = len(small)
    return out


class _CompileLog:
    """Collects jax's compile log: every program compiled (name, seconds), and the names of
    those that came from the persistent cache instead (their seconds are the cache read)."""

    def __init__(self):
        import logging

        self.compiled: list[tuple[str, float]] = []
        self.hits: list[str] = []
        log = self

        class Recorder(logging.Handler):
            def emit(self, record):
                message = record.getMessage()
                found = re.match(r"Finished XLA compilation of (.*) in ([0-9.e+-]+) sec", message)
                if found:
                    log.compiled.append((found[1], float(found[2])))
                elif message.startswith("Persistent compilation cache hit for"):
                    log.hits.append(message.split("'")[1])

        logging.getLogger("jax").addHandler(Recorder(logging.DEBUG))
        import jax.monitoring

        self.stages: list[tuple[str, float]] = []  # (stage, seconds), every program

        def listen(event, seconds, **_):
            if event in _STAGES:
                log.stages.append((_STAGES[event], seconds))

        jax.monitoring.register_event_duration_secs_listener(listen)

    def since(self, mark: tuple[int, int, int], prefix: str) -> dict:
        """Figures of the programs logged after `mark` (a `mark()`), keys prefixed."""
        compiled, hits = self.compiled[mark[0] :], self.hits[mark[1] :]
        recent = self.stages[mark[2] :]
        stages = {
            f"{prefix}_{stage}_event_s": sum(s for name, s in recent if name == stage)
            for stage in _STAGES.values()
        }
        return {
            **stages,
            f"{prefix}_programs": len(compiled) - len(hits),
            f"{prefix}_compile_s": sum(s for _, s in compiled),
            f"{prefix}_cache_hits": len(hits),
            f"{prefix}_slowest": sorted(compiled, key=lambda c: -c[1])[:6],
            f"{prefix}_compiled": compiled,
            f"{prefix}_by_program": _by_program(compiled),
        }

    def mark(self) -> tuple[int, int, int]:
        return len(self.compiled), len(self.hits), len(self.stages)


def _child(mode: str, size: int, level: int, cache_dir: str | None, mesh_path: str) -> None:
    """The measured process: prints one JSON line of its figures."""
    start = time.perf_counter()
    import jax

    import_s = time.perf_counter() - start
    if cache_dir:
        jax.config.update("jax_compilation_cache_dir", cache_dir)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", -1)
    jax.config.update("jax_log_compiles", True)
    log = _CompileLog()
    out = {"import_jax_s": import_s}
    if mode == "cli":
        target = os.path.join(tempfile.mkdtemp(), "out.png")
        mark, begin = log.mark(), time.perf_counter()
        # The console script's entry point (pyproject's `[project.scripts]`); importing
        # jaxnorm is part of what the command costs.
        from jaxnorm._cli import main

        code = main(["render", mesh_path, "-o", target, "--width", str(size), "--height",
                     str(size)])
        out.update(cli_s=time.perf_counter() - begin, code=code, **log.since(mark, "cli"))
    elif mode == "meshes":
        out.update(_many_meshes(log))
    else:
        import equinox as eqx
        import jax.numpy as jnp

        import jaxnorm

        mesh = jaxnorm.load_mesh(f"icosphere:{level}")
        camera = jaxnorm.Camera((0, 0, 3), (0, 0, 0), width=size, height=size)
        light = jaxnorm.Light((2, 2, 3))
        mark, begin = log.mark(), time.perf_counter()
        jax.block_until_ready(jaxnorm.render(mesh, camera, light).image)
        out.update(render_s=time.perf_counter() - begin, **log.since(mark, "render"))
        # A tree whose native rasterizer is available needs no capacities (the gradient of
        # an optimisation loop as its user writes it); older trees compute them once.
        native = getattr(jaxnorm.renderer, "native_status", lambda: (False, ""))()[0]
        caps = None if native else jaxnorm.capacities(mesh, camera)
        out["native"] = native

        def loss(vertices):
            moved = eqx.tree_at(lambda m: m.vertices, mesh, vertices)
            return jnp.mean(jaxnorm.render(moved, camera, light, capacities=caps).image)

        mark, begin = log.mark(), time.perf_counter()
        jax.block_until_ready(jax.grad(loss)(mesh.vertices))
        out.update(grad_s=time.perf_counter() - begin, **log.since(mark, "grad"))
        # The same calls warm: what the first ones are judged against.
        out["warm_render_s"] = _warm(
            lambda: jaxnorm.render(mesh, camera, light, capacities=caps).image
        )
        out["warm_grad_s"] = _warm(lambda: jax.grad(loss)(mesh.vertices))
        out["grad_over_warm_s"] = out["grad_s"] - out["warm_grad_s"]
    print("RESULT " + json.dumps(out))


def _warm(call, repeats: int = 3) -> float:
    """Median seconds of `call()` (blocked until ready) over `repeats` calls."""
    import jax

    samples = []
    for _ in range(repeats):
        begin = time.perf_counter()
        jax.block_until_ready(call())
        samples.append(time.perf_counter() - begin)
    return statistics.median(samples)


def _many_meshes(log: _CompileLog) -> dict:
    """Render 10 meshes of 576-81920 faces at 512^2; count the forward programs (`_render`,
    and apart the discrete programs `_resolve` of trees that split the render in two);
    then time each warm (without capacities where the native rasterizer is available, else
    its capacities computed once, as a loop does; median of 7 frames, ms): the throughput
    cost of the buckets' padding, against a tree with finer buckets."""
    import statistics

    import jax

    import jaxnorm

    names = ["icosphere:3", "uv_sphere:24", "torus:24", "icosphere:4", "uv_sphere:48",
             "torus:48", "icosphere:5", "uv_sphere:96", "torus:96", "icosphere:6"]
    camera = jaxnorm.Camera((0, 0, 3.5), (0, 0, 0), (0, 1, 0.2), width=512, height=512)
    light = jaxnorm.Light((2, 2, 3))
    faces, mark, begin = [], log.mark(), time.perf_counter()
    for name in names:
        mesh = jaxnorm.load_mesh(name)
        faces.append(mesh.num_faces)
        jax.block_until_ready(jaxnorm.render(mesh, camera, light).image)
    compiled = [name for name, _ in log.compiled[mark[0] :]]
    seconds = time.perf_counter() - begin
    warm_ms = {}
    native = getattr(jaxnorm.renderer, "native_status", lambda: (False, ""))()[0]
    for name in names:  # every program is compiled by now
        mesh = jaxnorm.load_mesh(name)
        caps = None if native else jaxnorm.capacities(mesh, camera)
        frames = []
        for _ in range(8):
            start = time.perf_counter()
            jax.block_until_ready(jaxnorm.render(mesh, camera, light, capacities=caps).image)
            frames.append(time.perf_counter() - start)
        warm_ms[name] = 1e3 * statistics.median(frames[1:])
    return {
        "faces": faces,
        "forward_programs": sum("_render" in name for name in compiled),
        "discrete_programs": sum("_resolve" in name for name in compiled),
        "all_programs": len(compiled),
        "seconds": seconds,
        "warm_ms": warm_ms,
        "warm_ms_total": sum(warm_ms.values()),
    }


def run_child(mode, size, level, root, cache_dir=None, mesh_path="", cli_cache="") -> dict:
    """Run one measured process importing the jaxnorm found in folder `root` (`cli_cache`:
    the command line's compilation cache folder, empty for none)."""
    args = [sys.executable, os.path.abspath(__file__), "--child", mode, "--child-size",
            str(size), "--child-level", str(level), "--child-mesh", mesh_path,
            "--child-root", root]
    if cache_dir:
        args += ["--child-cache", cache_dir]
    begin = time.perf_counter()
    env = {**os.environ, "JAXNORM_CACHE_DIR": cli_cache}
    done = subprocess.run(args, capture_output=True, text=True, check=False, env=env)
    wall = time.perf_counter() - begin
    lines = [line for line in done.stdout.splitlines() if line.startswith("RESULT ")]
    if done.returncode != 0 or not lines:
        raise RuntimeError(f"child {mode} failed:\n{done.stdout}\n{done.stderr}")
    return {**json.loads(lines[-1][len("RESULT "):]), "process_s": wall}


# Figures also kept process by process (`<key>_each`), to show their spread under load.
_EACH = ("render_s", "grad_s", "grad_over_warm_s", "cli_s", "import_jax_s")


def _commit(root: str) -> str:
    """The commit a source tree is at (`git describe --always --dirty`), recorded instead of
    its path, which names nothing outside this machine."""
    described = subprocess.run(["git", "-C", root, "describe", "--always", "--dirty"],
                               capture_output=True, text=True)
    return described.stdout.strip() or "not a git checkout"


def _medians(rows: list[dict]) -> dict:
    """Medians of the numeric figures; the other figures of the first row; the main
    figures (`_EACH`) of every process too."""
    numeric = [k for k, v in rows[0].items() if isinstance(v, (int, float))]
    each = {f"{k}_each": [r[k] for r in rows] for k in _EACH if k in rows[0]}
    # Per program: the median over the processes (0 where one did not compile it).
    programs = {}
    for key in (k for k in rows[0] if k.endswith("_by_program")):
        names = sorted({name for r in rows for name in r[key]})
        programs[key] = {
            name: statistics.median(r[key].get(name, 0.0) for r in rows) for name in names
        }
    return {**rows[0], **{k: statistics.median(r[k] for r in rows) for k in numeric}, **each,
            **programs}


def measure(roots: dict[str, str], size: int, level: int, repeats: int, meshes: bool) -> dict:
    """Every measurement for every source tree, the trees interleaved round by round (so that
    the machine's load hits them alike); medians per tree."""
    kinds = ("api", "cli", "cli_again", "cli_uncached", "cached")
    rows = {name: {kind: [] for kind in kinds} for name in roots}
    with tempfile.TemporaryDirectory() as folder:
        mesh_file = _mesh_file(folder)
        for _ in range(repeats):
            for name, root in roots.items():
                rows[name]["api"].append(run_child("api", size, level, root))
                cli_size = min(size, 256)
                with tempfile.TemporaryDirectory() as cache:
                    # The command's own persistent cache, fresh, then as a second run finds it.
                    for kind in ("cli", "cli_again"):
                        rows[name][kind].append(
                            run_child("cli", cli_size, level, root, None, mesh_file, cache)
                        )
                # With the command's cache turned off: what writing the cache costs a first run.
                rows[name]["cli_uncached"].append(
                    run_child("cli", cli_size, level, root, None, mesh_file, "")
                )
                with tempfile.TemporaryDirectory() as cache:
                    run_child("api", size, level, root, cache)
                    rows[name]["cached"].append(run_child("api", size, level, root, cache))
    result = {name: {k: _medians(v) for k, v in kinds.items()} for name, kinds in rows.items()}
    if meshes:
        for name, root in roots.items():
            result[name]["ten_meshes"] = run_child("meshes", 512, level, root)
    return result


def report_rows(result: dict) -> list[dict]:
    """The table: one row per figure, one column per source tree."""
    figures = [
        ("first render: seconds", "api", "render_s"),
        ("first render: programs compiled", "api", "render_programs"),
        ("first render: compile seconds", "api", "render_compile_s"),
        ("first render: trace / lower / XLA compile seconds (monitoring events)", "api",
         ("render_trace_event_s", "render_lower_event_s", "render_compile_event_s")),
        ("first gradient: seconds", "api", "grad_s"),
        ("first gradient: programs compiled", "api", "grad_programs"),
        ("first gradient: compile seconds", "api", "grad_compile_s"),
        ("first gradient: trace / lower / XLA compile seconds", "api",
         ("grad_trace_event_s", "grad_lower_event_s", "grad_compile_event_s")),
        ("warm render / warm gradient: seconds", "api", ("warm_render_s", "warm_grad_s")),
        ("first gradient minus a warm one: seconds", "api", "grad_over_warm_s"),
        ("`jaxnorm render` after import jax: seconds", "cli", "cli_s"),
        ("`jaxnorm render`: programs compiled", "cli", "cli_programs"),
        ("`jaxnorm render`: trace / lower / XLA compile seconds", "cli",
         ("cli_trace_event_s", "cli_lower_event_s", "cli_compile_event_s")),
        ("`jaxnorm render`, its cache turned off: seconds after import jax", "cli_uncached",
         "cli_s"),
        ("`import jax`: seconds", "cli", "import_jax_s"),
        ("`jaxnorm render` run again (its cache): seconds after import jax", "cli_again",
         "cli_s"),
        ("`jaxnorm render` run again: programs compiled (not from cache)", "cli_again",
         "cli_programs"),
        ("2nd process, persistent cache: first render seconds", "cached", "render_s"),
        ("2nd process: render programs compiled (not from cache)", "cached", "render_programs"),
        ("2nd process: first gradient seconds", "cached", "grad_s"),
        ("2nd process: gradient programs compiled (not from cache)", "cached", "grad_programs"),
        ("10 meshes of 576-81920 faces at 512^2: forward programs", "ten_meshes",
         "forward_programs"),
        ("10 meshes: their discrete programs (`_resolve`, none where the render is one "
         "program)", "ten_meshes", "discrete_programs"),
        ("10 meshes: all programs compiled", "ten_meshes", "all_programs"),
        ("10 meshes: seconds", "ten_meshes", "seconds"),
        ("10 meshes warm, each its median frame: sum of ms", "ten_meshes", "warm_ms_total"),
    ]
    rows = []
    for label, kind, key in figures:
        row = {"": label}
        for name, kinds in result.items():
            figures = kinds.get(kind, {})
            if isinstance(key, tuple):
                row[name] = " / ".join(f"{figures.get(k, float('nan')):.3g}" for k in key)
            else:
                row[name] = figures.get(key, "")
        if any(row[name] != "" for name in result):  # (the 10 meshes only with --meshes)
            rows.append(row)
    return rows


def mesh_rows(result: dict) -> list[dict]:
    """Each of the 10 meshes warm: its median frame (ms) per source tree."""
    trees = [name for name in result if "ten_meshes" in result[name]]
    if not trees:
        return []
    first = result[trees[0]]["ten_meshes"]
    rows = []
    for k, mesh in enumerate(first["warm_ms"]):
        row = {"mesh": mesh, "faces": first["faces"][k]}
        for tree in trees:
            row[f"{tree}: ms"] = result[tree]["ten_meshes"]["warm_ms"][mesh]
        rows.append(row)
    return rows


def _child_main(argv: list[str]) -> None:
    """A measured process: its arguments parsed without the experiments' common module, which
    imports jax (the process times `import jax` itself)."""
    import argparse

    p = argparse.ArgumentParser()
    for name, kind, default in (("--child", str, None), ("--child-size", int, 512),
                                ("--child-level", int, 4), ("--child-cache", str, None),
                                ("--child-mesh", str, ""), ("--child-root", str, "")):
        p.add_argument(name, type=kind, default=default)
    args, _ = p.parse_known_args(argv)
    sys.path.insert(0, args.child_root)
    _child(args.child, args.child_size, args.child_level, args.child_cache, args.child_mesh)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    if "--child" in argv:
        return _child_main(argv)
    from _common import markdown_table, parser, prepare_out, write_json, write_markdown

    p = parser(__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=3, help="fresh processes per measurement")
    p.add_argument("--meshes", action="store_true", help="also the 10-mesh compile count")
    p.add_argument(
        "--baseline",
        default=None,
        metavar="DIR",
        help="a source tree holding another jaxnorm (e.g. a git worktree of an older commit), "
        "measured side by side with this one",
    )
    args = p.parse_args(argv)
    from _timing import machine_info  # imports jax: not in the measured processes

    size, level = (64, 2) if args.smoke else (512, 4)
    repeats = 1 if args.smoke else args.repeats
    # The source tree this script belongs to (not whichever jaxnorm is installed), and the
    # baseline.
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    roots = {"this tree": here}
    if args.baseline:
        roots = {"baseline": os.path.abspath(args.baseline), **roots}
    result = measure(roots, size, level, repeats, args.meshes and not args.smoke)
    payload = {"machine": machine_info(), "repeats": repeats, "size": size, "level": level,
               "trees": {name: _commit(root) for name, root in roots.items()}, "results": result}
    out = prepare_out(args.out)
    name = "bench_first_frame_smoke" if args.smoke else "bench_first_frame"
    write_json(os.path.join(out, f"{name}.json"), payload)
    table = markdown_table(report_rows(result), ["", *roots], digits=3)
    sections = [(f"medians of {repeats} fresh processes each, {size}^2, icosphere:{level}", table)]
    meshes_table = mesh_rows(result)
    if meshes_table:
        columns = ["mesh", "faces", *(f"{tree}: ms" for tree in roots)]
        sections.append(("10 meshes at 512^2, warm: median frame, ms",
                         markdown_table(meshes_table, columns, digits=3)))
    write_markdown(os.path.join(out, f"{name}.md"), "Renderer first-frame latency", sections)
    for _, text in sections:
        print(text)


if __name__ == "__main__":
    main()
