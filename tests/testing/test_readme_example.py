"""The README's "Verify your own approximation with pytest" example, run as a newcomer runs
it: it passes as printed, and with the paper's eq. 9 it fails with the messages the README
shows."""

import pathlib
import re

README = pathlib.Path(__file__).resolve().parents[2] / "README.md"


def _section() -> str:
    text = README.read_text()
    start = text.index("## Verify your own approximation with pytest")
    return text[start : text.index("\n## ", start + 1)]


def _blocks(section: str) -> list[str]:
    return re.findall(r"```(?:python)?\n(.*?)```", section, flags=re.S)


def test_the_readme_example_passes_and_fails_as_described(pytester):
    example, failure = _blocks(_section())[:2]
    assert len(example.strip().splitlines()) == 10  # the ten-line file to copy
    printed = example.replace("[0.680850, -0.118922, 0.0142535]", "[0.681, -0.119, 0.014]")
    assert printed != example
    # Both files in one fresh session, as a newcomer runs pytest (x64 off; a subprocess also
    # keeps the modules it imports, such as compiled extensions, out of this process, where
    # pytester would unload them after an in-process run).
    pytester.makepyfile(test_my_approximation=example, test_printed_eq9=printed)
    result = pytester.runpytest_subprocess(
        "-p", "no:cacheprovider", "-v", "-k", "not (test_printed_eq9 and vertex)"
    )
    # as printed: all seven pass; with eq. 9 (vertex tests deselected) the first two fail
    result.assert_outcomes(passed=7, failed=2, deselected=5)
    outcomes = [line for line in result.outlines if line.endswith(("PASSED", "FAILED")) or
                " PASSED " in line or " FAILED " in line]
    passed = [line for line in outcomes if "PASSED" in line]
    failed = [line for line in outcomes if "FAILED" in line]
    assert len(passed) == 7 and all("test_my_approximation.py::" in line for line in passed)
    assert len(failed) == 2 and all("test_printed_eq9.py::" in line for line in failed)
    shown = [line[1:].strip() for line in failure.splitlines() if line.startswith("E ")]
    output = [line[1:].strip() for line in result.outlines if line.startswith("E ")]
    assert shown and all(line in output for line in shown), (shown, output)
