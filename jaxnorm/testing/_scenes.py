"""Small built-in scenes for tests: the built-in meshes at low detail and cameras that frame
them (the pytest plugin's fixtures are made of these)."""

import numpy as np

from .._camera import Camera
from .._io import BUILTIN_MESHES, Mesh

# A few hundred faces each, so tests that loop over every built-in mesh stay fast.
_DETAIL = {"icosphere": 2, "uv_sphere": 12, "torus": 12, "capsule": 8}

BUILTIN_MESH_SPECS: tuple[str, ...] = tuple(
    f"{name}:{_DETAIL[name]}" if name in _DETAIL else name for name in BUILTIN_MESHES
)
"""Every built-in mesh as a `jaxnorm.load_mesh` spec at low detail (`"icosphere:2"`, ...)."""


def framing_camera(
    width: int = 32, height: int = 32, *, orthographic: bool = False, **options
) -> Camera:
    """A camera at `(0, 0, 3)` looking at the origin (up `+y`) that frames the built-in
    meshes (unit size, centred at the origin).

    **Arguments:**

    - `width`, `height`: image size in pixels.
    - `orthographic`: glOrtho with half-height `ortho_scale = 1.25` instead of a 40 degree
      perspective.
    - `**options`: any other `jaxnorm.Camera` argument (`eye`, `target`, `up`, `fov_y`,
      `near`, `far`, `ortho_scale`) overrides the defaults.
    """
    if orthographic:
        options.setdefault("ortho_scale", 1.25)
    else:
        options.setdefault("fov_y", 40.0)
    eye = options.pop("eye", (0.0, 0.0, 3.0))
    target = options.pop("target", (0.0, 0.0, 0.0))
    up = options.pop("up", (0.0, 1.0, 0.0))
    return Camera(eye, target, up, width=width, height=height, **options)


def _cone(apex, base_centre, radius: float, segments: int = 12):
    """A closed circular cone (`(V, 3)`, `(F, 3)`) from its base disc to `apex`, outward
    faces counter-clockwise."""
    apex, base_centre = np.asarray(apex, float), np.asarray(base_centre, float)
    axis = apex - base_centre
    axis /= np.linalg.norm(axis)
    side = np.cross(axis, [0.0, 0.0, 1.0] if abs(axis[2]) < 0.9 else [1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    other = np.cross(axis, side)
    angles = 2 * np.pi * np.arange(segments) / segments
    ring = base_centre + radius * (np.cos(angles)[:, None] * side + np.sin(angles)[:, None] * other)
    vertices = np.concatenate([ring, [apex, base_centre]])
    tip, centre = segments, segments + 1
    faces = []
    for k in range(segments):
        n = (k + 1) % segments
        faces += [[k, n, tip], [n, k, centre]]
    return vertices, np.asarray(faces)


def spiked_sphere(
    size: int = 128, cones: int = 3, pointing: float = 1.0, base_px: float = 2.0,
    length_px: float = 23.0, radius: float = 0.4, level: int = 4,
) -> tuple[Mesh, Camera]:
    """A sphere with thin cones tapering to a point, seen face-on: the scene where a part
    narrower than a pixel stops covering pixel centres long before its tip.

    A sphere of `radius` (about 20.6 px at 128 px) at the origin, seen by a camera at
    `(0, 0, 3)` with a 45 degree field of view, `size` pixels square, and `cones` circular
    cones along `pointing` x (`+1` or `-1`), `base_px` pixels wide at the sphere's outline,
    tapering to a point `length_px` pixels beyond it (pixels of a 128 px picture: the scene
    is the same at every `size`), at heights spread over half the sphere. One mesh (the
    cones' bases hidden inside the sphere); flat normals."""
    camera = Camera((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), width=size, height=size, fov_y=45.0)
    pixel = 2 * 3.0 * np.tan(np.radians(22.5)) / 128
    sphere = _icosphere(level, radius)
    vertices, faces = [sphere[0]], [sphere[1]]
    offset = len(sphere[0])
    heights = np.linspace(-0.5, 0.5, cones) * radius if cones > 1 else np.zeros(cones)
    for y in heights:
        rim = np.sqrt(radius**2 - y**2)
        base = (pointing * (rim - 2 * pixel), y, 0.0)
        apex = (pointing * (rim + length_px * pixel), y, 0.0)
        cone_vertices, cone_faces = _cone(apex, base, base_px * pixel / 2)
        vertices.append(cone_vertices)
        faces.append(cone_faces + offset)
        offset += len(cone_vertices)
    return Mesh(np.concatenate(vertices).astype(np.float32), np.concatenate(faces)), camera


def parallax_slit(
    size: int = 128, slit_px: float = 0.0, turn_degrees: float = 10.0, near_width: float = 0.5
) -> tuple[Mesh, Camera]:
    """A near plate (`z = +0.5`, `near_width` wide) beside a far plate (`z = -0.5`), their
    facing edges abutting in the picture (or `slit_px` pixels apart at the near plate's
    depth, in pixels of a 128 px picture), the pair turned by `turn_degrees` about the view
    axis: moving the mesh in `+x` opens a see-through slit narrower than a pixel by
    parallax. Camera as `spiked_sphere`'s; the near plate is vertices 0-3."""
    camera = Camera((0.0, 0.0, 3.0), (0.0, 0.0, 0.0), width=size, height=size, fov_y=45.0)
    pixel_near = 2 * 2.5 * np.tan(np.radians(22.5)) / 128
    gap = slit_px * pixel_near
    far_edge = 0.0  # the far plate's edge projects to the picture's centre line
    near_edge = gap  # and the near one `gap` to its right at its depth
    quads = [
        [(near_edge, -0.4, 0.5), (near_edge + near_width, -0.4, 0.5),
         (near_edge + near_width, 0.4, 0.5), (near_edge, 0.4, 0.5)],
        # Taller in the picture than the near plate (34 px against 25 px at 128 px): the
        # slit ends at the near plate's corners, against the far plate.
        [(far_edge - 0.7, -0.8, -0.5), (far_edge, -0.8, -0.5),
         (far_edge, 0.8, -0.5), (far_edge - 0.7, 0.8, -0.5)],
    ]
    vertices = np.asarray(quads, float).reshape(-1, 3)
    angle = np.radians(turn_degrees)
    turn = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0],
                     [0, 0, 1]])
    vertices = vertices @ turn.T
    faces = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    return Mesh(vertices.astype(np.float32), faces), camera


def _icosphere(level: int, radius: float):
    """`(vertices, faces)` of trimesh's icosphere of `level` subdivisions and `radius`."""
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=level, radius=radius)
    return np.asarray(sphere.vertices), np.asarray(sphere.faces)
