"""Meshes for the renderer: arrays, `trimesh.Trimesh`, files trimesh loads, built-in shapes.

Normals are stored **per face corner**, shape `(F, 3, 3)` (face, corner, xyz), so smooth
vertex normals and crease-split normals (a vertex shading each side of a sharp edge with its own
normal, the paper's point R) are the same data structure.
"""

import os
import re

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float, Int

from ._memory import BYTES_PER_FACE, check_memory
from ._numerics import normalize_exact, power_of_two_scale
from ._validation import as_host, check_at_least, check_coordinates, check_finite, is_traced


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
      or `(V, 2)` per vertex (gathered per corner); OpenGL's convention: `(0, 0)` is the
      first texel of the texture's first stored row, `v` grows along the rows (an image
      file's bottom row, as OBJ and glTF-after-flip store them; the loaders handle the
      flip). Finite when concrete; any range (the texture's wrap mode decides what lies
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
        vertices = jnp.asarray(vertices).astype(dtype)
        faces = jnp.asarray(faces).astype(jnp.int32)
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
            opposite = jnp.asarray(opposite_vertices(host_faces, host_vertices))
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
    values = jnp.asarray(values).astype(dtype)
    per_corner = (faces.shape[0], 3, channels)
    if values.shape == (num_vertices, channels) and values.shape != per_corner:
        return values[faces]
    if values.shape != per_corner:
        raise ValueError(
            f"`{name}` must have shape (F, 3, {channels}) = {per_corner} (per corner) or "
            f"(V, {channels}) = {(num_vertices, channels)} (per vertex); got {values.shape}."
        )
    return values


def _flatten_scene(scene):
    """A `trimesh.Scene` (glTF/GLB, ...) as one `trimesh.Trimesh` in world coordinates: every
    mesh with its node's transform applied, concatenated. Where some meshes have vertex or
    face colours and others none, those get `Material`'s default albedo 0.8 (trimesh would
    give them its own default grey, 0.4)."""
    meshes = [g for g in scene.geometry.values() if hasattr(g, "faces")]
    coloured = [getattr(getattr(g, "visual", None), "kind", None) in ("vertex", "face")
                for g in meshes]
    if any(coloured) and not all(coloured):
        for mesh, has in zip(meshes, coloured):
            if not has and getattr(mesh.visual, "kind", None) is None:
                mesh.visual.vertex_colors = np.tile([204, 204, 204, 255], (len(mesh.vertices), 1))
    return scene.to_geometry()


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


def read_mesh_file(path: str):
    """`trimesh.load(path, force="mesh")`, each failure turned into a one-line `ValueError`
    that names the file and the problem (see `load_mesh`). Returns a processed
    `trimesh.Trimesh` (vertices merged, as `trimesh.load` does by default)."""
    import trimesh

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
        if extension == ".obj" and _OBJ_ZERO_INDEX.search(data):
            raise ValueError(
                f"Mesh file {path!r}: a face uses vertex index 0; OBJ indices start at 1 "
                "(negative indices count back from the last vertex)."
            )
    strips = extension == ".ply" and _PLY_STRIPS.search(data[: data.find(b"end_header")])
    try:
        if strips:
            loaded = _ply_with_strips(data)
        elif extension == ".off":
            loaded = _read_off(data)
        elif extension in (".glb", ".gltf"):
            loaded = trimesh.load(path, force="scene", process=False)  # see _flatten_scene
        else:
            loaded = trimesh.load(path, force="mesh", process=False)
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
        raise ValueError(
            f"Mesh file {path!r}: a face refers to a vertex that does not exist ({error})."
        ) from None
    except Exception as error:  # trimesh's parsers raise many types for malformed files
        reason = " ".join(str(error).split()) or type(error).__name__
        raise ValueError(
            f"Mesh file {path!r} cannot be read as a mesh ({type(error).__name__}: {reason})."
        ) from None
    if isinstance(loaded, trimesh.Scene):
        loaded = _flatten_scene(loaded)
    if not isinstance(loaded, trimesh.Trimesh):
        raise ValueError(
            f"Mesh file {path!r} holds no triangle mesh (trimesh read a "
            f"{type(loaded).__name__})."
        )
    vertices = np.asarray(loaded.vertices)
    faces = np.asarray(loaded.faces)
    try:
        _check_vertices(vertices, np.float32)
        if faces.size:
            _check_faces(faces, len(vertices))
    except ValueError as error:
        raise ValueError(f"Mesh file {path!r}: {error}") from None
    if len(faces) == 0:
        points = f" (only {len(vertices)} vertices)" if len(vertices) else ""
        raise ValueError(f"Mesh file {path!r} holds no triangles{points}.")
    # trimesh merges vertices on a grid of absolute spacing 1e-8 (in int64): far from unit
    # scale it overflows (above ~1e11) or merges every vertex into one (below ~1e-8).
    # Process such a mesh at a power-of-two scale (exact) that brings it near 1.
    largest = float(np.max(np.abs(vertices), initial=0.0))
    if largest > 2.0**32 or 0 < largest < 2.0**-16:
        scale = 2.0 ** -np.floor(np.log2(largest))
        loaded.apply_scale(scale)
        loaded.process()
        loaded.apply_scale(1 / scale)
        return loaded
    return loaded.process()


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


# An OBJ face line with a vertex index 0 (trimesh would silently read it as the last vertex).
_OBJ_ZERO_INDEX = re.compile(rb"^[ \t]*f[ \t](?:[^\n]*?[ \t])?[-+]?0+(?=[/ \t\r\n]|$)", re.M)


def load_mesh(source, normals: str | float | None = None, *, colours: bool = True) -> Mesh:
    """A renderer `Mesh` from a path (anything `trimesh.load` reads: OBJ, PLY, STL, GLB, ...),
    a built-in spec (`"icosphere:4"`, see `builtin_mesh`), a `trimesh.Trimesh`, or a `Mesh`.

    **Arguments:**

    - `source`: as above.
    - `normals`: see `Mesh.from_trimesh`; default `"vertex"`, except `"face"` for `box`.
    - `colours`: use the file's per-vertex (PLY, OBJ `v x y z r g b`, glTF `COLOR_0`) or
      per-face colours as `Mesh.colours` when it has them; `False` ignores them.

    Formats: polygons with more than three corners (OBJ, PLY, OFF) are split into triangles
    fanned from their first corner (trimesh's rule: right for convex polygons); PLY triangle
    strips (`element tristrips`, `-1` restarts) become triangles (`strips_to_triangles`);
    glTF/GLB scenes of several meshes are flattened into one mesh, each node's transform
    applied (world coordinates).

    **Errors:** `ValueError`, one line naming the file and the problem, for every file that
    cannot become a mesh: missing, a directory, unreadable, empty, not the format its
    extension says (or not UTF-8 text, for text formats), a format that needs an optional
    package (the message names it), a face index out of range, NaN or inf vertices, no
    triangles, coordinates beyond the renderer's range (see `Mesh`).
    """
    if isinstance(source, Mesh):
        return source
    import trimesh

    if isinstance(source, str | os.PathLike) and os.path.lexists(source):
        path = os.fspath(source)
        loaded = read_mesh_file(path)
        try:
            return Mesh.from_trimesh(
                loaded, "vertex" if normals is None else normals, colours=colours
            )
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
    if isinstance(source, trimesh.Trimesh | trimesh.Scene):
        return Mesh.from_trimesh(
            source, "vertex" if normals is None else normals, colours=colours
        )
    raise ValueError(f"Cannot make a mesh from {type(source).__name__}.")
