"""Every experiment script runs end to end at tiny size (`--smoke`) and writes sane results.

Each script is a subprocess with this interpreter, as a user runs it (started in the background
right after collection: see `smoke_runs.py`); the test checks the files exist, the
JSON has the expected keys and its numbers are finite where they must be, and the figures are
real PNGs.
"""

import json
import math
import os
import pathlib

import numpy as np
import pytest
from smoke_runs import smoke_result, start_smoke_runs

import jaxnorm.paper

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def smoke():
    # Only smoke tests are left in this process: its cores go to the runs (under xdist the
    # other workers keep theirs busy, and the waiting test runs its own script if unclaimed).
    start_smoke_runs(workers=1 if os.environ.get("PYTEST_XDIST_WORKER") else 2)

    def finished(script: str) -> pathlib.Path:
        proc, out = smoke_result(script)
        assert proc.returncode == 0, (
            f"{script} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
        )
        return out

    return finished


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


def test_speed(smoke):
    tmp_path = smoke("speed.py")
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


def test_speed_claims(smoke, tmp_path):
    from jaxnorm.paper import SPAN_BASELINE, SPEED_ROWS, SpeedFigure, speed_comparisons
    from jaxnorm.paper._speed_claims import speed_claim_rows

    out = smoke("speed_claims.py")
    eras = {cpu.era for cpu in jaxnorm.paper.CPU_TABLES}
    for claim in ("C7", "C8", "C9", "C10"):
        data = load(out, f"speed_{claim.lower()}.json")
        assert data["config"]["smoke"] and data["machine"]["cpu"]
        assert len(data["machine"]["load_average_1min"]) == 2
        figures = {f["key"]: f for f in data["figures"]}
        # every comparison of the registry, written as the contract reads it back
        assert [f["key"] for f in data["figures"]] == [c.key for c in speed_comparisons(claim)]
        for f in data["figures"]:
            assert SpeedFigure.from_dict(f).to_dict() == f
        for f in figures.values():
            for key in ("compute_bound_speedup", "memory_bound_speedup"):
                assert f[key] > 0 and math.isfinite(f[key]), (claim, f["key"], key)
            # paired timing: the median of the per-round ratios lies within their quartiles
            q1, q3 = f["compute_bound_quartiles"]
            assert q1 <= f["compute_bound_speedup"] <= q3, (claim, f["key"])
            assert {v["era"] for v in f["model"].values()} == eras
            assert all(v["speedup"] > 0 for v in f["model"].values())
        assert data["renderer"]["frame_ms"][SPAN_BASELINE] > 0
        # the claim rows read this evidence once it is not marked as a smoke run
        data["config"]["smoke"] = False
        (tmp_path / f"speed_{claim.lower()}.json").write_text(json.dumps(data))
    rows = {r["id"]: r for r in speed_claim_rows(tmp_path)}
    assert set(rows) == {r.id for r in SPEED_ROWS} | {"C10"}
    for row in rows.values():
        assert row["verdict"] in ("holds", "fails"), row
        assert data["machine"]["cpu"] in row["measured"]["summary"]
    assert "| C10: quadratic[eq9] |" in (out / "speed_claims.md").read_text()
    sweep = load(out, "speed_sweep.json")
    readings = {(r["method"], r["reading"]) for r in sweep["kernels"]}
    assert {
        (SPAN_BASELINE, "compute"),
        (SPAN_BASELINE, "memory"),
        ("spherical_recurrence", "compute"),
    } <= readings
    assert all(r["median_ms"] > 0 for r in sweep["kernels"])
    assert {r["era"] for r in sweep["model"]} == eras
    assert_png(out / "speed_sweep.png")


def test_accuracy(smoke):
    tmp_path = smoke("accuracy.py")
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


def test_drift(smoke):
    tmp_path = smoke("drift.py")
    data = load(tmp_path, "drift.json")
    assert data["restart"] and data["power_law_float32"] is not None
    for row in data["restart"]:
        assert math.isfinite(row["float64_error_at_longest_m_deg"])
        # float64 runs the same loop with ~1e-16 rounding: it must not drift visibly
        assert row["float64_error_at_longest_m_deg"] < 1e-6
    assert_png(tmp_path / "drift.png")


def test_spans(smoke):
    tmp_path = smoke("spans.py")
    data = load(tmp_path, "spans.json")
    (average,) = data["average_triangle"]
    assert average["spans"] > 0 and average["fragments"] >= average["spans"]
    assert 1 <= average["pixel_weighted_mean_span_length"] <= 48  # the smoke image is 48 px
    assert 0 <= average["pixel_weighted_mean_psi_degrees"] < 90
    assert_png(tmp_path / "spans.png")


def test_pictures(smoke):
    tmp_path = smoke("pictures.py")
    data = load(tmp_path, "pictures.json")
    rows = {r["method"]: r for r in data["methods"]}
    assert rows["linear"]["max_abs_intensity_diff"] == 0
    reasons = data.get("null_reasons", {})
    for i, row in enumerate(data["methods"]):
        assert row["finite"] and row["coverage_equal"]
        # an identical image has an infinite PSNR: null, explained (strict JSON)
        psnr = row["psnr_vs_linear_db"]
        assert psnr > 20 if psnr is not None else (
            reasons[f"methods[{i}].psnr_vs_linear_db"] == "+infinity"
        )
    assert len(data["crease"]) == 4
    assert_png(tmp_path / "pictures_methods.png")
    assert_png(tmp_path / "pictures_crease.png")


def test_inverse_rendering(smoke):
    tmp_path = smoke("inverse_rendering.py")
    data = load(tmp_path, "inverse_rendering.json")
    (run,) = data["runs"]
    losses = [h["loss"] for h in run["history"]]
    assert all(math.isfinite(x) for x in losses)
    assert losses[-1] < losses[0]  # BFGS makes progress even in a few steps
    assert_png(tmp_path / "inverse_rendering.png")


def test_texture_recovery(smoke):
    tmp_path = smoke("texture_recovery.py")
    data = load(tmp_path, "texture_recovery.json")
    assert data["config"]["views"] >= 8
    assert set(data["runs"]) == {"albedo", "normal map"}
    for name, run in data["runs"].items():
        history = run["history"]
        assert [h["step"] for h in history] == list(range(data["config"]["steps"] + 1))
        assert all(math.isfinite(h["loss"]) and h["loss"] >= 0 for h in history)
        assert history[-1]["loss"] < history[0]["loss"], name  # Adam descends from step 0
        assert history[-1]["image_psnr_db"] > history[0]["image_psnr_db"]
        assert 0 < run["seen_texel_fraction"] <= 1
        assert math.isfinite(run["held_out_psnr_db"])
    albedo, normal = data["runs"]["albedo"]["history"], data["runs"]["normal map"]["history"]
    assert albedo[-1]["texture_psnr_db"] > albedo[0]["texture_psnr_db"]
    assert normal[-1]["normal_angle_error_deg"] < normal[0]["normal_angle_error_deg"]
    assert_png(tmp_path / "texture_recovery.png")
    assert_png(tmp_path / "texture_recovery_maps.png")


def test_normal_mapping(smoke):
    tmp_path = smoke("normal_mapping.py")
    data = load(tmp_path, "normal_mapping.json")
    rows = {(r["span method"], r["normalizer"]): r for r in data["rows"]}
    config = data["config"]
    assert len(rows) == len(config["span_methods"]) * len(config["normalizers"]) >= 10
    for row in rows.values():
        assert all(math.isfinite(row[k]) for k in ("mean angle error (deg)", "max length error"))
    exact = rows[("linear", "exact (eq. 2)")]
    # float32 against float64 with the same methods: rounding only
    assert exact["max length error"] < 1e-5 and exact["mean angle error (deg)"] < 1e-2
    # the cheap normalizers leave a length error, which the exact one does not
    assert rows[("linear", "newton (eq. 4)")]["max length error"] > exact["max length error"]
    assert_png(tmp_path / "normal_mapping.png")


def test_image_fit(smoke):
    tmp_path = smoke("image_fit.py")
    data = load(tmp_path, "image_fit.json")
    assert data["fits"] and data["best"]
    for row in data["rows"]:
        assert math.isfinite(row["image_mse_vs_linear"]) and row["image_mse_vs_linear"] >= 0
    printed = [r for r in data["rows"] if r["coefficients_from"] == "printed eq. 9"]
    minimax = [r for r in data["rows"] if r["coefficients_from"].startswith("minimax")]
    # the re-derived minimax coefficients are ~50x more accurate than the printed ones
    assert min(r["function_max_abs_error"] for r in minimax) < printed[0]["function_max_abs_error"]
    assert_png(tmp_path / "image_fit.png")


def test_sensitivity(smoke):
    tmp_path = smoke("sensitivity.py")
    data = load(tmp_path, "sensitivity.json")
    assert data["rows"] and "linear" in data["methods_without_coefficients"]
    for row in data["rows"]:
        assert math.isfinite(row["dL_dc"]) and math.isfinite(row["finite_difference"])
        # reverse mode through the renderer agrees with a central difference (float32
        # renders, step 1e-4: a loose 25 % + 1e-3 tolerance)
        assert abs(row["dL_dc"] - row["finite_difference"]) <= 0.25 * abs(row["dL_dc"]) + 1e-3
    assert_png(tmp_path / "sensitivity.png")


def test_shape_pose(smoke):
    tmp_path = smoke("shape_pose.py")
    data = load(tmp_path, "shape_pose.json")
    assert data["pose"] and data["shape"]
    for run in data["pose"] + data["shape"]:
        losses = [h["loss"] for h in run["history"]]
        assert len(losses) == data["config"]["pose_steps" if "errors" in run else "shape_steps"] + 1
        assert all(math.isfinite(x) and x >= 0 for x in losses)
        assert losses[-1] < losses[0], (run["antialias"], losses)  # Adam descends from step 0
    for run in data["pose"]:
        assert set(run["errors"]) == {"translation_error", "rotation_error_deg", "scale_error"}
        # the start is the true pose moved by the configured offsets
        assert abs(run["start_errors"]["rotation_error_deg"] - 18.0) < 0.5
        assert run["true"]["scale"] == 0.9
    for run in data["shape"]:
        assert run["true_semi_axes"] == [1.25, 0.8, 0.95]
        assert all(abs(a - 1) < 1e-3 for a in run["start_semi_axes"])  # the unit sphere
        assert 0 < run["chamfer"] < run["start_chamfer"] * 1.5
        assert run["vertex_chamfer"] > 0
    for run in data["spot"]:
        assert run["true_scale"] == [1.2, 0.85, 1.1]
        assert len(run["history"]) == data["config"]["spot_steps"] + 1
        assert all(math.isfinite(h["loss"]) for h in run["history"])
        assert 0 < run["chamfer"] < 1.5 * run["start_chamfer"]
    assert_png(tmp_path / "shape_pose_convergence.png")
    assert_png(tmp_path / "shape_pose_images.png")


def test_silhouette_gradients(smoke):
    tmp_path = smoke("silhouette_gradients.py")
    data = load(tmp_path, "silhouette_gradients.json")
    rules = {row["rule"] for row in data["rows"]}
    assert len(rules) == 2
    for row in data["rows"]:
        assert math.isfinite(row["ratio"]) and row["truth"] != 0
        assert math.isfinite(row["secant_ratio"])
    assert_png(tmp_path / "silhouette_gradients.png")


def test_subpixel_coverage(smoke):
    tmp_path = smoke("subpixel_coverage.py")
    (row,) = load(tmp_path, "subpixel_coverage.json")["rows"]
    assert math.isfinite(row["x"]) and math.isfinite(row["y"])
    assert math.isfinite(row["x, mean"])
    maps = np.load(tmp_path / "subpixel_coverage_maps.npz")
    assert maps["truth"].shape == maps["gradient"].shape == (32, 32)
    assert np.abs(maps["truth"]).sum() > 0 and np.abs(maps["gradient"]).sum() > 0
    assert_png(tmp_path / "subpixel_coverage.png")


def test_bench_antialias(smoke):
    tmp_path = smoke("bench_antialias.py")
    (row,) = load(tmp_path, "bench_antialias.json")["rows"]
    assert row["crossings"] > 0
    for key in ("none_ms", "walk_ms", "centre_ms"):
        assert math.isfinite(row[key]) and row[key] > 0
    assert math.isfinite(row["walk_overhead"])
    assert (tmp_path / "bench_antialias.md").stat().st_size > 100


def test_bench_native(smoke):
    if not jaxnorm.renderer.native_status()[0]:
        pytest.skip(f"native rasterizer unavailable: {jaxnorm.renderer.native_status()[1]}")
    tmp_path = smoke("bench_native.py")
    (row,) = load(tmp_path, "bench_native_smoke.json")["results"]
    assert row["equal"]  # both rasterizers: the same triangle ids at every pixel
    assert row["image_max_difference"] < 1e-5  # and the same images (to rounding)
    assert all(math.isfinite(v) and v > 0 for v in row["median_ms"].values())
    assert len(row["median_ms"]) == 4
    assert (tmp_path / "bench_native_smoke.md").stat().st_size > 100


def test_bench_render(smoke):
    tmp_path = smoke("bench_render.py")
    data = load(tmp_path, "bench_render_smoke.json")
    assert data["machine"]["cores"] >= 1 and data["versions"]["jaxnorm"]
    (row,) = data["scenes"]
    for key in ("jaxnorm_forward_ms", "jaxnorm_gradient_ms"):
        assert math.isfinite(row[key]) and row[key] > 0
    stages = [k for k in row if k.startswith("stage_")]
    assert stages == [] or len(stages) == 4
    # each peer is either measured or skipped with its reason
    for name, key in (("Mitsuba 3", "mitsuba_forward_ms"), ("OpenGL", "opengl_forward_ms")):
        if key in row:
            assert row[key] > 0
        else:
            assert data["notes"][name].startswith("skipped: ")
    if "opengl_forward_ms" in row:
        # the same scene: OpenGL interpolates normals across the triangle where jaxnorm
        # normalizes the span ends first, which differs visibly only on this coarse mesh
        assert row["opengl_max_abs_diff"] < 0.02
    if "mitsuba_forward_ms" in row:
        assert row["mitsuba_coverage_iou"] > 0.9
    assert data["targets"] and all("met" in c for c in data["targets"])
    assert (tmp_path / "bench_render_smoke.md").stat().st_size > 500
