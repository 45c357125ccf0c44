"""What each normalizer's error costs on a normal-mapped surface: the perturbed normal's
angle and length errors and the image PSNR, per span method and per-pixel normalizer.

A normal map perturbs the interpolated normal at every pixel, `x T + y B + z N`, and the
result must be renormalized per pixel: the normalization the paper's methods make cheap.
Spot (its own texture coordinates, MikkTSpace-style tangents) carries the procedural bump
map of `texture_recovery.py`, sampled trilinearly, and is rendered in float32 for every
span method (the normal stage's `N`) and every normalizer of the perturbed normal
(`jaxnorm.NormalMap(..., normalizer)`): the paper's per-vector normalizers (eq. 2 exact,
eq. 4 Newton, eq. 5 Taylor) and the bisector factors of eqs. 8-9 used as
`2 v f(4 v.v - 2)`. The reference is the same scene in float64 with the classic `linear`
span method and the exact normalizer. Per-vector normalizers scale the vector and keep its
direction, so their angle error is the span method's and the filtering's; their length
error is what the shading sees (the renderer does not renormalize).

Writes normal_mapping.json, normal_mapping.md, normal_mapping.png.

    python experiments/normal_mapping.py
    python experiments/normal_mapping.py --smoke
"""

import math
import os

import jax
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
from _textured import lights, ring_cameras, spot_mesh, true_normal_map
from _timing import machine_info
from tqdm import tqdm

import jaxnorm
from jaxnorm.renderer import surface_inputs

SPAN_METHODS = {
    "linear": jaxnorm.Linear(),
    "dichotomy[eq9]": jaxnorm.Dichotomy(jaxnorm.EQ9),
    "quadratic[eq9]": jaxnorm.Quadratic(jaxnorm.EQ9),
}
NORMALIZERS = {
    "exact (eq. 2)": jaxnorm.Exact(),
    "newton (eq. 4)": jaxnorm.Newton(),
    "taylor (eq. 5)": jaxnorm.Taylor(),
    "factor eq. 8": jaxnorm.EQ8,
    "factor eq. 9": jaxnorm.EQ9,
}


def cast(tree, dtype):
    return jax.tree.map(
        lambda x: x.astype(dtype) if hasattr(x, "dtype") and jnp.issubdtype(x.dtype, jnp.floating)
        else x, tree,
    )


def scene(size, texture_size, dtype):
    mesh = cast(spot_mesh(), dtype)
    camera = cast(jax.tree.map(lambda x: x[0], ring_cameras(1, size)), dtype)
    return mesh, camera, cast(lights(camera), dtype), true_normal_map(texture_size).astype(dtype)


def shading_normals(mesh, camera, material, method):
    capacities = jaxnorm.capacities(mesh, camera)
    gbuffer = jaxnorm.rasterize(mesh, camera, capacities)
    normal = jaxnorm.pixel_normals(gbuffer, method)
    surface = surface_inputs(gbuffer, mesh, material, normal, normal.dtype)
    return np.asarray(surface.normal, np.float64), np.asarray(gbuffer.coverage)


def material_for(texels, normalizer):
    return jaxnorm.Material(ka=0.1, kd=0.7, ks=0.4, shininess=24.0,
                            albedo=np.full(3, 0.8, texels.dtype),
                            normal_map=jaxnorm.NormalMap(
                                jaxnorm.Texture(texels, jaxnorm.Trilinear()), normalizer))


def main(argv=None) -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--size", type=int, default=256)
    p.add_argument("--texture-size", type=int, default=256)
    args = p.parse_args(argv)
    if args.smoke:
        args.size, args.texture_size = 24, 16
    jax.config.update("jax_enable_x64", True)
    out = prepare_out(args.out)
    mesh64, camera64, lights64, texels64 = scene(args.size, args.texture_size, jnp.float64)
    reference_material = material_for(texels64, jaxnorm.Exact())
    reference_normals, covered = shading_normals(mesh64, camera64, reference_material,
                                                 jaxnorm.Linear())
    reference_image = np.asarray(
        jaxnorm.render(mesh64, camera64, lights64, reference_material, jaxnorm.Linear()).image
    )
    mesh, camera, light, texels = scene(args.size, args.texture_size, jnp.float32)
    rows, images = [], {}
    methods = ["linear", "dichotomy[eq9]"] if args.smoke else list(SPAN_METHODS)
    jobs = [(m, n) for m in methods for n in NORMALIZERS]
    for method_label, normalizer_label in tqdm(jobs, desc="normal mapping", disable=None):
        method, normalizer = SPAN_METHODS[method_label], NORMALIZERS[normalizer_label]
        material = material_for(texels, normalizer)
        normals, ours_covered = shading_normals(mesh, camera, material, method)
        both = covered & ours_covered
        length = np.linalg.norm(normals, axis=0)
        cosine = np.sum(normals * reference_normals, axis=0) / np.maximum(
            length * np.linalg.norm(reference_normals, axis=0), 1e-300)
        angle = np.degrees(np.arccos(np.clip(cosine, -1, 1)))[both]
        image = np.asarray(jaxnorm.render(mesh, camera, light, material, method).image)
        mse = float(np.mean((image.astype(np.float64) - reference_image) ** 2))
        rows.append({
            "span method": method_label,
            "normalizer": normalizer_label,
            "mean angle error (deg)": float(angle.mean()),
            "max angle error (deg)": float(angle.max()),
            "max length error": float(np.abs(length[both] - 1).max()),
            "mean length error": float(np.abs(length[both] - 1).mean()),
            "image PSNR (dB)": math.inf if mse == 0 else 10 * math.log10(1 / mse),
            "max pixel error": float(np.abs(image - reference_image).max()),
        })
        if method_label == "linear":
            images[normalizer_label] = image
    columns = list(rows[0])
    write_json(os.path.join(out, "normal_mapping.json"), {
        "experiment": "normal_mapping",
        "reference": "float64, linear span method, exact normalizer",
        "config": {"size": args.size, "texture_size": args.texture_size, "smoke": args.smoke,
                   "span_methods": methods, "normalizers": list(NORMALIZERS),
                   "filter": "trilinear", "seed": args.seed},
        "machine": machine_info(),
        "rows": rows,
    })
    write_markdown(
        os.path.join(out, "normal_mapping.md"),
        "Normalizers on a normal-mapped surface",
        [("Errors against float64 linear + exact",
          f"Spot with a bump normal map ({args.texture_size}^2, trilinear), one "
          f"{args.size}x{args.size} float32 view.\n\n" + markdown_table(rows, columns))],
    )
    plot(images, reference_image, os.path.join(out, "normal_mapping.png"))
    print(markdown_table(rows, columns))
    return 0


def plot(images, reference, path):
    plt = pyplot()
    fig, axes = plt.subplots(2, len(images), figsize=(2.6 * len(images), 5.4))
    for col, (label, image) in enumerate(images.items()):
        axes[0, col].imshow(np.clip(image, 0, 1))
        axes[0, col].set_title(label, fontsize=8)
        error = np.abs(image - reference).max(axis=-1)
        shown = axes[1, col].imshow(error, cmap="magma", vmin=0, vmax=max(error.max(), 1e-6))
        axes[1, col].set_title(f"|error|, max {error.max():.2g}", fontsize=8)
        fig.colorbar(shown, ax=axes[1, col], fraction=0.046)
        for row in (0, 1):
            axes[row, col].set_axis_off()
    fig.suptitle("linear span normals, each normalizer of the perturbed normal", fontsize=9)
    save_figure(fig, path, dpi=90)


if __name__ == "__main__":
    raise SystemExit(main())
