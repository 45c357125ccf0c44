"""What antialiasing costs in a forward frame: `jaxnorm.render` with the silhouette walk
(the default), with nvdiffrast's rule (`CentreTriangle`) and without antialiasing, timed in
sandwiched pairs (`_timing.time_paired`) on the scenes of `bench_render.py` (icospheres of
1280-81920 faces, 256^2-1024^2, method "linear").

The overhead of a rule is `t(rule) / t(no antialiasing) - 1`, the median of the per-round
ratios, with quartiles; the target is at most 25 % of the forward frame. Also the silhouette
crossings each scene needs (`jaxnorm.renderer.count_crossings`, the walk's work list) and the
compile time of each program.

Writes bench_antialias.json and bench_antialias.md.

    python experiments/bench_antialias.py
    python experiments/bench_antialias.py --smoke
"""

import os

import jax.numpy as jnp
from _common import markdown_table, parser, prepare_out, write_json, write_markdown
from _timing import machine_info, time_paired
from tqdm import tqdm

import jaxnorm
from jaxnorm.renderer import CentreTriangle, SilhouetteWalk, count_crossings

EYE = (0.0, 0.0, 3.0)
LIGHT = (2.0, 2.0, 3.0)
FOV_Y = 45.0
TARGET_OVERHEAD = 0.25
RULES = {"walk": SilhouetteWalk(), "centre": CentreTriangle()}


def bench_scene(level: int, size: int, rounds: int) -> dict:
    mesh = jaxnorm.load_mesh(f"icosphere:{level}")
    camera = jaxnorm.Camera(EYE, (0.0, 0.0, 0.0), width=size, height=size, fov_y=FOV_Y)
    capacities = jaxnorm.capacities(mesh, camera)
    light = jnp.asarray(LIGHT, jnp.float32)

    def forward(antialias):
        def frame(mesh, camera, light):
            return jaxnorm.render(mesh, camera, jaxnorm.Light(light), capacities=capacities,
                                  antialias=antialias).image

        return frame

    fns = {"none": forward(False), **{name: forward(rule) for name, rule in RULES.items()}}
    timings = time_paired(fns, {name: "none" for name in RULES}, mesh, camera, light,
                          rounds=rounds)
    row = {"faces": mesh.num_faces, "size": size,
           "crossings": int(count_crossings(mesh, camera))}
    for name in fns:
        row[f"{name}_ms"] = 1000 * timings.timing(name).median_s
        row[f"{name}_compile_s"] = timings.compile_s[name]
    for name in RULES:
        ratio = timings.ratio(name, "none")
        row[f"{name}_overhead"] = ratio.median - 1
        row[f"{name}_overhead_q1"] = ratio.q1 - 1
        row[f"{name}_overhead_q3"] = ratio.q3 - 1
    return row


def main(argv=None) -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--levels", type=int, nargs="+", default=[3, 4, 5, 6])
    p.add_argument("--sizes", type=int, nargs="+", default=[256, 512, 1024])
    p.add_argument("--rounds", type=int, default=15)
    args = p.parse_args(argv)
    if args.smoke:
        args.levels, args.sizes, args.rounds = [2], [32], 3
    out = prepare_out(args.out)
    scenes = [(level, size) for level in args.levels for size in args.sizes]
    rows = [bench_scene(level, size, args.rounds)
            for level, size in tqdm(scenes, desc="antialias cost", disable=None)]
    table = [
        {
            "faces": r["faces"], "pixels": f"{r['size']}²", "crossings": r["crossings"],
            "no AA (ms)": r["none_ms"], "walk (ms)": r["walk_ms"],
            "walk overhead": f"{100 * r['walk_overhead']:.0f} %",
            "nvdiffrast rule overhead": f"{100 * r['centre_overhead']:.0f} %",
        }
        for r in rows
    ]
    met = [r for r in rows if r["walk_overhead"] <= TARGET_OVERHEAD]
    verdict = (f"Target (the walk adds at most {100 * TARGET_OVERHEAD:.0f} % to the forward "
               f"frame): met in {len(met)} of {len(rows)} scenes"
               + ("" if len(met) == len(rows) else "; **missed** in the others") + ".")
    write_json(os.path.join(out, "bench_antialias.json"), {
        "experiment": "bench_antialias", "rows": rows, "target_overhead": TARGET_OVERHEAD,
        "rounds": args.rounds, "machine": machine_info(), "smoke": args.smoke,
    })
    write_markdown(os.path.join(out, "bench_antialias.md"),
                   "What antialiasing costs in a forward frame",
                   [("Forward frame, medians of sandwiched pairs", markdown_table(table)),
                    ("Target", verdict)])
    print(markdown_table(table))
    print(verdict)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
