"""Background smoke runs of the experiment scripts (used by this folder's conftest.py and tests).

Each script is compile-bound at smoke size and runs as `python SCRIPT --smoke`, as a user runs
it: in a child forked from one helper process that has imported the scripts' dependencies once
(`smoke_host.py`), or else as a fresh subprocess. Right
after collection, if any smoke test was selected, the scripts start one after another in a
background thread, and the smoke tests are moved to the end of the session; so the scripts
run while the rest of the suite runs, and each smoke test only waits for its script's result.
XLA's backend optimisation is turned down for them (smoke runs check plumbing and numbers,
never speed).

The runs are shared by every process of one pytest run (the xdist workers included): each
script is claimed by exactly one process (an atomic `mkdir` in a shared folder), which runs it
and writes its result there; a smoke test in any process waits for that result file. The
shared folder is in the run's folder from the environment (`SHARED_ENV`, set by the main
pytest process before any worker starts: tests/conftest.py).
"""

import json
import os
import pathlib
import subprocess
import sys
import threading
import time

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXPERIMENTS = ROOT / "experiments"
HOST = pathlib.Path(__file__).with_name("smoke_host.py")
SCRIPTS = (
    "accuracy.py",
    "speed.py",
    "speed_claims.py",
    "image_fit.py",
    "inverse_rendering.py",
    "sensitivity.py",
    "pictures.py",
    "drift.py",
    "spans.py",
    "shape_pose.py",
    "bench_render.py",
    "bench_native.py",
    "texture_recovery.py",
    "normal_mapping.py",
    "subpixel_coverage.py",
)
SMOKE_ENV = {
    **os.environ,
    "XLA_FLAGS": (
        os.environ.get("XLA_FLAGS", "")
        + " --xla_backend_optimization_level=0 --xla_llvm_disable_expensive_passes=true"
    ).strip(),
}
SMOKE_FILE = "test_experiments_smoke.py"
SHARED_ENV = "JAXNORM_TEST_RUN_DIR"  # made and removed by tests/conftest.py (RUN_DIR_ENV)
TIMEOUT_S = 900

_state: dict = {}
_lock = threading.Lock()


class SmokeResult:
    """A finished script: its exit status and the tails of its output."""

    def __init__(self, returncode: int, stdout: str, stderr: str):
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


def shared_folder() -> pathlib.Path:
    """The folder the processes of this pytest run share (the main process made the run's
    folder before any worker started and removes it at the end)."""
    folder = pathlib.Path(os.environ[SHARED_ENV]) / "smoke"
    folder.mkdir(exist_ok=True)
    return folder


def output_folder(script: str) -> pathlib.Path:
    return shared_folder() / script.removesuffix(".py")


def _result_file(script: str) -> pathlib.Path:
    return shared_folder() / f"{script}.result.json"


def _claim(script: str) -> bool:
    """True for exactly one process of the run: the one that then runs `script`."""
    try:
        os.mkdir(shared_folder() / f"{script}.claimed")
    except FileExistsError:
        return False
    return True


class _Host:
    """This process's `smoke_host.py` (started on first use): one request at a time."""

    def __init__(self):
        self.lock = threading.Lock()
        self.process: subprocess.Popen | None = None

    def run(self, script: str, args: list[str]) -> dict | None:
        """`script`'s result as `_run` makes it, or `None` when the host is busy, refuses
        or has died (the caller then starts a fresh interpreter)."""
        if not self.lock.acquire(blocking=False):
            return None
        try:
            if self.process is None:
                self.process = subprocess.Popen(
                    [sys.executable, str(HOST)], cwd=ROOT, env=SMOKE_ENV, text=True,
                    stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                )
            files = {name: shared_folder() / f"{script}.{name}" for name in ("stdout", "stderr")}
            request = {"script": str(EXPERIMENTS / script), "args": args, "timeout_s": TIMEOUT_S,
                       **{name: str(path) for name, path in files.items()}}
            self.process.stdin.write(json.dumps(request) + "\n")
            self.process.stdin.flush()
            reply = self.process.stdout.readline()
            returncode = json.loads(reply)["returncode"] if reply else None
            if returncode is None:
                return None
            output = {name: path.read_text(errors="replace") for name, path in files.items()}
            return {"returncode": returncode, **output}
        except (OSError, ValueError):  # the host died: run without it
            return None
        finally:
            self.lock.release()

    def close(self) -> None:
        """End the host (the end of its input ends it)."""
        with self.lock:
            if self.process is not None:
                try:
                    self.process.stdin.close()
                except OSError:  # it died with a request unread
                    pass
                self.process.wait()
                self.process.stdout.close()
                self.process = None


_host = _Host()


def _run(script: str) -> None:
    out = output_folder(script)
    args = ["--smoke", "--out", str(out)]
    try:
        result = _host.run(script, args)
        if result is None:
            proc = subprocess.run(
                [sys.executable, str(EXPERIMENTS / script), *args],
                cwd=ROOT,
                env=SMOKE_ENV,
                capture_output=True,
                text=True,
                timeout=TIMEOUT_S,
            )
            result = {"returncode": proc.returncode, "stdout": proc.stdout, "stderr": proc.stderr}
    except Exception as error:  # handed to the waiting test, which reports it
        result = {"returncode": -1, "stdout": "", "stderr": f"{type(error).__name__}: {error}"}
    result = {k: v[-6000:] if isinstance(v, str) else v for k, v in result.items()}
    path = _result_file(script)
    partial = path.with_suffix(".partial")
    partial.write_text(json.dumps(result))
    os.replace(partial, path)  # atomic: a waiting process never reads half a file


def _worker() -> None:
    while True:
        with _lock:
            if not _state.get("queue"):
                return
            script = _state["queue"].pop(0)
        if _claim(script):
            _run(script)


def start_smoke_runs(scripts=SCRIPTS, *, workers: int = 1) -> None:
    """Queue `scripts` (on the first call) and run them in `workers` background threads of
    this process (more join when a later call asks for more: one while the suite's other tests
    run, two once only smoke tests are left). Scripts another process has claimed are
    skipped here; their results are read from the shared folder."""
    with _lock:
        if "queue" not in _state:
            _state.update(queue=[s for s in SCRIPTS if s in set(scripts)], threads=[])
        missing = workers - len(_state["threads"])
    for _ in range(max(missing, 0)):
        thread = threading.Thread(target=_worker, daemon=True)
        thread.start()
        _state["threads"].append(thread)


def smoke_result(script: str) -> tuple[SmokeResult, pathlib.Path]:
    """Wait for `script`'s run (by whichever process claimed it; this one if none did):
    `(result, its output folder)`."""
    if _claim(script):
        _run(script)
    path = _result_file(script)
    deadline = time.monotonic() + 2 * TIMEOUT_S
    while not path.exists():
        if time.monotonic() > deadline:
            raise TimeoutError(f"no result from the smoke run of {script}")
        time.sleep(0.2)
    return SmokeResult(**json.loads(path.read_text())), output_folder(script)


def stop_smoke_runs() -> None:
    """Drop the runs not yet started here and wait for those this process is running."""
    with _lock:
        queued = "queue" in _state
        if queued:
            _state["queue"].clear()
    if queued:
        for thread in _state["threads"]:
            thread.join()
        _state.clear()
    _host.close()
