"""Shader-ready evaluation forms (`fitting.Horner`, `fitting.Estrin`, `fitting.shader_code`):
the code as emitted computes what is measured.

The truths: the emitted C code itself, compiled by the system compiler (`-ffp-contract=off`,
so that only the written `fmaf` calls fuse) and run on the same float32 points, must agree
bit for bit with `evaluate_in_format`; a hand-written numpy float32 evaluation of the z^2
form; closed-form operation counts; every float16 value of the interval enumerated by numpy
for the error."""

import shutil
import subprocess

import numpy as np
import pytest

import fitting
from fitting.testing import assert_error_bound

SIN7 = [0.0, 1.0, 0.0, -1 / 6, 0.0, 1 / 120, 0.0, -1 / 5040]


@pytest.mark.parametrize(
    "scheme, fma, counts",
    [
        # Horner over every power: 7 multiplications, an add per nonzero coefficient below
        # the top.
        (fitting.Horner(square=False), False, (7, 3, 0)),
        # In w = z^2: w, three steps in w, the final z: 5 multiplications.
        (fitting.Horner(), False, (5, 3, 0)),
        (fitting.Horner(), True, (2, 0, 3)),
        # Estrin in w: (c5 + c7 w) w^2 + (c1 + c3 w), times z.
        (fitting.Estrin(), False, (6, 3, 0)),
        (fitting.Estrin(), True, (3, 0, 3)),
    ],
)
def test_operation_counts(scheme, fma, counts):
    code = fitting.shader_code(SIN7, fitting.Float32(), scheme=scheme, fma=fma)
    assert (code.multiplies, code.adds, code.fmas) == counts
    assert code.operations == sum(counts)


def test_estrin_is_shallower_at_high_degree():
    c = np.zeros(14)
    c[1::2] = 1.0 / np.arange(1, 14, 2)  # atan-like odd degree 13
    horner = fitting.shader_code(c, fitting.Float32(), fma=True)
    estrin = fitting.shader_code(c, fitting.Float32(), scheme=fitting.Estrin(), fma=True)
    full = fitting.shader_code(c, fitting.Float32(), scheme=fitting.Horner(square=False))
    assert horner.operations < full.operations and horner.depth < full.depth
    assert estrin.depth < horner.depth


def test_square_form_matches_a_hand_written_float32_evaluation():
    x = np.linspace(0, np.pi / 2, 4097).astype(np.float32)
    c = [np.float32(v) for v in SIN7]
    w = x * x
    hand = x * (((c[7] * w + c[5]) * w + c[3]) * w + c[1])
    program = fitting.Horner().program(SIN7)
    got = fitting.evaluate_in_format(program, fitting.Float32(), x.astype(np.float64))
    np.testing.assert_array_equal(got, hand.astype(np.float64))


def test_square_form_needs_one_parity():
    with pytest.raises(ValueError, match="one parity"):
        fitting.Horner(square=True).program([1.0, 2.0, 3.0])
    # With square=None a polynomial of both parities is plain Horner.
    assert fitting.Horner().program([1.0, 2.0, 3.0]).counts == {"mul": 2, "add": 2, "fma": 0}


_C_MAIN = r"""
#include <math.h>
#include <stdio.h>
static float shader(float z) { %s return p; }
int main(void) {
  float z;
  while (fread(&z, sizeof z, 1, stdin) == 1) {
    float p = shader(z);
    fwrite(&p, sizeof p, 1, stdout);
  }
  return 0;
}
"""


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs a C compiler")
@pytest.mark.parametrize(
    "scheme", [fitting.Horner(square=False), fitting.Horner(), fitting.Estrin()], ids=str
)
@pytest.mark.parametrize("fma", [False, True])
def test_emitted_c_code_computes_what_is_measured(tmp_path, scheme, fma):
    coefficients = np.asarray(fitting.remez("sin(z)", 0.0, np.pi / 2, 7).coefficients)
    coefficients = np.where(np.arange(8) % 2 == 1, coefficients, 0.0)
    code = fitting.shader_code(coefficients, fitting.Float32(), scheme=scheme, fma=fma)
    source = tmp_path / "shader.c"
    source.write_text(_C_MAIN % code.c)
    binary = tmp_path / "shader"
    subprocess.run(
        [
            "gcc",
            "-O2",
            "-ffp-contract=off",
            "-fno-fast-math",
            str(source),
            "-o",
            str(binary),
            "-lm",
        ],
        check=True,
    )
    x = np.random.default_rng(3).uniform(0, np.pi / 2, 20000).astype(np.float32)
    out = subprocess.run([str(binary)], input=x.tobytes(), capture_output=True, check=True)
    compiled = np.frombuffer(out.stdout, np.float32)
    program = scheme.program(coefficients, fma)
    measured = fitting.evaluate_in_format(program, fitting.Float32(), x.astype(np.float64))
    np.testing.assert_array_equal(compiled.astype(np.float64), measured)


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs a C compiler")
@pytest.mark.parametrize("fma", [False, True])
def test_emitted_rational_c_code_computes_what_is_measured(tmp_path, fma):
    fit = fitting.rational_minimax("exp(z)", -1.0, 1.0, 3, 2)
    code = fit.shader_code(fitting.Float32(), fma=fma)
    assert code.divisions == 1
    source = tmp_path / "shader.c"
    source.write_text(_C_MAIN % code.c)
    binary = tmp_path / "shader"
    subprocess.run(
        [
            "gcc",
            "-O2",
            "-ffp-contract=off",
            "-fno-fast-math",
            str(source),
            "-o",
            str(binary),
            "-lm",
        ],
        check=True,
    )
    x = np.random.default_rng(4).uniform(-1, 1, 20000).astype(np.float32)
    out = subprocess.run([str(binary)], input=x.tobytes(), capture_output=True, check=True)
    compiled = np.frombuffer(out.stdout, np.float32)
    program = fit.quotient(None).program(fit.numerator, fma)
    measured = fitting.evaluate_in_format(program, fitting.Float32(), x.astype(np.float64))
    np.testing.assert_array_equal(compiled.astype(np.float64), measured)


@pytest.mark.parametrize("scheme", [fitting.Horner(), fitting.Estrin()], ids=str)
@pytest.mark.parametrize("fma", [False, True])
def test_format_error_of_a_scheme_is_exhaustive_in_float16(scheme, fma):
    a, b = 0.0, np.pi / 2
    result = fitting.format_error("sin(z)", SIN7, a, b, fitting.Float16(), scheme=scheme, fma=fma)
    assert result.exhaustive
    every = np.arange(0, 2**15, dtype=np.uint16).view(np.float16).astype(np.float64)
    every = every[(every >= a) & (every <= b)]
    p = fitting.evaluate_in_format(scheme.program(SIN7, fma), fitting.Float16(), every)
    assert result.count == every.size
    assert result.max_abs_error == np.max(np.abs(p - np.sin(every)))


def test_assert_error_bound_samples_float32_on_a_shader_interval():
    # [0, pi/2] holds over 1e9 float32 values: sampled per binade, as jaxnorm bounds does.
    c = np.asarray(fitting.remez("sin(z)", 0.0, np.pi / 2, 7).coefficients)
    c = np.where(np.arange(8) % 2 == 1, c, 0.0)
    found = fitting.format_error(
        "sin(z)", c, 0.0, np.pi / 2, fitting.Float32(), scheme=fitting.Horner(), fma=True
    )
    check = assert_error_bound(
        "sin(z)",
        c,
        (0, "pi/2"),
        abs=1.01 * found.max_abs_error,
        format=fitting.Float32(),
        scheme=fitting.Horner(),
        fma=True,
    )
    assert check.mode == "sampled" and check.format == "float32"
    assert check.max_abs_error == found.max_abs_error and check.count > 500000
    with pytest.raises(AssertionError, match="sampled per binade, float32 Horner \\("):
        assert_error_bound(
            "sin(z)", c, (0, "pi/2"), abs=0.5 * found.max_abs_error, format=fitting.Float32()
        )
    with pytest.raises(ValueError, match="pass `format` too"):
        assert_error_bound("sin(z)", c, (0, "pi/2"), abs=1e-3, scheme=fitting.Estrin())
