"""Silhouette gradient accuracy: nvdiffrast's rule against the silhouette walk, measured
against the supersampled coverage.

The issue's measure, as a new user would take it: a flat-coloured icosphere (ambient only,
so only coverage changes the image) moved sideways by one pixel; the loss `sum(w * image)`
with `w` a ramp across the image; the truth is the loss's change on an aliased render
supersampled 8x8 (box-downsampled) over that pixel of motion; the measured value is the
mean of `jax.grad` of the antialiased render over the motion (8 points), divided by the
truth (`jaxnorm.testing.silhouette_gradient_ratios`). Also the antialiased image's own
secant over the motion (how the image itself moves). Rules: `CentreTriangle()`
(nvdiffrast's: the triangle covering the nearer pixel centre must own the silhouette edge)
and `SilhouetteWalk()` (the default: every silhouette edge walked across the pixel grid).

The sphere of radius 1 is seen from 4 units with a 40 degree field of view (its outline
stays inside the frame). Supersampling is lowered where the truth's render would exceed
2048 pixels a side. `--smoke` runs one small case.

Writes silhouette_gradients.json, silhouette_gradients.md and silhouette_gradients.png.

    python experiments/silhouette_gradients.py
    python experiments/silhouette_gradients.py --smoke
"""

import os

import jax.numpy as jnp
import numpy as np
from _common import (
    markdown_table,
    parser,
    prepare_out,
    pyplot,
    save_figure,
    write_json,
    write_markdown,
)
from _timing import machine_info
from tqdm import tqdm

import jaxnorm
from jaxnorm.renderer import CentreTriangle, SilhouetteWalk
from jaxnorm.testing import Motion, pixel_length, silhouette_gradient_ratios

DISTANCE = 4.0
FOV_Y = 40.0
RULES = {"nvdiffrast (CentreTriangle)": CentreTriangle(), "silhouette walk": SilhouetteWalk()}


def measure(level: int, size: int, rule, samples: int) -> dict:
    source = jaxnorm.load_mesh(f"icosphere:{level}")
    mesh = jaxnorm.Mesh(np.asarray(source.vertices, np.float32), np.asarray(source.faces))
    base = jnp.asarray(mesh.vertices)
    camera = jaxnorm.Camera(np.array([0, 0, DISTANCE], np.float32), np.zeros(3, np.float32),
                            width=size, height=size, fov_y=FOV_Y)
    step = pixel_length(camera, DISTANCE)  # one pixel at the sphere

    def scene(theta):
        return mesh.with_vertices(base + theta[None]), camera

    supersample = max(1, min(8, 2048 // size))
    (check,) = silhouette_gradient_ratios(
        scene, jnp.zeros(3, jnp.float32), [Motion(np.array([1.0, 0, 0]), step)],
        supersample=supersample, samples=samples, rule=rule, secant=True,
    )
    return {
        "faces": mesh.num_faces, "supersample": supersample, "truth": check.truth,
        "gradient": check.gradient, "ratio": check.ratio,
        "secant_ratio": check.secant / check.truth,
    }


def plot(rows, levels, sizes, path):
    plt = pyplot()
    fig, axes = plt.subplots(1, len(sizes), figsize=(4.2 * len(sizes), 3.4), squeeze=False)
    for ax, size in zip(axes[0], sizes):
        for k, name in enumerate(RULES):
            ratios = [next(r["ratio"] for r in rows if r["rule"] == name and r["level"] == lv
                           and r["size"] == size) for lv in levels]
            ax.bar(np.arange(len(levels)) + 0.38 * (k - 0.5), ratios, 0.38, label=name)
        ax.axhspan(0.9, 1.1, color="0.85", zorder=0, label="within 10 %")
        ax.axhline(1.0, color="k", lw=0.7)
        ax.set_xticks(np.arange(len(levels)),
                      [f"icosphere:{lv}\n{20 * 4 ** lv} faces" for lv in levels], fontsize=7)
        ax.set_ylim(0, 1.25)
        ax.set_title(f"{size}x{size} px: jax.grad / supersampled truth", fontsize=9)
        ax.legend(fontsize=7, loc="upper left")
    save_figure(fig, path, dpi=100)


def main(argv=None) -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--levels", type=int, nargs="+", default=[2, 3, 4, 5])
    p.add_argument("--sizes", type=int, nargs="+", default=[64, 256])
    p.add_argument("--samples", type=int, default=8, help="gradients along the motion")
    args = p.parse_args(argv)
    if args.smoke:
        args.levels, args.sizes, args.samples = [2], [32], 2
    out = prepare_out(args.out)
    cases = [(lv, size, name) for size in args.sizes for lv in args.levels for name in RULES]
    rows = []
    for level, size, name in tqdm(cases, desc="silhouette gradients", disable=None):
        rows.append({"rule": name, "level": level, "size": size,
                     **measure(level, size, RULES[name], args.samples)})
    table = []
    for size in args.sizes:
        for level in args.levels:
            row = {"mesh": f"icosphere:{level}", "pixels": f"{size}²"}
            for name in RULES:
                found = next(r for r in rows if r["rule"] == name and r["level"] == level
                             and r["size"] == size)
                row[f"{name}: grad / truth"] = found["ratio"]
                row["image secant / truth"] = found["secant_ratio"]
            table.append(row)
    columns = ["mesh", "pixels", *[f"{n}: grad / truth" for n in RULES], "image secant / truth"]
    write_json(os.path.join(out, "silhouette_gradients.json"), {
        "experiment": "silhouette_gradients", "rows": rows, "smoke": args.smoke,
        "config": {"distance": DISTANCE, "fov_y": FOV_Y, "samples": args.samples},
        "machine": machine_info(),
    })
    write_markdown(os.path.join(out, "silhouette_gradients.md"),
                   "Silhouette gradients against the supersampled coverage",
                   [("One-pixel sideways motion of a flat-coloured icosphere",
                     markdown_table(table, columns))])
    plot(rows, args.levels, args.sizes, os.path.join(out, "silhouette_gradients.png"))
    print(markdown_table(table, columns))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
