"""Cameras with OpenGL conventions: gluLookAt, gluPerspective, glOrtho and the viewport map.

Window pixel `(row i, column j)` has its centre at `x = j + 0.5`, `y = i + 0.5`, with row 0 at
the **top** of the image (so window `y` grows downwards, unlike OpenGL's bottom-left origin).
Window depth is OpenGL's default `glDepthRange(0, 1)`: `z_window = (z_ndc + 1) / 2`.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from ._io import Mesh
from ._numerics import cross, dot, max_abs, power_of_two_scale
from ._validation import as_array, as_host, check_coordinates, check_finite, is_traced


# One program instead of some twenty eager operations (each compiled on first use), as a
# command's camera and light are made once.
@jax.jit
def look_at(
    eye: Float[ArrayLike, "3"], target: Float[ArrayLike, "3"], up: Float[ArrayLike, "3"]
) -> Float[Array, "4 4"]:
    """The view matrix of `gluLookAt(eye, target, up)`.

    **Arguments:**

    - `eye`: camera position, shape `(3,)`, world units.
    - `target`: the point looked at, shape `(3,)`; must differ from `eye`.
    - `up`: up direction, shape `(3,)`; must not be parallel to `target - eye`.

    **Returns:**

    `(4, 4)` matrix mapping homogeneous world coordinates (column vectors) to eye coordinates,
    in which the camera sits at the origin looking down `-z` with `+y` up. A degenerate input
    (`eye == target`, or `up` parallel to the view direction) gives zero rows (finite, and every
    triangle is then culled as zero-area); `Camera` rejects such input when it is concrete.
    """
    eye, target, up = (jnp.asarray(v) for v in (eye, target, up))
    dtype = jnp.result_type(eye, target, up, float)
    eye, target, up = (v.astype(dtype) for v in (eye, target, up))
    f = _unit(target - eye)
    s = _unit(cross(f, up))
    u = cross(s, f)
    zero = jnp.zeros((), dtype)
    one = jnp.ones((), dtype)
    return jnp.stack(
        [
            jnp.stack([s[0], s[1], s[2], -dot(s, eye)]),
            jnp.stack([u[0], u[1], u[2], -dot(u, eye)]),
            jnp.stack([-f[0], -f[1], -f[2], dot(f, eye)]),
            jnp.stack([zero, zero, zero, one]),
        ]
    )


def _unit(v: Float[Array, "3"]) -> Float[Array, "3"]:
    """`v / sqrt(v.v)` with a true division and square root (both correctly rounded), not the
    reciprocal square root of `normalize_exact`, which XLA may approximate: axis-aligned
    cameras then give exact matrices and exactly representable window coordinates. `v` is
    first scaled by a power of two (exact) so that `v.v` neither overflows nor underflows: an
    eye at 1e30 or a target 1e-30 away still gives a unit direction. Zero maps to zero with a
    zero gradient."""
    scale, _ = power_of_two_scale(max_abs(v))
    v = v * scale
    squared = dot(v, v)
    positive = squared > 0
    # The barrier stops XLA rewriting v / sqrt(x) into v * rsqrt(x), which is not exact.
    length = jax.lax.optimization_barrier(jnp.sqrt(jnp.where(positive, squared, 1)))
    return jnp.where(positive, v / length, 0)


def perspective(
    fov_y_degrees: Float[ArrayLike, ""],
    aspect: Float[ArrayLike, ""],
    near: Float[ArrayLike, ""],
    far: Float[ArrayLike, ""],
) -> Float[Array, "4 4"]:
    """The projection matrix of `gluPerspective(fov_y_degrees, aspect, near, far)`.

    **Arguments:**

    - `fov_y_degrees`: full vertical field of view in degrees, in `(0, 180)`.
    - `aspect`: width / height.
    - `near`, `far`: distances to the clip planes, `0 < near < far`.

    **Returns:**

    `(4, 4)` matrix from eye coordinates to clip coordinates; `w_clip = -z_eye`.
    """
    fov_y_degrees, aspect, near, far = (
        jnp.asarray(v) for v in (fov_y_degrees, aspect, near, far)
    )
    dtype = jnp.result_type(fov_y_degrees, aspect, near, far, float)
    f = 1 / jnp.tan(jnp.deg2rad(fov_y_degrees.astype(dtype)) / 2)
    zero = jnp.zeros((), dtype)
    return jnp.stack(
        [
            jnp.stack([f / aspect, zero, zero, zero]),
            jnp.stack([zero, f, zero, zero]),
            # 2 near (far / (near - far)), not 2 far near / (near - far): the product of
            # the planes overflows (or underflows) for scenes at 1e19 (or 1e-20) in float32.
            jnp.stack([zero, zero, (far + near) / (near - far), 2 * near * (far / (near - far))]),
            jnp.stack([zero, zero, -jnp.ones((), dtype), zero]),
        ]
    ).astype(dtype)


def orthographic(
    left: Float[ArrayLike, ""],
    right: Float[ArrayLike, ""],
    bottom: Float[ArrayLike, ""],
    top: Float[ArrayLike, ""],
    near: Float[ArrayLike, ""],
    far: Float[ArrayLike, ""],
) -> Float[Array, "4 4"]:
    """The projection matrix of `glOrtho(left, right, bottom, top, near, far)` (eye units;
    `near`/`far` are distances along `-z`, and may be negative as in glOrtho)."""
    left, right, bottom, top, near, far = (
        jnp.asarray(v) for v in (left, right, bottom, top, near, far)
    )
    dtype = jnp.result_type(left, right, bottom, top, near, far, float)
    zero = jnp.zeros((), dtype)
    return jnp.stack(
        [
            jnp.stack([2 / (right - left), zero, zero, -(right + left) / (right - left)]),
            jnp.stack([zero, 2 / (top - bottom), zero, -(top + bottom) / (top - bottom)]),
            jnp.stack([zero, zero, -2 / (far - near), -(far + near) / (far - near)]),
            jnp.stack([zero, zero, zero, jnp.ones((), dtype)]),
        ]
    ).astype(dtype)


def viewport(
    ndc: Float[Array, "3 ..."], width: int, height: int
) -> tuple[Float[Array, "..."], Float[Array, "..."], Float[Array, "..."]]:
    """Map normalized device coordinates to window coordinates.

    **Arguments:**

    - `ndc`: component-first `(3, *batch)` points, `x, y, z` in `[-1, 1]` inside the view volume.
    - `width`, `height`: image size in pixels.

    **Returns:**

    `(x, y, z)`: `x = (x_ndc + 1) width / 2` in `[0, width]`, `y = (1 - y_ndc) height / 2` in
    `[0, height]` (row 0 at the top), `z = (z_ndc + 1) / 2` in `[0, 1]`. Pixel `(i, j)` has its
    centre at `(j + 0.5, i + 0.5)`.
    """
    x = (ndc[0] + 1) * (width / 2)
    y = (1 - ndc[1]) * (height / 2)
    z = (ndc[2] + 1) / 2
    return x, y, z


def clip_to_window(
    clip: Float[Array, "4 ..."], width: int, height: int, projectable: Array
) -> tuple[Float[Array, "..."], Float[Array, "..."], Float[Array, "..."]]:
    """Clip coordinates to window coordinates: the perspective divide, then `viewport`.

    The one home of this transform: the rasterizer applies it to its (clipped) triangle
    corners, antialiasing to the same clip-space vertices the rasterizer used.

    **Arguments:**

    - `clip`: component-first `(4, *batch)` clip coordinates `x, y, z, w`.
    - `width`, `height`: image size in pixels.
    - `projectable`: `(*batch)` bool, the points to divide; they must have `w > 0`. Elsewhere
      the divide is skipped (the point maps to the window centre, depth 1/2), which keeps
      values and derivatives finite there: callers drop those points.

    **Returns:**

    `(x, y, z)` as `viewport` gives them.
    """
    w = clip[3]
    inverse_w = jnp.where(projectable, 1 / jnp.where(projectable, w, 1), 0)
    return viewport(clip[:3] * inverse_w[None], width, height)


class Camera(eqx.Module):
    """A pinhole (gluPerspective) or orthographic (glOrtho) camera placed by gluLookAt.

    Every numeric field is an array leaf, so `jax.grad` differentiates the image with respect
    to the camera and `jax.vmap` batches cameras (give leading batch axes to the leaves).

    **Arguments:**

    - `eye`, `target`, `up`: shape `(3,)`, world units (see `look_at`).
    - `width`, `height`: image size in pixels (static).
    - `fov_y`: full vertical field of view in degrees (perspective; default 45).
    - `near`, `far`: clip distances, `0 < near < far` for perspective (defaults 0.1, 100).
    - `ortho_scale`: if given, the camera is orthographic with
      `glOrtho(-ortho_scale * aspect, ortho_scale * aspect, -ortho_scale, ortho_scale, near,
      far)`: `ortho_scale` is half the visible height in world units.

    **Example:**

    ```python
    camera = jaxnorm.Camera(eye=[0, 0, 3], target=[0, 0, 0], up=[0, 1, 0],
                            width=256, height=256, fov_y=40.0)
    ```
    """

    eye: Float[Array, "3"]
    target: Float[Array, "3"]
    up: Float[Array, "3"]
    fov_y: Float[Array, ""]
    near: Float[Array, ""]
    far: Float[Array, ""]
    ortho_scale: Float[Array, ""]
    width: int = eqx.field(static=True)
    height: int = eqx.field(static=True)
    orthographic: bool = eqx.field(static=True)

    def __init__(
        self,
        eye: Float[ArrayLike, "3"],
        target: Float[ArrayLike, "3"],
        up: Float[ArrayLike, "3"] = (0.0, 1.0, 0.0),
        *,
        width: int,
        height: int,
        fov_y: Float[ArrayLike, ""] = 45.0,
        near: Float[ArrayLike, ""] = 0.1,
        far: Float[ArrayLike, ""] = 100.0,
        ortho_scale: Float[ArrayLike, ""] | None = None,
    ):
        width = int(width)
        height = int(height)
        if width < 1 or height < 1:
            raise ValueError(f"Image size must be at least 1x1 pixels; got {width}x{height}.")
        if width * height > np.iinfo(np.int32).max:
            raise ValueError(
                f"Image size {width}x{height} has {width * height:.3g} pixels; the renderer "
                f"numbers pixels with int32, so at most {np.iinfo(np.int32).max} (e.g. "
                "46340x46340)."
            )
        self.width = width
        self.height = height
        self.orthographic = ortho_scale is not None
        vectors = dict(eye=eye, target=target, up=up)
        vectors = {name: as_host(v) for name, v in vectors.items()}
        for name, v in vectors.items():
            if np.shape(v)[-1:] != (3,):
                raise ValueError(f"Camera `{name}` must have shape (3,); got {np.shape(v)}.")
        dtype = jnp.result_type(*vectors.values(), float)
        scalars = dict(fov_y=fov_y, near=near, far=far)
        scalars["ortho_scale"] = 1.0 if ortho_scale is None else ortho_scale
        scalars = {name: as_host(v) for name, v in scalars.items()}
        for name, v in {**vectors, **scalars}.items():
            if not is_traced(v):
                check_finite(f"Camera `{name}`", v, dtype)
                if name in ("eye", "target"):
                    check_coordinates(f"Camera `{name}` coordinates", v, dtype)
        self.eye, self.target, self.up = (as_array(v, dtype) for v in vectors.values())
        self.fov_y, self.near, self.far, self.ortho_scale = (
            as_array(v, dtype) for v in scalars.values()
        )
        _check_concrete(self)

    @classmethod
    def framing(
        cls,
        mesh,
        *,
        width: int,
        height: int,
        direction: Float[ArrayLike, "3"] | None = None,
        up: Float[ArrayLike, "3"] = (0.0, 1.0, 0.0),
        fov_y: float = 45.0,
        orthographic: bool = False,
        margin: float = 1.1,
    ) -> "Camera":
        """A camera that looks at the whole of `mesh`: the centre of its bounding sphere, from
        a distance that fits the sphere, enlarged by `margin`, in the view.

        **Arguments:**

        - `mesh`: a concrete (not traced) `jaxnorm.Mesh` with at least one face. Only the
          vertices that faces use are framed (stray unreferenced points are not).
        - `width`, `height`: image size in pixels.
        - `direction`: shape `(3,)`, from the mesh's centre towards the eye (any length but
          zero). Default `None`: `default_direction(up)`, which is `+z` for the default `up`
          (the eye on the `+z` side looking down `-z`, OpenGL's default camera) and turns
          with `up` (`-y` for a z-up world: its front view), except for a flat mesh (thinner
          than 1 % of its size across) whose plane that direction sees edge-on (within 15
          degrees): then its plane's normal, on the side of `up` (a ground plane is seen from
          above). `framing_direction` says which.
        - `up`: up direction; if it is (nearly) parallel to the direction (a view from above
          or below), the picture's up is `default_direction(up)`'s opposite or itself
          instead (for `+y` up: `-z` from above, `+z` from below, upright as a map).
        - `fov_y`: full vertical field of view in degrees, in `(0, 180)` (perspective).
        - `orthographic`: an orthographic camera whose `ortho_scale` fits the sphere.
        - `margin`: the sphere's radius is enlarged by this factor (`>= 1`) before fitting:
          1.1 leaves about 5 % of the image free on each side of the sphere's outline.

        **Returns:**

        A `Camera` with `target` the sphere's centre `c`, `eye = c + d direction / |direction|`
        where `d = margin r / sin(a)`, `r` the radius and `a` the smaller of the vertical and
        horizontal half-angles of the view (orthographic: `d = 3 margin r` and `ortho_scale =
        margin r / min(1, width / height)`), and clip planes `near = (d - r) / 2`, `far = 2
        (d + r)`, which hold the sphere with room to spare. The sphere is the bounding box's
        centre with the largest distance of a vertex from it (at most `sqrt(3)` times the
        smallest enclosing sphere's radius, and equal to it for symmetric meshes).

        **Errors:** `ValueError` when the mesh is traced, has no faces, or its vertices all
        coincide (nothing has an area to be seen), or when the mesh is so small for its
        distance from the origin that a camera cannot be placed in float32 (radius below
        1e-6 of the centre's distance from the origin: translate it towards the origin).

        **Example:**

        ```python
        mesh = jaxnorm.load_mesh("bunny.ply")
        camera = jaxnorm.Camera.framing(mesh, width=512, height=512)
        image = jaxnorm.render(mesh, camera, jaxnorm.Light.following(camera)).image
        ```
        """
        centre, radius = bounding_sphere(mesh)
        width, height = int(width), int(height)
        if not (1 <= margin < np.inf):
            raise ValueError(f"`margin` must be a finite number >= 1; got {margin}.")
        if not (0 < fov_y < 180):
            raise ValueError(f"`fov_y` must lie in (0, 180) degrees; got {fov_y}.")
        if direction is None:
            forward = framing_direction(mesh, up=up)
        else:
            forward = _unit_host(np.asarray(direction, np.float64), "`direction`")
        up = _unit_host(np.asarray(up, np.float64), "`up`")
        if abs(float(np.dot(forward, up))) > 0.999:
            # Straight down or up: keep the image upright as a map is (-z up seen from +y).
            up = -np.sign(np.dot(forward, up)) * default_direction(up)
        aspect = width / height if width >= 1 and height >= 1 else 1.0  # else Camera refuses
        reach = margin * radius
        if orthographic:
            distance = 3 * reach
            scale = reach / min(1.0, aspect)
        else:
            half = np.deg2rad(fov_y) / 2
            half = min(half, np.arctan(aspect * np.tan(half)))
            distance = reach / np.sin(half)
            scale = None
        eye = centre + distance * forward
        if radius < 1e-6 * float(np.max(np.abs(centre))):
            raise ValueError(
                f"The mesh is too small for its distance from the origin (radius "
                f"{radius:.3g} at centre {_show_point(centre)}): float32 cannot place a camera "
                "apart from it; translate the mesh towards the origin."
            )
        return cls(
            eye,
            centre,
            up,
            width=width,
            height=height,
            fov_y=fov_y,
            near=(distance - radius) / 2,
            far=2 * (distance + radius),
            ortho_scale=scale,
        )

    @property
    def aspect(self) -> float:
        return self.width / self.height

    def view_matrix(self) -> Float[Array, "4 4"]:
        """gluLookAt(eye, target, up)."""
        return look_at(self.eye, self.target, self.up)

    def projection_matrix(self) -> Float[Array, "4 4"]:
        """gluPerspective(fov_y, aspect, near, far) or the glOrtho box of `ortho_scale`."""
        if self.orthographic:
            s = self.ortho_scale
            a = self.aspect
            return orthographic(-s * a, s * a, -s, s, self.near, self.far)
        return perspective(self.fov_y, self.aspect, self.near, self.far)

    def matrix(self) -> Float[Array, "4 4"]:
        """Projection times view: homogeneous world coordinates to clip coordinates."""
        return self.projection_matrix() @ self.view_matrix()


def _check_concrete(camera: Camera) -> None:
    """Reject degenerate cameras when the values are known (not under a JAX transform)."""
    leaves = (camera.eye, camera.target, camera.up, camera.near, camera.far)
    leaves += (camera.fov_y, camera.ortho_scale)
    if any(isinstance(v, jax.core.Tracer) for v in leaves):
        return  # inside jit/vmap/grad: values unknown (documented in `look_at`)
    eye, target, up, near, far, fov, scale = (np.asarray(v, np.float64) for v in leaves)
    if eye.ndim != 1:  # batched cameras: checked per view by the renderer's finite outputs
        return
    # In float64 and on unit vectors: the check itself must not overflow for an eye at 1e30.
    forward = target - eye
    if not np.any(forward):
        raise ValueError("Camera `eye` and `target` coincide; move the target.")
    if not np.any(up):
        raise ValueError("Camera `up` is the zero vector; give an up direction such as 0,1,0.")
    forward = forward / np.max(np.abs(forward))
    forward = forward / np.linalg.norm(forward)
    up_unit = up / np.max(np.abs(up))
    up_unit = up_unit / np.linalg.norm(up_unit)
    if np.linalg.norm(np.cross(forward, up_unit)) <= 1e-12:
        raise ValueError("Camera `up` is parallel to `target - eye`; pick another up.")
    if camera.orthographic:
        if not near < far or not scale > 0:
            raise ValueError("Orthographic camera needs near < far and ortho_scale > 0.")
    elif not (0 < near < far and 0 < fov < 180):
        raise ValueError(
            f"Perspective camera needs 0 < near < far and 0 < fov_y < 180 degrees; got "
            f"near={near}, far={far}, fov_y={fov}."
        )


# A mesh thinner than this fraction of its bounding sphere's diameter counts as flat, and a
# flat mesh is seen edge-on when the view direction lies within this angle of its plane.
_FLAT_THICKNESS = 0.01
_EDGE_ON_DEGREES = 15.0


def _framed_points(mesh: Mesh) -> np.ndarray:
    """The vertices that faces use, float64 on the host, after the checks `framing` needs."""
    if not isinstance(mesh, Mesh):
        raise ValueError(f"`mesh` must be a jaxnorm.Mesh; got {type(mesh).__name__}.")
    if is_traced(mesh.vertices, mesh.faces):
        raise ValueError(
            "The mesh is traced (inside jit/vmap/grad): frame it outside the transformation."
        )
    if mesh.num_faces == 0:
        raise ValueError("The mesh has no faces: there is nothing to frame or to see.")
    vertices = np.asarray(mesh.vertices, np.float64)
    faces = np.asarray(mesh.faces)
    points = vertices[np.unique(faces)]
    if not np.all(np.isfinite(points)):  # a Mesh built outside the checks (tree_at)
        raise ValueError("The mesh's vertices must be finite to frame it; some hold NaN or inf.")
    low, high = points.min(axis=0), points.max(axis=0)
    if np.all(low == high):
        raise ValueError(
            f"Every vertex of the mesh is the same point {_show_point(low)}: its faces have "
            "no area, so nothing of it can be seen."
        )
    corners = vertices[faces]
    scale = np.max(high - low)
    areas = np.linalg.norm(
        np.cross((corners[:, 1] - corners[:, 0]) / scale, (corners[:, 2] - corners[:, 0]) / scale),
        axis=-1,
    )
    if not np.any(areas > 0):
        raise ValueError(
            f"Every face of the mesh has zero area (its {len(points)} vertices lie on one line): "
            "nothing of it can be seen."
        )
    return points


def bounding_sphere(mesh: Mesh) -> tuple[np.ndarray, float]:
    """`(centre, radius)` of a sphere holding every vertex that the faces of `mesh` use:
    the bounding box's centre and the largest distance of a vertex from it (float64, host;
    at most `sqrt(3)` times the smallest enclosing sphere's radius).

    **Errors:** as `Camera.framing` (traced, no faces, all vertices at one point or on a line).
    """
    points = _framed_points(mesh)
    centre = (points.min(axis=0) + points.max(axis=0)) / 2
    radius = float(np.max(np.linalg.norm(points - centre, axis=-1)))
    return centre, radius


def default_direction(up: Float[ArrayLike, "3"] = (0.0, 1.0, 0.0)) -> np.ndarray:
    """The default view direction (from the target towards the eye) for a world whose up is
    `up`: OpenGL's `+z` for `+y` up, turned with `up` by the smallest rotation that takes `+y`
    to it (so `-y`, the front view of a z-up world, for `up = +z`; `+z` for `up = +x`). For
    `up = -y` (no smallest rotation) it stays `+z`. Unit `(3,)` float64, perpendicular to
    `up`.

    **Example:**

    ```python
    default_direction((0.0, 0.0, 1.0))  # array([ 0., -1.,  0.])
    ```
    """
    up = _unit_host(np.asarray(up, np.float64), "`up`")
    y, z = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])
    cosine = float(up @ y)
    if cosine <= -1 + 1e-12:
        return z
    # Rodrigues' rotation taking y to up, applied to z: v + w x v + w x (w x v) / (1 + c).
    w = np.cross(y, up)
    turned = z + np.cross(w, z) + np.cross(w, np.cross(w, z)) / (1 + cosine)
    return turned / np.linalg.norm(turned)


def flat_normal(mesh: Mesh) -> np.ndarray | None:
    """The unit normal `(3,)` of a flat mesh's plane (its extent along its thinnest principal
    axis below 1 % of its bounding sphere's diameter), or `None` when the mesh is not flat.
    The sign is arbitrary. **Errors:** as `Camera.framing`."""
    points = _framed_points(mesh)
    centred = points - points.mean(axis=0)
    size = np.max(np.linalg.norm(centred, axis=-1))
    _, _, axes = np.linalg.svd(centred / size, full_matrices=False)
    normal = axes[-1]
    along = centred @ normal
    thickness = float(along.max() - along.min())
    return normal if thickness < _FLAT_THICKNESS * 2 * size else None


def is_edge_on(normal: np.ndarray, direction: Float[ArrayLike, "3"]) -> bool:
    """Whether `direction` (any length but zero) lies within 15 degrees of the plane whose unit
    normal is `normal`: a flat mesh seen along it shows (nearly) nothing."""
    direction = _unit_host(np.asarray(direction, np.float64), "`direction`")
    return abs(float(normal @ direction)) < np.sin(np.deg2rad(_EDGE_ON_DEGREES))


def framing_direction(
    mesh: Mesh, *, up: Float[ArrayLike, "3"] = (0.0, 1.0, 0.0)
) -> np.ndarray:
    """The default view direction of `Camera.framing` (from the mesh towards the eye), unit
    `(3,)` float64: `default_direction(up)` (`+z` for `+y` up), unless the mesh is flat
    (`flat_normal`) and that direction lies within 15 degrees of its plane. Then it is the
    plane's normal, signed towards `up` (a ground plane is seen from above), or, for a plane
    that holds `up`, towards the positive side of its largest component (a wall in the `yz`
    plane is seen from `+x`)."""
    default = default_direction(up)
    normal = flat_normal(mesh)
    if normal is None or not is_edge_on(normal, default):
        return default
    up = _unit_host(np.asarray(up, np.float64), "`up`")
    lean = float(normal @ up)
    if abs(lean) > 1e-6:
        return normal * np.sign(lean)
    return normal * np.sign(normal[np.argmax(np.abs(normal))])


def _unit_host(v: np.ndarray, name: str) -> np.ndarray:
    """`v / |v|` in float64 on the host, `v` of shape `(3,)`, finite and non-zero."""
    if v.shape != (3,) or not np.all(np.isfinite(v)) or not np.any(v):
        raise ValueError(f"{name} must be three finite numbers, not all zero; got {v.tolist()}.")
    v = v / np.max(np.abs(v))
    return v / np.linalg.norm(v)


def _show_point(p) -> str:
    return "(" + ", ".join(f"{float(v):.6g}" for v in p) + ")"
