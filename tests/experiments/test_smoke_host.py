"""smoke_host.py runs a script as `python SCRIPT ARGS` would: argv, sys.path[0], `__main__`,
the exit status of `sys.exit` and of an exception, and the output in the named files."""

import json
import subprocess
import sys
import textwrap

from smoke_runs import HOST

SCRIPT = textwrap.dedent(
    """
    import json, os, sys
    import helper_beside_the_script  # found through sys.path[0], as `python SCRIPT` finds it
    print(json.dumps({"argv": sys.argv, "path0": sys.path[0], "name": __name__}))
    print("to stderr", file=sys.stderr)
    mode = sys.argv[1]
    if mode == "code":
        sys.exit(3)
    if mode == "message":
        sys.exit("a message")
    if mode == "raise":
        raise RuntimeError("raised here")
    """
)


def test_the_host_runs_a_script_as_the_interpreter_does(tmp_path):
    script = tmp_path / "script.py"
    script.write_text(SCRIPT)
    (tmp_path / "helper_beside_the_script.py").write_text("")
    modes = ("ok", "code", "message", "raise")
    requests = [
        {"script": str(script), "args": [mode, "--out", "x"], "timeout_s": 60,
         "stdout": str(tmp_path / f"{mode}.out"), "stderr": str(tmp_path / f"{mode}.err")}
        for mode in modes
    ]
    host = subprocess.run([sys.executable, str(HOST)], input="".join(
        json.dumps(r) + "\n" for r in requests), capture_output=True, text=True, timeout=300)
    assert host.returncode == 0, host.stderr
    replies = [json.loads(line)["returncode"] for line in host.stdout.splitlines()]
    assert replies == [0, 3, 1, 1], host.stderr
    for mode in modes:
        printed = json.loads((tmp_path / f"{mode}.out").read_text().splitlines()[0])
        assert printed == {"argv": [str(script), mode, "--out", "x"], "path0": str(tmp_path),
                           "name": "__main__"}
        assert (tmp_path / f"{mode}.err").read_text().startswith("to stderr\n")
    assert (tmp_path / "message.err").read_text().endswith("a message\n")
    raised = (tmp_path / "raise.err").read_text()
    assert "Traceback" in raised and "RuntimeError: raised here" in raised
