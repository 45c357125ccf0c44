"""Every experiment script runs end to end at tiny size (`--smoke`) and writes sane results.

Each script is a subprocess with this interpreter, as a user runs it; the test checks the files
exist, the JSON has the expected keys and its numbers are finite where they must be, and the
figures are real PNGs.
"""

import json
import math
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
EXPERIMENTS = ROOT / "experiments"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def run_smoke(script: str, out: pathlib.Path) -> None:
    proc = subprocess.run(
        [sys.executable, str(EXPERIMENTS / script), "--smoke", "--out", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, f"{script} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"


def load(out: pathlib.Path, name: str) -> dict:
    path = out / name
    assert path.is_file(), f"{name} was not written"
    return json.loads(path.read_text())


def assert_png(path: pathlib.Path) -> None:
    assert path.is_file(), f"{path.name} was not written"
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC and len(data) > 2000, f"{path.name} is not a real PNG"


def finite_numbers(values) -> list[float]:
    flat = []
    stack = [values]
    while stack:
        v = stack.pop()
        if isinstance(v, dict):
            stack.extend(v.values())
        elif isinstance(v, list):
            stack.extend(v)
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            flat.append(float(v))
    assert flat, "no numbers found"
    return flat


def test_speed(tmp_path):
    run_smoke("speed.py", tmp_path)
    data = load(tmp_path, "speed.json")
    for key in ("machine", "hardware_note", "kernel", "layout", "config"):
        assert key in data
    methods = {row["method"] for row in data["kernel"]}
    assert "linear" in methods
    for row in data["kernel"] + data["layout"]:
        assert row["median_ms"] > 0 and math.isfinite(row["median_ms"])
    linear = [r for r in data["kernel"] if r["method"] == "linear"]
    assert all(r["speedup_vs_linear"] == 1.0 for r in linear)
    assert {r["layout"] for r in data["layout"]} >= {"component-first (3,N)", "rows (N,3) vmap"}
    for name in ("speed.csv", "speed.md"):
        assert (tmp_path / name).stat().st_size > 100
    assert_png(tmp_path / "speed.png")


def test_accuracy(tmp_path):
    run_smoke("accuracy.py", tmp_path)
    data = load(tmp_path, "accuracy.json")
    assert data["usable"], "no usable-range rows"
    labels = {v["label"] for v in data["variants"]}
    assert "linear" in labels
    for label, per_dtype in data["max_angle_error_deg"].items():
        for dtype, grid in per_dtype.items():
            numbers = finite_numbers(grid)
            assert all(x >= 0 for x in numbers), (label, dtype)
    # the classic method reproduces its end normals, so a 1-pixel span (t = 0, 1) is exact
    linear32 = data["max_angle_error_deg"]["linear"]["float32"]
    assert max(row[0] for row in linear32) < 1e-3
    for name in ("accuracy_angle.png", "accuracy_span.png", "accuracy_intensity.png"):
        assert_png(tmp_path / name)


def test_drift(tmp_path):
    run_smoke("drift.py", tmp_path)
    data = load(tmp_path, "drift.json")
    assert data["restart"] and data["power_law_float32"] is not None
    for row in data["restart"]:
        assert math.isfinite(row["float64_error_at_longest_m_deg"])
        # float64 runs the same loop with ~1e-16 rounding: it must not drift visibly
        assert row["float64_error_at_longest_m_deg"] < 1e-6
    assert_png(tmp_path / "drift.png")
