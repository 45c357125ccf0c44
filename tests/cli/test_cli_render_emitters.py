"""`jaxnorm render` compiles a single image's programs with XLA's classic loop emitters where
this XLA has them (`jaxnorm._xla_cpu.classic_emitters`): the flag is added to `XLA_FLAGS` for
the command only, never where the caller chose the emitters or where XLA would abort on it."""

import os
import subprocess
import sys

import pytest

from jaxnorm import _xla_cpu

FLAG = _xla_cpu.CLASSIC_EMITTERS_FLAG


@pytest.mark.parametrize("previous", [None, "--xla_cpu_enable_fast_math=false"])
def test_the_flag_is_added_for_the_block_and_put_back(monkeypatch, previous):
    monkeypatch.setattr(_xla_cpu, "has_classic_emitters", lambda: True)
    if previous is None:
        monkeypatch.delenv("XLA_FLAGS", raising=False)
    else:
        monkeypatch.setenv("XLA_FLAGS", previous)
    with _xla_cpu.classic_emitters():
        inside = os.environ["XLA_FLAGS"].split()
    assert inside == ([] if previous is None else [previous]) + [FLAG]
    assert os.environ.get("XLA_FLAGS") == previous


def test_a_chosen_emitter_or_an_xla_without_them_is_left_alone(monkeypatch):
    monkeypatch.setattr(_xla_cpu, "has_classic_emitters", lambda: True)
    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_use_fusion_emitters=true")
    with _xla_cpu.classic_emitters():
        assert os.environ["XLA_FLAGS"] == "--xla_cpu_use_fusion_emitters=true"
    monkeypatch.setattr(_xla_cpu, "has_classic_emitters", lambda: False)
    monkeypatch.delenv("XLA_FLAGS")
    with _xla_cpu.classic_emitters():
        assert "XLA_FLAGS" not in os.environ


# The command in a fresh process without XLA_FLAGS: this XLA's backend is made inside the
# block, so an unknown flag would abort it; the flag is in effect while it runs (jaxlib 0.10).
SCRIPT = """
import os, sys
from jaxnorm._cli import main, render
seen = []
run = render._run
render._run = lambda args: (seen.append(os.environ.get("XLA_FLAGS")), run(args))[1]
code = main(["render", "--builtin", "icosphere:1", "--width", "16", "--height", "16",
             "-o", sys.argv[1]])
print("RESULT", code, seen[0], os.environ.get("XLA_FLAGS"))
"""


def test_the_command_renders_with_the_emitters_this_xla_has(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    done = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path / "out.png")], env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    result = done.stdout.split("RESULT")[-1].split()
    expected = FLAG if _xla_cpu.has_classic_emitters() else "None"
    assert result == ["0", expected, "None"], done.stdout
    assert (tmp_path / "out.png").stat().st_size > 0
