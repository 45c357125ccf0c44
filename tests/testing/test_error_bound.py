"""fitting.testing.assert_error_bound: fails on the printed eq. 9 coefficients against the
paper's 2e-5 (naming the worst point), passes on the re-derived minimax ones, and its
reproduction command prints the same figures."""

import contextlib
import io
import json
import math
import re
import shlex

import jax
import jax.numpy as jnp
import pytest

import fitting
from fitting.testing import assert_error_bound
from jaxnorm._cli import main

FUNCTION = "1/sqrt(2+z)"
DOMAIN = ("sqrt(2)", 2)
PRINTED_EQ9 = [0.681, -0.119, 0.014]
MINIMAX_EQ9 = [0.680850, -0.118922, 0.0142535]  # re-derived minimax, 6 digits: 2.029e-5


def _error(message: str, kind: str) -> float:
    return float(re.search(rf"{kind} error (\S+) exceeds", message).group(1))


@pytest.mark.parametrize("mode", ["sampled", "certified", "exhaustive"])
def test_printed_eq9_fails_the_stated_bound_and_names_the_worst_point(mode):
    with pytest.raises(AssertionError) as info:
        assert_error_bound(FUNCTION, PRINTED_EQ9, DOMAIN, abs=2e-5, mode=mode)
    message = str(info.value)
    assert f"mode {mode!r}" in message
    assert "exceeds the bound 2e-05" in message and "margin -0.00098" in message
    # p(2) = 0.681 - 0.238 + 0.056 = 0.499 against f(2) = 0.5: the worst point is z = 2 (the
    # largest float32 below 2 where the exhaustive check's float32 Horner is worst).
    worst = float(re.search(r"worst point z = (\S+) ", message).group(1))
    assert worst == 2.0 if mode != "exhaustive" else 1.99999 < worst <= 2.0
    assert math.isclose(_error(message, "absolute"), 1e-3, rel_tol=1e-4)
    # the error is |p - f| at the worst point, p evaluated as the mode evaluates it
    f, p = (float(v) for v in re.search(r"\(f = (\S+), p = (\S+) in", message).groups())
    assert abs(p - f) == pytest.approx(_error(message, "absolute"), rel=1e-5)
    assert f"in {'float32 Horner' if mode == 'exhaustive' else 'float64'})" in message
    assert "--format" not in message  # float32 is the command's default
    assert "relative error" not in message  # only the asserted bound is reported
    limit = " --exhaustive-limit 134217728" if mode == "exhaustive" else ""
    assert message.rstrip().endswith(
        "reproduce: jaxnorm bounds --function '1/sqrt(2+z)' --domain='sqrt(2),2.0' "
        "--coeffs=0.681,-0.119,0.014" + limit
    )


@pytest.mark.parametrize("format, fma", [(fitting.Float32(), False), (fitting.Float16(), True)])
def test_the_reproduction_command_prints_the_same_figures(format, fma):
    with pytest.raises(AssertionError) as info:
        assert_error_bound(
            FUNCTION, PRINTED_EQ9, DOMAIN, abs=2e-5, rel=4e-5, format=format, fma=fma
        )
    message = str(info.value)
    command = message.split("reproduce: ", 1)[1].strip()
    assert command.endswith("# see its fused multiply-add figures") == fma
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(shlex.split(command, comments=True)[1:] + ["--json"]) == 0
    figures = json.loads(out.getvalue())
    key = f"{format.label}_{'fma_' if fma else ''}max"
    assert _error(message, "absolute") == pytest.approx(figures[f"{key}_abs_error"], 1e-5)
    assert _error(message, "relative") == pytest.approx(figures[f"{key}_rel_error"], 1e-5)


@pytest.mark.parametrize(
    "function, coefficients, domain, format",
    [
        # A negative domain, written as a user writes it.
        ("sin(z)", [0.0, 0.99, 0.0, -0.16], ("-pi/4", "pi/4"), fitting.Float16()),
        # More float32 values (10.5 million) than the command samples by default (2^23).
        ("1/sqrt(2+z)", [0.7, -0.1, 0.01], (1.0, 2.5), fitting.Float32()),
    ],
)
def test_the_reproduction_command_checks_the_same_values(function, coefficients, domain, format):
    with pytest.raises(AssertionError) as info:
        assert_error_bound(function, coefficients, domain, abs=1e-9, rel=1e-9, format=format)
    message = str(info.value)
    command = message.split("reproduce: ", 1)[1].strip()
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(shlex.split(command)[1:] + ["--json"]) == 0
    figures = json.loads(out.getvalue())
    assert figures["shader"]["horner_method"] == "exhaustive"
    key = f"{format.label}_max"
    assert _error(message, "absolute") == pytest.approx(figures[f"{key}_abs_error"], 1e-5)
    assert _error(message, "relative") == pytest.approx(figures[f"{key}_rel_error"], 1e-5)


def test_minimax_coefficients_pass_and_return_the_figures():
    sampled = assert_error_bound(FUNCTION, MINIMAX_EQ9, DOMAIN, abs=2.1e-5, rel=4.2e-5)
    assert sampled.mode == "certified"  # the default for a formula
    assert sampled.format is None and sampled.count == 8192
    assert sampled.domain == (math.sqrt(2), 2.0)
    # certified upper bound >= found maximum, and tight
    assert sampled.found_abs_error <= sampled.max_abs_error <= sampled.found_abs_error * 1.001
    assert 2.02e-5 < sampled.found_abs_error < 2.04e-5
    assert sampled.abs_margin == pytest.approx(2.1e-5 - sampled.max_abs_error)
    assert sampled.rel_margin > 0
    exhaustive = assert_error_bound(
        FUNCTION, MINIMAX_EQ9, DOMAIN, abs=2.1e-5, format=fitting.Float32()
    )
    assert exhaustive.mode == "exhaustive" and exhaustive.format == "float32"
    assert exhaustive.count == 4913933  # every float32 in [sqrt 2, 2]
    # float32 evaluation adds rounding of a few float32 ulps of 0.5 (6e-8 each)
    assert 0 < exhaustive.max_abs_error - exhaustive.found_abs_error < 1e-6
    assert 2**0.5 <= exhaustive.argmax_abs <= 2


def test_a_bound_that_holds_but_cannot_be_certified_says_so():
    found = assert_error_bound(FUNCTION, MINIMAX_EQ9, DOMAIN, abs=1.0, mode="sampled")
    certified = assert_error_bound(FUNCTION, MINIMAX_EQ9, DOMAIN, abs=1.0, mode="certified")
    assert found.max_abs_error < certified.max_abs_error  # interval overestimate, tiny
    between = 0.5 * (found.max_abs_error + certified.max_abs_error)
    assert_error_bound(FUNCTION, MINIMAX_EQ9, DOMAIN, abs=between, mode="sampled")
    with pytest.raises(AssertionError, match="may hold but cannot be certified"):
        assert_error_bound(FUNCTION, MINIMAX_EQ9, DOMAIN, abs=between, mode="certified")


def test_a_python_callable_is_sampled_and_the_command_asks_for_its_formula():
    def f(z):
        return 1 / jnp.sqrt(2 + z)

    with pytest.raises(AssertionError) as info:
        assert_error_bound(f, PRINTED_EQ9, (math.sqrt(2), 2.0), rel=4e-5)
    message = str(info.value)
    assert "mode 'sampled'" in message and "against f on" in message
    assert "relative error 0.002 exceeds the bound 4e-05" in message
    assert "--function EXPR --domain=1.4142135623730951,2.0" in message
    assert "write its formula in place of EXPR" in message


def test_works_with_x64_off_and_leaves_it_off():
    with jax.enable_x64(False):
        check = assert_error_bound(FUNCTION, PRINTED_EQ9, DOMAIN, abs=1.1e-3, mode="sampled")
        assert not jax.config.jax_enable_x64
    assert check.max_abs_error == pytest.approx(1e-3, rel=1e-9)  # float64, not float32


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(), "needs a bound"),
        (dict(abs=-1.0), "positive finite"),
        (dict(abs=1e-3, mode="random"), "Unknown mode"),
        (dict(abs=1e-3, format="float32"), "floating format object"),
        (dict(abs=1e-3, format=fitting.Fixed(8)), "floating format object"),
        (
            dict(abs=1e-3, format=fitting.Float32(), mode="certified"),
            "apply to modes 'exhaustive' and 'sampled'",
        ),
        (dict(abs=1e-3, fma=True, mode="sampled"), "pass `format` too"),
        (dict(abs=1e-3, domain=(2, 1)), "a < b|b > a|must be"),
        (dict(abs=1e-3, domain="sqrt(2),2"), "must be a pair"),
    ],
)
def test_bad_input_is_a_value_error(kwargs, match):
    domain = kwargs.pop("domain", DOMAIN)
    with pytest.raises(ValueError, match=match):
        assert_error_bound(FUNCTION, PRINTED_EQ9, domain, **kwargs)


def test_certified_needs_a_formula():
    with pytest.raises(ValueError, match="needs fn as a formula"):
        assert_error_bound(
            lambda z: 1 / jnp.sqrt(2 + z), PRINTED_EQ9, DOMAIN, abs=1e-3, mode="certified"
        )


def test_half_precision_formats_are_checked_exhaustively():
    # float16 rounds the coefficients and every step to 11 bits: the minimax coefficients,
    # 2.03e-5 over the reals, are 24x worse in a float16 shader (5.0e-4).
    with pytest.raises(AssertionError) as info:
        assert_error_bound(FUNCTION, MINIMAX_EQ9, DOMAIN, abs=2.1e-5, format=fitting.Float16())
    message = str(info.value)
    assert "every float16 value in [a, b], float16 Horner (600 points)" in message
    assert message.rstrip().endswith("--format float16")
    assert 4.9e-4 < _error(message, "absolute") < 5e-4
    check = assert_error_bound(
        FUNCTION, MINIMAX_EQ9, DOMAIN, abs=5e-3, format=fitting.BFloat16(), fma=True
    )
    assert check.format == "bfloat16" and check.fma and check.count == 75
    assert check.max_abs_error > 10 * check.found_abs_error
