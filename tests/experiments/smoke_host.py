"""Runs experiment scripts as `python SCRIPT ARGS...` runs them, each in a child forked from this
process, which has imported the scripts' common dependencies once (used by smoke_runs.py).

Starting a fresh interpreter and importing jax, jaxnorm, matplotlib and the rest costs about
2 s of CPU per script, a sixth of a smoke run. Forking is safe here because nothing this
process imports starts a thread or creates a JAX backend (checked below: otherwise every
request is refused and the caller starts a fresh interpreter instead). Each child is what the
interpreter would be: `sys.argv`, `sys.path[0]` (the script's folder), `__main__` and the exit
status as `python SCRIPT` has them; its standard output and error go to the files named in
the request.

Protocol, one JSON object a line: requests on standard input
`{"script", "args", "stdout", "stderr", "timeout_s"}`, replies on standard output
`{"returncode"}` (`null`: refused). End of input ends the host.
"""

import gc
import json
import os
import runpy
import signal
import sys
import threading
import traceback

# The experiment scripts' common imports (before any backend exists).
import equinox  # noqa: F401
import jax  # noqa: F401
import jax.numpy  # noqa: F401
import matplotlib
import numpy  # noqa: F401
import optax  # noqa: F401
import optimistix  # noqa: F401
import tqdm  # noqa: F401
import trimesh  # noqa: F401

import fitting  # noqa: F401
import jaxnorm  # noqa: F401
import jaxnorm.paper  # noqa: F401

matplotlib.use("Agg")  # as the scripts' pyplot() selects it
import matplotlib.pyplot  # noqa: E402, F401


def _fork_safe() -> bool:
    from jax._src import xla_bridge

    return threading.active_count() == 1 and not xla_bridge._backends


def _exit_status(error: SystemExit) -> int:
    """The status `python SCRIPT` exits with after `SystemExit(code)` (a message: 1)."""
    if error.code is None:
        return 0
    if isinstance(error.code, int):
        return error.code
    print(error.code, file=sys.stderr)
    return 1


def _child(request: dict) -> None:
    """Become `python SCRIPT ARGS` (never returns)."""
    status = 1
    try:
        opened = [(os.open(os.devnull, os.O_RDONLY), 0)]
        for fd, path in ((1, request["stdout"]), (2, request["stderr"])):
            opened.append((os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644), fd))
        for source, fd in opened:
            os.dup2(source, fd)
            os.close(source)
        signal.alarm(int(request["timeout_s"]))  # the default action ends the child
        script = os.path.abspath(request["script"])
        sys.argv = [script, *request["args"]]
        sys.path[0] = os.path.dirname(script)  # this file's folder, as for `python SCRIPT`
        try:
            runpy.run_path(script, run_name="__main__")
            status = 0
        except SystemExit as error:
            status = _exit_status(error)
        except BaseException:
            traceback.print_exc()
            status = 1
    finally:
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(status)


def main() -> None:
    safe = _fork_safe()
    # The imports above stay alive in every child: out of the collector's reach there, its
    # passes do not write to (and so copy) the pages that hold them.
    gc.freeze()
    for line in sys.stdin:
        request = json.loads(line)
        returncode = None
        if safe:
            sys.stdout.flush()
            sys.stderr.flush()
            pid = os.fork()
            if pid == 0:
                _child(request)
            returncode = os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])
        print(json.dumps({"returncode": returncode}), flush=True)


if __name__ == "__main__":
    main()
