"""Recover an albedo texture and a normal map of a real mesh from rendered views by gradient
descent through `jaxnorm.render` (nvdiffrast's best-known demo, on Keenan Crane's Spot).

Targets: Spot (CC0, the tests' copy, with its own texture coordinates) textured with a
procedural albedo texture (coloured checks, stripes and dots) and, in the second fit, a
procedural tangent-space normal map (bumps), rendered from `--views` cameras around it
(elevations alternating +-25 degrees) lit by a light that follows each camera plus a fixed
directional light. The fits start from a grey texture and a flat normal map and run Adam
(optax) on the texels (clipped to `[0, 1]` after each step) against the mean squared image
error over all views; both maps are sampled with trilinear mip-mapping (the level of detail
from the analytic UV derivatives). Recorded against the iterations: the image PSNR over the
training views and the texture's error over the texels the views see (a texel is seen when
the first gradient reaches it): the albedo's PSNR, the normal map's mean angle error in
degrees. Two held-out views are rendered at the end.

Writes texture_recovery.json, texture_recovery.md, texture_recovery.png,
texture_recovery_maps.png.

    python experiments/texture_recovery.py
    python experiments/texture_recovery.py --smoke
"""

import math
import os
import sys
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax
from _common import (
    markdown_table,
    parser,
    prepare_out,
    pyplot,
    save_figure,
    write_json,
    write_markdown,
)
from _textured import lights, ring_cameras, spot_mesh, true_albedo, true_normal_map
from _timing import machine_info
from tqdm import tqdm

import jaxnorm


def psnr(a, b) -> float:
    mse = float(np.mean((np.asarray(a, np.float64) - np.asarray(b, np.float64)) ** 2))
    return math.inf if mse == 0 else 10 * math.log10(1 / mse)


def decoded(texels):
    n = 2 * np.asarray(texels, np.float64) - 1
    return n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)


def mean_angle_deg(a, b, mask) -> float:
    cos = np.clip(np.sum(decoded(a) * decoded(b), -1), -1, 1)
    return float(np.degrees(np.arccos(cos))[mask].mean())


def seen_texels(mesh, cameras, capacities, shape) -> np.ndarray:
    """`(h, w)` bool: the texels a bilinear lookup at some covered pixel of some view reads
    (the four around each pixel's texture coordinates, wrapped). Texels outside it get
    gradients only through the coarse mip levels, which no view resolves."""
    h, w = shape
    seen = np.zeros(shape, bool)
    for k in range(cameras.eye.shape[0]):
        camera = jax.tree.map(lambda x, k=k: x[k], cameras)
        gbuffer = jaxnorm.rasterize(mesh, camera, capacities)
        uv = np.asarray(jaxnorm.interpolate_attributes(mesh.uvs, gbuffer, mesh.faces).value)
        uv = uv[:, np.asarray(gbuffer.coverage)]
        x, y = (uv[0] % 1) * w - 0.5, (uv[1] % 1) * h - 0.5
        for dx in (0, 1):
            for dy in (0, 1):
                seen[(np.floor(y).astype(int) + dy) % h, (np.floor(x).astype(int) + dx) % w] = True
    return seen


def fit(name, make_material, truth, start, mesh, cameras, capacities, steps, learning_rate,
        record_every):
    """Adam on the texels of one map; returns the history, the recovered texels and the
    seen-texel mask."""

    def images(texels):
        return jaxnorm.render_views(mesh, cameras, lights, make_material(texels),
                                    capacities=capacities).image

    target = images(jnp.asarray(truth))

    @eqx.filter_jit
    def loss_and_grad(texels):
        return jax.value_and_grad(lambda t: jnp.mean((images(t) - target) ** 2))(texels)

    optimizer = optax.adam(learning_rate)

    @eqx.filter_jit
    def update(texels, state, grad):
        updates, state = optimizer.update(grad, state, texels)
        return jnp.clip(optax.apply_updates(texels, updates), 0, 1), state

    texels = jnp.asarray(start)
    state = optimizer.init(texels)
    history = []
    started = time.perf_counter()
    seen = seen_texels(mesh, cameras, capacities, truth.shape[:2])
    for step in tqdm(range(steps + 1), desc=name, disable=None):
        loss, grad = loss_and_grad(texels)
        if step % record_every == 0 or step == steps:
            # The loss is the mean squared error over every pixel of every view.
            mse = float(loss)
            entry = {"step": step, "loss": mse,
                     "image_psnr_db": math.inf if mse == 0 else 10 * math.log10(1 / mse)}
            if name == "albedo":
                entry["texture_psnr_db"] = psnr(np.asarray(texels)[seen], truth[seen])
            else:
                entry["normal_angle_error_deg"] = mean_angle_deg(texels, truth, seen)
            history.append(entry)
            print(f"{name} step {step}: image PSNR {entry['image_psnr_db']:.2f} dB, "
                  f"{time.perf_counter() - started:.0f} s", file=sys.stderr, flush=True)
        if step < steps:
            texels, state = update(texels, state, grad)
    fitted = np.asarray(images(texels))
    return history, np.asarray(texels), seen, np.asarray(target), fitted


def main(argv=None) -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--size", type=int, default=256, help="image size of each view (pixels)")
    p.add_argument("--texture-size", type=int, default=128)
    p.add_argument("--views", type=int, default=8)
    p.add_argument("--steps", type=int, default=250)
    p.add_argument("--learning-rate", type=float, default=0.02)
    args = p.parse_args(argv)
    if args.smoke:
        args.size, args.texture_size, args.views, args.steps = 24, 16, 8, 3
    out = prepare_out(args.out)
    mesh = spot_mesh()
    cameras = ring_cameras(args.views, args.size)
    held_out = ring_cameras(2, args.size, offset=0.3 + np.pi / args.views)
    capacities = jaxnorm.capacities(mesh, cameras)
    held_caps = jaxnorm.capacities(mesh, held_out)
    record_every = max(1, args.steps // 30)
    size = args.texture_size
    albedo_truth = true_albedo(size)
    normal_truth = true_normal_map(size)

    def albedo_material(texels):
        return jaxnorm.Material(ka=0.3, kd=0.7, ks=0.2, shininess=24.0,
                                albedo_map=jaxnorm.Texture(texels, jaxnorm.Trilinear()))

    def normal_material(texels):
        return jaxnorm.Material(ka=0.1, kd=0.7, ks=0.4, shininess=24.0,
                                albedo=np.full(3, 0.8, np.float32),
                                normal_map=jaxnorm.NormalMap(
                                    jaxnorm.Texture(texels, jaxnorm.Trilinear())))

    runs = {}
    for name, make, truth, start in (
        ("albedo", albedo_material, albedo_truth, np.full_like(albedo_truth, 0.5)),
        ("normal map", normal_material, normal_truth,
         np.broadcast_to(np.float32([0.5, 0.5, 1.0]), normal_truth.shape).copy()),
    ):
        history, recovered, seen, target, fitted = fit(
            name, make, truth, start, mesh, cameras, capacities, args.steps,
            args.learning_rate, record_every,
        )

        def render(texels, views, caps, make=make):
            return np.asarray(jaxnorm.render_views(mesh, views, lights, make(jnp.asarray(texels)),
                                                   capacities=caps).image)

        held_target, held_recovered = render(truth, held_out, held_caps), render(
            recovered, held_out, held_caps)
        runs[name] = {
            "history": history,
            "seen_texel_fraction": float(seen.mean()),
            "held_out_psnr_db": psnr(held_recovered, held_target),
            "start_held_out_psnr_db": psnr(render(start, held_out, held_caps), held_target),
            "_pictures": {
                "truth": truth, "start": start, "recovered": recovered, "seen": seen,
                "target": target[0], "fitted": fitted[0],
                "held_target": held_target[0], "held_recovered": held_recovered[0],
            },
        }

    plot_history(runs, os.path.join(out, "texture_recovery.png"))
    plot_maps(runs, os.path.join(out, "texture_recovery_maps.png"))
    summary = []
    for name, run in runs.items():
        first, last = run["history"][0], run["history"][-1]
        row = {
            "map": name,
            "steps": last["step"],
            "start image PSNR (dB)": first["image_psnr_db"],
            "final image PSNR (dB)": last["image_psnr_db"],
            "held-out PSNR (dB)": run["held_out_psnr_db"],
            "seen texels": run["seen_texel_fraction"],
        }
        if name == "albedo":
            row["texture PSNR, start -> final (dB)"] = (
                f"{first['texture_psnr_db']:.2f} -> {last['texture_psnr_db']:.2f}")
        else:
            row["normal angle error, start -> final (deg)"] = (
                f"{first['normal_angle_error_deg']:.2f} -> {last['normal_angle_error_deg']:.2f}")
        summary.append(row)
    payload = {
        "experiment": "texture_recovery",
        "config": {"size": args.size, "texture_size": size, "views": args.views,
                   "steps": args.steps, "learning_rate": args.learning_rate,
                   "filter": "trilinear", "seed": args.seed, "smoke": args.smoke},
        "machine": machine_info(),
        "runs": {name: {k: v for k, v in run.items() if not k.startswith("_")}
                 for name, run in runs.items()},
    }
    write_json(os.path.join(out, "texture_recovery.json"), payload)
    columns = list(dict.fromkeys(k for row in summary for k in row))
    write_markdown(
        os.path.join(out, "texture_recovery.md"),
        "Texture and normal-map recovery on Spot",
        [("Summary", f"{args.views} views of {args.size}x{args.size} pixels, a "
                     f"{size}x{size} map, Adam (lr {args.learning_rate}), trilinear filtering."
                     "\n\n" + markdown_table(summary, columns))],
    )
    print(markdown_table(summary, columns))
    return 0


def plot_history(runs, path):
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    for name, run in runs.items():
        steps = [h["step"] for h in run["history"]]
        axes[0].plot(steps, [h["image_psnr_db"] for h in run["history"]], label=name)
    albedo = runs["albedo"]["history"]
    axes[1].plot([h["step"] for h in albedo], [h["texture_psnr_db"] for h in albedo], "C0")
    normal = runs["normal map"]["history"]
    axes[2].plot([h["step"] for h in normal], [h["normal_angle_error_deg"] for h in normal], "C1")
    axes[0].set_title("image PSNR, training views (dB)", fontsize=9)
    axes[1].set_title("albedo: texture PSNR, seen texels (dB)", fontsize=9)
    axes[2].set_title("normal map: mean angle error, seen (deg)", fontsize=9)
    axes[0].legend()
    for ax in axes:
        ax.set_xlabel("Adam step")
    save_figure(fig, path, dpi=90)


def plot_maps(runs, path):
    plt = pyplot()
    columns = ("truth", "start", "recovered", "target", "fitted", "held_target",
               "held_recovered")
    titles = ("true map", "start", "recovered map", "target view", "fitted view",
              "held-out target", "held-out fitted")
    fig, axes = plt.subplots(2, len(columns), figsize=(2.3 * len(columns), 5))
    for row, (name, run) in enumerate(runs.items()):
        pictures = run["_pictures"]
        for col, key in enumerate(columns):
            image = np.asarray(pictures[key], np.float64)
            if key in ("truth", "start", "recovered"):
                image = np.where(pictures["seen"][..., None], image, image * 0.35)[::-1]
            axes[row, col].imshow(np.clip(image, 0, 1), interpolation="nearest")
            axes[row, col].set_axis_off()
            axes[row, col].set_title(f"{name}: {titles[col]}", fontsize=7)
    fig.suptitle("maps shown with v up; texels no view sees are darkened", fontsize=8)
    save_figure(fig, path, dpi=90)


if __name__ == "__main__":
    raise SystemExit(main())
