"""Shape and pose from images: fit geometry through the renderer's silhouette gradients.

Two inverse problems, each solved twice: with `render(..., antialias=True)` (the default:
silhouette edges are blended by their coverage, so gradients reach vertex positions and pose
through the object's outline) and with `antialias=False` (hard coverage: only the shading of
covered pixels carries a gradient). Target and model images come from the same renderer
setting, so the runs differ only in the gradient the model gets.

1. Pose. An asymmetric bumpy ellipsoid (icosphere:3 with seeded Gaussian bumps) is moved by
   `v -> s R v + t` (scale `s`, rotation `R` from an axis-angle vector by Rodrigues' formula,
   translation `t`). Its vertex normals are recomputed from the moved vertices
   (`jaxnorm.vertex_normals`). Target images of the true pose from 4 views (`--pose-views`)
   (`jaxnorm.render_views`); the model starts from a seeded wrong pose and Adam (optax)
   minimises the mean squared image error over the 7 pose parameters.
2. Shape. A unit icosphere:3 is deformed into a target ellipsoid with semi-axes (1.25, 0.8,
   0.95) through free per-vertex offsets (642 x 3 parameters), from 6 views
   (`--shape-views`), with a uniform (umbrella) Laplacian regulariser on the offsets that
   keeps the deformation smooth; vertex normals are recomputed at every step. Reported: the
   semi-axes of the least-squares ellipsoid through the recovered vertices beside the true
   ones, the symmetric surface Chamfer distance to the target (mean point-to-surface distance
   of 4000 points spread over each surface, both ways: what images can observe) and the
   vertex Chamfer distance (nearest vertex, both ways: it also counts vertices sliding along
   the surface, which no image shows).
3. Spot from silhouettes. Keenan Crane's Spot (CC0, the tests' copy) stretched by
   `SPOT_SCALE` per axis is recovered from flat white images (its silhouettes alone) through
   per-vertex offsets of the unstretched Spot, with the same regulariser; reported: the
   recovered stretch (extent ratios) and the surface Chamfer distance.

Adam's rate decays along a cosine to 1 % of its start. `--smoke` (tiny images, 3 steps,
2 views) runs the pose with antialiasing and the shape without, one compilation each.

Writes shape_pose.json, shape_pose.md, shape_pose_convergence.png and shape_pose_images.png.

    python experiments/shape_pose.py
    python experiments/shape_pose.py --smoke
"""

import dataclasses
import os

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
from _timing import machine_info
from tqdm import tqdm

import jaxnorm

TRUE_POSE = {"translation": (0.12, -0.08, 0.1), "axis_angle_deg": (8.0, 22.0, -6.0), "scale": 0.9}
START_SPREAD = {"translation": 0.18, "rotation_deg": 18.0, "log_scale": 0.15}
TARGET_SEMI_AXES = (1.25, 0.8, 0.95)
MATERIAL = dict(ka=0.15, kd=0.7, ks=0.3, shininess=16.0, albedo=(0.85, 0.65, 0.45))
# Three white-ish directional lights (towards the light), so every view sees lit surface.
LIGHTS = ((0.6, 0.8, 1.0), (-1.0, 0.3, 0.2), (0.1, -0.7, -0.8))
LIGHT_COLOURS = ((0.8, 0.8, 0.8), (0.45, 0.45, 0.5), (0.35, 0.35, 0.3))
CAMERA_DISTANCE = 3.5
SPOT = os.path.join(os.path.dirname(__file__), "..", "tests", "data", "meshes", "spot.obj")
SPOT_SCALE = (1.2, 0.85, 1.1)


# --------------------------------------------------------------------------- scene pieces


def ring_cameras(num_views: int, size: int) -> jaxnorm.Camera:
    """`num_views` cameras around the origin (azimuths evenly spread, elevations alternating
    +-25 deg), stacked into one batched `Camera` for `render_views`."""
    cameras = []
    for k in range(num_views):
        azimuth = 2 * np.pi * k / num_views + 0.3
        elevation = np.radians(25.0 if k % 2 == 0 else -25.0)
        eye = CAMERA_DISTANCE * np.array(
            [
                np.cos(elevation) * np.sin(azimuth),
                np.sin(elevation),
                np.cos(elevation) * np.cos(azimuth),
            ],
            np.float32,
        )
        cameras.append(
            jaxnorm.Camera(
                eye,
                np.zeros(3, np.float32),
                np.array([0, 1, 0], np.float32),
                width=size,
                height=size,
                fov_y=40.0,
            )
        )
    return jax.tree.map(lambda *leaves: jnp.stack(leaves), *cameras)


def scene_lights() -> jaxnorm.Light:
    return jaxnorm.Light(
        np.asarray(LIGHTS, np.float32), np.asarray(LIGHT_COLOURS, np.float32), directional=True
    )


def scene_material() -> jaxnorm.Material:
    return jaxnorm.Material(**{k: np.asarray(v, np.float32) for k, v in MATERIAL.items()})


def sphere(level: int) -> tuple[np.ndarray, np.ndarray]:
    base = jaxnorm.load_mesh(f"icosphere:{level}")
    return np.asarray(base.vertices, np.float32), np.asarray(base.faces, np.int32)


def bumpy_ellipsoid(level: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """An object without symmetries (so every pose parameter is observable): an ellipsoid
    with semi-axes (1, 0.75, 0.6) and four seeded Gaussian bumps of height 0.12-0.3."""
    vertices, faces = sphere(level)
    rng = np.random.default_rng(seed)
    centres = rng.normal(size=(4, 3))
    centres /= np.linalg.norm(centres, axis=1, keepdims=True)
    heights = rng.uniform(0.12, 0.3, size=4)
    radius = 1 + np.sum(
        heights * np.exp(-np.sum((vertices[:, None] - centres[None]) ** 2, -1) / 0.15), axis=1
    )
    return (vertices * radius[:, None] * np.array([1.0, 0.75, 0.6])).astype(np.float32), faces


@dataclasses.dataclass(frozen=True)
class SmoothSurface:
    """The fixed connectivity of a smooth mesh whose vertices move: faces and the edge topology
    antialiasing needs (`Mesh.opposite`, built once on the host from the concrete faces).

    `mesh(vertices)` is the `Mesh` for `(V, 3)` vertices, which may be traced, with vertex
    normals recomputed from them (`jaxnorm.vertex_normals`), so shading follows the shape."""

    faces: np.ndarray
    opposite: jax.Array

    @classmethod
    def from_faces(cls, vertices: np.ndarray, faces: np.ndarray) -> "SmoothSurface":
        return cls(faces, jaxnorm.Mesh(vertices, faces).opposite)

    def mesh(self, vertices: jax.Array) -> jaxnorm.Mesh:
        normals = jaxnorm.vertex_normals(vertices, self.faces)
        return jaxnorm.Mesh(vertices, self.faces, normals, opposite=self.opposite)

    def meshes(self, vertex_sets) -> list[jaxnorm.Mesh]:
        """`mesh` for concrete vertex arrays, compiled once (eager normals go op by op)."""
        compiled = jax.jit(self.mesh)
        return [compiled(jnp.asarray(v)) for v in vertex_sets]


SIZES = ("spans", "fragments", "span_length", "antialias_pairs")


def union_capacities(meshes, cameras, headroom: float = 1.6) -> jaxnorm.Capacities:
    """Capacities covering every mesh in `meshes` seen by every camera, with room for the
    scene to grow while the optimiser moves it (an overflow stops the run with the renderer's
    capacity error rather than dropping work)."""
    each = [jaxnorm.capacities(mesh, cameras) for mesh in meshes]
    sizes = {}
    for field in SIZES:
        values = [getattr(c, field) for c in each]
        sizes[field] = None if None in values else int(headroom * max(values))
    return each[0]._replace(near_clipping=any(c.near_clipping for c in each), **sizes)


def render_images(mesh, cameras, capacities, antialias: bool, material=None) -> jax.Array:
    """`(B, H, W, 3)` images of `mesh` from every camera (shaded by `scene_material()`
    unless another material is given)."""
    return jaxnorm.render_views(
        mesh,
        cameras,
        scene_lights(),
        scene_material() if material is None else material,
        capacities=capacities,
        antialias=antialias,
    ).image


# --------------------------------------------------------------------------- pose


def rotation_matrix(axis_angle: jax.Array) -> jax.Array:
    """Rodrigues' formula `R = I + A K + B K^2` for the axis-angle vector `w` (radians), `K` the
    cross-product matrix of `w`, `A = sin(theta)/theta`, `B = (1 - cos(theta))/theta^2`; Taylor
    series below theta^2 = 1e-6 so that value and gradient are finite at `w = 0`."""
    theta2 = jnp.dot(axis_angle, axis_angle)
    small = theta2 < 1e-6
    theta = jnp.sqrt(jnp.where(small, 1.0, theta2))
    a = jnp.where(small, 1 - theta2 / 6, jnp.sin(theta) / theta)
    b = jnp.where(small, 0.5 - theta2 / 24, (1 - jnp.cos(theta)) / jnp.where(small, 1.0, theta2))
    x, y, z = axis_angle
    k = jnp.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]], axis_angle.dtype)
    return jnp.eye(3, dtype=axis_angle.dtype) + a * k + b * (k @ k)


def apply_pose(vertices: jax.Array, pose: dict) -> jax.Array:
    rotation = rotation_matrix(pose["axis_angle"])
    return jnp.exp(pose["log_scale"]) * vertices @ rotation.T + pose["translation"]


def pose_to_arrays(translation, axis_angle_deg, scale) -> dict:
    return {
        "translation": jnp.asarray(translation, jnp.float32),
        "axis_angle": jnp.radians(jnp.asarray(axis_angle_deg, jnp.float32)),
        "log_scale": jnp.log(jnp.asarray(scale, jnp.float32)),
    }


def pose_values(pose: dict) -> dict:
    return {
        "translation": [float(v) for v in np.asarray(pose["translation"])],
        "axis_angle_deg": [float(v) for v in np.degrees(np.asarray(pose["axis_angle"]))],
        "scale": float(np.exp(np.asarray(pose["log_scale"]))),
    }


def pose_errors(pose: dict, true: dict) -> dict:
    relative = (
        np.asarray(rotation_matrix(pose["axis_angle"]))
        @ np.asarray(rotation_matrix(true["axis_angle"])).T
    )
    cosine = np.clip((np.trace(relative) - 1) / 2, -1.0, 1.0)
    return {
        "translation_error": float(np.linalg.norm(pose["translation"] - true["translation"])),
        "rotation_error_deg": float(np.degrees(np.arccos(cosine))),
        "scale_error": float(abs(np.exp(pose["log_scale"]) - np.exp(true["log_scale"]))),
    }


def start_pose(true: dict, seed: int) -> dict:
    """The true pose pushed away by a seeded offset of fixed size in every parameter."""
    rng = np.random.default_rng(seed)

    def direction(n):
        v = rng.normal(size=n)
        return v / np.linalg.norm(v)

    return {
        "translation": true["translation"]
        + jnp.asarray(START_SPREAD["translation"] * direction(3), jnp.float32),
        "axis_angle": true["axis_angle"]
        + jnp.asarray(np.radians(START_SPREAD["rotation_deg"]) * direction(3), jnp.float32),
        "log_scale": true["log_scale"]
        + jnp.float32(START_SPREAD["log_scale"] * rng.choice([-1, 1])),
    }


# --------------------------------------------------------------------------- shape


def umbrella_laplacian(faces: np.ndarray, num_vertices: int):
    """The uniform Laplacian `(L x)_i = x_i - mean of x_j over the mesh neighbours j of i`,
    as a function of `(V, 3)` arrays (edges gathered on the host once)."""
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edges = np.unique(np.sort(edges, axis=1), axis=0)
    source = np.concatenate([edges[:, 0], edges[:, 1]])
    neighbour = np.concatenate([edges[:, 1], edges[:, 0]])
    degree = np.bincount(source, minlength=num_vertices).astype(np.float32)

    def laplacian(x: jax.Array) -> jax.Array:
        summed = jax.ops.segment_sum(x[neighbour], source, num_segments=num_vertices)
        return x - summed / degree[:, None]

    return laplacian


def fitted_semi_axes(vertices: np.ndarray) -> list[float]:
    """Semi-axes of the axis-aligned centred ellipsoid `p x^2 + q y^2 + r z^2 = 1` fitted to the
    points by least squares."""
    coefficients, *_ = np.linalg.lstsq(vertices**2, np.ones(len(vertices)), rcond=None)
    return [float(1 / np.sqrt(max(c, 1e-12))) for c in coefficients]


def vertex_chamfer(a: np.ndarray, b: np.ndarray) -> float:
    """Symmetric Chamfer distance between two vertex sets: the mean nearest-vertex distance
    from a to b and b to a. It also counts vertices sliding along the surface, which images
    cannot observe (up to about half an edge: 0.05 on icosphere:3)."""
    distances = np.linalg.norm(a[:, None] - b[None], axis=-1)
    return float(0.5 * (distances.min(1).mean() + distances.min(0).mean()))


def closest_on_triangles(points: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray):
    """`(N,)` distance from each point `(N, 3)` to its triangle `a, b, c` `(N, 3)` each
    (Ericson, Real-Time Collision Detection, 5.1.5: the Voronoi regions of the corners,
    edges and face)."""
    ab, ac, ap = b - a, c - a, points - a
    d1, d2 = np.sum(ab * ap, -1), np.sum(ac * ap, -1)
    bp = points - b
    d3, d4 = np.sum(ab * bp, -1), np.sum(ac * bp, -1)
    cp = points - c
    d5, d6 = np.sum(ab * cp, -1), np.sum(ac * cp, -1)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denominator = va + vb + vc
        v_face, w_face = vb / denominator, vc / denominator
        t_ab = d1 / (d1 - d3)
        t_ac = d2 / (d2 - d6)
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    closest = a + v_face[:, None] * ab + w_face[:, None] * ac
    regions = [
        (d1 <= 0) & (d2 <= 0), (d3 >= 0) & (d4 <= d3), (d6 >= 0) & (d5 <= d6),
        (vc <= 0) & (d1 >= 0) & (d3 <= 0), (vb <= 0) & (d2 >= 0) & (d6 <= 0),
        (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0),
    ]
    candidates = [a, b, c, a + t_ab[:, None] * ab, a + t_ac[:, None] * ac,
                  b + t_bc[:, None] * (c - b)]
    done = np.zeros(len(points), bool)
    for region, candidate in zip(regions, candidates):
        take = region & ~done
        closest[take] = candidate[take]
        done |= region
    return np.linalg.norm(points - closest, axis=-1)


def surface_distance(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray,
                     candidates: int = 24) -> np.ndarray:
    """`(N,)` distance from each point to the triangle mesh (exact point-to-triangle
    distances to the `candidates` triangles of nearest centroid)."""
    from scipy.spatial import cKDTree

    triangles = vertices[faces]
    _, nearest = cKDTree(triangles.mean(axis=1)).query(points, k=min(candidates, len(faces)))
    nearest = nearest.reshape(len(points), -1)
    repeated = np.repeat(points, nearest.shape[1], axis=0)
    corners = triangles[nearest.reshape(-1)]
    distance = closest_on_triangles(repeated, corners[:, 0], corners[:, 1], corners[:, 2])
    return distance.reshape(nearest.shape).min(axis=1)


def surface_samples(vertices: np.ndarray, faces: np.ndarray, count: int, seed: int):
    """`count` points spread uniformly over the mesh surface (area-weighted, seeded)."""
    rng = np.random.default_rng(seed)
    triangles = vertices[faces]
    area = 0.5 * np.linalg.norm(np.cross(triangles[:, 1] - triangles[:, 0],
                                         triangles[:, 2] - triangles[:, 0]), axis=-1)
    chosen = rng.choice(len(faces), size=count, p=area / area.sum())
    u, v = rng.random(count), rng.random(count)
    flip = u + v > 1
    u, v = np.where(flip, 1 - u, u), np.where(flip, 1 - v, v)
    t = triangles[chosen]
    return t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])


def surface_chamfer(a: np.ndarray, b: np.ndarray, faces_a: np.ndarray, faces_b: np.ndarray,
                    count: int = 4000, seed: int = 0) -> float:
    """Symmetric surface Chamfer distance: the mean distance from points spread over each
    surface to the other surface, averaged over both directions (what images can observe:
    vertices sliding along the surface do not change it)."""
    there = surface_distance(surface_samples(a, faces_a, count, seed), b, faces_b)
    back = surface_distance(surface_samples(b, faces_b, count, seed + 1), a, faces_a)
    return float(0.5 * (there.mean() + back.mean()))


# --------------------------------------------------------------------------- optimisation


def adam_fit(loss, params, truth, learning_rate: float, steps: int, record, desc: str):
    """Adam on `loss(params, target) -> (value, images)` from `params`, the target images being
    those of the parameters `truth`; `record(params)` gives the metrics logged per step. One
    compiled step serves the whole run (the target images come from it too). Returns the final
    parameters, the history (one dict per step, step 0 first) and the target, start and final
    images."""
    # Cosine decay to 1 % of the rate: large steps early, fine convergence at the end.
    optimizer = optax.adam(optax.cosine_decay_schedule(learning_rate, max(steps, 1), alpha=0.01))

    @eqx.filter_jit
    def step(params, state, target):
        (value, images), grads = jax.value_and_grad(loss, has_aux=True)(params, target)
        updates, state = optimizer.update(grads, state, params)
        finite = jnp.all(jnp.stack([jnp.all(jnp.isfinite(g)) for g in jax.tree.leaves(grads)]))
        return optax.apply_updates(params, updates), state, value, images, finite

    state = optimizer.init(params)
    shape = jax.eval_shape(lambda p: loss(p, jnp.zeros(()))[1], truth)  # traced, not compiled
    # `render_views` returns arrays on its device mesh, so every output of `step` lives there;
    # inputs placed there from the start keep one compiled step (a jit's cache key includes
    # its arguments' shardings: uncommitted start values would compile it twice more).
    params, state, truth, zeros = jax.device_put(
        (params, state, truth, jnp.zeros(shape.shape, shape.dtype)),
        jax.sharding.NamedSharding(jaxnorm.renderer.views_mesh(), jax.sharding.PartitionSpec()),
    )
    target = step(truth, state, zeros)[3]
    history = []
    for k in tqdm(range(steps + 1), desc=desc, leave=False, disable=None):
        new_params, new_state, value, images, finite = step(params, state, target)
        if not bool(finite):
            raise FloatingPointError(f"{desc}: non-finite gradient at step {k}.")
        history.append({"step": k, "loss": float(value), **record(params)})
        if k == 0:
            start_images = images
        if k < steps:
            params, state = new_params, new_state
    return params, history, {"target": target, "start": start_images, "recovered": images}


def pose_experiment(args, antialias: bool) -> dict:
    vertices, faces = bumpy_ellipsoid(3, args.seed)
    cameras = ring_cameras(args.pose_views, args.size)
    true = pose_to_arrays(**TRUE_POSE)
    start = start_pose(true, args.seed + 1)
    surface = SmoothSurface.from_faces(vertices, faces)
    meshes = surface.meshes([apply_pose(vertices, p) for p in (true, start)])
    capacities = union_capacities(meshes, cameras)

    def loss(pose, target):
        images = render_images(
            surface.mesh(apply_pose(vertices, pose)), cameras, capacities, antialias
        )
        return jnp.mean((images - target) ** 2), images

    recovered, history, images = adam_fit(
        loss,
        start,
        true,
        args.pose_lr,
        args.pose_steps,
        lambda p: pose_errors(p, true),
        f"pose (antialias={antialias})",
    )
    return {
        "antialias": antialias,
        "true": pose_values(true),
        "start": pose_values(start),
        "recovered": pose_values(recovered),
        "start_errors": pose_errors(start, true),
        "errors": pose_errors(recovered, true),
        "history": history,
        "images": images,
    }


def deformation_fit(vertices, faces, target_vertices, cameras, *, antialias: bool, material,
                    laplacian_weight: float, learning_rate: float, steps: int, record,
                    desc: str):
    """Per-vertex offsets of `vertices` fitted by Adam to the images of `target_vertices`
    from `cameras` (mean squared image error plus `laplacian_weight` times the mean squared
    umbrella Laplacian of the offsets). Returns the recovered vertices, the history and the
    images (as `adam_fit`)."""
    surface = SmoothSurface.from_faces(vertices, faces)
    capacities = union_capacities(surface.meshes((vertices, target_vertices)), cameras)
    laplacian = umbrella_laplacian(faces, len(vertices))

    def loss(offsets, target):
        mesh = surface.mesh(vertices + offsets)
        images = render_images(mesh, cameras, capacities, antialias, material)
        image_term = jnp.mean((images - target) ** 2)
        smooth_term = jnp.mean(jnp.sum(laplacian(offsets) ** 2, axis=-1))
        return image_term + laplacian_weight * smooth_term, images

    offsets, history, images = adam_fit(
        loss,
        jnp.zeros(vertices.shape, jnp.float32),
        jnp.asarray(target_vertices - vertices),
        learning_rate,
        steps,
        lambda offsets: record(vertices + np.asarray(offsets)),
        desc,
    )
    return vertices + np.asarray(offsets), history, images


def shape_experiment(args, antialias: bool) -> dict:
    vertices, faces = sphere(3)
    target_vertices = vertices * np.asarray(TARGET_SEMI_AXES, np.float32)

    def record(current):
        return {
            "chamfer": surface_chamfer(current, target_vertices, faces, faces, count=1000),
            "vertex_chamfer": vertex_chamfer(current, target_vertices),
            "semi_axes": fitted_semi_axes(current),
        }

    recovered, history, images = deformation_fit(
        vertices, faces, target_vertices, ring_cameras(args.shape_views, args.size),
        antialias=antialias, material=scene_material(), laplacian_weight=args.laplacian_weight,
        learning_rate=args.shape_lr, steps=args.shape_steps, record=record,
        desc=f"shape (antialias={antialias})",
    )
    return {
        "antialias": antialias,
        "true_semi_axes": list(TARGET_SEMI_AXES),
        "start_semi_axes": fitted_semi_axes(vertices),
        "recovered_semi_axes": fitted_semi_axes(recovered),
        "start_chamfer": surface_chamfer(vertices, target_vertices, faces, faces),
        "chamfer": surface_chamfer(recovered, target_vertices, faces, faces),
        "start_vertex_chamfer": vertex_chamfer(vertices, target_vertices),
        "vertex_chamfer": vertex_chamfer(recovered, target_vertices),
        "history": history,
        "images": images,
    }


def spot_vertices() -> tuple[np.ndarray, np.ndarray]:
    """Keenan Crane's Spot (CC0; the tests' copy), centred, its longest side 2 units."""
    mesh = jaxnorm.load_mesh(SPOT)
    vertices = np.asarray(mesh.vertices, np.float64)
    vertices -= (vertices.max(0) + vertices.min(0)) / 2
    vertices *= 2 / np.ptp(vertices, axis=0).max()
    return vertices.astype(np.float32), np.asarray(mesh.faces, np.int32)


def silhouette_material() -> jaxnorm.Material:
    """Flat white: the image is the coverage (the silhouette) alone."""
    return jaxnorm.Material(np.float32(1.0), np.float32(0.0), np.float32(0.0),
                            np.float32(1.0), np.ones(3, np.float32))


def spot_experiment(args, antialias: bool) -> dict:
    """Spot stretched non-uniformly (`SPOT_SCALE` per axis) recovered from its silhouettes
    alone (flat white images from `--shape-views` views) through per-vertex offsets of the
    undeformed Spot, with the same Laplacian regulariser as the ellipsoid."""
    vertices, faces = spot_vertices()
    target_vertices = vertices * np.asarray(SPOT_SCALE, np.float32)

    def extents(points):
        return [float(e) for e in np.ptp(points, axis=0) / np.ptp(vertices, axis=0)]

    def record(current):
        return {"chamfer": surface_chamfer(current, target_vertices, faces, faces, count=1000),
                "scale": extents(current)}

    recovered, history, images = deformation_fit(
        vertices, faces, target_vertices, ring_cameras(args.shape_views, args.spot_size),
        antialias=antialias, material=silhouette_material(),
        laplacian_weight=args.spot_laplacian_weight, learning_rate=args.shape_lr,
        steps=args.spot_steps, record=record,
        desc=f"Spot from silhouettes (antialias={antialias})",
    )
    return {
        "antialias": antialias,
        "true_scale": list(SPOT_SCALE),
        "recovered_scale": extents(recovered),
        "start_chamfer": surface_chamfer(vertices, target_vertices, faces, faces),
        "chamfer": surface_chamfer(recovered, target_vertices, faces, faces),
        "history": history,
        "images": images,
    }


# --------------------------------------------------------------------------- report


def plot_convergence(pose_runs, shape_runs, path):
    plt = pyplot()
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.6))
    for run in pose_runs:
        label = "antialias=True" if run["antialias"] else "antialias=False"
        steps = [h["step"] for h in run["history"]]
        style = "-" if run["antialias"] else "--"
        axes[0].semilogy(steps, [max(h["loss"], 1e-12) for h in run["history"]], style, label=label)
        errors = (("translation_error", "translation"), ("rotation_error_deg", "rotation (deg)"),
                  ("scale_error", "scale"))
        for colour, (key, name) in enumerate(errors):
            axes[1].semilogy(
                steps,
                [max(h[key], 1e-6) for h in run["history"]],
                style,
                color=f"C{colour}",
                label=f"{name}, {label}",
            )
    axes[0].set_title("pose: image MSE")
    axes[1].set_title("pose: parameter errors")
    for run in shape_runs:
        label = "antialias=True" if run["antialias"] else "antialias=False"
        steps = [h["step"] for h in run["history"]]
        style = "-" if run["antialias"] else "--"
        axes[2].semilogy(steps, [max(h["loss"], 1e-12) for h in run["history"]], style, label=label)
        axes[3].plot(
            steps,
            [h["chamfer"] for h in run["history"]],
            style,
            color="k",
            label=f"surface Chamfer, {label}",
        )
        for i, axis_name in enumerate("xyz"):
            axes[3].plot(
                steps,
                [h["semi_axes"][i] for h in run["history"]],
                style,
                color=f"C{i}",
                label=f"semi-axis {axis_name}, {label}",
            )
    for i, true_axis in enumerate(TARGET_SEMI_AXES):
        axes[3].axhline(true_axis, color=f"C{i}", lw=0.6, alpha=0.5)
    axes[2].set_title("shape: loss (image MSE + Laplacian)")
    axes[3].set_title("shape: semi-axes (true: thin lines) and Chamfer")
    for ax in axes:
        ax.set_xlabel("Adam step")
        ax.legend(fontsize=6)
    save_figure(fig, path, dpi=90)


def plot_images(pose_runs, shape_runs, spot_runs, path):
    plt = pyplot()
    rows = [("pose", pose_runs), ("shape", shape_runs), ("Spot", spot_runs)]
    fig, axes = plt.subplots(3, 4, figsize=(10, 8.1))
    for row, (name, runs) in enumerate(rows):
        by_aa = {run["antialias"]: run for run in runs}
        first = runs[0]
        panels = [("target", first["images"]["target"]), ("start", first["images"]["start"])]
        for aa in (True, False):
            if aa in by_aa:
                panels.append((f"recovered, antialias={aa}", by_aa[aa]["images"]["recovered"]))
        for col in range(4):
            ax = axes[row, col]
            ax.axis("off")
            if col < len(panels):
                title, images = panels[col]
                ax.imshow(np.clip(np.asarray(images[0]), 0, 1), interpolation="nearest")
                ax.set_title(f"{name}: {title}", fontsize=8)
    save_figure(fig, path, dpi=90)


def main(argv=None) -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--size", type=int, default=64, help="image size in pixels")
    p.add_argument("--pose-views", type=int, default=4)
    p.add_argument("--shape-views", type=int, default=6)
    p.add_argument("--pose-steps", type=int, default=200)
    p.add_argument("--shape-steps", type=int, default=300)
    p.add_argument("--pose-lr", type=float, default=0.01)
    p.add_argument("--shape-lr", type=float, default=0.005)
    p.add_argument("--laplacian-weight", type=float, default=20.0)
    p.add_argument("--spot-size", type=int, default=96, help="image size of the Spot fit")
    p.add_argument("--spot-steps", type=int, default=300)
    p.add_argument("--spot-laplacian-weight", type=float, default=20.0)
    args = p.parse_args(argv)
    if args.smoke:
        # Two views each: both experiments then share the capacity pre-pass's compilation.
        args.size, args.pose_steps, args.shape_steps = 16, 3, 3
        args.spot_size, args.spot_steps = 16, 2
        args.pose_views = args.shape_views = 2
    out = prepare_out(args.out)
    settings = (True, False)
    pose_settings = shape_settings = settings
    if args.smoke:  # one compilation per experiment; the settings differ only in the flag
        pose_settings, shape_settings = settings[:1], settings[-1:]
    pose_runs = [pose_experiment(args, aa) for aa in pose_settings]
    shape_runs = [shape_experiment(args, aa) for aa in shape_settings]
    spot_runs = [spot_experiment(args, aa) for aa in pose_settings]

    pose_table = [
        {"": "true", **_flat(pose_runs[0]["true"])},
        {"": "start", **_flat(pose_runs[0]["start"]), **pose_runs[0]["start_errors"]},
    ]
    pose_table += [
        {"": f"recovered, antialias={r['antialias']}", **_flat(r["recovered"]), **r["errors"]}
        for r in pose_runs
    ]
    shape_table = [
        {"": "true", "semi-axes": _triple(TARGET_SEMI_AXES)},
        {
            "": "start",
            "semi-axes": _triple(shape_runs[0]["start_semi_axes"]),
            "surface Chamfer": shape_runs[0]["start_chamfer"],
            "vertex Chamfer": shape_runs[0]["start_vertex_chamfer"],
        },
    ]
    shape_table += [
        {
            "": f"recovered, antialias={r['antialias']}",
            "semi-axes": _triple(r["recovered_semi_axes"]),
            "semi-axes error": max(abs(a / b - 1) for a, b in
                                   zip(r["recovered_semi_axes"], TARGET_SEMI_AXES)),
            "surface Chamfer": r["chamfer"],
            "vertex Chamfer": r["vertex_chamfer"],
        }
        for r in shape_runs
    ]
    spot_table = [
        {"": "true", "scale": _triple(SPOT_SCALE)},
        {"": "start", "scale": _triple((1.0, 1.0, 1.0)),
         "surface Chamfer": spot_runs[0]["start_chamfer"]},
    ] + [
        {"": f"recovered, antialias={r['antialias']}", "scale": _triple(r["recovered_scale"]),
         "scale error": max(abs(a / b - 1) for a, b in zip(r["recovered_scale"], SPOT_SCALE)),
         "surface Chamfer": r["chamfer"]}
        for r in spot_runs
    ]
    notes = (
        ["smoke run: pose and Spot with antialias=True only, shape with antialias=False only"]
        if args.smoke
        else []
    )
    payload = {
        "experiment": "shape_pose",
        "optimizer": {
            "pose": f"optax.adam, cosine decay from {args.pose_lr} to 1 %",
            "shape": f"optax.adam, cosine decay from {args.shape_lr} to 1 %",
        },
        "config": {
            "size": args.size,
            "pose_steps": args.pose_steps,
            "shape_steps": args.shape_steps,
            "spot_size": args.spot_size,
            "spot_steps": args.spot_steps,
            "spot_laplacian_weight": args.spot_laplacian_weight,
            "spot_scale": list(SPOT_SCALE),
            "laplacian_weight": args.laplacian_weight,
            "seed": args.seed,
            "pose_views": args.pose_views,
            "shape_views": args.shape_views,
            "camera_distance": CAMERA_DISTANCE,
        },
        "notes": notes,
        "pose": [{k: v for k, v in r.items() if k != "images"} for r in pose_runs],
        "shape": [{k: v for k, v in r.items() if k != "images"} for r in shape_runs],
        "spot": [{k: v for k, v in r.items() if k != "images"} for r in spot_runs],
        "machine": machine_info(),
        "smoke": args.smoke,
    }
    pose_columns = ["", "translation", "axis-angle (deg)", "scale"] + list(pose_runs[0]["errors"])
    shape_columns = ["", "semi-axes", "semi-axes error", "surface Chamfer", "vertex Chamfer"]
    spot_columns = ["", "scale", "scale error", "surface Chamfer"]
    write_json(os.path.join(out, "shape_pose.json"), payload)
    write_markdown(
        os.path.join(out, "shape_pose.md"),
        "Shape and pose from images",
        [
            (
                f"Pose ({args.pose_views} views, {args.size} px, Adam)",
                markdown_table(pose_table, pose_columns),
            ),
            (
                f"Shape: sphere to ellipsoid ({args.shape_views} views, {args.size} px, Adam, "
                "Laplacian regulariser)",
                markdown_table(shape_table, shape_columns),
            ),
            (
                f"Shape: Spot stretched by ({_triple(SPOT_SCALE)}), from its silhouettes alone "
                f"({args.shape_views} views, {args.spot_size} px, Adam, Laplacian regulariser)",
                markdown_table(spot_table, spot_columns),
            ),
        ]
        + ([("Notes", "\n".join(f"- {n}" for n in notes))] if notes else []),
    )
    plot_convergence(pose_runs, shape_runs, os.path.join(out, "shape_pose_convergence.png"))
    plot_images(pose_runs, shape_runs, spot_runs, os.path.join(out, "shape_pose_images.png"))
    print(markdown_table(pose_table, pose_columns))
    print(markdown_table(shape_table, shape_columns))
    print(markdown_table(spot_table, spot_columns))
    return 0


def _flat(values: dict) -> dict:
    return {
        "translation": _triple(values["translation"]),
        "axis-angle (deg)": _triple(values["axis_angle_deg"]),
        "scale": values["scale"],
    }


def _triple(values) -> str:
    return ", ".join(f"{v:.3f}" for v in values)


if __name__ == "__main__":
    raise SystemExit(main())
