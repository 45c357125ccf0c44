"""`jaxnorm render MESH -o out.png` without camera flags: the whole mesh in the picture,
centred, at any scale and position (the real mesh spot.obj as it is, and scaled and moved
far from the origin; meshes made here), with the chosen camera printed as flags that repeat
the picture; flat meshes, turntables, mesh colours; bad meshes refused in one line."""

import os
import shlex

import numpy as np
import pytest
import trimesh
from cli_contract import error, run

SPOT = os.path.join(os.path.dirname(__file__), "..", "data", "meshes", "spot.obj")
SIZE = ["--width", "48", "--height", "48"]
TINY = ["--width", "8", "--height", "8"]  # for input refused before any render


def _render(capsys, *argv):
    code, out, err = run(capsys, "render", *argv)
    assert code == 0, err
    assert "Traceback" not in err
    return out, err


def _camera_flags(out: str) -> list[str]:
    (line,) = [line for line in out.splitlines() if line.startswith("camera (framing")]
    return shlex.split(line.split("): ", 1)[1])


def _check_framed(covered: np.ndarray, least: float = 0.08):
    """The covered pixels: a reasonable part of the image, centred, touching no border."""
    height, width = covered.shape
    assert least <= covered.mean() <= 0.7, covered.mean()
    rows, columns = np.nonzero(covered)
    assert rows.min() > 0 and columns.min() > 0
    assert rows.max() < height - 1 and columns.max() < width - 1
    centre = np.array([(rows.min() + rows.max()) / 2, (columns.min() + columns.max()) / 2])
    np.testing.assert_array_less(np.abs(centre - np.array([height, width]) / 2 + 0.5), 4)
    # Not a speck: the mesh spans at least half the image one way.
    assert max(rows.max() - rows.min(), columns.max() - columns.min()) >= min(height, width) / 2


def test_spot_is_framed_at_its_own_and_at_far_scales_and_positions(tmp_path, capsys):
    images = {}
    moved = trimesh.load(SPOT, force="mesh", process=False)
    moved.apply_scale(250.0)
    moved.apply_translation((1e4, -3e3, 7e2))
    far = str(tmp_path / "spot_far.obj")
    moved.export(far)
    # trimesh's export writes an MTL beside the copy (its default material: Kd 0.4 and a
    # placeholder texture), which the command would read; the copy is compared without it.
    for name, path, flags in (("own", SPOT, []), ("far", far, ["--no-materials"])):
        npy = str(tmp_path / f"{name}.npy")
        out, _ = _render(capsys, path, *SIZE, *flags, "-o", str(tmp_path / f"{name}.png"),
                         "--npy", npy)
        images[name] = np.load(npy)
        covered = images[name].max(axis=-1) > 0
        _check_framed(covered)
        # Lit from the front by the light that follows the camera: most pixels well above
        # the ambient term alone (0.1 x 0.8; the brightest diffuse is 0.7 x 0.8 more).
        assert np.median(images[name].max(axis=-1)[covered]) > 0.25
        flags = _camera_flags(out)
        assert flags[0] == "--eye" and "--near" in flags and "--far" in flags
        if name == "own":
            # Repeating the printed camera gives the same picture.
            repeat = str(tmp_path / "repeat.npy")
            _render(capsys, path, *SIZE, *flags, "-o", str(tmp_path / "r.png"), "--npy", repeat)
            np.testing.assert_array_equal(np.load(repeat), images[name])
    # The same picture at 250x the size, 10^4 away: framing does not depend on scale.
    own, far_covered = images["own"].max(-1) > 0, images["far"].max(-1) > 0
    assert (own & far_covered).sum() / (own | far_covered).sum() > 0.97


def test_a_flat_mesh_seen_edge_on_is_turned_face_on_and_said(tmp_path, capsys):
    # A ground grid flat in y: the default direction +z would see it edge-on (a line).
    u, v = np.meshgrid(np.linspace(-3, 3, 4), np.linspace(-2, 2, 4), indexing="ij")
    points = np.c_[u.ravel() + 50.0, np.full(16, 10.0), v.ravel() - 20.0]
    faces = [(4 * i + j, 4 * i + j + 1, 4 * (i + 1) + j + 1) for i in range(3) for j in range(3)]
    faces += [(4 * i + j, 4 * (i + 1) + j + 1, 4 * (i + 1) + j) for i in range(3) for j in range(3)]
    path = str(tmp_path / "ground.obj")
    trimesh.Trimesh(points, faces, process=False).export(path)
    npy = str(tmp_path / "ground.npy")
    out, err = _render(capsys, path, *SIZE, "-o", str(tmp_path / "g.png"), "--npy", npy)
    assert "note: the mesh is flat" in err and "edge-on" in err and "0,1,0" in err
    flags = _camera_flags(out)
    assert flags[flags.index("--up") + 1] == "0.0,0.0,-1.0"  # a map: seen from above
    covered = np.load(npy).max(axis=-1) > 0
    _check_framed(covered, least=0.3)


def test_views_make_a_turntable_sheet_lit_in_every_view(tmp_path, capsys):
    from PIL import Image

    output, npy = str(tmp_path / "sheet.png"), str(tmp_path / "views.npy")
    out, _ = _render(
        capsys, SPOT, "--width", "32", "--height", "32", "--views", "4", "-o", output, "--npy", npy
    )
    assert "4 views of 32x32 in a 2x2 sheet" in out
    views = np.load(npy)
    with Image.open(output) as sheet:
        pixels = np.asarray(sheet.convert("RGB"))
    assert pixels.shape == (64, 64, 3)
    expected = np.round(np.clip(views, 0, 1) * 255).astype(np.uint8)
    np.testing.assert_array_equal(pixels[:32, 32:], expected[1])  # view 1: top right
    np.testing.assert_array_equal(pixels[32:, :32], expected[2])
    covered = views.max(axis=-1) > 0
    # The views turn about +y: spot's body runs along z, so the side views (1 and 3, from
    # +x and -x) see more of it than the view from behind (0), and, spot being nearly
    # mirror-symmetric, each side's silhouette is the other's mirror image.
    counts = covered.sum(axis=(1, 2))
    assert min(counts[1], counts[3]) > 1.2 * counts[0], counts
    mirrored = covered[3][:, ::-1]
    assert (covered[1] & mirrored).sum() / (covered[1] | mirrored).sum() > 0.9
    # The light follows each view: every view is lit from the front, none in shadow.
    brightness = [np.median(v.max(-1)[c]) for v, c in zip(views, covered, strict=True)]
    assert min(brightness) > 0.75 * max(brightness), brightness


def test_file_colours_and_albedo_override(tmp_path, capsys):
    ply = (
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
        "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0 255 0 0\n1 0 0 255 0 0\n1 1 0 255 0 0\n0 1 0 255 0 0\n4 0 1 2 3\n"
    )
    path = tmp_path / "red.ply"
    path.write_text(ply)
    flat = ["--width", "8", "--height", "8", "--ka", "1", "--kd", "0", "--ks", "0"]
    flat += ["--no-antialias"]  # edge pixels would blend with the background
    for extra, colour in (([], [1, 0, 0]), (["--albedo", "0,0,0.5"], [0, 0, 0.5])):
        npy = str(tmp_path / "c.npy")
        _render(capsys, str(path), *flat, *extra, "-o", str(tmp_path / "c.png"), "--npy", npy)
        image = np.load(npy)
        covered = image.max(axis=-1) > 0
        assert covered.sum() > 10
        np.testing.assert_allclose(image[covered], [colour] * covered.sum(), atol=1e-6)


@pytest.mark.parametrize(
    "content, fragments",
    [
        ("v 1 2 3\nv 1 2 3\nv 1 2 3\nf 1 2 3\n", ["same point (1, 2, 3)", "nothing"]),
        ("v 0 0 0\nv 1 1 1\nv 2 2 2\nf 1 2 3\n", ["zero area", "one line"]),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", ["no triangles"]),
        ("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", ["NaN"]),
        ("v 0 0 0\nv inf 0 0\nv 0 1 0\nf 1 2 3\n", ["inf"]),
    ],
)
def test_meshes_with_nothing_to_see_are_refused(tmp_path, capsys, content, fragments):
    path = tmp_path / "bad.obj"
    path.write_text(content)
    output = str(tmp_path / "x.png")
    line = error(capsys, "render", str(path), *TINY, "-o", output, output=output)
    for fragment in fragments:
        assert fragment in line, line


@pytest.mark.parametrize(
    "flags, fragment",
    [
        (["--direction", "0,0,0"], "`direction` must be three finite numbers, not all zero"),
        (["--direction", "1,0,0", "--eye", "0,0,3"], "cannot be combined with --eye"),
        (["--ortho", "--target", "0,0,0"], "--ortho without SCALE"),
        (["--views", "-2"], "--views must be >= 0"),
        (["--views", "3", "--bench", "2"], "--views cannot be combined"),
        (["--far", "0.05"], "near"),
    ],
)
def test_bad_framing_options(tmp_path, capsys, flags, fragment):
    output = str(tmp_path / "x.png")
    line = error(
        capsys, "render", "--builtin", "icosphere:1", *TINY, "-o", output, *flags, output=output
    )
    assert fragment in line, line


def test_a_mesh_small_for_its_distance_from_the_origin_gets_a_note(tmp_path, capsys, monkeypatch):
    import jaxnorm

    def stop(*args, **kwargs):  # the note comes before the render: nothing to compile
        raise ValueError("stopped before rendering")

    monkeypatch.setattr(jaxnorm, "capacities", stop)  # the pure-JAX path's first call
    monkeypatch.setattr(jaxnorm, "render", stop)
    path = tmp_path / "speck.obj"
    # 0.01 across at 1e3 from the origin: float32 steps there are 6e-5, 0.9 % of its radius.
    path.write_text("v 1000 1000 1000\nv 1000.01 1000 1000\nv 1000 1000.01 1000\nf 1 2 3\n")
    output = str(tmp_path / "x.png")
    # Two lines on stderr (the note, then the error), so not `error`'s one-line contract.
    code, _, err = run(capsys, "render", str(path), *TINY, "-o", output)
    assert code == 2 and "stopped before rendering" in err
    assert "note: the mesh is small for its distance from the origin" in err
