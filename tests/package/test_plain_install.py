"""A plain `pip install .` (no extras) into a fresh virtual environment renders a user's own
mesh file to a PNG, and the comparison sheet, from the `jaxnorm` console script.

Slow (pip installs jax and the rest, from the index or pip's cache: about a minute and a
half on a 2-core machine), so one test; `make test-py313` leaves it to the run on the default
python3."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

ROOT = Path(__file__).resolve().parents[2]

# A textured-looking OBJ of our own making (texture coordinates, as most real OBJ files have:
# trimesh then needs Pillow even to load it), a triangular prism at its own scale and place.
PRISM_OBJ = """\
v 100 200 300
v 104 200 300
v 102 203 300
v 100 200 306
v 104 200 306
v 102 203 306
vt 0 0
vt 1 0
vt 0.5 1
f 1/1 3/3 2/2
f 4/1 5/2 6/3
f 1/1 2/2 5/2 4/1
f 2/1 3/3 6/3 5/2
f 3/3 1/1 4/1 6/3
"""


@pytest.mark.slow
def test_plain_install_renders_a_users_mesh(tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    bin_dir = venv / ("Scripts" if os.name == "nt" else "bin")
    install = subprocess.run(
        [str(bin_dir / "python"), "-m", "pip", "install", "--quiet",
         "--disable-pip-version-check", str(ROOT)],
        capture_output=True, text=True, timeout=1200,
    )
    assert install.returncode == 0, install.stderr[-3000:]
    mesh = tmp_path / "prism.obj"
    mesh.write_text(PRISM_OBJ)
    jaxnorm = str(bin_dir / "jaxnorm")
    # Run outside the source tree, so that the installed package is the one imported.
    picture = tmp_path / "prism.png"
    run = subprocess.run(
        [jaxnorm, "render", str(mesh), "--width", "24", "--height", "24", "-o", str(picture)],
        capture_output=True, text=True, cwd=tmp_path, timeout=600,
    )
    assert run.returncode == 0, run.stderr
    assert "camera (framing the mesh's bounding sphere" in run.stdout
    assert str(venv) in subprocess.run(
        [str(bin_dir / "python"), "-c", "import jaxnorm; print(jaxnorm.__file__)"],
        capture_output=True, text=True, cwd=tmp_path, check=True,
    ).stdout
    with Image.open(picture) as image:
        assert image.format == "PNG" and image.size == (24, 24)
        pixels = np.asarray(image.convert("RGB"))
    covered = pixels.max(axis=-1) > 0
    rows, columns = np.nonzero(covered)
    assert 0.05 < covered.mean() < 0.8
    assert rows.min() > 0 and columns.min() > 0 and rows.max() < 23 and columns.max() < 23
    # Every command-line path works on the plain install: the comparison sheet too.
    sheet = tmp_path / "sheet.png"
    run = subprocess.run(
        [jaxnorm, "render", "--builtin", "icosphere:1", "--width", "8", "--height", "8",
         "--compare", "--methods", "linear,dichotomy:eq9", "-o", str(sheet)],
        capture_output=True, text=True, cwd=tmp_path, timeout=600,
    )
    assert run.returncode == 0, run.stderr
    with Image.open(sheet) as image:
        assert image.format == "PNG" and min(image.size) > 100
