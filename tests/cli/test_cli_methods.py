"""Method names exist only on the command line: every label and NAME:OPTION form parses to
the method object it names, and bad names are one-line errors."""

import equinox as eqx
import pytest
from cli_contract import error

import jaxnorm
import jaxnorm.paper
from jaxnorm._cli.methods import parse_interpolator

EXTRA = (
    jaxnorm.SphericalRecurrence(256),
    jaxnorm.Dichotomy(jaxnorm.EQ9, depth=4, renormalize=True),
    jaxnorm.Dichotomy(renormalize=True),
)


@pytest.mark.parametrize("method", jaxnorm.paper.INTERPOLATORS + EXTRA, ids=lambda m: m.label)
def test_labels_round_trip(method):
    parsed = parse_interpolator(method.label)
    assert type(parsed) is type(method) and parsed.label == method.label
    assert eqx.tree_equal(parsed, method)  # the same options and factor coefficients


def test_name_option_forms():
    assert parse_interpolator("dichotomy:eq9").factor is jaxnorm.EQ9
    assert parse_interpolator("quadratic:exact").label == "quadratic"
    custom = parse_interpolator("quadratic:0.681/-0.119/0.014")
    assert custom.factor.domain == jaxnorm.Z_DOMAIN and custom.factor.degree == 2
    assert parse_interpolator("spherical_recurrence:64").m == 64


@pytest.mark.parametrize(
    "spec,message",
    [
        ("nope", "unknown method"),
        ("slerp:3", "takes no :OPTION"),
        ("dichotomy:", "give an option"),
        ("dichotomy:eq10", "unknown factor"),
        ("spherical_recurrence:x", "positive integer"),
        ("linear[x]", "unknown option"),
        ("dichotomy[depth=x]", "integer"),
    ],
)
def test_bad_names(spec, message):
    with pytest.raises(ValueError, match=message):
        parse_interpolator(spec)


def test_render_reports_a_bad_method_without_traceback(capsys):
    line = error(capsys, "render", "--builtin", "icosphere:0", "--width", "8", "--height", "8",
                 "--method", "dichotomy:eq10")
    assert "unknown factor" in line
