"""An installed copy judges the speed claims from the evidence it ships: a wheel built from this
tree, installed (not editable) into a fresh virtual environment, runs `jaxnorm claims` away from
any checkout and finds `speed_c7.json` ... `speed_c10.json` inside itself.

The fresh environment reuses this one's dependencies (jax, equinox, ...) as plain path entries
of a `.pth` file: the `.pth` files among them (an editable jaxnorm's) are not run, and the
environment's own site-packages comes first, so the only jaxnorm it can import is the wheel's;
the test checks that it does. Building the wheel needs hatchling: installed here (the `test`
extra), or fetched by pip's isolated build.
"""

import importlib.util
import json
import os
import pathlib
import subprocess
import sys

import pytest

from jaxnorm.paper import SPEED_ROWS
from jaxnorm.paper._speed_claims import speed_claim_rows

ROOT = pathlib.Path(__file__).resolve().parents[2]
SPEED = ("C7", "C8", "C9", "C10")


def _run(argv, cwd, timeout=600):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    proc = subprocess.run(
        [str(a) for a in argv], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
    )
    assert proc.returncode == 0, f"{argv} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout


def _dependency_dirs() -> list[str]:
    return [
        p for p in sys.path
        if p.rstrip(os.sep).endswith(("site-packages", "dist-packages")) and os.path.isdir(p)
    ]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """`(python, jaxnorm script, site-packages)` of a fresh environment holding the wheel."""
    tmp = tmp_path_factory.mktemp("installed")
    isolation = [] if importlib.util.find_spec("hatchling") is None else ["--no-build-isolation"]
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", *isolation, "-w",
          tmp / "dist", ROOT], cwd=tmp)
    (wheel,) = (tmp / "dist").glob("jaxnorm-*.whl")
    venv = tmp / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], cwd=tmp)
    bin_dir = venv / ("Scripts" if os.name == "nt" else "bin")
    python = bin_dir / ("python.exe" if os.name == "nt" else "python")
    _run([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", "--no-index",
          "-q", wheel], cwd=tmp)
    site = pathlib.Path(_run(
        [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=tmp
    ).strip())
    (site / "zz_dependencies.pth").write_text("\n".join(_dependency_dirs()) + "\n")
    return python, bin_dir / "jaxnorm", site


def test_an_installed_copy_judges_the_speed_claims_from_its_own_evidence(installed, tmp_path):
    python, script, site = installed
    where = json.loads(_run([python, "-c", (
        "import json, jaxnorm, jaxnorm.paper; print(json.dumps([jaxnorm.__file__, "
        "str(jaxnorm.paper.default_speed_evidence())]))"
    )], cwd=tmp_path))
    shipped = site / "jaxnorm" / "paper" / "speed_evidence"
    assert pathlib.Path(where[0]).is_relative_to(site), where
    assert pathlib.Path(where[1]) == shipped, where

    table = json.loads(_run([script, "claims", "--json", *SPEED], cwd=tmp_path))
    rows = {row["id"]: row for row in table["rows"] if row["id"] != "C9 (identity)"}
    assert set(rows) == {r.id for r in SPEED_ROWS} | {"C10"}
    # the same verdicts as this checkout judges from its experiments/results, read from the copy
    # inside the installed package
    expected = {r["id"]: r["verdict"] for r in speed_claim_rows(ROOT / "experiments" / "results")}
    for id, row in rows.items():
        assert row["verdict"] in ("holds", "fails"), (id, row["measured"])
        assert row["verdict"] == expected[id], id
        assert str(shipped) in row["evidence"], row["evidence"]
