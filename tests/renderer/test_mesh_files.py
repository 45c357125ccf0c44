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
