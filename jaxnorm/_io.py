"""Meshes for the renderer: arrays, `trimesh.Trimesh`, files trimesh loads, built-in shapes.

Normals are stored **per face corner**, shape `(F, 3, 3)` (face, corner, xyz), so smooth
vertex normals and crease-split normals (a vertex shading each side of a sharp edge with its own
normal, the paper's point R) are the same data structure.
"""

import dataclasses
import functools
import os
import re

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float, Int

from ._memory import BYTES_PER_FACE, check_memory
from ._numerics import normalize_exact, power_of_two_scale
from ._validation import (
    as_array,
    as_host,
    check_at_least,
    check_coordinates,
    check_finite,
    is_traced,
)


class Mesh(eqx.Module):
    """A triangle mesh with per-corner normals.

    **Arguments:**

    - `vertices`: `(V, 3)` world positions.
    - `faces`: `(F, 3)` integer vertex indices in `[0, V)`.
    - `normals`: `(F, 3, 3)` normal of each face corner, or `(V, 3)` vertex normals (gathered
      per corner), or `None` for flat face normals `(v1 - v0) x (v2 - v0)` (eq. 3, normalized).
      Normals need not be unit: span end normals are normalized exactly by the renderer.

    - `opposite`: `(F, 3)` edge topology for silhouette antialiasing: entry `[f, k]` is the
      vertex of the neighbouring face across the edge opposite corner `k` of face `f`, or -1
      where no single neighbour shares that edge (a boundary or non-manifold edge, always a
      silhouette). Default: built once on the host from `faces` by `opposite_vertices`, edges
      matched by vertex position when `vertices` are concrete (so the seams of a file whose
      vertices are split by texture coordinates or normals are not boundaries), else by
      vertex index. When `faces` is traced it
      cannot be built: give it, or keep a mesh built outside and replace its vertices with
      `mesh.with_vertices(...)`.

    - `colours`: optional albedo per face corner, `(F, 3, 3)` RGB (face, corner, rgb), or
      `(V, 3)` per vertex (gathered per corner), values `>= 0` (1 is full reflectance, as
      `Material.albedo`). When given, the renderer interpolates it over each triangle and
      uses it instead of `Material.albedo`. `load_mesh` fills it from files with vertex or
      face colours (8-bit values divided by 255, no gamma curve: the renderer's colours are
      written to images as they are).

    - `uvs`: optional texture coordinates per face corner, `(F, 3, 2)` (face, corner, `(u, v)`),
      or `(V, 2)` per vertex (gathered per corner); OpenGL's convention: `u` runs along a
      texture array's columns and `v` along its rows, `texels[0]` (the first row) being the
      row at `v = 0`, so texel `(floor(v H), floor(u W))` is sampled at `(u, v)`. An image
      file stores its top row first, and OBJ's (and PLY's) `v = 0` is the picture's
      bottom: its array is flipped, `image[::-1]`, as OpenGL's `glTexImage2D` receives an
      OBJ texture (`jaxnorm.load_materials` does it). glTF counts `v` from the top: its
      `v` is stored here as `1 - v` (`load_mesh` does it), so the same flipped array
      applies. Finite when concrete; any range (the texture's wrap mode decides what lies
      outside `[0, 1]`).

    `vertices`, `normals`, `colours` and `uvs` are array leaves (differentiable); `faces` and
    `opposite` are integer leaves.

    **Errors:** concrete (not traced) input is validated before any cast, with a `ValueError`
    naming the problem: vertices and normals finite (NaN and inf said as such), vertex
    coordinates at most 1/64 of the dtype's largest number (5.3e36 in float32: beyond that
    the renderer's differences and sums overflow), face indices in `[0, V)` (checked before
    the cast to int32, which would wrap `2**40` to 0). Under `jit`/`vmap`/`grad` the values
    are not checked here: the renderer checks traced face indices (an equinox runtime error)
    and drops triangles with non-finite vertices. Flat normals are computed with the edges
    scaled by a common power of two, so meshes far from unit scale (1e19, 1e-20) get them.

    **Example:**

    ```python
    mesh = jaxnorm.Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=3))
    ```
    """

    vertices: Float[Array, "V 3"]
    faces: Int[Array, "F 3"]
    normals: Float[Array, "F 3 3"]
    opposite: Int[Array, "F 3"] | None
    colours: Float[Array, "F 3 3"] | None
    uvs: Float[Array, "F 3 2"] | None

    def __init__(
        self,
        vertices: Float[ArrayLike, "V 3"],
        faces: Int[ArrayLike, "F 3"],
        normals: Float[ArrayLike, "F 3 3"] | Float[ArrayLike, "V 3"] | None = None,
        opposite: Int[ArrayLike, "F 3"] | None = None,
        *,
        colours: Float[ArrayLike, "F 3 3"] | Float[ArrayLike, "V 3"] | None = None,
        uvs: Float[ArrayLike, "F 3 2"] | Float[ArrayLike, "V 2"] | None = None,
    ):
        vertices = np.asarray(vertices) if np.isscalar(vertices) else as_host(vertices)
        if not jnp.issubdtype(vertices.dtype, jnp.floating):
            vertices = vertices.astype(jnp.result_type(float))
        if vertices.ndim != 2 or vertices.shape[1] != 3:
            raise ValueError(f"`vertices` must have shape (V, 3); got {vertices.shape}.")
        dtype = jnp.result_type(vertices)
        if not is_traced(vertices):
            _check_vertices(np.asarray(vertices), dtype)
        faces = np.asarray(faces) if np.isscalar(faces) else as_host(faces)
        if faces.ndim != 2 or faces.shape[1] != 3:
            raise ValueError(f"`faces` must have shape (F, 3) (triangles); got {faces.shape}.")
        if not jnp.issubdtype(faces.dtype, jnp.integer) or faces.dtype == bool:
            raise ValueError(f"`faces` must be integer vertex indices; got dtype {faces.dtype}.")
        if vertices.shape[0] > np.iinfo(np.int32).max:
            raise ValueError(
                f"The mesh has {vertices.shape[0]} vertices; the renderer indexes them with "
                f"int32, so at most {np.iinfo(np.int32).max}."
            )
        if not is_traced(faces):
            # Before the cast to int32, which would wrap 2**40 to 0.
            _check_faces(np.asarray(faces), vertices.shape[0])
        # Kept on the host for the edge topology: under jit the int32 cast below is staged and
        # gives a tracer even for concrete faces.
        host_faces = None if is_traced(faces) else np.asarray(faces)
        host_vertices = None if is_traced(vertices) else np.asarray(vertices)
        vertices = as_array(vertices, dtype)
        faces = as_array(faces, jnp.int32)
        num_faces = faces.shape[0]
        if normals is None:
            flat = _flat_normals(vertices, faces)
            normals = jnp.broadcast_to(flat[:, None, :], (num_faces, 3, 3))
        else:
            normals = _per_corner("normals", normals, faces, vertices.shape[0], dtype)
        if opposite is not None:
            opposite = jnp.asarray(opposite)
            if opposite.shape != faces.shape or not jnp.issubdtype(opposite.dtype, jnp.integer):
                raise ValueError(
                    f"`opposite` must be an integer array of shape {faces.shape} (one vertex per "
                    f"face edge); got {opposite.shape} {opposite.dtype}."
                )
            opposite = opposite.astype(jnp.int32)
        elif host_faces is not None:
            opposite = as_array(opposite_vertices(host_faces, host_vertices), jnp.int32)
        if colours is not None:
            colours = _per_corner("colours", colours, faces, vertices.shape[0], dtype, at_least=0)
        if uvs is not None:
            uvs = _per_corner("uvs", uvs, faces, vertices.shape[0], dtype, channels=2)
        self.vertices = vertices
        self.faces = faces
        self.normals = normals
        self.opposite = opposite
        self.colours = colours
        self.uvs = uvs

    def with_vertices(self, vertices: Float[ArrayLike, "V 3"]) -> "Mesh":
        """The same mesh (faces, normals, topology) with new vertex positions `(V, 3)`, for
        example inside a loss that moves the vertices; works under `jit`/`grad`."""
        vertices = jnp.asarray(vertices)
        if vertices.shape != self.vertices.shape:
            raise ValueError(
                f"`vertices` must have the mesh's shape {self.vertices.shape}; got "
                f"{vertices.shape}."
            )
        return eqx.tree_at(lambda m: m.vertices, self, vertices)

    @property
    def num_faces(self) -> int:
        return self.faces.shape[0]

    @classmethod
    def from_trimesh(
        cls, mesh, normals: str | float = "vertex", *, colours: bool = True
    ) -> "Mesh":
        """Build a `Mesh` from a `trimesh.Trimesh`.

        **Arguments:**

        - `mesh`: a `trimesh.Trimesh` (a `trimesh.Scene` is concatenated into one mesh).
        - `normals`: `"vertex"` (the mesh's `vertex_normals`: those stored in the file when it
          had some, else trimesh's average), `"uniform"`, `"area"` or `"angle"` (computed by
          `jaxnorm.vertex_normals` with that weighting; `"uniform"` is the paper's equal-weight
          average), `"face"` (flat shading), or a crease angle in degrees
          (`jaxnorm.corner_normals`: each side of an edge sharper than the angle keeps its own
          normal, the paper's point R).
        - `colours`: take the mesh's vertex or face colours (trimesh's `visual`, when it
          holds colours rather than a texture) as `Mesh.colours`; `False` ignores them.
        """
        import trimesh

        from ._normals import corner_normals, vertex_normals

        if isinstance(mesh, trimesh.Scene):
            mesh = mesh.to_geometry()
        if not isinstance(mesh, trimesh.Trimesh):
            raise ValueError(f"Expected a trimesh.Trimesh; got {type(mesh).__name__}.")
        vertices = np.asarray(mesh.vertices, dtype=np.float32)
        faces = np.asarray(mesh.faces, dtype=np.int32)
        if isinstance(normals, str):
            if normals == "vertex":
                corner = np.asarray(mesh.vertex_normals, dtype=np.float32)[faces]
            elif normals in ("uniform", "area", "angle"):
                corner = np.asarray(vertex_normals(vertices, faces, normals))[faces]
            elif normals == "face":
                corner = None
            else:
                raise ValueError(
                    f"Unknown normals option {normals!r}; use 'vertex', 'uniform', 'area', "
                    "'angle', 'face' or a crease angle in degrees."
                )
        else:
            angle = float(normals)
            if not np.isfinite(angle) or angle < 0:
                raise ValueError(
                    f"The crease angle must be a finite number of degrees >= 0; got {angle}."
                )
            corner = np.asarray(corner_normals(vertices, faces, angle))
        return cls(vertices, faces, corner, colours=_trimesh_colours(mesh) if colours else None)


def _per_corner(
    name: str, values, faces, num_vertices: int, dtype, at_least=None, channels: int = 3
):
    """A `Mesh` attribute given per corner `(F, 3, C)` or per vertex `(V, C)` (gathered per
    corner), `C = channels`, checked finite (and `>= at_least`) when concrete and cast to
    `dtype`."""
    values = as_host(values)
    if not is_traced(values):
        check_finite(f"Mesh `{name}`", values, dtype)
        if at_least is not None:
            check_at_least(f"Mesh `{name}`", values, at_least)
    values = as_array(values, dtype)
    per_corner = (faces.shape[0], 3, channels)
    if values.shape == (num_vertices, channels) and values.shape != per_corner:
        return values[faces]
    if values.shape != per_corner:
        raise ValueError(
            f"`{name}` must have shape (F, 3, {channels}) = {per_corner} (per corner) or "
            f"(V, {channels}) = {(num_vertices, channels)} (per vertex); got {values.shape}."
        )
    return values


def _trimesh_colours(mesh) -> np.ndarray | None:
    """`(F, 3, 3)` float32 corner colours in `[0, 1]` from a trimesh mesh's vertex or face
    colours, or `None` when it has none (trimesh's `visual.kind` is then not "vertex" or
    "face"; alpha is dropped)."""
    visual = getattr(mesh, "visual", None)
    kind = getattr(visual, "kind", None)
    if kind == "vertex":
        rgb = np.asarray(visual.vertex_colors)[:, :3][np.asarray(mesh.faces)]
    elif kind == "face":
        rgb = np.repeat(np.asarray(visual.face_colors)[:, None, :3], 3, axis=1)
    else:
        return None
    return (rgb.astype(np.float32) / 255).astype(np.float32)


def opposite_vertices(
    faces: Int[np.ndarray, "F 3"], vertices: Float[np.ndarray, "V 3"] | None = None
) -> Int[np.ndarray, "F 3"]:
    """For each face corner, the vertex across the opposite edge in the neighbouring face.

    **Arguments:**

    - `faces`: `(F, 3)` integer vertex indices (numpy, host).
    - `vertices`: `(V, 3)` positions (numpy, host), optional: vertices at exactly the same
      position count as one for matching edges (files split vertices along texture and
      normal seams; those seams are not boundaries of the surface). The entries returned
      are still indices into `vertices`.

    **Returns:**

    `(F, 3)` int32: entry `[f, k]` is the third vertex of the other face sharing the edge
    `(faces[f, k+1], faces[f, k+2])` (indices mod 3), or -1 when no other face or more than
    one other face shares it, or when face `f` repeats a vertex. Edges match by vertex index
    (by position with `vertices`), in either direction. This is nvdiffrast's
    edge-to-opposite-vertex table (Laine et al. 2020, built there in a hash on the GPU), made
    by sorting on the host.
    """
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    num_faces = faces.shape[0]
    out = np.full((num_faces, 3), -1, dtype=np.int32)
    if num_faces == 0:
        return out
    welded = faces
    if vertices is not None:
        positions = np.asarray(vertices).reshape(-1, 3)
        _, canonical = np.unique(positions, axis=0, return_inverse=True)
        welded = canonical.reshape(-1)[faces]
    a = welded[:, [1, 2, 0]]
    b = welded[:, [2, 0, 1]]
    proper = (welded[:, 0] != welded[:, 1]) & (welded[:, 1] != welded[:, 2]) & (
        welded[:, 2] != welded[:, 0]
    )
    low, high = np.minimum(a, b), np.maximum(a, b)
    key = (low * (int(welded.max()) + 1) + high).reshape(-1)
    slot = np.arange(3 * num_faces)
    keep = np.repeat(proper, 3)
    key, slot = key[keep], slot[keep]
    order = np.argsort(key, kind="stable")
    key, slot = key[order], slot[order]
    # Keys seen exactly twice are manifold interior edges: each side gets the other's vertex.
    starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    counts = np.diff(np.r_[starts, key.size])
    pairs = starts[counts == 2]
    first, second = slot[pairs], slot[pairs + 1]
    third = faces.reshape(-1)
    flat = out.reshape(-1)
    flat[first] = third[second]
    flat[second] = third[first]
    return flat.reshape(num_faces, 3)


def _flat_normals(vertices: Array, faces: Array) -> Float[Array, "F 3"]:
    """Unit face normals `(v1 - v0) x (v2 - v0)` (eq. 3), zero for degenerate faces.

    The edges are scaled by a power of two common to the mesh before the cross product, so a
    mesh at 1e19 (whose edge products overflow float32) or at 1e-20 (underflow) still gets
    its normals; the scale is exact and the unit normals do not depend on it."""
    corners = vertices[faces]
    edges = jnp.stack([corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]])
    scale, _ = power_of_two_scale(jnp.max(jnp.abs(edges), initial=0))
    edges = edges * scale
    return normalize_exact(jnp.cross(edges[0], edges[1]).T).T


def _check_vertices(vertices: np.ndarray, dtype) -> None:
    """Finite vertices, within the float range that the renderer's arithmetic keeps finite."""
    for label, bad in (("NaN", np.isnan(vertices)), ("inf", np.isinf(vertices))):
        rows = np.nonzero(np.any(bad, axis=1))[0]
        if rows.size:
            count = "1 vertex holds" if rows.size == 1 else f"{rows.size} vertices hold"
            raise ValueError(
                f"Mesh vertices must be finite; {count} {label} (first: vertex {rows[0]}, "
                f"counting from 0, = {vertices[rows[0]].tolist()})."
            )
    check_coordinates("Mesh vertices", vertices, dtype)


def _check_faces(faces: np.ndarray, num_vertices: int) -> None:
    if faces.size and (faces.min() < 0 or faces.max() >= num_vertices):
        bad = np.nonzero(np.any((faces < 0) | (faces >= num_vertices), axis=1))[0]
        count = "1 face" if bad.size == 1 else f"{bad.size} faces"
        raise ValueError(
            f"Face indices out of range: they must lie in [0, {num_vertices}) (the number of "
            f"vertices); {count} do not (first: face {bad[0]} = {faces[bad[0]].tolist()})."
        )


# The names `builtin_mesh` accepts.
BUILTIN_MESHES = ("icosphere", "uv_sphere", "torus", "capsule", "box")


def builtin_mesh(spec: str) -> "object":
    """A `trimesh.Trimesh` from `trimesh.creation`, nothing downloaded.

    **Arguments:**

    - `spec`: `NAME[:DETAIL]`: `icosphere:N` (`icosphere(subdivisions=N)`, default 3, unit
      radius, its vertex normals are the unit positions), `uv_sphere:N` (N segments),
      `torus:N` (major radius 1, minor 0.35, N major sections), `capsule:N` (radius 0.5,
      height 1, N sections), `box` (unit cube; flat faces, creases everywhere).
    """
    import trimesh

    name, _, detail = spec.partition(":")
    if name not in BUILTIN_MESHES:
        raise ValueError(f"Unknown built-in mesh {name!r}; choose one of {list(BUILTIN_MESHES)}.")
    try:
        level = int(detail) if detail else None
    except ValueError:
        raise ValueError(f"Built-in mesh detail must be an integer; got {detail!r}.") from None
    if level is not None and level < 0:
        raise ValueError(f"Built-in mesh detail must be >= 0; got {level}.")
    faces = builtin_face_count(name, level)
    if faces > np.iinfo(np.int32).max // 2:
        raise ValueError(
            f"Built-in mesh {spec!r} would have about {faces:.3g} faces, more than the renderer "
            "indexes with int32; choose a smaller detail."
        )
    check_memory(
        f"Built-in mesh {spec!r} ({faces:.3g} faces)",
        BYTES_PER_FACE * faces,
        "choose a smaller detail",
    )
    if name == "icosphere":
        return trimesh.creation.icosphere(subdivisions=3 if level is None else level)
    if name == "uv_sphere":
        n = 32 if level is None else max(level, 3)
        return trimesh.creation.uv_sphere(count=[n, n])
    if name == "torus":
        n = 48 if level is None else max(level, 3)
        return trimesh.creation.torus(
            major_radius=1.0, minor_radius=0.35, major_sections=n, minor_sections=max(n // 2, 3)
        )
    if name == "capsule":
        n = 32 if level is None else max(level, 3)
        return trimesh.creation.capsule(height=1.0, radius=0.5, count=[n, n])
    return trimesh.creation.box()


def builtin_face_count(name: str, level: int | None) -> int:
    """Faces of the built-in mesh `name` at detail `level` (`None`: the default), computed
    from the construction without building it."""
    if name == "icosphere":
        return 20 * 4 ** (3 if level is None else level)
    if name == "box":
        return 12
    default = 48 if name == "torus" else 32
    n = default if level is None else max(level, 3)
    if name == "torus":
        return 2 * n * max(n // 2, 3)
    even = n + n % 2  # trimesh rounds the sphere and capsule counts up to even
    return 4 * even * (even - 2) if name == "uv_sphere" else 2 * even * even


# Optional packages trimesh imports for some formats: module name -> what to pip install.
_OPTIONAL_PACKAGES = {
    "charset_normalizer": "charset-normalizer",
    "collada": "pycollada",
    "networkx": "networkx",
    "lxml": "lxml",
    "shapely": "shapely",
    "rtree": "rtree",
    "scipy": "scipy",
    "xxhash": "xxhash",
    "PIL": "pillow",
}
# Formats whose trimesh loader needs an optional package even for a well-formed file.
_FORMAT_PACKAGES = {".dae": "pycollada", ".zae": "pycollada", ".3mf": "networkx and lxml"}
# Text formats: undecodable bytes mean garbage (trimesh would need charset-normalizer).
_TEXT_FORMATS = (".obj", ".off")


@dataclasses.dataclass(frozen=True)
class FileMesh:
    """A mesh file's triangles and what the file stores with them, nothing merged or
    recomputed (host numpy arrays; `read_mesh_file` makes it, `load_mesh` turns it into a
    `Mesh`, `jaxnorm.load_materials` reads the materials it refers to).

    - `vertices`: `(V, 3)` float64 in the file's order (glTF: each node's transform applied).
    - `faces`: `(F, 3)` int64 indices into `vertices`.
    - `normals`: `(F, 3, 3)` float64 corner normals stored in the file (OBJ `vn`, PLY
      `nx ny nz`, OFF `NOFF`, glTF `NORMAL`), or `None`; `normal_given` `(F, 3)` bool marks the
      corners that have one (an OBJ may give `vn` to some faces only).
    - `colours`: `(F, 3, 3)` float64 corner colours in `[0, 1]`, or `None`.
    - `uvs`: `(F, 3, 2)` float64 corner texture coordinates in `Mesh.uvs`'s convention, or
      `None`; `uv_given` as for normals.
    - `face_material`: `(F,)` int64 index into `material_names`, -1 for a face without one.
    - `material_names`: one name per material the faces refer to.
    - `material_source`: what `load_materials` needs to read them (format-specific, private).
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None = None
    normal_given: np.ndarray | None = None
    colours: np.ndarray | None = None
    uvs: np.ndarray | None = None
    uv_given: np.ndarray | None = None
    face_material: np.ndarray | None = None
    material_names: tuple[str, ...] = ()
    material_source: object = None


# What each extension's content looks like: a format is named by a signature in its first
# bytes (GLB's magic, PLY's and OFF's first word, glTF's JSON, OBJ's `v`/`f` statements,
# STL's ASCII keywords or binary size), so that a file named for another format is said to be
# one (an OBJ renamed to .stl) rather than failing inside the wrong reader.
_FORMAT_NAMES = {
    ".obj": "OBJ", ".ply": "PLY", ".off": "OFF", ".stl": "STL", ".glb": "GLB",
    ".gltf": "glTF",
}
_OBJ_VERTEX = re.compile(rb"^[ \t]*v[ \t]+[-+.\d]", re.M)
_OBJ_FACE = re.compile(rb"^[ \t]*f[ \t]+[-+\d]", re.M)


def sniff_format(data: bytes) -> str | None:
    """The mesh format `data` looks like: one of `_FORMAT_NAMES`'s values, or `None` when no
    signature matches. Only unambiguous signatures count (a binary STL's 80-byte header may
    say anything, so its size decides)."""
    if data[:4] == b"glTF":
        return "GLB"
    head = data[:4096].lstrip()
    if re.match(rb"ply[ \t]*\r?\n", head):
        return "PLY"
    if len(data) >= 84 and len(data) == 84 + 50 * int.from_bytes(data[80:84], "little"):
        return "STL"
    if head[:1] == b"{" and b'"asset"' in data[:65536]:
        return "glTF"
    first = re.sub(rb"#[^\n]*", b"", head).split(None, 1)[:1]
    if first and first[0] in (b"OFF", b"COFF", b"NOFF", b"CNOFF"):
        return "OFF"
    if head.startswith(b"solid") and b"facet" in data[:65536] and b"vertex" in data[:65536]:
        return "STL"
    sample = data[:65536]
    if b"\x00" not in sample and _OBJ_VERTEX.search(sample) and _OBJ_FACE.search(data):
        return "OBJ"
    return None


def _check_format(path: str, extension: str, data: bytes) -> None:
    """Refuse a file whose content is plainly another mesh format than its extension says."""
    expected = _FORMAT_NAMES.get(extension)
    found = sniff_format(data)
    if expected is None or found is None or found == expected:
        return
    if {expected, found} == {"GLB", "glTF"}:
        return  # trimesh reads either under both names
    suffix = {v: k for k, v in _FORMAT_NAMES.items()}[found]
    raise ValueError(
        f"Mesh file {path!r} is named {extension} but its content is {found}, not {expected} "
        f"(rename it to {suffix})."
    )


def read_mesh_file(path: str) -> FileMesh:
    """The triangles of a mesh file and what it stores with them (see `FileMesh`), each failure
    a one-line `ValueError` that names the file and the problem (see `load_mesh`).

    OBJ is read here (`jaxnorm._obj`), keeping the file's `v`, `vt`, `vn` as written; the other
    formats with trimesh's readers, without its processing (`process=False`: no vertex merging
    and no normals recomputed). PLY normals (`nx ny nz`, which trimesh's reader drops) and
    texture coordinates (`s t`, `u v`, `texture_u texture_v`, or a per-face `texcoord` list on
    triangles) are taken from the file's own elements."""
    if os.path.isdir(path):
        raise ValueError(f"Mesh file {path!r} is a directory, not a mesh file.")
    if not os.path.exists(path):
        raise ValueError(f"Mesh file {path!r} does not exist (a broken link).")
    try:
        with open(path, "rb") as file:
            data = file.read()
    except OSError as error:
        raise ValueError(f"Mesh file {path!r} cannot be read: {error.strerror}.") from None
    if not data.strip():
        raise ValueError(f"Mesh file {path!r} is empty.")
    extension = os.path.splitext(path)[1].lower()
    _check_format(path, extension, data)
    if extension in _TEXT_FORMATS:
        try:
            data.decode("utf-8")
        except UnicodeDecodeError as error:
            raise ValueError(
                f"Mesh file {path!r} is not a text {extension[1:].upper()} file (not UTF-8: "
                f"byte {error.start} is {data[error.start]:#04x}); a file in another text "
                "encoding can be read once the optional package charset-normalizer is "
                "installed (pip install charset-normalizer)."
            ) from None
    strips = extension == ".ply" and _PLY_STRIPS.search(data[: data.find(b"end_header")])
    try:
        if extension == ".obj":
            from ._obj import read_obj

            try:
                geometry = read_obj(data.decode("utf-8"))
            except ValueError as error:
                raise ValueError(f"Mesh file {path!r}: {error}.") from None
            result = _obj_file_mesh(geometry, path)
        elif strips:
            result = _trimesh_file_mesh(_ply_with_strips(data), _ply_extras(data))
        elif extension == ".ply":
            import io

            import trimesh
            from trimesh.exchange.ply import load_ply

            kwargs = load_ply(io.BytesIO(data), fix_texture=False, skip_materials=True)
            extras = _ply_extras(data, kwargs.pop("metadata", {}), path)
            kwargs.pop("visual", None)  # texture coordinates: from the file's own elements
            result = _trimesh_file_mesh(trimesh.Trimesh(**kwargs, process=False), extras)
        elif extension == ".off":
            result = _trimesh_file_mesh(_read_off(data))
        elif extension in (".glb", ".gltf"):
            import trimesh

            scene = trimesh.load(path, force="scene", process=False)
            result = _scene_file_mesh(scene, path)
        else:
            import trimesh

            loaded = trimesh.load(path, force="mesh", process=False)
            if not isinstance(loaded, trimesh.Trimesh):
                raise ValueError(
                    f"Mesh file {path!r} holds no triangle mesh (trimesh read a "
                    f"{type(loaded).__name__})."
                )
            # STL facet normals are not kept: writers often leave them zero, and the facet's
            # winding says the same.
            result = _trimesh_file_mesh(loaded)
    except ValueError as error:
        if f"{path!r}" in str(error):
            raise
        reason = " ".join(str(error).split()) or type(error).__name__
        raise ValueError(
            f"Mesh file {path!r} cannot be read as a mesh (ValueError: {reason})."
        ) from None
    except ImportError as error:  # ModuleNotFoundError included
        if error.name == "charset_normalizer" and extension not in _FORMAT_PACKAGES:
            raise ValueError(
                f"Mesh file {path!r} is not a valid {extension[1:].upper() or 'mesh'} file "
                "(trimesh fell back to reading it as text and it is not UTF-8; text in "
                "another encoding needs the optional package charset-normalizer)."
            ) from None
        package = _FORMAT_PACKAGES.get(extension) or _OPTIONAL_PACKAGES.get(
            (error.name or "").split(".")[0], error.name or "an optional package"
        )
        raise ValueError(
            f"Mesh file {path!r}: reading {extension or 'this'} files needs the optional "
            f"package {package} (pip install {package.replace(' and ', ' ')}), or convert the "
            "file to OBJ, PLY, STL or GLB."
        ) from None
    except IndexError as error:
        detail = str(error)
        if "does not exist" not in detail:
            detail = f"a face refers to a vertex that does not exist ({detail})"
        raise ValueError(f"Mesh file {path!r}: {detail}.") from None
    except Exception as error:  # trimesh's parsers raise many types for malformed files
        reason = " ".join(str(error).split()) or type(error).__name__
        raise ValueError(
            f"Mesh file {path!r} cannot be read as a mesh ({type(error).__name__}: {reason})."
        ) from None
    vertices, faces = result.vertices, result.faces
    try:
        _check_vertices(vertices, np.float32)
        if faces.size:
            _check_faces(faces, len(vertices))
    except ValueError as error:
        raise ValueError(f"Mesh file {path!r}: {error}") from None
    if len(faces) == 0:
        points = f" (only {len(vertices)} vertices)" if len(vertices) else ""
        raise ValueError(f"Mesh file {path!r} holds no triangles{points}.")
    return result


def _obj_file_mesh(geometry, path: str) -> FileMesh:
    colours = geometry.vertex_colours
    return FileMesh(
        vertices=geometry.vertices,
        faces=geometry.faces,
        normals=geometry.normals,
        normal_given=geometry.normal_given,
        colours=None if colours is None else colours[geometry.faces],
        uvs=geometry.uvs,
        uv_given=geometry.uv_given,
        face_material=geometry.face_material,
        material_names=geometry.material_names,
        material_source=("obj", path, geometry.libraries),
    )


def _trimesh_file_mesh(mesh, extras: dict | None = None) -> FileMesh:
    """A `FileMesh` of an unprocessed `trimesh.Trimesh`: its vertices, faces and colours, and
    the per-vertex normals and texture coordinates in `extras` (`"normals"` `(V, 3)`,
    `"uvs"` `(V, 2)` or `"corner_uvs"` `(F, 3, 2)`, `"texture"` a file name)."""
    extras = extras or {}
    vertices = np.asarray(mesh.vertices, np.float64)
    faces = np.asarray(mesh.faces, np.int64).reshape(-1, 3)
    normals = extras.get("normals")
    if normals is None and "vertex_normals" in mesh._cache:  # given to the constructor
        normals = np.asarray(mesh.vertex_normals)
    colours = _trimesh_colours(mesh)
    uvs = extras.get("corner_uvs")
    if uvs is None and extras.get("uvs") is not None:
        uvs = np.asarray(extras["uvs"], np.float64)[faces]
    texture = extras.get("texture")
    return FileMesh(
        vertices=vertices,
        faces=faces,
        normals=None if normals is None else np.asarray(normals, np.float64)[faces],
        normal_given=None if normals is None else np.ones(faces.shape, bool),
        colours=None if colours is None else colours.astype(np.float64),
        uvs=uvs,
        uv_given=None if uvs is None else np.ones(faces.shape, bool),
        face_material=np.full(len(faces), 0 if texture else -1, np.int64),
        material_names=("texture",) if texture else (),
        material_source=("ply", extras.get("path"), texture) if texture else None,
    )


# PLY vertex properties that hold texture coordinates, in the order tried (trimesh's list).
_PLY_UV_NAMES = (("texture_u", "texture_v"), ("u", "v"), ("s", "t"))


def _ply_extras(data: bytes, metadata: dict | None = None, path: str | None = None) -> dict:
    """Normals, texture coordinates and the texture file of a PLY file, from its raw elements
    (trimesh's reader drops the normals and merges per-face texture coordinates)."""
    import io

    if metadata is None:
        from trimesh.exchange.ply import load_ply

        metadata = load_ply(io.BytesIO(data), fix_texture=False, skip_materials=True)[
            "metadata"
        ]
    raw = metadata.get("_ply_raw", {})
    extras: dict = {"path": path}
    vertex = raw.get("vertex", {}).get("data")
    names = _field_names(vertex)
    if {"nx", "ny", "nz"} <= names:
        extras["normals"] = np.stack(
            [np.asarray(vertex[k], np.float64).reshape(-1) for k in ("nx", "ny", "nz")],
            axis=-1,
        )
    for u, v in _PLY_UV_NAMES:
        if {u, v} <= names:
            extras["uvs"] = np.stack(
                [np.asarray(vertex[k], np.float64).reshape(-1) for k in (u, v)], axis=-1
            )
            break
    face = raw.get("face", {}).get("data")
    if "uvs" not in extras and "texcoord" in _field_names(face):
        texcoord = face["texcoord"]
        if texcoord.dtype.names:  # binary: (count, values) per face
            texcoord = texcoord["f1"]
        texcoord = np.asarray(texcoord, np.float64)
        if texcoord.ndim == 2 and texcoord.shape[1] == 6:
            extras["corner_uvs"] = texcoord.reshape(-1, 3, 2)
    header = data[: data.find(b"end_header")].decode("latin-1")
    found = re.search(r"^comment[ \t]+TextureFile[ \t]+(.+?)[ \t]*$", header, re.M | re.I)
    if found:
        extras["texture"] = found.group(1)
    return extras


def _field_names(element) -> set:
    if element is None:
        return set()
    if isinstance(element, dict):
        return set(element)
    return set(getattr(getattr(element, "dtype", None), "names", None) or ())


def _scene_file_mesh(scene, path: str) -> FileMesh:
    """A glTF/GLB scene as one `FileMesh` in world coordinates: each node's geometry (one per
    glTF primitive) with the node's transform applied to its vertices and, by the inverse
    transpose, to its normals (each kept at its stored length); a mirroring transform
    reverses the winding, as the glTF specification says. Each primitive's material is one
    material (`face_material`). Where some primitives have vertex colours and others none,
    those get `Material`'s default albedo 0.8."""
    import trimesh

    pieces = []
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        mesh = scene.geometry[name]
        if isinstance(mesh, trimesh.Trimesh):
            pieces.append((np.asarray(transform, np.float64), mesh))
    if not pieces:
        return FileMesh(np.zeros((0, 3)), np.zeros((0, 3), np.int64))
    coloured = [_trimesh_colours(mesh) is not None for _, mesh in pieces]
    with_normals = ["vertex_normals" in mesh._cache for _, mesh in pieces]
    with_uvs = [_trimesh_uv(mesh) is not None for _, mesh in pieces]
    materials: list = []
    parts = {k: [] for k in ("vertices", "faces", "normals", "given", "colours", "uvs", "uvg",
                             "material")}
    offset = 0
    for (transform, mesh), has_colours, has_normals, has_uvs in zip(
        pieces, coloured, with_normals, with_uvs, strict=True
    ):
        linear = transform[:3, :3]
        vertices = np.asarray(mesh.vertices, np.float64) @ linear.T + transform[:3, 3]
        faces = np.asarray(mesh.faces, np.int64)
        order = [0, 2, 1] if np.linalg.det(linear) < 0 else [0, 1, 2]
        faces = faces[:, order]
        parts["vertices"].append(vertices)
        parts["faces"].append(faces + offset)
        offset += len(vertices)
        if has_normals:
            stored = np.asarray(mesh.vertex_normals, np.float64)
            turned = stored @ np.linalg.inv(linear)  # rows times the inverse transpose's T
            length = np.linalg.norm(turned, axis=-1, keepdims=True)
            scale = np.divide(np.linalg.norm(stored, axis=-1, keepdims=True), length,
                              out=np.zeros_like(length), where=length > 0)
            parts["normals"].append((turned * scale)[faces])
        else:
            parts["normals"].append(np.zeros(faces.shape + (3,)))
        parts["given"].append(np.full(faces.shape, has_normals))
        colours = _trimesh_colours(mesh)
        parts["colours"].append(
            np.full(faces.shape + (3,), 0.8) if colours is None else colours[:, order]
        )
        uv = _trimesh_uv(mesh)
        parts["uvs"].append(np.zeros(faces.shape + (2,)) if uv is None else uv[faces])
        parts["uvg"].append(np.full(faces.shape, uv is not None))
        material = getattr(getattr(mesh, "visual", None), "material", None)
        index = -1
        if material is not None:
            if not any(material is m for m in materials):
                materials.append(material)
            index = next(k for k, m in enumerate(materials) if m is material)
        parts["material"].append(np.full(len(faces), index, np.int64))
    given = np.concatenate(parts["given"])
    uv_given = np.concatenate(parts["uvg"])
    names = tuple(getattr(m, "name", None) or f"material {k}" for k, m in enumerate(materials))
    return FileMesh(
        vertices=np.concatenate(parts["vertices"]),
        faces=np.concatenate(parts["faces"]),
        normals=np.concatenate(parts["normals"]) if any(with_normals) else None,
        normal_given=given if any(with_normals) else None,
        colours=np.concatenate(parts["colours"]) if any(coloured) else None,
        uvs=np.concatenate(parts["uvs"]) if any(with_uvs) else None,
        uv_given=uv_given if any(with_uvs) else None,
        face_material=np.concatenate(parts["material"]),
        material_names=names,
        material_source=("gltf", path, tuple(materials)),
    )


def _trimesh_uv(mesh) -> np.ndarray | None:
    """`(V, 2)` texture coordinates of a trimesh mesh's `TextureVisuals` (its loaders have
    already flipped glTF's `v` to OBJ's), or `None`."""
    uv = getattr(getattr(mesh, "visual", None), "uv", None)
    if uv is None or np.shape(uv) != (len(mesh.vertices), 2):
        return None
    return np.asarray(uv, np.float64)


@functools.lru_cache(maxsize=2)
def _read_cached(path: str, stamp: tuple) -> FileMesh:
    del stamp  # part of the key only: a moved or changed file is read again
    return read_mesh_file(path)


def read_mesh_file_cached(path: str) -> FileMesh:
    """`read_mesh_file`, the last two files kept while unchanged (same size and modification
    time), so that `load_mesh` and `load_materials` of one file read it once."""
    try:
        info = os.stat(path)
    except OSError:
        return read_mesh_file(path)
    return _read_cached(path, (os.path.realpath(path), info.st_size, info.st_mtime_ns))


# A PLY header declaring triangle strips (`element tristrips N`), as some scanners write them.
_PLY_STRIPS = re.compile(rb"^element[ \t]+tristrips[ \t]", re.M)


def strips_to_triangles(strips) -> Int[np.ndarray, "F 3"]:
    """Triangles of triangle strips, as OpenGL's `GL_TRIANGLE_STRIP` draws them.

    **Arguments:**

    - `strips`: a sequence of 1-D integer arrays (one per PLY `tristrips` element), each a
      strip of vertex indices in which `-1` ends one strip and starts the next.

    **Returns:**

    `(F, 3)` int64 triangles: strip `s` gives `(s[k], s[k+1], s[k+2])` for even `k` and
    `(s[k+1], s[k], s[k+2])` for odd `k`, so every triangle keeps the winding of the first
    (OpenGL's rule). Triangles that repeat a vertex, which strips use to turn corners and to
    join strips, are dropped.
    """
    triangles = []
    for strip in strips:
        strip = np.asarray(strip, dtype=np.int64).reshape(-1)
        # Split at the restarts; each piece is one strip.
        ends = np.flatnonzero(strip < 0)
        for piece in np.split(strip, ends):
            piece = piece[piece >= 0]
            if piece.size < 3:
                continue
            k = np.arange(piece.size - 2)
            odd = k % 2 == 1
            first = np.where(odd, piece[k + 1], piece[k])
            second = np.where(odd, piece[k], piece[k + 1])
            triangles.append(np.stack([first, second, piece[k + 2]], axis=1))
    if not triangles:
        return np.zeros((0, 3), np.int64)
    faces = np.concatenate(triangles)
    proper = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (
        faces[:, 2] != faces[:, 0]
    )
    return faces[proper]


def _ply_with_strips(data: bytes):
    """The bytes of a PLY file whose faces are (also) triangle strips, as a `trimesh.Trimesh`
    (not yet processed): trimesh reads the elements, `strips_to_triangles` makes the faces.
    Raises what trimesh's reader raises, and `IndexError` for a strip index beyond the
    vertices (`read_mesh_file` turns both into its one-line errors)."""
    import io

    import trimesh
    from trimesh.exchange.ply import load_ply

    kwargs = load_ply(io.BytesIO(data))
    element = kwargs["metadata"]["_ply_raw"]["tristrips"]["data"]
    if isinstance(element, dict):  # ASCII: {property: (N, length) array}
        strips = next(iter(element.values()))
    else:  # binary: a structured array of (count, indices) per strip element
        strips = element[element.dtype.names[0]]["f1"]
    faces = strips_to_triangles(list(strips))
    vertices = np.asarray(kwargs["vertices"])
    if faces.size and faces.max() >= len(vertices):
        raise IndexError(
            f"a triangle strip uses vertex {int(faces.max())}, counting from 0, of "
            f"{len(vertices)}"
        )
    listed = kwargs.get("faces")
    if listed is not None and len(listed):
        listed = np.asarray(listed)
        listed = trimesh.geometry.triangulate_quads(listed) if listed.shape[1:] != (3,) else listed
        faces = np.concatenate([np.asarray(listed, np.int64), faces])
    kwargs["faces"] = faces
    kwargs.pop("metadata")
    return trimesh.Trimesh(**kwargs, process=False)


def _read_off(data: bytes):
    """An OFF file (Geomview's `[C][N]OFF`) as a `trimesh.Trimesh` (not yet processed).

    Read here rather than by trimesh, whose reader fails on files mixing polygon sizes
    (triangles beside quads, as most OFF files of polygon meshes do). Comments (`#`) and
    blank lines are skipped; `COFF` vertex colours (`x y z r g b [a]`, integers 0-255 or
    floats 0-1) and face colours after a face's indices are kept; `NOFF` normals are kept;
    polygons are split into triangles fanned from their first corner. Raises `ValueError`
    (malformed) or `IndexError` (an index beyond the vertices), which `read_mesh_file` turns
    into its one-line errors."""
    import trimesh

    lines = []
    for line in data.decode("utf-8").splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            lines.append(line)
    if not lines or not lines[0].split()[0].endswith("OFF"):
        raise ValueError("the file does not start with OFF")
    keyword, *rest = lines[0].split()
    if keyword.lstrip("CN") != "OFF" or keyword.startswith("4") or "ST" in keyword:
        raise ValueError(f"the OFF variant {keyword!r} is not supported (OFF, COFF, NOFF)")
    counts = rest if rest else lines[1].split()
    body = lines[1:] if rest else lines[2:]
    num_vertices, num_faces = int(counts[0]), int(counts[1])
    if len(body) < num_vertices + num_faces:
        raise ValueError(
            f"the header promises {num_vertices} vertices and {num_faces} faces; the file has "
            f"{len(body)} lines of them"
        )
    rows = [np.array(line.split(), np.float64) for line in body[:num_vertices]]
    if any(len(row) < 3 for row in rows):
        raise ValueError("a vertex line has fewer than three coordinates")
    vertices = np.array([row[:3] for row in rows])
    normals = np.array([row[3:6] for row in rows]) if "N" in keyword else None
    colour_from = 6 if "N" in keyword else 3
    vertex_colours = None
    if "C" in keyword:
        vertex_colours = _colours_255([row[colour_from : colour_from + 4] for row in rows])
    faces, face_colours = [], []
    for line in body[num_vertices : num_vertices + num_faces]:
        values = line.split()
        corners = int(values[0])
        index = np.array(values[1 : 1 + corners], np.int64)
        if index.size != corners or corners < 3:
            raise ValueError(f"the face line {line!r} does not list its {corners} corners")
        if index.min() < 0 or index.max() >= num_vertices:
            raise IndexError(f"a face uses vertex {int(index.max())} of {num_vertices}")
        fan = np.stack([np.full(corners - 2, index[0]), index[1:-1], index[2:]], axis=1)
        faces.append(fan)
        extra = values[1 + corners :]
        face_colours.append(np.repeat([extra[:4]], corners - 2, axis=0) if extra else None)
    faces = np.concatenate(faces) if faces else np.zeros((0, 3), np.int64)
    kwargs = {}
    if vertex_colours is not None:
        kwargs["vertex_colors"] = vertex_colours
    elif face_colours and all(c is not None and len(c[0]) >= 3 for c in face_colours):
        kwargs["face_colors"] = _colours_255(np.concatenate(face_colours).astype(np.float64))
    return trimesh.Trimesh(vertices, faces, vertex_normals=normals, process=False, **kwargs)


def _colours_255(rows) -> np.ndarray:
    """OFF colours (`r g b [a]` rows, integers 0-255 or floats 0-1) as uint8 RGBA."""
    rgba = np.ones((len(rows), 4))
    values = np.array([np.r_[row, [255.0] * (4 - len(row))][:4] for row in rows], np.float64)
    floats = np.all(values[:, :3] <= 1)
    rgba = np.clip(np.round(values * 255) if floats else values, 0, 255)
    rgba[:, 3] = 255
    return rgba.astype(np.uint8)


def load_mesh(source, normals: str | float | None = None, *, colours: bool = True) -> Mesh:
    """A renderer `Mesh` from a path (OBJ, PLY, STL, OFF, GLB/glTF, or another format trimesh
    reads), a built-in spec (`"icosphere:4"`, see `builtin_mesh`), a `trimesh.Trimesh`, or a
    `Mesh`.

    **Arguments:**

    - `source`: as above.
    - `normals`: `"vertex"` (the default; `"face"` for `box`), `"uniform"`, `"area"`,
      `"angle"`, `"face"` or a crease angle in degrees, as in `Mesh.from_trimesh`. For a
      file, `"vertex"` means the normals **stored in the file**, per corner, exactly as
      written (OBJ `vn`, PLY `nx ny nz`, OFF `NOFF`, glTF `NORMAL`; not normalized, not
      merged); only corners the file gives no normal get the angle-weighted vertex normal
      (`jaxnorm.vertex_normals`) of the vertices welded by position (so texture seams do
      not crease). The other options recompute every normal that way (the user's choice);
      the crease angle uses `jaxnorm.corner_normals`.
    - `colours`: use the file's per-vertex (PLY, OBJ `v x y z r g b`, glTF `COLOR_0`) or
      per-face colours as `Mesh.colours` when it has them; `False` ignores them.

    A file's vertices, faces, colours and texture coordinates are kept as stored: no vertices
    are merged or split (an OBJ's `v` lines are the vertices, its corners' `vt` and `vn` the
    corner attributes). Texture coordinates go into `Mesh.uvs` (OpenGL's convention, see
    `Mesh`: OBJ and PLY as stored; glTF's `v`, which counts from the image's top, as
    `1 - v`); corners of faces the file gives none (an OBJ face without `vt`) get `(0, 0)`.
    The materials and textures are read by `jaxnorm.load_materials`, whose
    `face_material` follows these faces.

    Formats: polygons with more than three corners (OBJ, PLY, OFF) are split into triangles
    fanned from their first corner (right for convex polygons); PLY triangle strips
    (`element tristrips`, `-1` restarts) become triangles (`strips_to_triangles`); glTF/GLB
    scenes of several meshes are flattened into one mesh, each node's transform applied
    (world coordinates; normals by its inverse transpose, at their stored length). STL
    facet normals are not read (the facet's winding says the same).

    **Errors:** `ValueError`, one line naming the file and the problem, for every file that
    cannot become a mesh: missing, a directory, unreadable, empty, not the format its
    extension says (an OBJ named `.stl` is said to be an OBJ), not UTF-8 text (for text
    formats), a format that needs an optional package (the message names it), a face index
    out of range (OBJ: with its line), NaN or inf vertices, normals or texture coordinates,
    no triangles, coordinates beyond the renderer's range (see `Mesh`).

    **Example:**

    ```python
    mesh = jaxnorm.load_mesh("spot.obj")           # the file's normals and UVs
    smooth = jaxnorm.load_mesh("spot.obj", normals="angle")  # recomputed, by choice
    ```
    """
    if isinstance(source, Mesh):
        return source
    # trimesh is imported only where it is used: an OBJ file is read without it, and importing
    # it is a large part of a command's start.
    if isinstance(source, str | os.PathLike) and os.path.lexists(source):
        path = os.fspath(source)
        stored = read_mesh_file_cached(path)
        try:
            return _mesh_from_file(stored, "vertex" if normals is None else normals, colours)
        except ValueError as error:
            raise ValueError(f"Mesh file {path!r}: {error}") from None
    if isinstance(source, os.PathLike):
        raise ValueError(f"Mesh file {os.fspath(source)!r} does not exist.")
    if isinstance(source, str):
        if source.partition(":")[0] not in BUILTIN_MESHES:
            raise ValueError(
                f"{source!r} is neither an existing mesh file (there is no such file) nor a "
                f"built-in mesh ({', '.join(BUILTIN_MESHES)})."
            )
        default = "face" if source.startswith("box") else "vertex"
        return Mesh.from_trimesh(builtin_mesh(source), default if normals is None else normals)
    import trimesh

    if isinstance(source, trimesh.Trimesh | trimesh.Scene):
        return Mesh.from_trimesh(
            source, "vertex" if normals is None else normals, colours=colours
        )
    raise ValueError(f"Cannot make a mesh from {type(source).__name__}.")


_NORMAL_OPTIONS = ("vertex", "uniform", "area", "angle", "face")


def _mesh_from_file(stored: FileMesh, normals: str | float, colours: bool) -> Mesh:
    """A `Mesh` of a file's `FileMesh` with the `normals` option of `load_mesh`."""
    vertices = stored.vertices.astype(np.float32)
    faces = stored.faces
    if isinstance(normals, str) and normals not in _NORMAL_OPTIONS:
        raise ValueError(
            f"Unknown normals option {normals!r}; use 'vertex', 'uniform', 'area', 'angle', "
            "'face' or a crease angle in degrees."
        )
    if normals == "face":
        corner = None
    elif normals == "vertex" and stored.normals is not None and stored.normal_given.all():
        corner = stored.normals.astype(np.float32)
    else:
        computed = _welded_normals(vertices, faces, "angle" if normals == "vertex" else normals)
        if normals == "vertex" and stored.normals is not None:
            computed = np.where(stored.normal_given[..., None], stored.normals, computed)
        corner = np.asarray(computed, np.float32)
    uvs = None if stored.uvs is None else stored.uvs.astype(np.float32)
    kept = stored.colours if colours and stored.colours is not None else None
    return Mesh(
        vertices,
        faces,
        corner,
        colours=None if kept is None else kept.astype(np.float32),
        uvs=uvs,
    )


def _welded_normals(vertices: np.ndarray, faces: np.ndarray, option) -> np.ndarray:
    """`(F, 3, 3)` normals computed over the vertices welded by exact position: vertex normals
    (`"uniform"`, `"area"`, `"angle"`) or, for a number, `corner_normals` at that crease
    angle in degrees."""
    from ._normals import corner_normals, vertex_normals

    unique, inverse = np.unique(vertices, axis=0, return_inverse=True)
    welded = inverse.reshape(-1)[faces]
    if isinstance(option, str):
        return np.asarray(vertex_normals(unique, welded, option))[welded]
    angle = float(option)
    if not np.isfinite(angle) or angle < 0:
        raise ValueError(f"The crease angle must be a finite number of degrees >= 0; got {angle}.")
    return np.asarray(corner_normals(unique, welded, angle))
