"""Coverage-conserving silhouette gradients: parts and gaps narrower than a pixel.

The scenes where the pixel-pair blend saw nothing before: a sphere with thin cones tapering
to a point (`jaxnorm.testing.spiked_sphere`), a see-through slit that parallax opens between
a near and a far plate (`parallax_slit`), and a lit outline over the same mesh (a sphere in
front of a larger sphere, both shaded). Each row is `jaxnorm.testing.silhouette_gradient_ratios`
(flat white, ambient only, unless lit; loss `sum(w * image)` with a ramp `w`; truth: the
supersampled, aliased loss's change over one pixel of motion; measured: the mean of
`jax.grad` of the antialiased render over that motion), plus two conservation checks: the
image sum of d(coverage)/ds (uniform weights) against the true change of area, for the
cones growing longer (their apexes moved) and for the slit opening (the near plate alone
moved, its far edge beyond the frame).

Writes subpixel_coverage.json, subpixel_coverage.md and, with `--maps`, the per-pixel
gradient and truth of the cone scene (subpixel_coverage_maps.npz); `--figure BEFORE.npz`
draws subpixel_coverage.png from the maps of this run and of an earlier one.

    python experiments/subpixel_coverage.py --maps
    python experiments/subpixel_coverage.py --smoke
"""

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
from _timing import machine_info
from tqdm import tqdm

import jaxnorm
from jaxnorm.testing import (
    Motion,
    parallax_slit,
    pixel_length,
    ramp_weights,
    silhouette_gradient_ratios,
    spiked_sphere,
    translated_vertices,
)

FLAT = jaxnorm.Material(ka=1.0, kd=0.0, ks=0.0, albedo=(1.0, 1.0, 1.0))
LIGHT = jaxnorm.Light([0.0, 0.0, 1.0])


# Sub-pixel placements of a scene (pixels along (0.3, 1)): the line samples' rounding at the
# ends of edges moves one placement's ratio; their mean gradient over their mean truth is
# the expectation over where the scene falls on the pixel grid.
OFFSETS = (0.0, 0.25, 0.5, 0.75)


def placements(make, size, step, supersample, mask=None, weights=None):
    """The x motion's ratio (of the vertices in `mask`, measured with `weights`) at each
    placement, and over the placements."""
    checks = []
    for offset in OFFSETS:
        mesh, camera = make()
        shift = jnp.asarray([[0.3 * offset * step, offset * step, 0.0]])
        mesh = mesh.with_vertices(jnp.asarray(mesh.vertices) + shift)
        (check,) = silhouette_gradient_ratios(
            translated_vertices(mesh, camera, mask), jnp.zeros(2),
            [Motion(np.array([1.0, 0.0]), step, weights=weights)],
            supersample=supersample, samples=4,
        )
        checks.append(check)
    ratios = [c.ratio for c in checks]
    mean = sum(c.gradient for c in checks) / sum(c.truth for c in checks)
    return {"x, placements": f"{min(ratios):.3f}-{max(ratios):.3f}", "x, mean": mean}


def ratios(scene, size, step, supersample, axes=("x", "y"), **options):
    motions = []
    if "x" in axes:
        motions.append(Motion(np.array([1.0, 0.0]), step))
    if "y" in axes:
        motions.append(Motion(np.array([0.0, 1.0]), step,
                              weights=ramp_weights(size, size, slope=(0.25, 2.0))))
    checks = silhouette_gradient_ratios(scene, jnp.zeros(2), motions, supersample=supersample,
                                        samples=4, **options)
    return {axis: c.ratio for axis, c in zip(axes, checks)}


def conservation(scene, size, step, supersample):
    """The image sum of d(coverage)/ds against the true change of area, px² per px."""
    (check,) = silhouette_gradient_ratios(
        scene, jnp.zeros(2), [Motion(np.array([1.0, 0.0]), step, weights=np.ones((size, size)))],
        supersample=supersample, samples=4,
    )
    return {"gradient": check.gradient * step, "truth": check.truth * step, "x": check.ratio}


def two_spheres_lit(size):
    back = jaxnorm.load_mesh("icosphere:4")
    unit = np.asarray(back.vertices)
    vertices = np.concatenate([0.6 * unit + [0.1, 0.0, -0.3], 0.25 * unit + [-0.1, 0.05, 0.6]])
    faces = np.concatenate([np.asarray(back.faces), np.asarray(back.faces) + len(unit)])
    normals = np.concatenate([unit, unit])  # smooth: the spheres' own normals
    mesh = jaxnorm.Mesh(vertices.astype(np.float32), faces, normals.astype(np.float32))
    front = np.arange(len(vertices)) >= len(back.vertices)
    camera = jaxnorm.Camera((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), width=size, height=size, fov_y=45.0)
    return mesh, camera, front


CASES = {
    # name: (size, supersample, what)
    "3 cones, 128 px": (128, 8, "cones"),
    "3 cones, 64 px": (64, 8, "cones"),
    "1 cone, 128 px": (128, 8, "cone1"),
    "5 cones, 128 px": (128, 8, "cone5"),
    "3 cones pointing -x, 128 px": (128, 8, "cones-x"),
    "sphere alone, 128 px": (128, 8, "sphere"),
    "slit (abutting), 128 px": (128, 24, "slit"),
    "slit (abutting), 64 px": (64, 24, "slit"),
    "slit 0.5 px, 128 px": (128, 24, "slit0.5"),
    "slit 3 px, 128 px": (128, 24, "slit3"),
    "lit sphere over sphere, 128 px": (128, 8, "lit"),
    "conservation: cones growing, 128 px": (128, 8, "grow"),
    "conservation: cones growing, 64 px": (64, 8, "grow"),
    "conservation: slit opening, 128 px": (128, 24, "open"),
    "conservation: slit opening, 64 px": (64, 24, "open"),
}


def measure(what, size, supersample):
    if what in ("cones", "cone1", "cone5", "cones-x", "sphere"):
        cones = {"cones": 3, "cone1": 1, "cone5": 5, "cones-x": 3, "sphere": 0}[what]
        pointing = -1.0 if what == "cones-x" else 1.0
        mesh, camera = spiked_sphere(size, cones=cones, pointing=pointing)
        step = pixel_length(camera, 3.0)
        row = ratios(translated_vertices(mesh, camera), size, step, supersample)
        if what in ("cones", "sphere"):
            row |= placements(lambda: spiked_sphere(size, cones=cones), size, step, supersample)
        return row
    if what.startswith("slit"):
        gap = float(what[4:] or 0.0)
        mesh, camera = parallax_slit(size, slit_px=gap)
        step = pixel_length(camera, 2.5)
        row = ratios(translated_vertices(mesh, camera), size, step, supersample)
        if what == "slit":
            row |= placements(lambda: parallax_slit(size), size, step, supersample)
        return row
    if what == "lit":
        mesh, camera, front = two_spheres_lit(size)
        return ratios(translated_vertices(mesh, camera, front), size, pixel_length(camera, 2.4),
                      supersample, axes=("x",), material=jaxnorm.Material(),
                      light=jaxnorm.Light([2.0, 2.0, 3.0]))
    if what == "grow":
        mesh, camera = spiked_sphere(size)
        step = pixel_length(camera, 3.0)
        # 10 pixels of the 128-pixel picture the scene is laid out in, inside the outline.
        apexes = np.asarray(mesh.vertices)[:, 0] > 0.4 + 10 * step * size / 128
        return conservation(
            translated_vertices(mesh, camera, apexes), size, step, supersample
        ) | placements(
            lambda: spiked_sphere(size), size, step, supersample, apexes, np.ones((size, size)))
    if what == "open":
        mesh, camera = parallax_slit(size, near_width=2.0)
        step = pixel_length(camera, 2.5)
        near = np.arange(len(mesh.vertices)) < 4
        return conservation(
            translated_vertices(mesh, camera, near), size, step, supersample
        ) | placements(
            lambda: parallax_slit(size, near_width=2.0), size, step, supersample, near,
            np.ones((size, size)))
    raise ValueError(what)


def cone_maps(size: int = 128, supersample: int = 16):
    """Per-pixel d(image)/ds of the cone scene over one pixel of x motion: the gradient (mean
    of 4 forward-mode derivatives along the motion) and the supersampled truth."""
    mesh, camera = spiked_sphere(size)
    step = pixel_length(camera, 3.0)
    base = jnp.asarray(mesh.vertices)
    fine = jaxnorm.Camera(camera.eye, camera.target, camera.up, width=size * supersample,
                          height=size * supersample, fov_y=45.0)

    def image(s, view, antialias=True):
        shifted = mesh.with_vertices(base + jnp.array([1.0, 0.0, 0.0]) * s)
        return jaxnorm.render(shifted, view, LIGHT, FLAT, antialias=antialias).image[..., 0]

    def coverage(s):
        return np.asarray(image(s, fine, False)).reshape(
            size, supersample, size, supersample).mean(axis=(1, 3))

    truth = coverage(step) - coverage(0.0)
    gradient = np.mean([
        np.asarray(jax.jvp(lambda s: image(s, camera), (jnp.float32(t),), (jnp.float32(step),))[1])
        for t in (np.arange(4) + 0.5) / 4 * step
    ], axis=0)
    return truth, gradient


def figure(after, before, path):
    plt = pyplot()
    truth = after["truth"]
    panels = [("supersampled truth", truth), ("gradient before", before["gradient"]),
              ("gradient now", after["gradient"])]
    fig, axes = plt.subplots(1, 3, figsize=(12, 4.2))
    size = truth.shape[0]
    window = (slice(40 * size // 128, 88 * size // 128), slice(70 * size // 128, 118 * size // 128))
    for ax, (title, values) in zip(axes, panels):
        # A scale for the cones (about 0.08 per pixel); the outline saturates it.
        shown = ax.imshow(values[window], cmap="RdBu_r", vmin=-0.15, vmax=0.15)
        total = values.sum()
        ax.set_title(f"{title}\nimage sum {total:+.2f} px² per px", fontsize=9)
        ax.set_xticks([]), ax.set_yticks([])
    fig.colorbar(shown, ax=axes, shrink=0.8, label="d(coverage)/ds per pixel of motion")
    save_figure(fig, path, dpi=100)


def main(argv=None) -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--maps", action="store_true", help="also save the cone scene's maps")
    p.add_argument("--figure", metavar="BEFORE.npz", help="draw the figure against these maps")
    args = p.parse_args(argv)
    out = prepare_out(args.out)
    cases = dict(list(CASES.items())[:1]) if args.smoke else CASES
    rows = []
    for name, (size, supersample, what) in tqdm(cases.items(), desc="sub-pixel coverage",
                                                disable=None):
        if args.smoke:
            size, supersample = 32, 4
        rows.append({"scene": name, **measure(what, size, supersample)})
    columns = ["scene", "x", "y", "x, placements", "x, mean", "gradient", "truth"]
    table = [{c: row.get(c, "") for c in columns} for row in rows]
    write_json(os.path.join(out, "subpixel_coverage.json"), {
        "experiment": "subpixel_coverage", "rows": rows, "smoke": args.smoke,
        "machine": machine_info(),
    })
    write_markdown(os.path.join(out, "subpixel_coverage.md"),
                   "Silhouette gradients on parts and gaps narrower than a pixel",
                   [("jax.grad / supersampled truth: x, y motion at one placement, x over "
                     "4 sub-pixel placements (range, mean); conservation: image sums of "
                     "d(coverage)/ds and the true change of area, px² per px",
                     markdown_table(table, columns))])
    print(markdown_table(table, columns))
    if args.maps or args.figure or args.smoke:
        truth, gradient = cone_maps(*((32, 4) if args.smoke else (128, 16)))
        maps = os.path.join(out, "subpixel_coverage_maps.npz")
        np.savez(maps, truth=truth, gradient=gradient)
        if args.figure or args.smoke:  # (a smoke run draws its own maps as "before")
            figure({"truth": truth, "gradient": gradient}, np.load(args.figure or maps),
                   os.path.join(out, "subpixel_coverage.png"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
