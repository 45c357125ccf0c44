"""Coarse-to-fine tiled rasterization (issue 20's candidate, `_tiled.py`) against `rasterize`.

Scenes: those of `bench_render.py` (a smooth icosphere, 1280-81920 faces, 256^2-1024^2, no
culling). For each scene and tile shape: the candidate's G-buffer is compared with today's
field by field (`triangle`, `depth`, `span`, `t`, `local`, `position`; bit for bit), and
today's rasterizer, the candidate and the candidate stopped after each of its stages
(cumulative: span table + binning, then the edge crossings of every level, then the dense
test; the rest is the per-pixel gathers) are timed interleaved round by round, medians in
ms, each call compiled beforehand and blocked until done. Also timed, for the first tile
shape: the gradient of `sum(depth) + sum(t) + sum(position)` with respect to the vertices
through each rasterizer (the two gradients are compared).

Usage:

    python experiments/bench_tiled.py                  # 1280-81920 faces at 256^2-1024^2
    python experiments/bench_tiled.py --smoke          # one tiny scene, seconds

Writes bench_tiled.json and bench_tiled.md (`--smoke`: bench_tiled_smoke.*) to `--out`.
"""

import dataclasses
import os

import equinox as eqx
import jax
import numpy as np
from _common import markdown_table, parser, prepare_out, write_json, write_markdown
from _tiled import BINNED, CROSSINGS, TESTED, TileCaps, count_tiles, plan_levels, rasterize_tiled
from _timing import machine_info
from bench_render import FULL_LEVELS, FULL_SIZES, interleaved_medians, load_average, make_scene

from jaxnorm.renderer._buckets import padded_mesh, round_up
from jaxnorm.renderer._rasterize import rasterize_unchecked

FIELDS = ("triangle", "depth", "span", "t", "local", "position")
STAGES = {"binning": BINNED, "crossings": CROSSINGS, "test": TESTED}


def tile_caps(mesh, camera, caps, tile_h: int, tile_w: int) -> TileCaps:
    """The candidate's capacities for one scene: a counting pass at a guessed pair capacity,
    a second one at the exact count when the guess was short."""
    guess = round_up(8 * mesh.num_faces, 1024)
    pairs, per_tile = count_tiles(mesh, camera, "none", tile_h, tile_w, guess)
    if int(pairs) > guess:
        pairs, per_tile = count_tiles(mesh, camera, "none", tile_h, tile_w, round_up(pairs, 1024))
    levels = plan_levels(np.asarray(per_tile))
    return TileCaps(
        caps.spans,
        round_up(int(pairs), 1024),
        tile_h,
        tile_w,
        levels,
        caps.span_length,
        caps.near_clipping,
    )


def depth_t_position(gbuffer) -> jax.Array:
    return gbuffer.depth.sum() + gbuffer.t.sum() + gbuffer.position.sum()


def bench_scene(level: int, size: int, tiles: list[tuple[int, int]], repeats: int) -> list[dict]:
    scene = make_scene(level, size)
    mesh, camera, caps = padded_mesh(scene.mesh), scene.camera, scene.capacities
    today = rasterize_unchecked(mesh, camera, caps, "none")
    calls = {
        "rasterize": lambda: jax.block_until_ready(rasterize_unchecked(mesh, camera, caps, "none"))
    }
    rows = []
    for n, (tile_h, tile_w) in enumerate(tiles):
        tcaps = tile_caps(mesh, camera, caps, tile_h, tile_w)
        gbuffer, num_pairs, needed = rasterize_tiled(mesh, camera, tcaps)
        fits = (
            int(num_pairs) <= tcaps.pairs
            and all(int(v) <= t for v, (t, _, _) in zip(needed[:-1], tcaps.levels))
            and int(needed[-1]) <= tcaps.levels[-1][2]
        )
        equal = {f: bool(np.array_equal(getattr(today, f), getattr(gbuffer, f))) for f in FIELDS}
        name = f"tiled {tile_h}x{tile_w}"
        calls[name] = lambda t=tcaps: jax.block_until_ready(rasterize_tiled(mesh, camera, t))
        if n == 0:
            for stage, stop in STAGES.items():
                staged = dataclasses.replace(tcaps, stage=stop)
                calls[f"{name} to {stage}"] = lambda s=staged: jax.block_until_ready(
                    rasterize_tiled(mesh, camera, s)
                )
        rows.append(
            {
                "faces": scene.mesh.num_faces,
                "size": size,
                "tile": f"{tile_h}x{tile_w}",
                "pairs": int(num_pairs),
                "levels": tcaps.levels,
                "pixel_tests": sum(t * (k1 - k0) for t, k0, k1 in tcaps.levels) * tile_h * tile_w,
                "fragments_capacity": caps.fragments,
                "fits": fits,
                "gbuffer_equal": all(equal.values()),
                "fields_differing": [f for f, same in equal.items() if not same],
            }
        )
    # Gradients through each rasterizer (first tile shape).
    first = tile_caps(mesh, camera, caps, *tiles[0])

    def gradient(rasterize):
        def loss(vertices):
            return depth_t_position(rasterize(eqx.tree_at(lambda m: m.vertices, mesh, vertices)))

        return jax.jit(jax.grad(loss))

    grad_today = gradient(lambda m: rasterize_unchecked(m, camera, caps, "none"))
    grad_tiled = gradient(lambda m: rasterize_tiled(m, camera, first)[0])
    g0, g1 = np.asarray(grad_today(mesh.vertices)), np.asarray(grad_tiled(mesh.vertices))
    calls["rasterize gradient"] = lambda: jax.block_until_ready(grad_today(mesh.vertices))
    calls[f"tiled {tiles[0][0]}x{tiles[0][1]} gradient"] = lambda: jax.block_until_ready(
        grad_tiled(mesh.vertices)
    )
    medians = interleaved_medians(calls, repeats)
    for row in rows:
        row["rasterize_ms"] = medians["rasterize"]
        row["tiled_ms"] = medians[f"tiled {row['tile']}"]
        row["tiled_over_rasterize"] = row["tiled_ms"] / row["rasterize_ms"]
    # Cumulative: the candidate stopped after each stage (differences of medians would be
    # noisier than the stages' own times).
    for stage in STAGES:
        rows[0][f"tiled_to_{stage}_ms"] = medians[f"tiled {rows[0]['tile']} to {stage}"]
    rows[0]["rasterize_gradient_ms"] = medians["rasterize gradient"]
    rows[0]["tiled_gradient_ms"] = medians[f"tiled {rows[0]['tile']} gradient"]
    rows[0]["gradient_max_abs_diff"] = float(np.max(np.abs(g0 - g1)))
    rows[0]["gradient_max_abs"] = float(np.max(np.abs(g0)))
    rows[0]["load_average"] = load_average()
    return rows


def main(argv=None):
    p = parser(__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=9, help="interleaved timing rounds per scene")
    p.add_argument("--levels", type=int, nargs="+", default=FULL_LEVELS, help="icosphere levels")
    p.add_argument("--sizes", type=int, nargs="+", default=FULL_SIZES, help="image sizes")
    p.add_argument("--tiles", nargs="+", default=["2x32", "8x8"], help="tile shapes HxW")
    args = p.parse_args(argv)
    levels, sizes = ((2,), (32,)) if args.smoke else (args.levels, args.sizes)
    repeats = 2 if args.smoke else args.repeats
    tiles = [tuple(int(v) for v in t.split("x")) for t in args.tiles]
    out = prepare_out(args.out)
    name = "bench_tiled_smoke" if args.smoke else "bench_tiled"
    payload = {"machine": machine_info(), "load_average_start": load_average(), "repeats": repeats}
    rows = []
    for level in levels:
        for size in sizes:
            rows.extend(bench_scene(level, size, tiles, repeats))
            print(
                {k: rows[-len(tiles)][k] for k in rows[-len(tiles)] if k.endswith("_ms")},
                flush=True,
            )
            payload.update(scenes=rows, load_average_end=load_average())
            write_json(os.path.join(out, f"{name}.json"), payload)
            columns = [
                "faces",
                "size",
                "tile",
                "pairs",
                "pixel_tests",
                "fragments_capacity",
                "gbuffer_equal",
                "rasterize_ms",
                "tiled_ms",
                "tiled_over_rasterize",
            ]
            stage_columns = ["faces", "size", "tile"] + [
                k
                for k in rows[0]
                if k.startswith("tiled_to_") or k == "tiled_ms" or "gradient" in k
            ]
            write_markdown(
                os.path.join(out, f"{name}.md"),
                "Tiled rasterizer candidate against rasterize",
                [
                    (
                        "",
                        f"Machine: {payload['machine']['cpu']}, "
                        f"{payload['machine']['cores']} cores, {payload['machine']['backend']}; "
                        f"medians of {repeats} interleaved rounds, ms.\n",
                    ),
                    (
                        "Side by side",
                        markdown_table([{k: r.get(k) for k in columns} for r in rows]),
                    ),
                    (
                        "Candidate per stage, and gradients",
                        markdown_table(
                            [
                                {k: r.get(k) for k in stage_columns}
                                for r in rows
                                if "tiled_to_test_ms" in r
                            ]
                        ),
                    ),
                ],
            )
    print(f"wrote {os.path.join(out, name)}.json and .md")


if __name__ == "__main__":
    main()
