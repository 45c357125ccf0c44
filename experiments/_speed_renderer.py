"""The speed claims inside the renderer: a whole frame per method and, when the renderer exposes
its stages (`jaxnorm.renderer`), the normal stage alone within the deferred pipeline, all in
one paired run (`_timing.time_paired`) against `linear[unscaled]`."""

from _timing import time_paired

import jaxnorm
from jaxnorm.paper import SPAN_BASELINE


def renderer_stages():
    """The deferred renderer's separately callable stages (`jaxnorm.renderer` with
    `rasterize`, `pixel_normals`, `shade`, `antialias`), or None when this jaxnorm's renderer
    is one piece (`jaxnorm.render` only)."""
    try:
        import jaxnorm.renderer as renderer
    except ImportError:
        return None
    needed = ("rasterize", "pixel_normals", "shade", "antialias")
    return renderer if all(hasattr(renderer, name) for name in needed) else None


def renderer_readings(
    methods: dict, size: int, mesh_spec: str, rounds: int, min_sample_s: float = 0.01
):
    """`(readings, paired timings)`, side by side in one paired run (forward, float32; each
    method's frame and normal stage sandwiched between `linear[unscaled]`'s): a whole frame per
    method and, when the renderer has stages, each stage alone within the pipeline: the normal
    stage per method on a G-buffer rasterized once, and rasterize, shade and antialias once
    each. The
    mesh and camera are arguments of every timed function (closed-over arrays would be
    compile-time constants)."""
    from _scenes import standard_scene

    scene = standard_scene(size, mesh_spec, eye=(0.4, 0.6, 3.2), fov_y=45.0)
    caps = scene.capacities
    renderer = renderer_stages()
    fns = {
        f"frame|{label}": (
            lambda mesh, camera, extra, light, material, f=f: (
                jaxnorm.render(mesh, camera, light, material, method=f, capacities=caps).image
            )
        )
        for label, f in methods.items()
    }
    extra = ()
    if renderer is not None:
        gbuffer = renderer.rasterize(scene.mesh, scene.camera, caps)
        normal = renderer.pixel_normals(gbuffer, jaxnorm.Linear(scaled=False))
        colour = renderer.shade(
            normal, gbuffer.position, scene.camera.eye, scene.light, scene.material
        )
        extra = (gbuffer, normal, colour)
        for label, f in methods.items():
            fns[f"normals|{label}"] = lambda mesh, camera, extra, light, material, f=f: (
                renderer.pixel_normals(extra[0], f)
            )
        fns["stage|rasterize"] = lambda mesh, camera, extra, light, material: renderer.rasterize(
            mesh, camera, caps
        )
        fns["stage|shade"] = lambda mesh, camera, extra, light, material: renderer.shade(
            extra[1], extra[0].position, camera.eye, light, material
        )
        fns["stage|antialias"] = lambda mesh, camera, extra, light, material: renderer.antialias(
            extra[2], extra[0], mesh, camera, capacity=getattr(caps, "antialias_pairs", None)
        )
    baselines = {
        k: k.split("|")[0] + f"|{SPAN_BASELINE}"
        for k in fns
        if k.split("|")[0] in ("frame", "normals")
    }
    baselines = {k: v for k, v in baselines.items() if v in fns and v != k}
    paired = time_paired(
        fns,
        baselines,
        scene.mesh,
        scene.camera,
        extra,
        scene.light,
        scene.material,
        rounds=rounds,
        min_sample_s=min_sample_s,
    )
    ms = {k: 1e3 * paired.timing(k).median_s for k in fns}
    readings = {
        "scene": {
            "mesh": mesh_spec,
            "size": size,
            "faces": scene.mesh.num_faces,
            "fragments_capacity": caps.fragments,
        },
        "stages_available": renderer is not None,
        "rounds": rounds,
        "frame_ms": {k.split("|", 1)[1]: v for k, v in ms.items() if k.startswith("frame|")},
        "normal_stage_ms": {
            k.split("|", 1)[1]: v for k, v in ms.items() if k.startswith("normals|")
        },
        "other_stages_ms": {k.split("|", 1)[1]: v for k, v in ms.items() if k.startswith("stage|")},
    }
    return readings, paired


def renderer_figure(readings: dict, paired, slow: str, fast: str) -> dict:
    """The frame-level and normal-stage speed-ups t(slow) / t(fast), paired medians over the
    rounds, and the normal stage's share of the frame with `slow`."""
    frame = readings["frame_ms"]
    stage = readings["normal_stage_ms"]
    ratio = paired.ratio(f"frame|{slow}", f"frame|{fast}")
    out = {
        "frame_speedup": ratio.median,
        "frame_speedup_quartiles": [ratio.q1, ratio.q3],
        "frame_ms": {slow: frame[slow], fast: frame[fast]},
        "scene": readings["scene"],
    }
    if slow in stage and fast in stage:
        ratio = paired.ratio(f"normals|{slow}", f"normals|{fast}")
        out["normal_stage_speedup"] = ratio.median
        out["normal_stage_speedup_quartiles"] = [ratio.q1, ratio.q3]
        out["normal_stage_share_of_frame"] = stage[slow] / frame[slow]
        out["normal_stage_ms"] = {slow: stage[slow], fast: stage[fast]}
    return out

