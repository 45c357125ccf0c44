"""A mesh file's materials and textures (`jaxnorm.load_materials`), checked against the
images and numbers they were written from: OBJ + MTL, GLB (parsed here byte by byte for its
texture coordinates), PLY, the real Spot mesh with a texture written here; and bad input
(missing, truncated, not an image, 16-bit, greyscale, palette, alpha; faces without texture
coordinates or with NaN ones; an MTL that names itself or a directory): one line each, or a
note."""

import json
import os
import shutil
import struct

import numpy as np
import pytest
import trimesh
from PIL import Image

import jaxnorm
import jaxnorm._memory as memory

SPOT = os.path.join(os.path.dirname(__file__), "..", "data", "meshes", "spot.obj")


def _picture(height=6, width=8, seed=0) -> np.ndarray:
    """An 8-bit RGB picture whose pixels all differ, with a red 2 x 2 block in its
    bottom-left corner and a blue one in its top-left corner, as one looks at it."""
    rng = np.random.default_rng(seed)
    pixels = rng.integers(20, 230, size=(height, width, 3), dtype=np.uint8)
    pixels[-2:, :2] = (255, 0, 0)  # bottom left
    pixels[:2, :2] = (0, 0, 255)  # top left
    return pixels


def _sample(texels: np.ndarray, uv) -> np.ndarray:
    """The texel at `(u, v)`, nearest, by `Mesh.uvs`'s convention (`texels[0]` at v = 0)."""
    h, w = texels.shape[:2]
    return texels[int(np.floor(uv[1] * h)), int(np.floor(uv[0] * w))]


SQUARE_OBJ = """mtllib scene.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vt 0.05 0.05
vt 0.95 0.05
vt 0.95 0.95
vt 0.05 0.95
usemtl painted
f 1/1 2/2 3/3
usemtl plain
f 1/1 3/3 4/4
"""


def _write_square(folder, mtl: str, obj: str = SQUARE_OBJ):
    (folder / "scene.obj").write_text(obj)
    (folder / "scene.mtl").write_text(mtl)
    return str(folder / "scene.obj")


def test_obj_mtl_colours_and_maps(tmp_path):
    picture, specular = _picture(), _picture(seed=1)
    shininess = np.arange(12, dtype=np.uint8).reshape(3, 4) * 20
    normal = _picture(4, 4, seed=2)
    height = (np.arange(16, dtype=np.uint8).reshape(4, 4) * 16)
    Image.fromarray(picture).save(tmp_path / "albedo.png")
    Image.fromarray(specular).save(tmp_path / "spec.png")
    Image.fromarray(shininess).save(tmp_path / "shine.png")
    (tmp_path / "maps").mkdir()
    Image.fromarray(normal).save(tmp_path / "maps" / "normal.png")
    Image.fromarray(height).save(tmp_path / "maps" / "height.png")
    mtl = """# two materials
newmtl painted
Kd 0.5 0.25 1
Ks 0.1 0.2 0.3
Ns 64
map_Kd albedo.png
map_Ks -clamp on spec.png
map_Ns shine.png
norm maps/normal.png
newmtl plain
Kd 0.2
map_Bump -bm 0.5 maps\\height.png
"""
    path = _write_square(tmp_path, mtl)
    materials = jaxnorm.load_materials(path)
    # -clamp on changes the picture outside [0, 1] and is not applied: said; -bm is read.
    (note,) = materials.notes
    assert "'painted'" in note and "map_ks -clamp" in note
    np.testing.assert_array_equal(materials.face_material, [0, 1])
    painted, plain = materials.materials
    assert (painted.name, plain.name) == ("painted", "plain")
    np.testing.assert_array_equal(painted.diffuse, np.float32([0.5, 0.25, 1]))
    np.testing.assert_array_equal(painted.specular, np.float32([0.1, 0.2, 0.3]))
    assert painted.shininess == 64 and plain.shininess is None and plain.specular is None
    np.testing.assert_array_equal(plain.diffuse, np.float32([0.2, 0.2, 0.2]))  # "Kd r"
    # Each image as written, 8-bit values / 255, its bottom row first (texels[0] at v = 0).
    for array, written in ((painted.diffuse_map, picture), (painted.specular_map, specular),
                           (painted.normal_map, normal)):
        assert array.dtype == np.float32 and array.shape == written.shape
        np.testing.assert_array_equal(array, (written[::-1] / 255).astype(np.float32))
    np.testing.assert_array_equal(painted.shininess_map[..., 0],
                                  (shininess[::-1] / 255).astype(np.float32))
    np.testing.assert_array_equal(plain.bump_map[..., 0], (height[::-1] / 255).astype(np.float32))
    assert plain.bump_multiplier == 0.5 and plain.normal_map is None
    assert dict(painted.sources)["diffuse_map"] == str(tmp_path / "albedo.png")
    # OBJ's v counts from the picture's bottom: vt (0.05, 0.05) is in the red block at the
    # bottom left, (0.05, 0.95) in the blue one at the top left.
    mesh = jaxnorm.load_mesh(path)
    uvs = np.asarray(mesh.uvs)
    np.testing.assert_array_equal(_sample(painted.diffuse_map, uvs[0, 0]), [1, 0, 0])
    np.testing.assert_array_equal(_sample(painted.diffuse_map, uvs[1, 2]), [0, 0, 1])
    # Without a texture the material colours stand in per face.
    np.testing.assert_array_equal(materials.face_colours()[:, 0], np.float32([[0.5, 0.25, 1],
                                                                              [0.2, 0.2, 0.2]]))


def test_spot_with_a_texture(tmp_path):
    # Spot's own file names no material; with an MTL and a texture written here beside a
    # copy, every face has the material and its texture coordinates sample the picture as
    # OBJ's convention says (v from the bottom row), checked corner by corner.
    with open(SPOT) as file:
        text = file.read()
    (tmp_path / "spot.obj").write_text("mtllib spot.mtl\nusemtl cow\n" + text)
    picture = _picture(64, 48, seed=3)
    Image.fromarray(picture).save(tmp_path / "spot.png")
    (tmp_path / "spot.mtl").write_text("newmtl cow\nKd 1 1 1\nmap_Kd spot.png\n")
    path = str(tmp_path / "spot.obj")
    materials = jaxnorm.load_materials(path)
    mesh = jaxnorm.load_mesh(path)
    assert materials.notes == () and np.all(materials.face_material == 0)
    assert len(materials.face_material) == mesh.num_faces == 5856
    uvs = np.asarray(mesh.uvs, np.float64).reshape(-1, 2)
    inside = np.all((uvs >= 0) & (uvs < 1), axis=1)
    assert inside.mean() > 0.99
    rows = 64 - 1 - np.floor(uvs[inside, 1] * 64).astype(int)  # from the picture's top
    columns = np.floor(uvs[inside, 0] * 48).astype(int)
    texels = materials.materials[0].diffuse_map
    sampled = np.array([_sample(texels, uv) for uv in uvs[inside]])
    np.testing.assert_array_equal(sampled, picture[rows, columns] / np.float32(255))


def _glb_json_and_binary(path):
    with open(path, "rb") as file:
        data = file.read()
    assert data[:4] == b"glTF"
    length = struct.unpack_from("<I", data, 12)[0]
    header = json.loads(data[20 : 20 + length])
    binary = data[20 + length + 8 :]
    return header, binary


def _accessor(header, binary, index) -> np.ndarray:
    accessor = header["accessors"][index]
    view = header["bufferViews"][accessor["bufferView"]]
    assert accessor["componentType"] == 5126  # float
    width = {"VEC2": 2, "VEC3": 3}[accessor["type"]]
    start = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
    return np.frombuffer(binary, "<f4", accessor["count"] * width, start).reshape(-1, width)


def test_glb_base_colour_normal_texture_and_per_primitive_materials(tmp_path):
    picture, normal = _picture(), _picture(4, 4, seed=5)
    square = trimesh.Trimesh(
        [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]], process=False
    )
    uv = np.array([[0.05, 0.05], [0.95, 0.05], [0.95, 0.95], [0.05, 0.95]])
    textured = square.copy()
    textured.visual = trimesh.visual.TextureVisuals(
        uv=uv,
        material=trimesh.visual.material.PBRMaterial(
            name="skin", baseColorFactor=[0.5, 1.0, 0.25, 1.0],
            baseColorTexture=Image.fromarray(picture), normalTexture=Image.fromarray(normal),
        ),
    )
    other = square.copy()
    other.apply_translation((2, 0, 0))
    other.visual = trimesh.visual.TextureVisuals(
        uv=uv, material=trimesh.visual.material.PBRMaterial(name="tint",
                                                            baseColorFactor=[0.2, 0.4, 0.6, 1])
    )
    scene = trimesh.Scene()
    scene.add_geometry(textured, node_name="a")
    scene.add_geometry(other, node_name="b")
    path = str(tmp_path / "scene.glb")
    scene.export(path)
    # The file's own texture coordinates (glTF: t from the image's top row).
    header, binary = _glb_json_and_binary(path)
    stored_uv = _accessor(header, binary, header["meshes"][0]["primitives"][0]["attributes"]
                          ["TEXCOORD_0"])
    mesh = jaxnorm.load_mesh(path)
    materials = jaxnorm.load_materials(path)
    assert mesh.num_faces == 4 and materials.notes == ()
    by_name = {m.name: k for k, m in enumerate(materials.materials)}
    assert sorted(by_name) == ["skin", "tint"]
    skin, tint = (materials.materials[by_name[name]] for name in ("skin", "tint"))
    # Each primitive's faces have its material (the second square lies at x >= 2).
    on_second = np.asarray(mesh.vertices)[np.asarray(mesh.faces)][:, :, 0].min(axis=1) >= 2
    np.testing.assert_array_equal(materials.face_material,
                                  np.where(on_second, by_name["tint"], by_name["skin"]))
    np.testing.assert_allclose(skin.diffuse, [0.5, 1.0, 0.25], atol=1 / 255)
    np.testing.assert_allclose(tint.diffuse, [0.2, 0.4, 0.6], atol=1 / 255)
    np.testing.assert_array_equal(skin.diffuse_map, (picture[::-1] / 255).astype(np.float32))
    np.testing.assert_array_equal(skin.normal_map, (normal[::-1] / 255).astype(np.float32))
    assert tint.diffuse_map is None
    # Mesh.uvs is glTF's (s, 1 - t); a corner at stored t samples image row floor(t H)
    # counted from the top: the blue block for t near 0, the red one for t near 1.
    faces = np.asarray(mesh.faces)[~on_second] % 4  # both primitives: the same four corners
    uvs = np.asarray(mesh.uvs)[~on_second]
    np.testing.assert_allclose(uvs[..., 0], stored_uv[faces][..., 0], atol=1e-7)
    np.testing.assert_allclose(uvs[..., 1], 1 - stored_uv[faces][..., 1], atol=1e-7)
    for face in range(2):
        for corner in range(3):
            s, t = stored_uv[faces[face, corner]]
            truth = picture[int(t * 6), int(s * 8)] / np.float32(255)
            np.testing.assert_array_equal(_sample(skin.diffuse_map, uvs[face, corner]), truth)


def test_ply_texture_file_comment(tmp_path):
    picture = _picture()
    Image.fromarray(picture).save(tmp_path / "skin.png")
    text = (
        "ply\nformat ascii 1.0\ncomment TextureFile skin.png\nelement vertex 3\n"
        "property float x\nproperty float y\nproperty float z\nproperty float s\n"
        "property float t\nelement face 1\nproperty list uchar int vertex_indices\n"
        "end_header\n0 0 0 0.05 0.05\n1 0 0 0.95 0.05\n0 1 0 0.05 0.95\n3 0 1 2\n"
    )
    path = tmp_path / "skin.ply"
    path.write_text(text)
    materials = jaxnorm.load_materials(str(path))
    (skin,) = materials.materials
    np.testing.assert_array_equal(skin.diffuse_map, (picture[::-1] / 255).astype(np.float32))
    uvs = np.asarray(jaxnorm.load_mesh(str(path)).uvs)
    np.testing.assert_array_equal(_sample(skin.diffuse_map, uvs[0, 0]), [1, 0, 0])


def test_files_without_materials_have_none(tmp_path):
    path = tmp_path / "box.stl"
    trimesh.creation.box().export(path)
    materials = jaxnorm.load_materials(str(path))
    assert materials.materials == () and np.all(materials.face_material == -1)
    assert not materials.textured
    assert jaxnorm.load_materials(SPOT).materials == ()


# --- bad input -------------------------------------------------------------------------------

PAINTED = "newmtl painted\nKd 1 1 1\nmap_Kd {name}\nnewmtl plain\nKd 0.5 0.5 0.5\n"


def _one_line(error) -> str:
    message = str(error.value)
    assert "\n" not in message, message
    return message


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        (lambda p: p.write_bytes(_png_bytes()[:60]), "cannot be read"),  # truncated
        (lambda p: p.write_text("not an image at all\n"), "is not an image"),
        (lambda p: p.mkdir(), "is a directory"),
        (lambda p: Image.fromarray(np.zeros((2, 2), np.int32) - 5, "I").save(p.with_suffix(
            ".tif")), "beyond 16-bit range"),
        (lambda p: Image.fromarray(np.full((2, 2), 2.0, np.float32), "F").save(p.with_suffix(
            ".tif")), "outside [0, 1]"),
    ],
)
def test_unusable_textures_are_one_line_errors(tmp_path, content, fragment):
    texture = tmp_path / "albedo.png"
    content(texture)
    name = "albedo.tif" if (tmp_path / "albedo.tif").exists() else "albedo.png"
    path = _write_square(tmp_path, PAINTED.format(name=name))
    with pytest.raises(ValueError) as error:
        jaxnorm.load_materials(path)
    message = _one_line(error)
    assert repr(str(tmp_path / name)) in message and fragment in message, message
    jaxnorm.load_mesh(path)  # the geometry alone still loads


def _png_bytes() -> bytes:
    import io

    buffer = io.BytesIO()
    Image.fromarray(_picture(32, 32)).save(buffer, format="PNG")
    return buffer.getvalue()


def test_missing_files_are_notes(tmp_path):
    path = _write_square(tmp_path, PAINTED.format(name="gone.png"))
    materials = jaxnorm.load_materials(path)
    (note,) = materials.notes
    assert "gone.png" in note and "does not exist" in note
    assert materials.materials[0].diffuse_map is None
    np.testing.assert_array_equal(materials.face_material, [0, 1])
    os.remove(tmp_path / "scene.mtl")
    materials = jaxnorm.load_materials(path)
    assert any("scene.mtl" in n and "does not exist" in n for n in materials.notes)
    assert any("'painted'" in n for n in materials.notes)
    np.testing.assert_array_equal(materials.face_material, [-1, -1])


def test_an_mtllib_that_names_the_obj_or_a_directory(tmp_path):
    (tmp_path / "scene.obj").write_text(SQUARE_OBJ.replace("mtllib scene.mtl", "mtllib scene.obj"))
    with pytest.raises(ValueError) as error:
        jaxnorm.load_materials(str(tmp_path / "scene.obj"))
    assert "names the OBJ file itself" in _one_line(error)
    (tmp_path / "lib").mkdir()
    (tmp_path / "scene.obj").write_text(SQUARE_OBJ.replace("mtllib scene.mtl", "mtllib lib"))
    with pytest.raises(ValueError) as error:
        jaxnorm.load_materials(str(tmp_path / "scene.obj"))
    assert "'lib' is a directory" in _one_line(error)
    # A map that names its own MTL file: not an image.
    path = _write_square(tmp_path, PAINTED.format(name="scene.mtl"))
    with pytest.raises(ValueError) as error:
        jaxnorm.load_materials(path)
    assert "scene.mtl' is not an image" in _one_line(error)


def test_image_modes(tmp_path):
    grey = np.arange(48, dtype=np.uint8).reshape(6, 8) * 5
    deep = (np.arange(48, dtype=np.uint16).reshape(6, 8) * 1361)
    palette = Image.fromarray(_picture()).convert("P", palette=Image.Palette.ADAPTIVE, colors=7)
    rgba = np.dstack([_picture(), np.full((6, 8), 128, np.uint8)])
    cases = {
        "grey.png": (Image.fromarray(grey), np.repeat(grey[..., None], 3, -1) / 255),
        "deep.png": (Image.fromarray(deep), np.repeat(deep[..., None], 3, -1) / 65535),
        "palette.png": (palette, np.asarray(palette.convert("RGB")) / 255),
        "alpha.png": (Image.fromarray(rgba), rgba[..., :3] / 255),
    }
    for name, (image, truth) in cases.items():
        image.save(tmp_path / name)
        path = _write_square(tmp_path, PAINTED.format(name=name))
        materials = jaxnorm.load_materials(path)
        texels = materials.materials[0].diffuse_map
        assert texels.dtype == np.float32 and texels.shape == (6, 8, 3), name
        np.testing.assert_array_equal(texels, truth[::-1].astype(np.float32), err_msg=name)
        assert bool(materials.notes) == (name == "alpha.png"), materials.notes
    assert "alpha channel" in materials.notes[0]


def test_maps_on_faces_without_texture_coordinates(tmp_path):
    Image.fromarray(_picture()).save(tmp_path / "albedo.png")
    obj = SQUARE_OBJ.replace("f 1/1 2/2 3/3", "f 1 2 3")
    path = _write_square(tmp_path, PAINTED.format(name="albedo.png"), obj)
    materials = jaxnorm.load_materials(path)
    (note,) = materials.notes
    assert "'painted'" in note and "1 of its 1 faces have no texture coordinates" in note
    mesh = jaxnorm.load_mesh(path)
    np.testing.assert_array_equal(np.asarray(mesh.uvs)[0], 0)  # documented: (0, 0)
    # NaN texture coordinates: the mesh is refused in one line naming the file.
    path = _write_square(tmp_path, PAINTED.format(name="albedo.png"),
                         SQUARE_OBJ.replace("vt 0.95 0.05", "vt nan 0.05"))
    with pytest.raises(ValueError) as error:
        jaxnorm.load_mesh(path)
    message = _one_line(error)
    assert "scene.obj" in message and "uvs" in message and "NaN" in message


def test_undefined_material_is_a_note(tmp_path):
    shutil.copy(SPOT, tmp_path / "plain.obj")
    path = _write_square(tmp_path, "newmtl painted\nKd 1 0 0\n")
    materials = jaxnorm.load_materials(path)
    (note,) = materials.notes
    assert "'plain'" in note and "default material" in note
    np.testing.assert_array_equal(materials.face_material, [0, -1])


def test_gltf_image_files_missing_or_broken(tmp_path):
    # A .gltf naming its texture by file name: trimesh leaves out, without a word, an image
    # it cannot read; here a missing one is a note and a broken one a one-line error.
    square = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [1, 1, 0]], [[0, 1, 2]], process=False)
    square.visual = trimesh.visual.TextureVisuals(
        uv=np.array([[0, 0], [1, 0], [1, 1.0]]),
        material=trimesh.visual.material.PBRMaterial(
            name="m", baseColorTexture=Image.fromarray(_picture())
        ),
    )
    files = trimesh.Scene(square).export(file_type="gltf")
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    header = json.loads(files["model.gltf"])
    header["images"] = [{"uri": "skin%20one.png"}]  # a URI: the space escaped
    path = tmp_path / "model.gltf"
    path.write_text(json.dumps(header))
    materials = jaxnorm.load_materials(str(path))
    (note,) = materials.notes
    assert "skin one.png" in note and "does not exist" in note
    assert materials.materials[0].diffuse_map is None
    (tmp_path / "skin one.png").write_text("not a picture")
    with pytest.raises(ValueError) as error:
        jaxnorm.load_materials(str(path))
    assert "skin one.png' is not an image" in _one_line(error)
    Image.fromarray(_picture(seed=9)).save(tmp_path / "skin one.png")
    materials = jaxnorm.load_materials(str(path))
    assert materials.notes == ()
    np.testing.assert_array_equal(materials.materials[0].diffuse_map,
                                  (_picture(seed=9)[::-1] / 255).astype(np.float32))


def test_one_texel_and_too_large_textures(tmp_path, monkeypatch):
    Image.fromarray(np.array([[[10, 20, 30]]], np.uint8)).save(tmp_path / "one.png")
    path = _write_square(tmp_path, PAINTED.format(name="one.png"))
    texels = jaxnorm.load_materials(path).materials[0].diffuse_map
    np.testing.assert_array_equal(texels, np.float32([[[10, 20, 30]]]) / np.float32(255))
    # A texture beyond the memory the machine has is refused before it is decoded.
    monkeypatch.setattr(memory, "available_memory", lambda: 1000)
    Image.fromarray(_picture(16, 16)).save(tmp_path / "big.png")
    path = _write_square(tmp_path, PAINTED.format(name="big.png"))
    with pytest.raises(ValueError) as error:
        jaxnorm.load_materials(path)
    message = _one_line(error)
    assert "big.png" in message and "16x16" in message and "smaller texture" in message


def test_texture_names_from_windows_tools(tmp_path):
    # Backslash folders and a name that differs from the file's only in letter case.
    (tmp_path / "Maps").mkdir()
    picture = _picture()
    Image.fromarray(picture).save(tmp_path / "Maps" / "Skin.PNG")
    path = _write_square(tmp_path, PAINTED.format(name="Maps\\skin.png"))
    materials = jaxnorm.load_materials(path)
    assert materials.notes == ()
    np.testing.assert_array_equal(materials.materials[0].diffuse_map,
                                  (picture[::-1] / 255).astype(np.float32))
    assert dict(materials.materials[0].sources)["diffuse_map"] == str(
        tmp_path / "Maps" / "Skin.PNG")
