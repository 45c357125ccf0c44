"""`jaxnorm render` and the world's up direction: `--up` is respected by the framed camera
(the default view direction turns with it), replaced only where it cannot be the picture's up
(a view along it) and then said; a flat mesh's edge-on turntable views are said to be
edge-on; a mesh without faces is refused in one line."""

import os
import shlex

import numpy as np
from cli_contract import error, run

import jaxnorm
from jaxnorm._camera import default_direction

SPOT = os.path.join(os.path.dirname(__file__), "..", "data", "meshes", "spot.obj")
SIZE = ["--width", "40", "--height", "40"]


def _render(capsys, *argv):
    code, out, err = run(capsys, "render", *argv)
    assert code == 0, err
    assert "Traceback" not in err
    return out, err


def _camera_flags(out: str) -> list[str]:
    (line,) = [line for line in out.splitlines() if line.startswith("camera (framing")]
    return shlex.split(line.split("): ", 1)[1])


def _turned_spot(tmp_path) -> str:
    """Spot turned a quarter turn about +x, so that its up (+y) becomes +z (a z-up file, as
    Blender writes them): `(x, y, z) -> (x, -z, y)`, exact in floating point."""
    lines = []
    with open(SPOT) as file:
        text = file.read()
    for line in text.splitlines():
        if line.startswith("v "):
            x, y, z = line.split()[1:4]
            minus_z = z[1:] if z.startswith("-") else "-" + z
            line = f"v {x} {minus_z} {y}"
        lines.append(line)
    path = tmp_path / "spot_z_up.obj"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def test_default_direction_turns_with_up():
    # The smallest rotation taking +y to up, applied to OpenGL's +z.
    np.testing.assert_array_equal(default_direction((0, 1, 0)), [0, 0, 1])
    np.testing.assert_allclose(default_direction((0, 0, 1)), [0, -1, 0], atol=1e-15)
    np.testing.assert_allclose(default_direction((1, 0, 0)), [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(default_direction((0, 3, 3)), [0, -1, 1] / np.sqrt(2), atol=1e-15)
    np.testing.assert_array_equal(default_direction((0, -1, 0)), [0, 0, 1])
    for up in np.random.default_rng(0).normal(size=(20, 3)):
        d = default_direction(up)
        assert abs(d @ up) < 1e-12 and abs(np.linalg.norm(d) - 1) < 1e-12


def test_a_z_up_mesh_with_up_z_is_the_y_up_picture(tmp_path, capsys):
    # The same scene turned as a whole: the picture of the turned mesh with the turned up is
    # the picture of the original with the default up (the camera turns with it).
    npy = {name: str(tmp_path / f"{name}.npy") for name in ("y", "z")}
    out_y, _ = _render(capsys, SPOT, *SIZE, "-o", str(tmp_path / "y.png"), "--npy", npy["y"])
    out_z, err_z = _render(capsys, _turned_spot(tmp_path), *SIZE, "--up", "0,0,1",
                           "-o", str(tmp_path / "z.png"), "--npy", npy["z"])
    flags = _camera_flags(out_z)
    assert flags[flags.index("--up") + 1] == "0.0,0.0,1.0"  # respected, not replaced
    assert "note" not in err_z
    eye = np.array([float(v) for v in flags[flags.index("--eye") + 1].split(",")])
    target = np.array([float(v) for v in flags[flags.index("--target") + 1].split(",")])
    # Seen from -y: the front of a z-up world (where +z is seen from for y up).
    offset = (eye - target) / np.linalg.norm(eye - target)
    np.testing.assert_allclose(offset, [0, -1, 0], atol=1e-6)
    y, z = np.load(npy["y"]), np.load(npy["z"])
    assert (y.max(-1) > 0).mean() > 0.1
    # Equal to float32 rounding of the turned eye and light (1e-4 of full scale, at most a
    # handful of edge pixels whose coverage rounds the other way).
    close = np.abs(y - z).max(axis=-1) < 1e-4
    assert close.mean() > 0.99, close.mean()


def test_a_view_along_up_replaces_the_pictures_up_and_says_why(tmp_path, capsys):
    out, err = _render(capsys, SPOT, *SIZE, "--up", "0,0,1", "--direction", "0,0,2",
                       "-o", str(tmp_path / "top.png"))
    flags = _camera_flags(out)
    assert flags[flags.index("--up") + 1] == "0.0,1.0,0.0"
    (note,) = [line for line in err.splitlines() if "note" in line]
    assert "view direction 0,0,1 is along --up 0,0,1" in note and "its up is 0,1,0" in note


def _wall(tmp_path) -> str:
    """A 4 x 4 grid in the plane z = 2 (a wall facing +z), as an OBJ file."""
    u, v = np.meshgrid(np.linspace(-1, 1, 4), np.linspace(-1, 1, 4), indexing="ij")
    text = "".join(f"v {a:g} {b:g} 2\n" for a, b in zip(u.ravel(), v.ravel(), strict=True))
    for i in range(3):
        for j in range(3):
            a = 4 * i + j + 1
            text += f"f {a} {a + 4} {a + 5}\nf {a} {a + 5} {a + 1}\n"
    path = tmp_path / "wall.obj"
    path.write_text(text)
    return str(path)


def test_edge_on_turntable_views_of_a_flat_mesh_are_said_to_be_edge_on(tmp_path, capsys):
    # Seen face-on from +z (view 0) and from -z (view 2); views 1 and 3, from +x and -x, hold
    # the wall's plane: edge-on, not "outside".
    npy = str(tmp_path / "views.npy")
    out, err = _render(capsys, _wall(tmp_path), *SIZE, "--views", "4",
                       "-o", str(tmp_path / "sheet.png"), "--npy", npy)
    covered = (np.load(npy).max(axis=-1) > 0).sum(axis=(1, 2))
    assert covered[0] > 100 and covered[2] > 100 and covered[1] == covered[3] == 0, covered
    notes = [line for line in err.splitlines() if "note" in line]
    assert len(notes) == 1, err
    assert "views [1, 3]" in notes[0] and "edge-on" in notes[0] and "outside" not in err
    # A mesh that is not flat gets no such note.
    _, err = _render(capsys, "--builtin", "icosphere:1", *SIZE, "--views", "4",
                     "-o", str(tmp_path / "ball.png"))
    assert "edge-on" not in err


def test_a_mesh_without_faces_is_refused(tmp_path, capsys, monkeypatch):
    # The loaders refuse files without triangles; the command refuses any such mesh itself.
    empty = jaxnorm.Mesh(np.zeros((3, 3)), np.zeros((0, 3), int))
    monkeypatch.setattr(jaxnorm, "load_mesh", lambda *args, **kwargs: empty)
    output = str(tmp_path / "out.png")
    line = error(capsys, "render", SPOT, *SIZE, "--eye", "0,0,3", "-o", output, output=output)
    assert "no faces" in line
