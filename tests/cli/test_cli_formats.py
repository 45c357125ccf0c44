"""`jaxnorm fit --format ...` and `jaxnorm bounds --format ...`: coefficients in number formats,
printed as C / GLSL source, with every error the shader sees; large float32 ranges and ranges
through 0 answered (issue 9, class 5)."""

import io
import math

import numpy as np
import pytest
from cli_contract import run, strict_json

import fitting

EQ9 = ["--function", "1/sqrt(2+z)", "--domain", "sqrt(2),2"]


def test_fit_float16_json_is_source_ready(capsys):
    code, out, _ = run(capsys, "fit", *EQ9, "--degree", "2", "--format", "float16", "--json")
    assert code == 0
    data = strict_json(out)
    f16 = fitting.Float16()
    for c, (name, literal) in zip(data["coefficients"], data["literals"].items()):
        assert f16.contains(c) and float.fromhex(literal["hex"]) == c
        assert literal["c"].endswith("f16") and literal["glsl"].endswith("hf")
        assert f16.round(float(literal["glsl"][:-2])) == c
    best, naive = data["errors"]["best"], data["errors"]["naive"]
    assert best["reals_found_abs"] <= naive["reals_found_abs"]
    assert best["reals_found_abs"] <= best["reals_certified_abs"]
    # float16 is always checked exhaustively: 600 values in [sqrt 2, 2].
    assert best["horner_method"] == "exhaustive" and best["horner_checked"] == 600
    # The evaluation in float16 is independent of the search: recompute it.
    z = f16.values(math.sqrt(2), 2.0)
    p = fitting.horner_in_format(data["coefficients"], z, f16)
    assert best["horner_abs"] == pytest.approx(np.max(np.abs(p - 1 / np.sqrt(2 + z))), rel=1e-12)
    assert best["horner_abs"] <= best["horner_certified_abs"]
    assert data["objective"]["lower_bound"] <= data["objective"]["best"]
    assert data["source"]["glsl"].startswith("float16_t p = ")


def test_fit_odd_monomials_with_a_fixed_coefficient(capsys):
    code, out, _ = run(
        capsys,
        "fit",
        "--function",
        "sin(z)",
        "--domain=-1,1",
        "--degree",
        "5",
        "--monomials",
        "odd",
        "--fix",
        "c1=1",
        "--format",
        "bfloat16",
        "--json",
    )
    assert code == 0
    data = strict_json(out)
    c = data["coefficients"]
    assert c[1] == 1.0 and c[0] == c[2] == c[4] == 0.0 and len(c) == 6
    assert data["monomials"] == [1, 3, 5] and data["fixed"] == {"c1": 1.0}
    assert all(fitting.BFloat16().contains(v) for v in c)


def test_fit_chebyshev_basis_reports_clenshaw_in_the_format(capsys):
    code, out, _ = run(
        capsys,
        "fit",
        "--function",
        "exp(z)",
        "--domain",
        "0,1",
        "--degree",
        "3",
        "--format",
        "float16",
        "--basis",
        "chebyshev",
        "--json",
    )
    assert code == 0
    data = strict_json(out)
    best = data["errors"]["best"]
    assert data["basis"] == "chebyshev" and best["evaluation"] == "Clenshaw"
    assert best["horner_method"] == "exhaustive" and best["horner_checked"] == 15361
    q = np.asarray(data["coefficients"])
    z = np.linspace(0, 1, 10001)
    dense = np.max(np.abs(np.exp(z) - np.polynomial.chebyshev.chebval(2 * z - 1, q)))
    assert best["reals_found_abs"] == pytest.approx(dense, rel=1e-4)


def test_fit_weight_function_and_float16_always_exhaustive(capsys):
    code, out, _ = run(
        capsys,
        "fit",
        "--function",
        "sqrt(z)",
        "--domain",
        "0.25,1",
        "--degree",
        "2",
        "--format",
        "float16",
        "--weight",
        "1/sqrt(z)",
        "--exhaustive-limit",
        "10",
        "--json",
    )
    assert code == 0
    data = strict_json(out)
    assert data["weight"] == "weighted by 1/sqrt(z)"
    # The weighted error is what was minimised: |f - p| / sqrt(z) = relative error of sqrt.
    objective = data["objective"]
    assert objective["lower_bound"] <= objective["best"] <= objective["naive"]
    assert objective["best"] == pytest.approx(data["errors"]["best"]["reals_found_rel"], rel=1e-6)
    # float16 has fewer than 2^16 values: always checked exhaustively, whatever the limit.
    assert data["errors"]["best"]["horner_method"] == "exhaustive"
    code, _, err = run(capsys, "fit", *EQ9, "--degree", "2", "--weight", "1/z")
    assert code == 2 and "add --format" in err


def test_fit_table_prints_every_error(capsys):
    code, out, _ = run(
        capsys,
        "fit",
        "--function",
        "exp(z)",
        "--domain",
        "0,1",
        "--degree",
        "2",
        "--format",
        "fixed:8",
    )
    assert code == 0
    for text in (
        "naive",
        "float64 minimax",
        "reals (certified)",
        "float32 Horner + FMA",
        "C:",
        "GLSL:",
        "* 2^-8" if False else "c2",
    ):
        assert text in out


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--degree", "2", "--format", "float8"], "unknown format"),
        (["--degree", "2", "--format", "float16", "--fix", "c0=0.1"], "not a value of float16"),
        (["--degree", "2", "--monomials", "odd"], "add --format"),
        (["--degree", "2", "--format", "float16,float32"], "one per coefficient"),
        (["--format", "float16", "--monomials", "odd"], "needs --degree"),
        (["--degree", "2", "--format", "float16", "--fix", "x=1"], "cK=VALUE"),
        (["--degree", "2", "--format", "float16", "--monomials", "1,x"], "--monomials"),
    ],
)
def test_fit_format_errors(capsys, extra, message):
    code, _, err = run(capsys, "fit", *EQ9, *extra)
    assert code == 2 and message in err and "Traceback" not in err


def test_bounds_format_reports_rounding_and_is_exhaustive(capsys):
    code, out, _ = run(
        capsys, "bounds", *EQ9, "--coeffs", "0.681,-0.119,0.014", "--format", "float16", "--json"
    )
    assert code == 0
    data = strict_json(out)
    assert data["not_representable"] == ["c0", "c1", "c2"]
    # 0.681, -0.119 and 0.014 are how float16 writes the values they round to.
    assert data["format_literals"] == ["c0", "c1", "c2"]
    f16 = fitting.Float16()
    assert data["stored_coefficients"] == [float(f16.round(c)) for c in (0.681, -0.119, 0.014)]
    assert data["float16_method"] == "exhaustive" and data["float16_count"] == 600


def test_bounds_over_all_of_float32_zero_to_one(capsys):
    # Issue 9 class 5: 1.07e9 float32 values, refused before; now sampled per binade and said so,
    # beside a certified bound for the float32 evaluation.
    code, out, _ = run(
        capsys,
        "bounds",
        "--function",
        "exp(z)",
        "--domain",
        "0,1",
        "--coeffs",
        "1,1,0.5",
        "--samples-per-binade",
        "64",
        "--json",
    )
    assert code == 0
    data = strict_json(out)
    shader = data["shader"]
    assert (
        shader["horner_method"] == "sampled"
        and "64 evenly spaced per binade" in (shader["horner_note"])
    )
    assert shader["horner_values_in_domain"] == 1065353217
    # The maximum is at z = 1 (e - 2.5), which the sampling includes; the certified bound holds.
    assert data["float32_max_abs_error"] == pytest.approx(math.e - 2.5, rel=1e-6)
    assert data["float32_max_abs_error"] <= shader["horner_certified_abs"]


def test_bounds_through_zero_and_exhaustive_on_request(capsys):
    code, out, _ = run(
        capsys,
        "bounds",
        "--function",
        "sin(z)",
        "--domain=-1,1",
        "--coeffs",
        "0,1,0,-0.1666",
        "--samples-per-binade",
        "32",
        "--json",
    )
    assert code == 0 and strict_json(out)["float32_method"] == "sampled"
    a, b = 0.5, 0.5 + 2**-12  # 2049 float32 values: exhaustive, against numpy float32 Horner
    code, out, _ = run(
        capsys,
        "bounds",
        "--function",
        "sin(z)",
        f"--domain={a},{b}",
        "--coeffs",
        "0,1,0,-0.1666",
        "--json",
    )
    data = strict_json(out)
    z = fitting.Float32().values(a, b).astype(np.float32)
    p = np.float32(0)
    for c in np.float32([0, 1, 0, -0.1666])[::-1]:
        p = p * z + c
    assert data["float32_method"] == "exhaustive" and data["float32_count"] == z.size
    assert data["float32_max_abs_error"] == np.max(
        np.abs(p.astype(np.float64) - np.sin(z.astype(np.float64)))
    )


def test_headline_is_the_error_in_the_shader_format_with_the_best_degree(capsys):
    argv = ["fit", "--function", "1/sqrt(z)", "--domain", "1,4", "--degree", "6", "--relative"]
    code, out, _ = run(capsys, *argv, "--format", "float16", "--json")
    assert code == 0
    data = strict_json(out)
    head = data["headline"]
    best = data["errors"]["best"]
    assert head["format"] == "float16" and head["kind"] == "rel"
    assert head["error"] == max(best["horner_rel"], best["horner_fma_rel"])
    assert head["far_above_reals"] and head["error"] > 4 * data["objective"]["best"]
    # The degree named does best in float16 among the degrees tried, each refitted.
    rows = dict((d, e) for d, e in head["by_degree"])
    assert head["best_degree"] < 6 and head["best_degree_error"] == min(rows.values())
    refit = fitting.fpminimax(
        fitting.Expr("1/sqrt(z)"),
        1.0,
        4.0,
        head["best_degree"],
        fitting.Float16(),
        weight="relative",
    )
    check = fitting.format_error(
        fitting.Expr("1/sqrt(z)"), refit.coefficients, 1.0, 4.0, fitting.Float16()
    )
    assert check.max_rel_error <= head["best_degree_error"]
    code, out, _ = run(capsys, *argv, "--format", "float16")
    lines = out.splitlines()
    # Right under the coefficients (title, column names, c0 .. c6).
    assert "as the shader computes it (float16 Horner" in lines[2 + 7]
    assert f"warning: degree {head['best_degree']} does best in float16" in out


def test_bounds_knows_the_format_literals_that_fit_prints(capsys):
    code, out, _ = run(capsys, "fit", *EQ9, "--degree", "2", "--format", "float32", "--json")
    literals = [v["glsl"] for v in strict_json(out)["literals"].values()]
    coeffs = ",".join(literals)
    code, out, _ = run(capsys, "bounds", *EQ9, f"--coeffs={coeffs}", "--json")
    data = strict_json(out)
    assert data["format_literals"] == data["not_representable"]  # all literals, none rounded
    code, out, _ = run(capsys, "bounds", *EQ9, f"--coeffs={coeffs}")
    assert "not values of the format" not in out and "decimal literals of values" in out
    code, out, _ = run(capsys, "bounds", *EQ9, "--coeffs=0.68085000001,-0.119,0.014")
    assert "c0: not values of the format" in out


def test_degree_search_in_the_shader_format(capsys):
    argv = ["fit", "--function", "exp(z)", "--domain", "0,1", "--degree", "8"]
    code, out, err = run(capsys, *argv, "--format", "float16", "--max-error", "4e-3", "--json")
    assert code == 0, err
    data = strict_json(out)
    search = data["degree_search"]
    # float16 Horner on [0, 1]: 0.010 at degree 2, 0.0021 at degree 3.
    assert [row["degree"] for row in search] == [0, 1, 2, 3]
    assert data["headline"]["error"] <= 4e-3 and search[-1]["error"] == data["headline"]["error"]
    assert all(row["error"] > 4e-3 for row in search[:-1])
    assert "degree search for max error 0.004 (error in the format)" in err
    code, _, err = run(capsys, *argv, "--format", "float16", "--max-error", "1e-7")
    assert code == 2 and "no degree up to 8 meets --max-error 1e-07" in err
    assert "format's rounding limits" in err


def test_degree_table_draws_a_progress_bar_on_a_terminal(monkeypatch):
    from jaxnorm._cli.formats import DegreeTable

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    screen = Terminal()
    monkeypatch.setattr("sys.stderr", screen)
    table = DegreeTable(1e-6, "max absolute error")
    table.row(0, 0.5, "lower bound", 0.25)
    table.row(1, 1e-7, "fit", 0.5)
    table.close()
    text = screen.getvalue()
    assert "[" + "#" * 8 + "." * 22 + "] degree 0" in text  # a quarter of 30 columns
    assert "\r\033[K" in text and text.endswith("\r\033[K")  # erased when done
    rows = [line.split("\r\033[K")[-1] for line in text.split("\n") if "fit" in line]
    assert "       1         1e-07  fit  meets" in rows


def test_fit_emits_the_z_squared_form_and_compares_forms(capsys):
    code, out, _ = run(
        capsys,
        "fit",
        "--function",
        "sin(z)",
        "--domain",
        "0,pi/2",
        "--degree",
        "7",
        "--monomials",
        "odd",
        "--format",
        "float16",
        "--forms",
        "--json",
    )
    assert code == 0
    data = strict_json(out)
    source = data["source"]
    assert source["glsl"].startswith("float16_t w = z * z; float16_t p = z * (")
    assert source["operations"] == {"multiplies": 5, "adds": 3, "fmas": 0, "depth": 8}
    assert "fma(" in source["glsl_fma"] and source["operations_fma"]["fmas"] == 3
    best = data["errors"]["best"]
    assert best["evaluation"] == "Horner in z^2" and best["horner_method"] == "exhaustive"
    # The figures are of the emitted form: recompute them on every float16 of the interval.
    f16 = fitting.Float16()
    z = f16.values(0.0, math.pi / 2)
    program = fitting.Horner().program(data["coefficients"])
    
    p = fitting.evaluate_in_format(program, f16, z)
    assert best["horner_abs"] == np.max(np.abs(p - np.sin(z)))
    forms = {(r["scheme"], r["fma"]): r for r in data["forms"]}
    assert len(forms) == 6
    assert forms[("horner", False)]["error"] == best["horner_abs"]
    assert forms[("horner", True)]["error"] == best["horner_fma_abs"]
    assert forms[("horner-powers", False)]["multiplies"] == 7
    assert forms[("estrin", True)]["depth"] < forms[("horner", True)]["depth"]
