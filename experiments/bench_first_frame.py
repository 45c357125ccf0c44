"""First-frame latency of the renderer: what a new process pays before its first image.

Each measurement runs in a fresh Python process (nothing compiled yet), so that it sees what a
user sees. Three kinds of process, each repeated `--repeats` times, medians reported:

- `api`: `jaxnorm.render` of a smooth `icosphere:4` (5120 faces) at 512^2, then the first
  gradient of the mean image with respect to the vertex positions (the capacities computed
  once, as an optimisation loop does); the wall time of each, and the programs XLA compiled
  during each with their compile seconds (from jax's compile log, `jax_log_compiles`);
- `cli`: `jaxnorm render MESH -o out.png` (the command's own entry point, in-process) on a
  5120-face sphere's OBJ file at the command's default 256^2, timed from after `import jax`
  to the written file, plus the time of `import jax` itself; then once more, as a second run
  finds the command's persistent compilation cache (`JAXNORM_CACHE_DIR`, fresh per pair);
- `api` again in two processes sharing a fresh persistent compilation cache
  (`jax_compilation_cache_dir`): the second process should compile nothing, every program a
  cache hit.

With `--baseline DIR`, every process is run for that source tree too, round by round
between the two, and the table shows them side by side.

Also: `--meshes` renders 10 meshes of 576-81920 faces in one process and counts the forward
programs compiled (the capacities' buckets decide how many).

Usage:

    python experiments/bench_first_frame.py --baseline OLD --repeats 2 --meshes
                                                         # about 30 minutes on 2 busy cores
    python experiments/bench_first_frame.py --smoke      # tiny sizes, one repeat

Writes bench_first_frame.json and .md (`--smoke`: bench_first_frame_smoke.*) to `--out`.
"""

import importlib.util
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

from _common import markdown_table, parser, prepare_out, write_json, write_markdown

_BACKEND_COMPILE = "/jax/core/compile/backend_compile_duration"


def _mesh_file(folder: str) -> str:
    """An OBJ file of a smooth 5120-face sphere for the `cli` process (a user's mesh file)."""
    import trimesh

    path = os.path.join(folder, "sphere.obj")
    trimesh.creation.icosphere(subdivisions=4).export(path)
    return path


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

    def since(self, mark: tuple[int, int], prefix: str) -> dict:
        """Figures of the programs logged after `mark` (a `mark()`), keys prefixed."""
        compiled, hits = self.compiled[mark[0] :], self.hits[mark[1] :]
        return {
            f"{prefix}_programs": len(compiled) - len(hits),
            f"{prefix}_compile_s": sum(s for _, s in compiled),
            f"{prefix}_cache_hits": len(hits),
            f"{prefix}_slowest": sorted(compiled, key=lambda c: -c[1])[:6],
        }

    def mark(self) -> tuple[int, int]:
        return len(self.compiled), len(self.hits)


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
        from jaxnorm._cli import main

        target = os.path.join(tempfile.mkdtemp(), "out.png")
        mark, begin = log.mark(), time.perf_counter()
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
        caps = jaxnorm.capacities(mesh, camera)

        def loss(vertices):
            moved = eqx.tree_at(lambda m: m.vertices, mesh, vertices)
            return jnp.mean(jaxnorm.render(moved, camera, light, capacities=caps).image)

        mark, begin = log.mark(), time.perf_counter()
        jax.block_until_ready(jax.grad(loss)(mesh.vertices))
        out.update(grad_s=time.perf_counter() - begin, **log.since(mark, "grad"))
    print("RESULT " + json.dumps(out))


def _many_meshes(log: _CompileLog) -> dict:
    """Render 10 meshes of 1k-100k faces at 512^2; count the forward (`_render`) programs."""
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
    return {
        "faces": faces,
        "forward_programs": sum("_render" in name for name in compiled),
        "all_programs": len(compiled),
        "seconds": time.perf_counter() - begin,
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


def _medians(rows: list[dict]) -> dict:
    """Medians of the numeric figures; the other figures of the first row."""
    numeric = [k for k, v in rows[0].items() if isinstance(v, (int, float))]
    return {**rows[0], **{k: statistics.median(r[k] for r in rows) for k in numeric}}


def measure(roots: dict[str, str], size: int, level: int, repeats: int, meshes: bool) -> dict:
    """Every measurement for every source tree, the trees interleaved round by round (so that
    the machine's load hits them alike); medians per tree."""
    rows = {name: {"api": [], "cli": [], "cli_again": [], "cached": []} for name in roots}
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
        ("first gradient: seconds", "api", "grad_s"),
        ("first gradient: programs compiled", "api", "grad_programs"),
        ("first gradient: compile seconds", "api", "grad_compile_s"),
        ("`jaxnorm render` after import jax: seconds", "cli", "cli_s"),
        ("`jaxnorm render`: programs compiled", "cli", "cli_programs"),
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
        ("10 meshes: all programs compiled", "ten_meshes", "all_programs"),
        ("10 meshes: seconds", "ten_meshes", "seconds"),
    ]
    rows = []
    for label, kind, key in figures:
        row = {"": label}
        for name, kinds in result.items():
            row[name] = kinds.get(kind, {}).get(key, "")
        rows.append(row)
    return rows


def main(argv=None):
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
    p.add_argument("--child", default=None, help=argparse_hidden())
    p.add_argument("--child-size", type=int, default=512, help=argparse_hidden())
    p.add_argument("--child-level", type=int, default=4, help=argparse_hidden())
    p.add_argument("--child-cache", default=None, help=argparse_hidden())
    p.add_argument("--child-mesh", default="", help=argparse_hidden())
    p.add_argument("--child-root", default="", help=argparse_hidden())
    args = p.parse_args(argv)
    if args.child:
        sys.path.insert(0, args.child_root)
        return _child(args.child, args.child_size, args.child_level, args.child_cache,
                      args.child_mesh)
    from _timing import machine_info  # imports jax: not in the measured processes

    size, level = (64, 2) if args.smoke else (512, 4)
    repeats = 1 if args.smoke else args.repeats
    # The jaxnorm this process would import (found without importing it), and the baseline.
    here = os.path.dirname(os.path.dirname(importlib.util.find_spec("jaxnorm").origin))
    roots = {"this tree": here}
    if args.baseline:
        roots = {"baseline": os.path.abspath(args.baseline), **roots}
    result = measure(roots, size, level, repeats, args.meshes and not args.smoke)
    payload = {"machine": machine_info(), "repeats": repeats, "size": size, "level": level,
               "roots": roots, "results": result}
    out = prepare_out(args.out)
    name = "bench_first_frame_smoke" if args.smoke else "bench_first_frame"
    write_json(os.path.join(out, f"{name}.json"), payload)
    table = markdown_table(report_rows(result), ["", *roots], digits=3)
    write_markdown(
        os.path.join(out, f"{name}.md"),
        "Renderer first-frame latency",
        [(f"medians of {repeats} fresh processes each, {size}^2, icosphere:{level}", table)],
    )
    print(table)


def argparse_hidden():
    import argparse

    return argparse.SUPPRESS


if __name__ == "__main__":
    main()
