"""Renderer benchmark against its peers: jaxnorm, Mitsuba 3 and OpenGL side by side in one run.

Scene: a smooth icosphere (`icosphere:3`-`icosphere:6`, 1280-81920 faces, unit radius, vertex
normals), camera at (0, 0, 3) looking at the origin, fov_y 45 degrees, one point light at
(2, 2, 3), the default material, Phong, no culling; images of 256^2, 512^2 and 1024^2.

Timed, each call finishing its work and returning host (numpy) arrays:

- jaxnorm forward (`jaxnorm.render`, method "linear", antialiased and not), and forward +
  gradient of the mean image with respect to the vertex positions; jit-compiled once with mesh,
  camera and light as arguments and capacities computed beforehand; and the forward and
  gradient without capacities, as a user of the native rasterizer writes them (under `jit`
  the blend then chooses its list's length at run time, and near clipping stays on), and
  once more with only near clipping switched off (`Capacities(1, 1, 1, near_clipping=False)`);
- Mitsuba 3.9.1, variant `llvm_ad_rgb`, `direct` integrator, 1 sample per pixel: forward, and
  forward + gradient of the mean image with respect to the vertex positions;
- OpenGL through moderngl on Mesa llvmpipe (headless EGL): forward, reading back the
  framebuffer.

All calls of one scene are interleaved round by round, so the machine's noise hits every
renderer alike and the ratios of medians are the result. Also recorded: jaxnorm's per-stage
times (rasterize, normals, shade, antialias), compile times, XLA's temporary memory for
forward and gradient, peak RSS; the machine, its load and every version; and how well the
images agree (OpenGL pixel for pixel against jaxnorm without antialiasing; Mitsuba in
coverage). A peer that cannot load is skipped with the reason in the output.

Targets (issue 28; benchmark figures, not tests), at every scene: forward at least 1.5x
Mitsuba's speed, forward + gradient at least 1.5x Mitsuba's speed, forward within 3x of
OpenGL's time; and (issue 8) antialiasing adds at most 25 % to the forward time. jaxnorm
runs with its default rasterizer (the native one where it can be built; recorded with the
versions).

Usage:

    python experiments/bench_render.py            # full table (20-25 minutes on 2 busy cores)
    python experiments/bench_render.py --smoke    # tiny sizes, seconds; peers if installed

Writes bench_render.json and bench_render.md (`--smoke`: bench_render_smoke.*) to `--out`.
"""

import dataclasses
import functools
import os
import statistics
import time
from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from _common import markdown_table, parser, prepare_out, write_json, write_markdown
from _peers import PEERS, PeerScene, PeerUnavailable
from _timing import machine_info, peak_rss_mb
from tqdm import tqdm

import jaxnorm
import jaxnorm.paper

EYE = (0.0, 0.0, 3.0)
LIGHT = (2.0, 2.0, 3.0)
FOV_Y = 45.0
FULL_LEVELS = (3, 4, 5, 6)  # 1280, 5120, 20480, 81920 faces
FULL_SIZES = (256, 512, 1024)
SMOKE_LEVELS = (2,)
SMOKE_SIZES = (32,)
TARGET_MITSUBA_FORWARD = 1.5
TARGET_MITSUBA_GRADIENT = 1.5
TARGET_OPENGL_RATIO = 3.0
TARGET_ANTIALIAS_OVERHEAD = 0.25


@dataclasses.dataclass(frozen=True)
class Scene:
    """One benchmark scene: jaxnorm's objects and the same scene for the peers."""

    mesh: jaxnorm.Mesh
    camera: jaxnorm.Camera
    light: jax.Array
    capacities: jaxnorm.Capacities
    peer: PeerScene


def make_scene(level: int, size: int) -> Scene:
    mesh = jaxnorm.load_mesh(f"icosphere:{level}")
    camera = jaxnorm.Camera(
        EYE, (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), width=size, height=size, fov_y=FOV_Y
    )
    light = jnp.asarray(LIGHT, jnp.float32)
    material = jaxnorm.Material()
    faces = np.asarray(mesh.faces)
    # The icosphere is smooth: every corner of a vertex carries that vertex's normal.
    vertex_normals = np.zeros(np.asarray(mesh.vertices).shape, np.float32)
    vertex_normals[faces.ravel()] = np.asarray(mesh.normals).reshape(-1, 3)
    peer = PeerScene(
        vertices=np.asarray(mesh.vertices, np.float32),
        faces=faces.astype(np.uint32),
        normals=vertex_normals,
        eye=np.asarray(camera.eye, np.float32),
        target=np.asarray(camera.target, np.float32),
        up=np.asarray(camera.up, np.float32),
        fov_y=float(camera.fov_y),
        near=float(camera.near),
        far=float(camera.far),
        width=size,
        height=size,
        clip_matrix=np.asarray(camera.matrix(), np.float32),
        light=np.asarray(light),
        light_colour=np.ones(3, np.float32),
        ka=float(material.ka),
        kd=float(material.kd),
        ks=float(material.ks),
        shininess=float(material.shininess),
        albedo=np.asarray(material.albedo, np.float32),
    )
    return Scene(mesh, camera, light, jaxnorm.capacities(mesh, camera), peer)


def jaxnorm_functions(capacities: jaxnorm.Capacities) -> dict[str, Callable]:
    """The jaxnorm functions timed, each of `(mesh, camera, light)`: with the scene's
    capacities, and (`*_no_capacities`) without, as the native rasterizer allows."""

    def forward(mesh, camera, light, antialias=True, capacities=capacities):
        return jaxnorm.render(
            mesh, camera, jaxnorm.Light(light), capacities=capacities, antialias=antialias
        ).image

    def gradient(mesh, camera, light, capacities=capacities):
        def loss(vertices):
            moved = eqx.tree_at(lambda m: m.vertices, mesh, vertices)
            return forward(moved, camera, light, capacities=capacities).mean()

        return jax.grad(loss)(mesh.vertices)

    def forward_no_aa(mesh, camera, light):
        return forward(mesh, camera, light, antialias=False)

    functions = {"forward": forward, "forward_no_aa": forward_no_aa, "gradient": gradient}
    if jaxnorm.renderer.native_status()[0]:
        functions["forward_no_capacities"] = functools.partial(forward, capacities=None)
        functions["gradient_no_capacities"] = functools.partial(gradient, capacities=None)
        # Without capacities under `jit` near clipping stays on (traced vertices cannot tell
        # whether a triangle crosses the near plane): the same calls with it switched off,
        # the native rasterizer reading nothing else of these (`render`'s `capacities`).
        no_clipping = jaxnorm.Capacities(1, 1, 1, near_clipping=False)
        functions["forward_no_clipping"] = functools.partial(forward, capacities=no_clipping)
        functions["gradient_no_clipping"] = functools.partial(gradient, capacities=no_clipping)
    return functions


def compile_function(fn: Callable, *args) -> tuple[Callable, float, float | None]:
    """`(compiled, compile seconds, XLA temporary buffer MiB or None)`."""
    start = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    seconds = time.perf_counter() - start
    memory = compiled.memory_analysis()
    temp_mb = None if memory is None else memory.temp_size_in_bytes / 2**20
    return compiled, seconds, temp_mb


def interleaved_medians(calls: dict[str, Callable[[], object]], repeats: int) -> dict[str, float]:
    """Median milliseconds of each no-argument call (each must finish its work before it
    returns), after two warm-up calls each, interleaved round by round."""
    for call in calls.values():
        for _ in range(2):
            call()
    samples: dict[str, list[float]] = {name: [] for name in calls}
    for _ in range(repeats):
        for name, call in calls.items():
            start = time.perf_counter()
            call()
            samples[name].append(1000 * (time.perf_counter() - start))
    return {name: statistics.median(s) for name, s in samples.items()}


def stage_medians(scene: Scene, repeats: int) -> dict[str, float]:
    """Median ms of each stage of `jaxnorm.render`, compiled and timed on its own (interleaved)
    from the previous stage's concrete output: rasterize -> pixel_normals -> shade ->
    antialias. Their sum exceeds the fused render (each stage here writes its full buffer)."""
    mesh, camera, capacities = scene.mesh, scene.camera, scene.capacities
    light, material = jaxnorm.Light(scene.light), jaxnorm.Material()

    def rasterize(mesh, camera):
        return jaxnorm.rasterize(mesh, camera, capacities)

    def normals(gbuffer):
        return jaxnorm.pixel_normals(gbuffer, jaxnorm.Linear())

    def shade(normal, gbuffer, eye):
        colour = jaxnorm.shade(normal, gbuffer.position, eye, light, material, jaxnorm.Phong())
        return jnp.where(gbuffer.coverage[None], colour, 0)

    def antialias(colour, gbuffer, mesh, camera):
        return jaxnorm.antialias(colour, gbuffer, mesh, camera, capacity=capacities.antialias_pairs)

    calls = {}

    def compiled_stage(name, fn, *args):
        compiled = jax.jit(fn).lower(*args).compile()
        calls[name] = lambda: jax.block_until_ready(compiled(*args))
        return compiled(*args)

    gbuffer = compiled_stage("rasterize", rasterize, mesh, camera)
    normal = compiled_stage("normals", normals, gbuffer)
    colour = compiled_stage("shade", shade, normal, gbuffer, camera.eye)
    compiled_stage("antialias", antialias, colour, gbuffer, mesh, camera)
    return interleaved_medians(calls, repeats)


def load_peers(scene: Scene, notes: dict[str, str]) -> dict[str, object]:
    """The peers that load for `scene`; the others' reasons go into `notes` (once each)."""
    peers = {}
    for peer_class in PEERS:
        if peer_class.name in notes:
            continue
        try:
            peers[peer_class.name] = peer_class(scene.peer)
        except PeerUnavailable as reason:
            notes[peer_class.name] = f"skipped: {reason}"
    return peers


def agreement(scene: Scene, peers: dict[str, object]) -> dict[str, float]:
    """How far the peers' images are from jaxnorm's (a check that all drew the same scene)."""
    result = jaxnorm.render(
        scene.mesh,
        scene.camera,
        jaxnorm.Light(scene.light),
        capacities=scene.capacities,
        antialias=False,
    )
    image, coverage = np.asarray(result.image), np.asarray(result.coverage)
    out = {}
    if "OpenGL" in peers:
        gl = peers["OpenGL"].forward()
        out["opengl_max_abs_diff"] = float(np.max(np.abs(gl - image)))
        out["opengl_pixels_over_1e-3"] = int(np.sum(np.max(np.abs(gl - image), axis=-1) > 1e-3))
    if "Mitsuba 3" in peers:
        hit = peers["Mitsuba 3"].forward()[..., 3] > 0.5
        out["mitsuba_coverage_iou"] = float(np.sum(hit & coverage) / max(np.sum(hit | coverage), 1))
    return out


def bench_scene(level: int, size: int, repeats: int, notes: dict[str, str]) -> dict:
    scene = make_scene(level, size)
    args = (scene.mesh, scene.camera, scene.light)
    row = {"faces": scene.mesh.num_faces, "size": size}
    calls = {}
    for name, fn in jaxnorm_functions(scene.capacities).items():
        compiled, seconds, temp_mb = compile_function(fn, *args)
        row[f"jaxnorm_{name}_compile_s"] = seconds
        row[f"jaxnorm_{name}_xla_temp_mb"] = temp_mb
        calls[f"jaxnorm_{name}"] = lambda compiled=compiled: jax.tree.map(
            np.asarray, compiled(*args)
        )
    peers = load_peers(scene, notes)
    for peer_name, peer in peers.items():
        key = "mitsuba" if peer_name == "Mitsuba 3" else "opengl"
        calls[f"{key}_forward"] = peer.forward
        if hasattr(peer, "forward_and_gradient"):
            calls[f"{key}_gradient"] = peer.forward_and_gradient
    medians = interleaved_medians(calls, repeats)
    row.update({f"{name}_ms": ms for name, ms in medians.items()})
    stages = stage_medians(scene, repeats)
    row.update({f"stage_{name}_ms": ms for name, ms in stages.items()})
    row.update(agreement(scene, peers))
    for peer in peers.values():
        peer.close()
    fwd, grad = medians["jaxnorm_forward"], medians["jaxnorm_gradient"]
    if "mitsuba_forward" in medians:
        row["speedup_vs_mitsuba_forward"] = medians["mitsuba_forward"] / fwd
        row["speedup_vs_mitsuba_gradient"] = medians["mitsuba_gradient"] / grad
    if "opengl_forward" in medians:
        row["jaxnorm_over_opengl_forward"] = fwd / medians["opengl_forward"]
    if "jaxnorm_forward_no_aa" in medians:
        row["antialias_overhead"] = fwd / medians["jaxnorm_forward_no_aa"] - 1
    row["peak_rss_mb_so_far"] = peak_rss_mb()
    row["load_average"] = load_average()
    return row


def _check(name: str, value: float | None, limit: float, larger_is_better: bool) -> dict:
    if value is None:
        return {
            "target": name,
            "value": None,
            "limit": limit,
            "met": False,
            "note": "missed: not measured (peer or antialiasing unavailable)",
        }
    met = value >= limit if larger_is_better else value <= limit
    note = (
        "met"
        if met
        else f"missed: {value:.3g} against {'>=' if larger_is_better else '<='} {limit}"
    )
    return {"target": name, "value": value, "limit": limit, "met": met, "note": note}


def targets(rows: list[dict]) -> list[dict]:
    checks = []
    for row in rows:
        scene = f"{row['faces']} faces, {row['size']}^2"
        checks.append(
            _check(
                f"forward >= {TARGET_MITSUBA_FORWARD}x Mitsuba's speed ({scene})",
                row.get("speedup_vs_mitsuba_forward"),
                TARGET_MITSUBA_FORWARD,
                True,
            )
        )
        checks.append(
            _check(
                f"forward+gradient >= {TARGET_MITSUBA_GRADIENT}x Mitsuba's speed ({scene})",
                row.get("speedup_vs_mitsuba_gradient"),
                TARGET_MITSUBA_GRADIENT,
                True,
            )
        )
        checks.append(
            _check(
                f"antialiasing adds <= 25 % to forward ({scene})",
                row.get("antialias_overhead"),
                TARGET_ANTIALIAS_OVERHEAD,
                False,
            )
        )
        checks.append(
            _check(
                f"forward within {TARGET_OPENGL_RATIO}x of OpenGL ({scene})",
                row.get("jaxnorm_over_opengl_forward"),
                TARGET_OPENGL_RATIO,
                False,
            )
        )
    return checks


def load_average() -> list[float] | None:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:
        return None


def versions(notes: dict[str, str]) -> dict[str, str]:
    out = {"jaxnorm": jaxnorm.__version__}
    available, reason = jaxnorm.renderer.native_status()
    out["jaxnorm rasterizer"] = (
        "NativeRasterizer" if available else f"ScanlineRasterizer (native unavailable: {reason})"
    )
    # The process-wide allocator setting applies to the peers in this process as well.
    out["freed memory retained for reuse (process-wide)"] = str(
        jaxnorm.renderer.retain_freed_memory()
    )
    scene = make_scene(1, 8)
    for peer_class in PEERS:
        try:
            peer = peer_class(scene.peer)
        except PeerUnavailable as reason:
            notes[peer_class.name] = f"skipped: {reason}"
            continue
        out[peer_class.name] = peer.version
        peer.close()
    return out


def _fmt(value, digits=3):
    if value is None:
        return "-"
    return f"{value:.{digits}g}"


def summary_table(rows: list[dict]) -> str:
    lines = [
        "| faces | pixels | jaxnorm fwd / fwd+grad | no capacities: fwd / fwd+grad "
        "| no capacities, no near clipping | jaxnorm fwd, no AA | Mitsuba fwd / fwd+grad "
        "| OpenGL fwd | vs Mitsuba fwd / grad | jaxnorm / OpenGL | AA overhead |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        mitsuba = (
            f"{_fmt(r.get('mitsuba_forward_ms'))} / {_fmt(r.get('mitsuba_gradient_ms'))}"
            if "mitsuba_forward_ms" in r
            else "skipped"
        )
        opengl = _fmt(r["opengl_forward_ms"]) if "opengl_forward_ms" in r else "skipped"
        overhead = r.get("antialias_overhead")
        lines.append(
            f"| {r['faces']} | {r['size']}² | {_fmt(r['jaxnorm_forward_ms'])} / "
            f"{_fmt(r['jaxnorm_gradient_ms'])} | "
            f"{_fmt(r.get('jaxnorm_forward_no_capacities_ms'))} / "
            f"{_fmt(r.get('jaxnorm_gradient_no_capacities_ms'))} | "
            f"{_fmt(r.get('jaxnorm_forward_no_clipping_ms'))} / "
            f"{_fmt(r.get('jaxnorm_gradient_no_clipping_ms'))} | "
            f"{_fmt(r.get('jaxnorm_forward_no_aa_ms'))} | "
            f"{mitsuba} | {opengl} | "
            f"{_fmt(r.get('speedup_vs_mitsuba_forward'))}x / "
            f"{_fmt(r.get('speedup_vs_mitsuba_gradient'))}x | "
            f"{_fmt(r.get('jaxnorm_over_opengl_forward'))}x | "
            f"{'-' if overhead is None else f'{100 * overhead:.0f} %'} |"
        )
    return "\n".join(lines) + "\n"


def write_report(path: str, payload: dict) -> None:
    machine = payload["machine"]
    header = (
        f"Machine: {machine['cpu']}, {machine['cores']} cores (shared with other jobs), "
        f"{machine['platform']}, "
        + ("CPU only (no GPU); " if machine["backend"] == "cpu" else f"{machine['backend']}; ")
        + f"load average at start / end {payload['load_average_start']} / "
        f"{payload['load_average_end']}. Versions: "
        + "; ".join(f"{k}: {v}" for k, v in payload["versions"].items())
        + f"; jax {machine['jax']} on {machine['backend']}. Medians of {payload['repeats']} "
        "interleaved rounds, ms; every call returns host arrays. Gradients: of the mean image "
        "with respect to the vertex positions."
    )
    notes = "".join(f"- {name}: {note}\n" for name, note in payload["notes"].items())
    checks = markdown_table(
        [{"target": c["target"], "value": c["value"], "met": c["note"]} for c in payload["targets"]]
    )
    stage_columns = ["faces", "size"] + [
        k for k in payload["scenes"][0] if k.endswith("_xla_temp_mb")
    ]
    stage_table = markdown_table(
        [
            {
                k: r.get(k)
                for k in ["faces", "size", "jaxnorm_forward_ms"]
                + [c for c in r if c.startswith("stage_")]
            }
            for r in payload["scenes"]
        ]
    )
    sections = [
        ("", header + "\n\n" + (notes or "All peers loaded; nothing skipped.\n")),
        ("Side by side", summary_table(payload["scenes"])),
        ("Targets", checks),
        ("jaxnorm per stage (ms; each stage compiled and timed on its own)", stage_table),
        (
            "Images agree",
            markdown_table(
                [
                    {
                        k: r.get(k)
                        for k in (
                            "faces",
                            "size",
                            "opengl_max_abs_diff",
                            "opengl_pixels_over_1e-3",
                            "mitsuba_coverage_iou",
                        )
                    }
                    for r in payload["scenes"]
                ]
            ),
        ),
        (
            "jaxnorm memory (XLA temporaries, MiB), compile times, load average after the scene",
            markdown_table(
                [
                    {
                        k: r.get(k)
                        for k in stage_columns
                        + [c for c in r if c.endswith("_compile_s")]
                        + ["peak_rss_mb_so_far", "load_average"]
                    }
                    for r in payload["scenes"]
                ]
            ),
        ),
    ]
    write_markdown(path, "Renderer benchmark: jaxnorm, Mitsuba 3, OpenGL", sections)


def main(argv=None):
    p = parser(__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=15, help="interleaved timing rounds per scene")
    p.add_argument("--levels", type=int, nargs="+", default=FULL_LEVELS, help="icosphere levels")
    p.add_argument("--sizes", type=int, nargs="+", default=FULL_SIZES, help="image sizes")
    args = p.parse_args(argv)
    levels, sizes = (SMOKE_LEVELS, SMOKE_SIZES) if args.smoke else (args.levels, args.sizes)
    repeats = 2 if args.smoke else args.repeats
    out = prepare_out(args.out)
    notes: dict[str, str] = {}
    payload = {
        "machine": machine_info(),
        "load_average_start": load_average(),
        "versions": versions(notes),
        "repeats": repeats,
    }
    name = "bench_render_smoke" if args.smoke else "bench_render"
    scenes = [(lv, s) for lv in levels for s in sizes]
    rows = []
    for level, size in tqdm(scenes, desc="scenes"):
        rows.append(bench_scene(level, size, repeats, notes))
        tqdm.write(str({k: v for k, v in rows[-1].items() if k.endswith("_ms")}))
        # Written after every scene, so that a long run interrupted still leaves its rows.
        payload.update(
            scenes=rows,
            complete=len(rows) == len(scenes),
            targets=targets(rows),
            notes=notes,
            load_average_end=load_average(),
            peak_rss_mb=peak_rss_mb(),
        )
        write_json(os.path.join(out, f"{name}.json"), payload)
        write_report(os.path.join(out, f"{name}.md"), payload)
    for check in payload["targets"]:
        print(("MET    " if check["met"] else "MISSED ") + check["target"] + f": {check['value']}")
    print(f"wrote {os.path.join(out, name)}.json and .md")


if __name__ == "__main__":
    main()
