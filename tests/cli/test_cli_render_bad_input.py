"""Bad input to `jaxnorm render` and to mesh loading: one line `jaxnorm render: error: ...` on
stderr, exit status 2, no traceback, nothing printed and no work done before the check (nothing
written; `cli_contract.error`).

Mesh files are tiny files written to a temporary directory; renders are 8x8 pixels.
"""

import os

import numpy as np
import pytest
import trimesh
from cli_contract import error, run

import jaxnorm

TINY = ["--width", "8", "--height", "8"]


def _obj(tmp_path, name: str, text: str | bytes) -> str:
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return str(path)


TRIANGLE_OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"


# --- class 6: mesh loader failures --------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "content", "fragments"),
    [
        ("oob.obj", TRIANGLE_OBJ + "f 1 2 5\n", ["vertex that does not exist"]),
        ("negative.obj", TRIANGLE_OBJ + "f -1 -2 -9\n", ["vertex that does not exist"]),
        ("zero.obj", TRIANGLE_OBJ + "f 1 2 0\n", ["vertex index 0", "start at 1"]),
        ("random.obj", bytes(range(128, 256)) * 8, ["not a text OBJ file", "UTF-8"]),
        ("random.off", bytes(range(255, 127, -1)) * 8, ["not a text OFF file"]),
        ("random.stl", bytes(range(128, 256)) * 8, ["not a valid STL file"]),
        ("random.ply", b"\x00\x01garbage" * 50, ["cannot be read as a mesh"]),
        ("random.glb", b"\x00\x01garbage" * 50, ["cannot be read as a mesh"]),
        ("random.dae", b"<garbage" * 50, ["optional package pycollada", "pip install"]),
        ("random.3mf", b"PK garbage" * 50, ["optional package networkx"]),
        ("nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 1 3 4\n", ["NaN"]),
        ("inf.obj", "v 0 0 0\nv 1 -inf 0\nv 0 1 0\nf 1 2 3\n", ["inf"]),
        ("huge.obj", "v 0 0 0\nv 1e39 0 0\nv 0 1 0\nf 1 2 3\n", ["largest coordinate"]),
        ("empty.obj", "", ["is empty"]),
        ("points.obj", TRIANGLE_OBJ, ["no triangles"]),
    ],
)
def test_mesh_file_failures_are_one_line_naming_the_file(tmp_path, name, content, fragments):
    path = _obj(tmp_path, name, content)
    with pytest.raises(ValueError) as error:
        jaxnorm.load_mesh(path)
    message = str(error.value)
    assert "\n" not in message and repr(path) in message
    for fragment in fragments:
        assert fragment in message, message
    assert "holds no triangles" not in message or name == "points.obj"


def test_mesh_file_failures_through_the_cli(tmp_path, capsys):
    output = str(tmp_path / "out.png")
    path = _obj(tmp_path, "nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 1 3 4\n")
    line = error(capsys, "render", path, *TINY, "-o", output, output=output)
    assert "nan.obj" in line and "NaN" in line
    line = error(capsys, "render", str(tmp_path), *TINY, "-o", output, output=output)
    assert "is a directory" in line
    line = error(capsys, "render", str(tmp_path / "missing.obj"), *TINY, "-o", output)
    assert "missing.obj" in line and "neither an existing mesh file" in line


def test_a_good_obj_still_loads(tmp_path):
    mesh = jaxnorm.load_mesh(_obj(tmp_path, "ok.obj", TRIANGLE_OBJ + "f 1 2 3\nf -1 -2 -3\n"))
    assert mesh.num_faces == 2


# --- class 7: output paths checked before any work ----------------------------------------


@pytest.mark.parametrize(
    ("flags", "fragment"),
    [
        (["-o", "/proc/x.png"], "cannot be written"),
        (["-o", "{tmp}/no/such/dir/x.png"], "does not exist"),
        (["-o", "{tmp}"], "is a directory"),
        (["-o", "{tmp}/x.xyz"], "extension '.xyz'"),
        (["-o", "{tmp}/x"], "no extension"),
        (["-o", "{tmp}/x.png", "--npy", "/proc/raw"], "--npy '/proc/raw.npy' cannot be written"),
        (["-o", "{tmp}/x.png", "--npy", "{tmp}/no/raw.npy"], "--npy '{tmp}/no/raw.npy'"),
        (["-o", "{tmp}/x.png", "--compare", "-o", "{tmp}/sheet.docx"], "extension '.docx'"),
    ],
)
def test_output_paths_are_checked_before_any_work(tmp_path, capsys, monkeypatch, flags, fragment):
    def no_work(*args, **kwargs):
        raise AssertionError("the mesh was loaded before the output paths were checked")

    monkeypatch.setattr(jaxnorm, "load_mesh", no_work)
    flags = [flag.replace("{tmp}", str(tmp_path)) for flag in flags]
    line = error(capsys, "render", "--builtin", "icosphere:1", *TINY, *flags)
    assert fragment.replace("{tmp}", str(tmp_path)) in line, line


# --- class 8: sizes, memory and method options checked up front ---------------------------


@pytest.mark.parametrize(
    ("flags", "fragments"),
    [
        (["--width", "100000", "--height", "100000"], ["int32"]),
        (["--width", "50000", "--height", "50000"], ["int32"]),
        (["--builtin", "uv_sphere:100000"], ["uv_sphere:100000", "faces"]),
        (["--builtin", "icosphere:30"], ["icosphere:30", "faces"]),
        (["--builtin", "torus:10000000"], ["torus:10000000"]),
        (["--method", "linear:eq9"], ["linear", "takes no :OPTION", "dichotomy"]),
        (["--method", "slerp:eq8"], ["slerp", "takes no :OPTION"]),
        (["--method", "dichotomy:eq7"], ["eq7"]),
        (["--method", "dichotomy:"], ["give an option after ':'"]),
        (["--method", "nosuch"], ["unknown method 'nosuch'"]),
        (["--compare", "--methods", "linear,quadratic:eq5"], ["--methods", "eq5"]),
    ],
)
def test_sizes_and_options_are_refused_up_front(tmp_path, capsys, flags, fragments):
    output = str(tmp_path / "x.png")
    argv = ["--builtin", "icosphere:1", *TINY, "-o", output, *flags]
    line = error(capsys, "render", *argv, output=output)
    for fragment in fragments:
        assert fragment in line, line


def test_memory_estimate_refuses_with_the_estimate(tmp_path, capsys, monkeypatch):
    import jaxnorm._memory

    # Pretend the machine has 300 MiB: an 8192x8192 render (2 GiB of pixel buffers alone)
    # and a 1.3 million face built-in mesh are refused before anything is allocated.
    monkeypatch.setattr(jaxnorm._memory, "available_memory", lambda: 300 * 2**20)
    output = str(tmp_path / "x.png")
    big = ["--width", "8192", "--height", "8192"]
    line = error(capsys, "render", "--builtin", "icosphere:1", *big, "-o", output)
    assert "8192x8192 render needs about 2.1 GiB" in line
    assert "300.0 MiB available" in line and "--width" in line
    line = error(capsys, "render", "--builtin", "icosphere:8", *TINY, "-o", output)
    assert "icosphere:8" in line and "MiB available" in line and "smaller detail" in line


def test_memory_estimate_of_the_render_itself_refuses(tmp_path, capsys, monkeypatch):
    import jaxnorm._memory

    # 150 MiB: more than the command's early check of the pixel buffers of a 512x512 image
    # allows for (136 MiB), less than a first render needs (a 256x256 one raises a fresh
    # process's peak memory by 200 MiB, measured): refused, with the estimate, by the
    # renderer (the native one at render's entry, the pure-JAX one by jaxnorm.capacities),
    # before the image is written.
    monkeypatch.setattr(jaxnorm._memory, "available_memory", lambda: 150 * 2**20)
    output = str(tmp_path / "x.png")
    size = ["--width", "512", "--height", "512", "--eye", "0,0,3", "--target", "0,0,0"]
    line = error(capsys, "render", "--builtin", "icosphere:1", *size, "-o", output,
                 output=output)
    assert "512x512 render of 80 faces" in line and "needs about" in line, line
    assert "150.0 MiB available" in line, line


# --- class 11: material and light values --------------------------------------------------


@pytest.mark.parametrize(
    ("flags", "fragment"),
    [
        (["--ka", "nan"], "`ka` must be finite; it holds NaN"),
        (["--kd", "inf"], "`kd` must be finite; it holds inf"),
        (["--ks", "-0.5"], "`ks` must be >= 0"),
        (["--shininess", "0"], "`shininess` must be > 0"),
        (["--shininess", "-2"], "`shininess` must be > 0"),
        (["--albedo", "0.5,-1,0.5"], "`albedo` must be >= 0"),
        (["--light", "0,0,0", "--directional"], "zero vector"),
        (["--fov-y", "nan"], "`fov_y` must be finite"),
        (["--normals", "nan"], "crease angle"),
        (["--normals", "-10"], "crease angle"),
    ],
)
def test_bad_material_light_and_camera_values(tmp_path, capsys, flags, fragment):
    output = str(tmp_path / "x.png")
    line = error(capsys, "render", "--builtin", "icosphere:1", *TINY, "-o", output, *flags)
    assert fragment in line, line


# --- classes 12 and 13: far coordinates, misleading messages ------------------------------


def test_far_eye_is_not_reported_as_parallel_up(tmp_path, capsys):
    output = str(tmp_path / "x.png")
    argv = ["--builtin", "icosphere:1", *TINY, "-o", output, "--eye", "0,0,1e30"]
    code, out, err = run(capsys, "render", *argv)
    assert code == 0
    assert "parallel" not in err
    # Nothing is in view (the sphere is 1e30 away, far is 100): said, not silent.
    assert "0 pixels covered" in out and "note: no pixel is covered" in err
    assert os.path.exists(output)


def test_far_scaled_scene_renders_like_the_unit_scene(tmp_path, capsys):
    images = []
    for scale in (1.0, 1e20):
        mesh = tmp_path / f"sphere{scale:g}.obj"
        sphere = trimesh.creation.icosphere(subdivisions=1)  # the built-in icosphere:1
        sphere.apply_scale(scale)
        sphere.export(str(mesh))
        npy = str(tmp_path / f"image{scale:g}.npy")
        s = f"{scale:g}"
        argv = [str(mesh), *TINY, "-o", str(tmp_path / f"x{s}.png"), "--npy", npy]
        argv += ["--eye", f"0,0,{3 * scale:g}", "--near", f"{0.1 * scale:g}"]
        argv += ["--far", f"{100 * scale:g}", "--light", f"{2 * scale:g},{2 * scale:g},{s}"]
        code, _, err = run(capsys, "render", *argv)
        assert code == 0, err
        images.append(np.load(npy))
    assert (images[0].sum(-1) > 0).sum() > 10
    np.testing.assert_allclose(images[1], images[0], atol=1e-4)


def test_huge_coordinates_are_refused_with_the_limit(tmp_path, capsys):
    output = str(tmp_path / "x.png")
    path = _obj(tmp_path, "huge.obj", "v 0 0 0\nv 3e38 0 0\nv 0 1 0\nf 1 2 3\n")
    line = error(capsys, "render", path, *TINY, "-o", output, output=output)
    assert "huge.obj" in line and "largest coordinate" in line and "rescale" in line
    # Beyond the coordinate limit of float64 too (the suite runs with x64 on).
    argv = ["--builtin", "icosphere:1", *TINY, "-o", output, "--eye", "0,0,1e307"]
    line = error(capsys, "render", *argv, output=output)
    assert "`eye`" in line
