"""`jaxnorm render MESH` reads the file's materials with no flags (an OBJ's MTL colours
here), prints their notes (a missing texture), refuses unusable ones in one line (with the
way round: --no-materials), and reads --texture, checked before any work."""

import os

import numpy as np
import pytest
from cli_contract import error, run
from PIL import Image

SIZE = ["--width", "32", "--height", "32"]
# A unit square in z = 0 seen face-on by an orthographic camera; no specular highlight, so
# each pixel's colour is its albedo times one grey factor.
CAMERA = ["--eye", "0.5,0.5,3", "--target", "0.5,0.5,0", "--ortho", "0.6", "--ks", "0"]
OBJ = """mtllib square.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
usemtl red
f 1/1 2/2 3/3
usemtl green
f 1/1 3/3 4/4
"""
MTL = "newmtl red\nKd 1 0 0\n{red}newmtl green\nKd 0 1 0\n"


def _square(tmp_path, red_extra: str = "", obj: str = OBJ) -> str:
    (tmp_path / "square.obj").write_text(obj)
    (tmp_path / "square.mtl").write_text(MTL.format(red=red_extra))
    return str(tmp_path / "square.obj")


def _render(capsys, *argv):
    code, out, err = run(capsys, "render", *argv)
    assert code == 0, err
    assert "Traceback" not in err
    return out, err


def _image(capsys, tmp_path, *argv):
    npy = str(tmp_path / "image.npy")
    _, err = _render(capsys, *argv, *SIZE, *CAMERA, "-o", str(tmp_path / "i.png"), "--npy", npy)
    return np.load(npy), err


def test_the_files_material_colours_are_used_with_no_flags(tmp_path, capsys):
    image, err = _image(capsys, tmp_path, _square(tmp_path))
    assert "note" not in err
    lit = image.max(axis=-1) > 0.05
    # Below the diagonal the red face (x > y in the picture's lower right), above it green.
    rows, columns = np.nonzero(lit)
    x, y = columns, 31 - rows
    red = lit.copy()
    red[rows, columns] = x > y + 2
    green = lit.copy()
    green[rows, columns] = y > x + 2
    assert red.sum() > 50 and green.sum() > 50
    np.testing.assert_array_equal(image[red][:, 1:], 0)
    assert np.all(image[red][:, 0] > 0.05)
    np.testing.assert_array_equal(image[green][:, [0, 2]], 0)
    # --no-materials: the default grey albedo everywhere (channels equal to float32
    # rounding: each is shaded on its own).
    plain, _ = _image(capsys, tmp_path, _square(tmp_path), "--no-materials")
    np.testing.assert_allclose(plain[lit], plain[lit][:, :1].repeat(3, axis=1), atol=1e-6)
    assert plain[lit].min() > 0.05


def test_a_missing_texture_is_a_note_and_the_render_goes_on(tmp_path, capsys):
    path = _square(tmp_path, "map_Kd gone.png\n")
    image, err = _image(capsys, tmp_path, path)
    assert "gone.png" in err and "does not exist" in err
    assert image.max() > 0


def test_an_unusable_texture_is_one_line_naming_the_way_round(tmp_path, capsys):
    (tmp_path / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\n truncated")
    path = _square(tmp_path, "map_Kd broken.png\n")
    output = str(tmp_path / "out.png")
    line = error(capsys, "render", path, *SIZE, "-o", output, output=output)
    assert "broken.png" in line and "--no-materials" in line
    _render(capsys, path, *SIZE, "--no-materials", "-o", output)


def test_a_textured_file_and_the_texture_flag_colour_the_surface(tmp_path, capsys):
    # A one-colour texture under Kd 1 1 1, no highlight: every lit pixel is the texture's
    # colour times one grey shading factor (MTL: map_Kd multiplies Kd), so its channels
    # stand as the texture's do; --texture replaces the file's map.
    Image.fromarray(np.full((4, 4, 3), (200, 100, 50), np.uint8)).save(tmp_path / "skin.png")
    Image.fromarray(np.full((4, 4, 3), (40, 80, 160), np.uint8)).save(tmp_path / "sky.png")
    obj = OBJ.replace("usemtl green\n", "")
    (tmp_path / "square.obj").write_text(obj)
    (tmp_path / "square.mtl").write_text("newmtl red\nKd 1 1 1\nmap_Kd skin.png\n")
    path = str(tmp_path / "square.obj")
    for flags, colour in (([], (200, 100, 50)), (["--texture", str(tmp_path / "sky.png")],
                                                 (40, 80, 160))):
        image, err = _image(capsys, tmp_path, path, *flags)
        assert "note" not in err, err
        lit = image.max(axis=-1) > 0.05
        assert lit.mean() > 0.3
        # The antialiased outline blends with the background: inside pixels only.
        inner = lit & np.roll(lit, 1, 0) & np.roll(lit, -1, 0) & np.roll(lit, 1, 1) & np.roll(
            lit, -1, 1)
        ratio = image[inner] / image[inner][:, :1]
        expected = np.array(colour, np.float64) / colour[0]
        np.testing.assert_allclose(ratio, np.broadcast_to(expected, ratio.shape), rtol=1e-5)


@pytest.mark.parametrize(
    ("flags", "fragment"),
    [
        (["--texture", "{tmp}/none.png"], "does not exist"),
        (["--texture", "{tmp}"], "is a directory"),
        (["--texture", "{tmp}/skin.png", "--albedo", "1,0,0"], "give one of them"),
        (["--texture", "{tmp}/text.png"], "is not an image"),
    ],
)
def test_texture_flag_errors(tmp_path, capsys, flags, fragment):
    Image.fromarray(np.zeros((2, 2, 3), np.uint8)).save(tmp_path / "skin.png")
    (tmp_path / "text.png").write_text("hello")
    path = _square(tmp_path)
    output = str(tmp_path / "out.png")
    flags = [f.replace("{tmp}", str(tmp_path)) for f in flags]
    line = error(capsys, "render", path, *SIZE, *flags, "-o", output, output=output)
    assert fragment in line, line
    # A built-in mesh, or a file without texture coordinates, cannot take a texture.
    line = error(capsys, "render", "--builtin", "box", "--texture", str(tmp_path / "skin.png"),
                 *SIZE, "-o", output, output=output)
    assert "built-in meshes have none" in line
    bare = tmp_path / "bare.obj"
    bare.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    line = error(capsys, "render", str(bare), "--texture", str(tmp_path / "skin.png"), *SIZE,
                 "-o", output, output=output)
    assert "no texture coordinates" in line and os.path.basename(str(bare)) in line


def test_a_glb_with_per_primitive_materials(tmp_path, capsys):
    import trimesh

    scene = trimesh.Scene()
    triangles = {"red": ([[0, 0, 0], [1, 0, 0], [1, 1, 0]], [1.0, 0, 0, 1]),
                 "green": ([[0, 0, 0], [1, 1, 0], [0, 1, 0]], [0, 1.0, 0, 1])}
    for name, (corners, factor) in triangles.items():
        mesh = trimesh.Trimesh(corners, [[0, 1, 2]], process=False)
        mesh.visual = trimesh.visual.TextureVisuals(
            uv=np.zeros((3, 2)),
            material=trimesh.visual.material.PBRMaterial(name=name, baseColorFactor=factor),
        )
        scene.add_geometry(mesh, node_name=name)
    path = str(tmp_path / "square.glb")
    scene.export(path)
    image, err = _image(capsys, tmp_path, path)
    assert "note" not in err
    lit = image.max(axis=-1) > 0.05
    rows, columns = np.nonzero(lit)
    x, y = columns, 31 - rows
    red, green = lit.copy(), lit.copy()
    red[rows, columns] = x > y + 2
    green[rows, columns] = y > x + 2
    assert red.sum() > 50 and green.sum() > 50
    np.testing.assert_array_equal(image[red][:, 1:], 0)
    np.testing.assert_array_equal(image[green][:, [0, 2]], 0)


def test_a_textured_glb_colours_the_surface(tmp_path, capsys):
    import trimesh

    square = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]],
                             [[0, 1, 2], [0, 2, 3]], process=False)
    square.visual = trimesh.visual.TextureVisuals(
        uv=np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]]),
        material=trimesh.visual.material.PBRMaterial(
            name="skin", baseColorFactor=[1.0, 1.0, 1.0, 1.0],
            baseColorTexture=Image.fromarray(np.full((4, 4, 3), (60, 180, 120), np.uint8)),
        ),
    )
    path = str(tmp_path / "square.glb")
    trimesh.Scene(square).export(path)
    image, err = _image(capsys, tmp_path, path)
    assert "note" not in err, err
    lit = image.max(axis=-1) > 0.05
    inner = lit & np.roll(lit, 1, 0) & np.roll(lit, -1, 0) & np.roll(lit, 1, 1) & np.roll(
        lit, -1, 1)
    assert inner.mean() > 0.3
    ratio = image[inner] / image[inner][:, :1]
    np.testing.assert_allclose(ratio, np.broadcast_to([1, 3, 2], ratio.shape), rtol=1e-5)
