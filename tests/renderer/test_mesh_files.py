"""Mesh files in the formats people have: PLY triangle strips (ASCII and binary, with strip
restarts), polygons of more than three corners (PLY, OFF, OBJ), per-vertex colours (PLY, OBJ),
glTF/GLB scenes of several meshes with node transforms. Every file is written here, and the
loaded mesh is checked against the geometry it was written from."""

import struct

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

import jaxnorm
from jaxnorm._io import strips_to_triangles
from jaxnorm.testing import assert_unit_normals

# A 2 x 3 zigzag of vertices in the plane z = 0: 0 (0,0), 1 (1,0), 2 (0,1), 3 (1,1), ...
ZIGZAG = np.array([[i % 2, i // 2, 0.0] for i in range(8)], np.float32)


def _signed_areas(vertices, faces) -> np.ndarray:
    """z of (v1 - v0) x (v2 - v0) / 2 for triangles in the plane z = 0."""
    corners = np.asarray(vertices, np.float64)[np.asarray(faces)]
    return np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])[:, 2] / 2


def test_strips_alternate_winding_and_restart():
    faces = strips_to_triangles([[0, 1, 2, 3, 4, 5]])
    np.testing.assert_array_equal(faces, [[0, 1, 2], [2, 1, 3], [2, 3, 4], [4, 3, 5]])
    # Every triangle of the strip faces the same way (+z), as OpenGL draws strips.
    assert np.all(_signed_areas(ZIGZAG, faces) > 0)
    # A restart (-1) begins a new strip whose parity starts again at even; pieces shorter
    # than three indices make nothing; repeated indices (degenerate joins) are dropped.
    faces = strips_to_triangles([[0, 1, 2, -1, 2, 3, 4, 5, -1, 6, -1], [4, 5, 6, 7, 7, 7]])
    np.testing.assert_array_equal(
        faces, [[0, 1, 2], [2, 3, 4], [4, 3, 5], [4, 5, 6], [6, 5, 7]]
    )
    assert np.all(_signed_areas(ZIGZAG, faces) != 0)
    assert strips_to_triangles([[0, 1], [-1]]).shape == (0, 3)


def _ply_header(fmt: str, vertices: int, extra: str) -> bytes:
    return (
        f"ply\nformat {fmt} 1.0\nelement vertex {vertices}\nproperty float x\n"
        f"property float y\nproperty float z\n{extra}end_header\n"
    ).encode()


def test_ply_triangle_strips_ascii_and_binary(tmp_path):
    strip = [0, 1, 2, 3, -1, 2, 3, 4, 5, 6, 7]
    text = _ply_header("ascii", 8, "element tristrips 1\nproperty list int int vertex_indices\n")
    text += "".join(f"{x:g} {y:g} {z:g}\n" for x, y, z in ZIGZAG).encode()
    text += (f"{len(strip)} " + " ".join(map(str, strip)) + "\n").encode()
    binary = _ply_header(
        "binary_little_endian", 8, "element tristrips 1\nproperty list int int vertex_indices\n"
    )
    binary += ZIGZAG.astype("<f4").tobytes() + struct.pack("<i", len(strip))
    binary += np.asarray(strip, "<i4").tobytes()
    expected = strips_to_triangles([strip])
    assert len(expected) == 6
    for name, data in (("ascii.ply", text), ("binary.ply", binary)):
        path = tmp_path / name
        path.write_bytes(data)
        mesh = jaxnorm.load_mesh(str(path))
        vertices, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
        # Same triangles (as vertex positions: loading may renumber vertices).
        np.testing.assert_array_equal(
            np.sort(vertices[faces].reshape(-1, 9), axis=0),
            np.sort(ZIGZAG[expected].reshape(-1, 9), axis=0),
        )
        assert np.all(_signed_areas(vertices, faces) > 0)  # one winding throughout
    bad = tmp_path / "bad.ply"
    bad.write_bytes(text.replace(b" 6 7\n", b" 6 9\n"))
    with pytest.raises(ValueError, match="vertex that does not exist"):
        jaxnorm.load_mesh(str(bad))


# A convex hexagon, counter-clockwise in z = 0; its area by the shoelace formula.
HEXAGON = np.array(
    [[2, 0, 0], [1, 1.7, 0], [-1, 1.7, 0], [-2, 0, 0], [-1, -1.7, 0], [1, -1.7, 0]]
)
HEXAGON_AREA = 0.5 * abs(
    np.sum(HEXAGON[:, 0] * np.roll(HEXAGON[:, 1], -1) - np.roll(HEXAGON[:, 0], -1) * HEXAGON[:, 1])
)


@pytest.mark.parametrize("name", ["hexagon.ply", "hexagon.off", "hexagon.obj"])
def test_polygons_are_triangulated(tmp_path, name):
    # A hexagon and, beside it, a quad: six and four corners in one face each.
    quad = np.array([[3, 0, 0], [4, 0, 0], [4, 1, 0], [3, 1, 0]])
    points = np.r_[HEXAGON, quad]
    polygons = [list(range(6)), [6, 7, 8, 9]]
    if name.endswith(".ply"):
        text = _ply_header(
            "ascii", 10, "element face 2\nproperty list uchar int vertex_indices\n"
        ).decode()
        text += "".join(f"{x:g} {y:g} {z:g}\n" for x, y, z in points)
        text += "".join(f"{len(p)} " + " ".join(map(str, p)) + "\n" for p in polygons)
    elif name.endswith(".off"):
        text = f"OFF\n{len(points)} {len(polygons)} 0\n"
        text += "".join(f"{x:g} {y:g} {z:g}\n" for x, y, z in points)
        text += "".join(f"{len(p)} " + " ".join(map(str, p)) + "\n" for p in polygons)
    else:
        text = "".join(f"v {x:g} {y:g} {z:g}\n" for x, y, z in points)
        text += "".join("f " + " ".join(str(i + 1) for i in p) + "\n" for p in polygons)
    path = tmp_path / name
    path.write_text(text)
    mesh = jaxnorm.load_mesh(str(path))
    assert mesh.num_faces == 4 + 2
    areas = _signed_areas(mesh.vertices, mesh.faces)
    # Counter-clockwise polygons give counter-clockwise triangles that tile them exactly.
    assert np.all(areas > 0)
    np.testing.assert_allclose(areas.sum(), HEXAGON_AREA + 1.0, rtol=1e-6)


COLOURS = np.array([[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 255]])
SQUARE = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])


@pytest.mark.parametrize("name", ["colours.ply", "colours.obj"])
def test_vertex_colours_become_the_mesh_colours(tmp_path, name):
    if name.endswith(".ply"):
        extra = "property uchar red\nproperty uchar green\nproperty uchar blue\n"
        text = (
            "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
            f"property float z\n{extra}element face 1\nproperty list uchar int vertex_indices\n"
            "end_header\n"
        )
        text += "".join(
            " ".join(map(str, [*p, *c])) + "\n" for p, c in zip(SQUARE, COLOURS, strict=True)
        )
        text += "4 0 1 2 3\n"
    else:  # the common OBJ extension `v x y z r g b`, colours in [0, 1]
        text = "".join(
            " ".join(["v", *map(str, p), *(f"{v / 255:g}" for v in c)]) + "\n"
            for p, c in zip(SQUARE, COLOURS, strict=True)
        )
        text += "f 1 2 3 4\n"
    path = tmp_path / name
    path.write_text(text)
    mesh = jaxnorm.load_mesh(str(path))
    assert mesh.colours is not None and mesh.colours.shape == (2, 3, 3)
    # Each corner carries the colour written with its vertex (found by position).
    vertices, colours = np.asarray(mesh.vertices), np.asarray(mesh.colours)
    for face in range(mesh.num_faces):
        for corner in range(3):
            row = np.flatnonzero(np.all(SQUARE == vertices[mesh.faces[face, corner]], axis=1))
            np.testing.assert_allclose(colours[face, corner], COLOURS[row[0]] / 255, atol=1e-6)
    assert jaxnorm.load_mesh(str(path), colours=False).colours is None
    # A file without colours has none (the material's albedo is used).
    plain = tmp_path / ("plain" + path.suffix)
    plain.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n" if name.endswith(".obj") else
                     text.replace(extra, "").replace(" 255 0 0\n", "\n")
                     .replace(" 0 255 0\n", "\n").replace(" 0 0 255\n", "\n")
                     .replace(" 255 255 255\n", "\n"))
    assert jaxnorm.load_mesh(str(plain)).colours is None


def _scene():
    """A box and a coloured icosphere under two node transforms, and their world vertices."""
    box = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    ball = trimesh.creation.icosphere(subdivisions=1)
    ball.visual.vertex_colors = np.tile([255, 0, 0, 255], (len(ball.vertices), 1))
    turn = trimesh.transformations.compose_matrix(translate=(10, 0, 0), angles=(0.3, 0.2, 0))
    grow = trimesh.transformations.compose_matrix(scale=(2, 2, 2), translate=(0, -5, 1))
    scene = trimesh.Scene()
    scene.add_geometry(box, node_name="box", transform=turn)
    scene.add_geometry(ball, node_name="ball", transform=grow)
    world = {
        "box": trimesh.transform_points(box.vertices, turn),
        "ball": trimesh.transform_points(ball.vertices, grow),
    }
    return scene, world, len(box.faces) + len(ball.faces)


@pytest.mark.parametrize("kind", ["glb", "gltf"])
def test_gltf_scenes_are_flattened_into_world_space(tmp_path, kind):
    scene, world, num_faces = _scene()
    if kind == "glb":
        path = tmp_path / "scene.glb"
        scene.export(str(path))
    else:  # a .gltf beside its buffer files
        for name, data in scene.export(file_type="gltf").items():
            (tmp_path / name).write_bytes(data)
        path = tmp_path / "model.gltf"
    mesh = jaxnorm.load_mesh(str(path))
    assert mesh.num_faces == num_faces
    vertices = np.asarray(mesh.vertices, np.float64)
    truth = np.concatenate(list(world.values()))
    # Every loaded vertex is a transformed one and every transformed one is loaded.
    assert cKDTree(truth).query(vertices)[0].max() < 1e-5
    assert cKDTree(vertices).query(truth)[0].max() < 1e-5
    # The ball's red vertex colours are kept; the box, which has none, gets the default 0.8.
    colours = np.asarray(mesh.colours).reshape(-1, 3)
    corners = vertices[np.asarray(mesh.faces)].reshape(-1, 3)
    on_ball = cKDTree(world["ball"]).query(corners)[0] < 1e-5
    np.testing.assert_allclose(colours[on_ball], [[1, 0, 0]] * on_ball.sum(), atol=1e-6)
    np.testing.assert_allclose(colours[~on_ball], 0.8, atol=1e-6)


# --- what the file stores is kept: normals, texture coordinates, vertices ----------------

SPOT = __import__("pathlib").Path(__file__).parents[1] / "data" / "meshes" / "spot.obj"


def _corner_obj(rng, *, scale=1.0):
    """A 4 x 4 grid of vertices in z = 0.3 x y, two triangles per cell, every corner with its
    own `vt` and its own unit `vn` (times `scale`) leaning differently at each face, so that
    no two faces at a vertex agree (a merge or a recomputation changes them)."""
    grid = np.array([[x, y, 0.3 * x * y] for y in range(4) for x in range(4)], np.float64)
    faces = []
    for y in range(3):
        for x in range(3):
            a = 4 * y + x
            faces += [[a, a + 1, a + 5], [a, a + 5, a + 4]]
    faces = np.array(faces)
    normals = rng.normal(size=faces.shape + (3,)) * [0.3, 0.3, 1] + [0, 0, 2]
    normals = normals / np.linalg.norm(normals, axis=-1, keepdims=True) * scale
    uvs = rng.uniform(-0.5, 1.5, size=faces.shape + (2,))
    text = "".join(f"v {float(x)!r} {float(y)!r} {float(z)!r}\n" for x, y, z in grid)
    text += "".join(f"vt {float(u)!r} {float(v)!r}\n" for u, v in uvs.reshape(-1, 2))
    text += "".join(
        f"vn {float(x)!r} {float(y)!r} {float(z)!r}\n" for x, y, z in normals.reshape(-1, 3)
    )
    for f, face in enumerate(faces):
        text += "f " + " ".join(f"{v + 1}/{3 * f + k + 1}/{3 * f + k + 1}" for k, v in
                                enumerate(face)) + "\n"
    return text, grid, faces, normals, uvs


@pytest.mark.parametrize("scale", [1.0, 2.5])
def test_obj_corner_normals_and_uvs_are_the_files_own(tmp_path, scale):
    text, grid, faces, normals, uvs = _corner_obj(np.random.default_rng(0), scale=scale)
    path = tmp_path / "corners.obj"
    path.write_text(text)
    mesh = jaxnorm.load_mesh(str(path))
    # The file's `v` lines are the vertices, in order; its faces index them unchanged.
    np.testing.assert_array_equal(np.asarray(mesh.vertices), grid.astype(np.float32))
    np.testing.assert_array_equal(np.asarray(mesh.faces), faces)
    # Each corner's normal and texture coordinates are the ones written for it, not merged,
    # normalized or recomputed (float32 rounding of the written float64 numbers only).
    np.testing.assert_array_equal(np.asarray(mesh.normals), normals.astype(np.float32))
    np.testing.assert_array_equal(np.asarray(mesh.uvs), uvs.astype(np.float32))
    if scale == 1.0:
        assert_unit_normals(mesh.normals)
    # Recomputing is the user's choice: trimesh's angle-weighted vertex normals of the same
    # surface (its own implementation, vertices merged) are what "angle" gives.
    smooth = jaxnorm.load_mesh(str(path), normals="angle")
    truth = trimesh.Trimesh(grid, faces).vertex_normals[faces]
    np.testing.assert_allclose(np.asarray(smooth.normals), truth, atol=1e-6)
    assert not np.allclose(np.asarray(smooth.normals), normals, atol=1e-2)
    flat = jaxnorm.load_mesh(str(path), normals="face")
    face_truth = trimesh.Trimesh(grid, faces).face_normals
    np.testing.assert_allclose(np.asarray(flat.normals), np.repeat(face_truth[:, None], 3, 1),
                               atol=1e-6)


def test_obj_normals_given_to_some_faces_only(tmp_path):
    # One face names its `vn`, the other none: the first keeps the file's, the second gets
    # the vertex normal of the vertices welded by position (here: the plane's +z).
    text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0.6 0 0.8\nvn 0 0.6 0.8\nvn 0 0 1\n"
    text += "f 1//1 2//2 3//3\nf 1 3 4\n"
    path = tmp_path / "some.obj"
    path.write_text(text)
    mesh = jaxnorm.load_mesh(str(path))
    np.testing.assert_array_equal(
        np.asarray(mesh.normals), np.float32([[[0.6, 0, 0.8], [0, 0.6, 0.8], [0, 0, 1]],
                                             [[0, 0, 1]] * 3])
    )
    assert mesh.uvs is None


def _parse_obj_numbers(path):
    """The `v`, `vt` and the `f v/vt` indices of an OBJ file, read with numpy alone (every face
    of the file is a triangle with v/vt corners, as Spot's)."""
    lines = [line.split() for line in path.read_text().splitlines() if line.strip()]
    v = np.array([[float(t) for t in line[1:4]] for line in lines if line[0] == "v"])
    vt = np.array([[float(t) for t in line[1:3]] for line in lines if line[0] == "vt"])
    f = np.array([[[int(i) - 1 for i in corner.split("/")[:2]] for corner in line[1:]]
                  for line in lines if line[0] == "f"])
    return v, vt, f


def test_spot_is_loaded_as_stored():
    v, vt, f = _parse_obj_numbers(SPOT)
    mesh = jaxnorm.load_mesh(str(SPOT))
    np.testing.assert_array_equal(np.asarray(mesh.vertices), v.astype(np.float32))
    np.testing.assert_array_equal(np.asarray(mesh.faces), f[:, :, 0])
    np.testing.assert_array_equal(np.asarray(mesh.uvs), vt[f[:, :, 1]].astype(np.float32))
    # Spot has no `vn`: its normals are computed (angle-weighted, the vertices welded by
    # position), unit everywhere, and equal trimesh's of the merged mesh (1e-5: summed in
    # float32 here, in float64 by trimesh, over up to 12 faces of a few-degree spread).
    assert_unit_normals(mesh.normals)
    merged = trimesh.Trimesh(v, f[:, :, 0])
    np.testing.assert_allclose(
        np.asarray(mesh.normals), merged.vertex_normals[f[:, :, 0]], atol=1e-5
    )


def test_ply_normals_and_texture_coordinates_are_kept(tmp_path):
    # trimesh's PLY reader drops nx ny nz; they are read from the file's elements.
    normals = np.array([[0, 0, 1], [0.6, 0, 0.8], [0, 0.6, 0.8], [0, -0.6, 0.8]])
    uv = np.array([[0, 0], [1, 0], [1, 1], [0.25, 0.75]])
    extra = "property float nx\nproperty float ny\nproperty float nz\nproperty float s\n"
    extra += "property float t\nelement face 2\nproperty list uchar int vertex_indices\n"
    text = _ply_header("ascii", 4, extra).decode()
    text += "".join(" ".join(f"{x:g}" for x in [*p, *n, *t]) + "\n"
                    for p, n, t in zip(SQUARE, normals, uv, strict=True))
    text += "3 0 1 2\n3 0 2 3\n"
    path = tmp_path / "normals.ply"
    path.write_text(text)
    mesh = jaxnorm.load_mesh(str(path))
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    np.testing.assert_array_equal(np.asarray(mesh.faces), faces)
    np.testing.assert_allclose(np.asarray(mesh.normals), normals[faces], atol=1e-7)
    np.testing.assert_allclose(np.asarray(mesh.uvs), uv[faces], atol=1e-7)
    # Per-face `texcoord` lists (triangles): each corner its own.
    corner_uv = np.array([[0, 0, 1, 0, 1, 1], [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]])
    extra = "element face 2\nproperty list uchar int vertex_indices\n"
    extra += "property list uchar float texcoord\n"
    text = _ply_header("ascii", 4, extra).decode()
    text += "".join(" ".join(f"{x:g}" for x in p) + "\n" for p in SQUARE)
    text += "".join("3 " + " ".join(map(str, f)) + " 6 " + " ".join(f"{x:g}" for x in t) + "\n"
                    for f, t in zip(faces, corner_uv, strict=True))
    path.write_text(text)
    np.testing.assert_allclose(
        np.asarray(jaxnorm.load_mesh(str(path)).uvs), corner_uv.reshape(2, 3, 2), atol=1e-7
    )


def test_gltf_normals_are_kept_and_turned_by_the_node(tmp_path):
    ball = trimesh.creation.icosphere(subdivisions=1)
    # Stored normals that are not the sphere's own (a recomputation would change them).
    stored = ball.vertices * [1.0, 2.0, 0.5]
    stored = stored / np.linalg.norm(stored, axis=-1, keepdims=True)
    mesh = trimesh.Trimesh(ball.vertices, ball.faces, vertex_normals=stored, process=False)
    turn = trimesh.transformations.compose_matrix(angles=(0.3, 0.2, 0.1), translate=(1, 2, 3))
    scene = trimesh.Scene()
    scene.add_geometry(mesh, node_name="ball", transform=turn)
    path = tmp_path / "ball.glb"
    scene.export(str(path))
    loaded = jaxnorm.load_mesh(str(path))
    np.testing.assert_array_equal(np.asarray(loaded.faces), ball.faces)
    truth = stored @ turn[:3, :3].T  # a rotation: its own inverse transpose
    np.testing.assert_allclose(np.asarray(loaded.normals), truth[ball.faces], atol=1e-6)
    assert_unit_normals(loaded.normals)


@pytest.mark.parametrize(
    ("written", "named", "found"),
    [("obj", "stl", "OBJ"), ("ply", "obj", "PLY"), ("off", "ply", "OFF"), ("stl", "obj", "STL"),
     ("glb", "ply", "GLB")],
)
def test_a_file_named_for_another_format_is_said_to_be_one(tmp_path, written, named, found):
    box = trimesh.creation.box()
    data = box.export(file_type=written)
    path = tmp_path / f"model.{named}"
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    with pytest.raises(ValueError) as error:
        jaxnorm.load_mesh(str(path))
    message = str(error.value)
    assert "\n" not in message and repr(str(path)) in message
    assert f"its content is {found}, not {named.upper()}" in message
    assert f"rename it to .{written}" in message
    # Under its own name the same bytes load.
    right = tmp_path / f"model.{written}"
    right.write_bytes(path.read_bytes())
    assert jaxnorm.load_mesh(str(right)).num_faces == 12


def test_obj_forward_references_and_index_errors(tmp_path):
    # Faces may name vertices written after them (as several exporters do); an index past
    # the file's end is refused with its line.
    path = tmp_path / "forward.obj"
    path.write_text("f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n")
    mesh = jaxnorm.load_mesh(str(path))
    np.testing.assert_array_equal(np.asarray(mesh.faces), [[0, 1, 2]])
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1 2 3\nf 1/1 2/1 3/2\n")
    with pytest.raises(ValueError) as error:
        jaxnorm.load_mesh(str(path))
    message = str(error.value)
    assert "line 6" in message and "texture coordinate that does not exist" in message
    assert "index 2; the file has 1" in message


def _same_parse(a, b):
    for x, y in zip(a, b, strict=True):
        if x is None or y is None:
            assert x is None and y is None
        elif isinstance(x, list | tuple) and x and isinstance(x[0], str):
            assert list(x) == list(y)
        else:
            np.testing.assert_array_equal(np.asarray(x, np.float64).reshape(-1),
                                          np.asarray(y, np.float64).reshape(-1))


def test_the_numpy_obj_parse_agrees_with_the_line_by_line_one(tmp_path):
    from jaxnorm._obj import _parse_lines, _parse_regular

    corners, *_ = _corner_obj(np.random.default_rng(1))
    with open(SPOT) as file:
        spot = file.read()
    regular = {
        "spot": spot,
        "corners": corners,
        "quads and materials": "mtllib a.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\n"
        "usemtl x\nf 1 2 3 4\ng part\ns off\nusemtl y\nf 2 5 3\nusemtl x\nf 1 3 4\n",
        "colours and vt w": "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nvt 0 0 0\nvt 1 0 0\n"
        "vt 0 1 0\nf 1/1 2/2 3/3\n",
        "v//vn": "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\n",
    }
    for name, text in regular.items():
        fast = _parse_regular(text)
        assert fast is not None, name
        _same_parse(fast, _parse_lines(text))
    # Anything else is left to the line-by-line parse (which names the line of an error).
    irregular = [
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n",  # negative indices
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf\t1 2 3\n",  # tabs
        "v 0 0 0\nv 1 0 0\nv 0 1 0 # a comment\nf 1 2 3\n",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3\n",  # corners written differently
        "v 0 0 0\nv 1 0 0\nv 0 1 0 0.5 0.5 0.5\nf 1 2 3\n",  # some vertices with colours
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",  # an index past the end
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n",
    ]
    for text in irregular:
        assert _parse_regular(text) is None, text


def test_a_mirroring_gltf_node_keeps_the_surface_facing_out(tmp_path):
    # A mirror (x -> -x) reverses the winding (the glTF specification: the faces are flipped
    # where the determinant is negative); the normals follow by the inverse transpose. The
    # mirrored sphere's faces and normals still point outwards, away from its centre.
    ball = trimesh.creation.icosphere(subdivisions=1)
    mesh = trimesh.Trimesh(ball.vertices, ball.faces, vertex_normals=ball.vertex_normals,
                           process=False)
    mirror = np.diag([-2.0, 1.0, 1.0, 1.0])
    mirror[:3, 3] = (5, 0, 0)
    scene = trimesh.Scene()
    scene.add_geometry(mesh, node_name="ball", transform=mirror)
    path = tmp_path / "mirrored.glb"
    scene.export(str(path))
    loaded = jaxnorm.load_mesh(str(path))
    vertices = np.asarray(loaded.vertices, np.float64)
    faces = np.asarray(loaded.faces)
    corners = vertices[faces]
    outward = corners.mean(axis=1) - [5, 0, 0]
    winding = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    assert np.all(np.sum(winding * outward, axis=-1) > 0)
    normals = np.asarray(loaded.normals, np.float64)
    truth = ball.vertex_normals * [-0.5, 1, 1]
    truth /= np.linalg.norm(truth, axis=-1, keepdims=True)
    np.testing.assert_allclose(normals, truth[ball.faces[:, [0, 2, 1]]], atol=1e-6)
    assert np.all(np.sum(normals * (corners - [5, 0, 0]), axis=-1) > 0)
