"""How the tests run the command line, and its contracts, in one place for every test of
`jaxnorm <command>`:

- **errors**: bad input is one line `jaxnorm <command>: error: ...` on stderr, exit status 2,
  no traceback, nothing on stdout, and nothing written before the check (`error`,
  `assert_one_line_error`);
- **JSON**: every `--json` output is strict JSON (`strict_json`), non-finite numbers `null` with
  their reasons under `"null_reasons"` (`fitting.to_json`).
"""

import json
import os

from jaxnorm._cli import main


def run(capsys, *argv: str) -> tuple[int, str, str]:
    """`jaxnorm argv...` in this process: `(exit status, stdout, stderr)`."""
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def assert_one_line_error(code, err: str, command: str | None, *fragments: str) -> str:
    """The error contract on an exit status and stderr; returns the error line. `command` is
    the subcommand (`"fit"`), or None for errors of `jaxnorm` itself."""
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    prefix = f"jaxnorm {command}: error: " if command else "jaxnorm: error: "
    assert lines[0].startswith(prefix), lines[0]
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    return lines[0]


def error(capsys, command: str, *argv: str, output: str | None = None) -> str:
    """Run `jaxnorm command argv...`, assert it failed by the error contract, printed nothing
    on stdout and (when given) did not write `output`; return the error line."""
    code, out, err = run(capsys, command, *argv)
    line = assert_one_line_error(code, err, command)
    assert out == "", out
    if output is not None:
        assert not os.path.exists(output), f"{output} was written before the check"
    return line


def strict_json(text: str):
    """`text` parsed as strict JSON (no `Infinity` / `NaN`)."""

    def reject(name):
        raise AssertionError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=reject)
