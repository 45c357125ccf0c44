"""Silhouette gradients against the truth an optimiser needs: what the image really does
over a pixel of motion, measured by supersampled coverage.

A gradient check with a tiny finite-difference step only checks the derivative of the
antialiasing blend formula. This one compares `jax.grad` of the antialiased render with the
change of the same loss on a supersampled, aliased render (the box-filtered coverage) over
a motion of about one pixel:

- the scene is flat-coloured (ambient only), so only coverage changes the image;
- the loss is `sum(weights * image)` with `weights` a ramp across the image (so the
  changes on opposite sides of an object do not cancel);
- truth: `(L_ss(theta + step d) - L_ss(theta)) / step` with `L_ss` the loss of the render
  at `supersample` times the resolution, antialiasing off, box-downsampled;
- measured: the mean over the motion of `d . grad L(theta + s step d)` at `samples`
  midpoints `s` in `(0, 1)`, `L` the loss of the antialiased render at the base resolution.

`theta` is one parameter vector of the scene (a pose, a scale, a camera position): every
motion of one scene shares the compiled programs.
"""

import dataclasses
from collections.abc import Callable, Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._camera import Camera
from .._io import Mesh
from ..renderer import AbstractSilhouetteRule, Capacities, Light, Material, SilhouetteWalk, render
from ..renderer import capacities as scene_capacities

Scene = Callable[[jax.Array], tuple[Mesh, Camera]]


@dataclasses.dataclass(frozen=True)
class SilhouetteGradientCheck:
    """What `silhouette_gradient_ratio` measured (floats).

    - `truth`: the supersampled loss's secant over the motion, per unit of the parameter.
    - `gradient`: the mean directional derivative `d . jax.grad` over the motion.
    - `ratio`: `gradient / truth` (1 is exact).
    - `secant`: the antialiased image's own secant over the motion (how the image moves,
      whatever its gradient; NaN when not measured).
    - `conditioning`: `|truth|` over the truth's sum of absolute per-pixel changes, in
      `(0, 1]`: near 0 the changes cancel (gains on one side of the object, losses on the
      other) and the ratio magnifies every pixel's error; weights along the motion raise it.
    """

    truth: float
    gradient: float
    ratio: float
    secant: float
    conditioning: float


def _resized(camera: Camera, factor: int) -> Camera:
    """The same camera at `factor` times the resolution (the same view)."""
    return Camera(
        camera.eye, camera.target, camera.up,
        width=camera.width * factor, height=camera.height * factor,
        fov_y=camera.fov_y, near=camera.near, far=camera.far,
        ortho_scale=camera.ortho_scale if camera.orthographic else None,
    )


def ramp_weights(height: int, width: int, slope: tuple[float, float] = (1.0, 0.5)) -> np.ndarray:
    """`(H, W)` weights rising across the image: `0.25 + a x + b y` with `(a, b) = slope` and
    `x`, `y` the pixel centre in units of the image size (`y` down). The default rises to the
    right and, half as fast, down; a motion whose changes on opposite sides would cancel
    under it is measured better with a ramp along the motion (see `Motion.weights`)."""
    y = (np.arange(height) + 0.5)[:, None] / height
    x = (np.arange(width) + 0.5)[None, :] / width
    return 0.25 + slope[0] * x + slope[1] * y


def _box_downsample(image: jax.Array, factor: int) -> jax.Array:
    height, width = image.shape[0] // factor, image.shape[1] // factor
    return image.reshape(height, factor, width, factor).mean(axis=(1, 3))


def _covering_capacities(posed: list[tuple[Mesh, Camera]], factor: int) -> Capacities:
    """Capacities covering every posed scene at `factor` times the resolution, with headroom
    (one compiled program for the whole motion)."""
    counted = [scene_capacities(mesh, _resized(camera, factor)) for mesh, camera in posed]
    caps = Capacities(
        *(int(1.25 * max(c[i] for c in counted)) + 8 for i in range(3)),
        near_clipping=any(c.near_clipping for c in counted),
    )
    pairs = [c.antialias_pairs for c in counted]
    if all(p is not None for p in pairs):
        caps = caps._replace(antialias_pairs=int(1.25 * max(pairs)) + 8)
    return caps


@dataclasses.dataclass(frozen=True)
class Motion:
    """A motion of a scene's parameter: from `theta` along `direction` (an array shaped as
    `theta`) by `step` (a length in units of `theta`; choose it so that the silhouette moves
    by about one pixel), measured with the loss weights `weights` (`(H, W)`; default the
    weights given to `silhouette_gradient_ratios`)."""

    direction: np.ndarray
    step: float
    weights: np.ndarray | None = None

    def __post_init__(self):
        object.__setattr__(self, "direction", np.asarray(self.direction))
        object.__setattr__(self, "step", float(self.step))
        if self.weights is not None:
            object.__setattr__(self, "weights", np.asarray(self.weights))
        if not self.step > 0 or not np.all(np.isfinite(self.direction)):
            raise ValueError(f"A Motion needs a finite direction and a step > 0; got {self}.")


def pixel_length(camera: Camera, distance: float) -> float:
    """The world length of one pixel (its height) at `distance` in front of `camera` (world
    units along the view axis; for an orthographic camera, at any distance): the step of a
    `Motion` that moves a silhouette there by about one pixel."""
    if camera.orthographic:
        return 2 * float(camera.ortho_scale) / camera.height
    return 2 * float(distance) * float(np.tan(np.radians(float(camera.fov_y) / 2))) / camera.height


def translated_vertices(
    mesh: Mesh, camera: Camera, mask=None, along=(1.0, 0.0, 0.0)
) -> Scene:
    """The scene `theta -> (mesh, camera)` of `silhouette_gradient_ratios` for a motion of
    the vertices: those in `mask` (`(V,)` bool, default all) move by
    `theta[0] * along + theta[1] * (0, 1, 0)`, the others stay; `theta` has shape `(2,)`
    and `camera` does not move."""
    base = jnp.asarray(mesh.vertices)
    mask = jnp.asarray(np.ones(len(base), bool) if mask is None else mask)[:, None]
    along = jnp.asarray(along, base.dtype)
    up = jnp.asarray([0.0, 1.0, 0.0], base.dtype)

    def scene(theta):
        shift = theta[0] * along + theta[1] * up
        return mesh.with_vertices(base + jnp.where(mask, shift, 0)), camera

    return scene


def silhouette_gradient_ratios(
    scene: Scene,
    theta,
    motions: Sequence[Motion],
    *,
    supersample: int = 8,
    samples: int = 8,
    rule: AbstractSilhouetteRule = SilhouetteWalk(),
    weights: np.ndarray | None = None,
    material: Material | None = None,
    light: Light | None = None,
    secant: bool = False,
) -> list[SilhouetteGradientCheck]:
    """Measure silhouette gradients against the supersampled coverage over each motion.

    **Arguments:**

    - `scene`: `theta -> (mesh, camera)`, traceable (`jax.grad` differentiates it); the
      mesh needs its edge topology (make it once and move it with `mesh.with_vertices`).
    - `theta`: the parameter array at the start of every motion (its dtype is the dtype
      the scene is rendered in when the scene follows it).
    - `motions`: `Motion`s from `theta`. All of them share three compiled programs (the
      supersampled loss, the batch of gradients, the capacities' pre-passes).
    - `supersample`: the truth's samples per pixel along each axis.
    - `samples`: gradient evaluations along each motion (at the midpoints of `samples`
      equal parts).
    - `rule`: the antialiasing rule measured (`SilhouetteWalk()` or `CentreTriangle()`).
    - `weights`: `(H, W)` loss weights (default `ramp_weights`).
    - `material`, `light`: the shading; default a flat white (ambient only), so that only
      coverage changes the image. With lighting, the truth and the gradient include the
      shading's change (exact in the interior): scenes whose objects must differ in colour
      where one hides another need it.
    - `secant`: also measure the antialiased image's own secant (one more compilation).

    **Returns:** one `SilhouetteGradientCheck` per motion (`secant` NaN unless asked).
    """
    theta = jnp.asarray(theta)
    motions = list(motions)
    ends = [theta + m.step * jnp.asarray(m.direction, theta.dtype) for m in motions]
    _, camera = eqx.filter_eval_shape(scene, theta)
    if weights is None:
        weights = ramp_weights(camera.height, camera.width)
    if material is None:
        material = Material(ka=1.0, kd=0.0, ks=0.0, albedo=(1.0, 1.0, 1.0))
    if light is None:
        light = Light([0.0, 0.0, 1.0])
    pose = eqx.filter_jit(scene)  # one program, not one per operation of the scene
    posed = [pose(t) for t in (theta, *ends)]
    caps = _covering_capacities(posed, 1)
    fine_caps = _covering_capacities(posed, supersample)

    @eqx.filter_jit
    def fine_image(theta):
        mesh, camera = scene(theta)
        image = render(mesh, _resized(camera, supersample), light, material, capacities=fine_caps,
                       antialias=False).image[..., 0]
        return _box_downsample(image, supersample)

    def loss(theta, weights):
        mesh, camera = scene(theta)
        image = render(mesh, camera, light, material, capacities=caps, antialias=rule).image
        return jnp.sum(weights * image[..., 0])

    @eqx.filter_jit
    def mean_derivative(theta, direction, step, weights):
        offsets = (jnp.arange(samples, dtype=theta.dtype) + 0.5) / samples
        points = theta[None] + offsets[:, None] * (step * direction)[None]
        gradients = jax.vmap(jax.grad(loss), in_axes=(0, None))(points, weights)
        return jnp.mean(gradients @ direction)

    value = eqx.filter_jit(loss)
    start_fine = np.asarray(fine_image(theta), np.float64)
    checks = []
    for motion, end in zip(motions, ends):
        direction = jnp.asarray(motion.direction, theta.dtype)
        step = jnp.asarray(motion.step, theta.dtype)
        motion_weights = weights if motion.weights is None else motion.weights
        motion_weights = np.asarray(motion_weights, np.float64)
        change = motion_weights * (np.asarray(fine_image(end), np.float64) - start_fine)
        truth = float(change.sum()) / motion.step
        conditioning = abs(float(change.sum())) / max(float(np.abs(change).sum()), 1e-300)
        traced_weights = jnp.asarray(motion_weights, theta.dtype)
        gradient = float(mean_derivative(theta, direction, step, traced_weights))
        moved = float("nan")
        if secant:
            moved = (float(value(end, traced_weights)) - float(value(theta, traced_weights)))
            moved /= motion.step
        ratio = gradient / truth if truth != 0 else float("nan")
        checks.append(SilhouetteGradientCheck(truth, gradient, ratio, moved, conditioning))
    return checks
