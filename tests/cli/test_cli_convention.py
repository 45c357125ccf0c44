"""The one error convention of the command line: `jaxnorm <command>: error: ...` on one line of
stderr, exit status 2, no traceback; internal errors exit 1 and say they are bugs."""

import json

import pytest
from cli_contract import assert_one_line_error, run

import fitting
from jaxnorm._cli import main


@pytest.mark.parametrize(
    "argv, command, fragment",
    [
        (["fit", "--function", "z", "--domain", "0,1", "--degree", "two"], "fit", "--degree"),
        (["fit", "--domain", "0,1", "--degree", "2"], "fit", "--function"),
        (["bounds", "--function", "z", "--domain", "0,1"], "bounds", "--coeffs"),
        (["render", "--width", "wide"], "render", "--width"),
        (["nosuchcommand"], None, "invalid choice"),
        (
            ["fit", "--function", "z", "--domain", "0,1", "--degree", "1", "--bogus"],
            None,
            "--bogus",
        ),
    ],
)
def test_usage_errors_are_one_line(capsys, argv, command, fragment):
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    err = capsys.readouterr().err
    assert_one_line_error(exit_info.value.code, err, command, fragment)
    assert "--help" in err


def test_value_and_os_errors_are_one_line(capsys, monkeypatch):
    def broken(*args, **kwargs):
        raise ValueError("first line\nsecond line")

    monkeypatch.setattr(fitting, "remez", broken)
    code, _, err = run(capsys, "fit", "--function", "z", "--domain", "0,1", "--degree", "1")
    assert_one_line_error(code, err, "fit", "first line second line")

    def unreadable(*args, **kwargs):
        raise PermissionError(13, "Permission denied", "/no/such/place.png")

    monkeypatch.setattr(fitting, "remez", unreadable)
    code, _, err = run(capsys, "fit", "--function", "z", "--domain", "0,1", "--degree", "1")
    assert_one_line_error(code, err, "fit", "/no/such/place.png", "Permission denied")


def test_internal_errors_say_bug_and_exit_1(capsys, monkeypatch):
    def bug(*args, **kwargs):
        raise KeyError("oops")

    monkeypatch.setattr(fitting, "remez", bug)
    monkeypatch.delenv("JAXNORM_TRACEBACK", raising=False)
    code, _, err = run(capsys, "fit", "--function", "z", "--domain", "0,1", "--degree", "1")
    assert code == 1 and len(err.strip().splitlines()) == 1
    assert "internal error (KeyError" in err and "bug" in err and "Traceback" not in err
    monkeypatch.setenv("JAXNORM_TRACEBACK", "1")
    with pytest.raises(KeyError):
        main(["fit", "--function", "z", "--domain", "0,1", "--degree", "1"])


def test_strict_json_writes_null_with_reasons():
    text = fitting.to_json(
        {"a": float("inf"), "b": [1.0, float("nan")], "c": {"d": -float("inf")}, "e": 2},
        {"a": "infinite: f vanishes"},
    )
    data = json.loads(text, parse_constant=lambda name: pytest.fail(f"non-strict {name}"))
    assert data["a"] is None and data["b"] == [1.0, None] and data["c"]["d"] is None
    assert data["e"] == 2
    assert data["null_reasons"] == {
        "a": "infinite: f vanishes",
        "b[1]": "undefined (NaN)",
        "c.d": "-infinity",
    }
    assert "null_reasons" not in json.loads(fitting.to_json({"a": 1.0}))


def test_the_one_encoder_converts_arrays_rounds_on_request_and_keeps_its_key():
    import jax.numpy as jnp
    import numpy as np

    data = {"x": jnp.array([1.0, jnp.inf]), "n": np.int64(3), "t": (np.float32(0.5),)}
    assert json.loads(fitting.to_json(data)) == {
        "x": [1.0, None], "n": 3, "t": [0.5], "null_reasons": {"x[1]": "+infinity"}
    }
    assert json.loads(fitting.to_json({"p": 3.14159265}, significant=3)) == {"p": 3.14}
    with pytest.raises(ValueError, match="null_reasons"):
        fitting.to_json({"null_reasons": {}})
