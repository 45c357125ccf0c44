"""Strict test configuration: float64 available, no silent rank promotion, seeded keys.

**XLA compiles the suite's programs with its cheap CPU options** (no LLVM optimisation, the
classic loop emitters where this XLA has them): most of the suite's time is XLA compiling
small programs, which these options make about 3-4x faster, while the programs compute the
same operations in IEEE arithmetic (rounding may differ where the optimiser would contract a
multiply-add or reorder a reduction). `JAXNORM_TEST_XLA_DEFAULTS=1` runs the suite with XLA's
defaults instead, as CI's second run (`make test-py313`) does, so that the numerics users get
by default are checked too.

The main pytest process (xdist's controller when the suite runs in parallel) makes one folder
shared by every process of the run, before any worker starts, and removes it at the end: its
path is in the environment variable `JAXNORM_TEST_RUN_DIR` (the experiment smoke runs use it;
see tests/experiments/smoke_runs.py)."""

import gc
import os
import shutil
import subprocess
import sys
import tempfile

from jaxnorm._xla_cpu import CLASSIC_EMITTERS_FLAG, has_classic_emitters

FAST_COMPILE_FLAGS = ("--xla_backend_optimization_level=0", CLASSIC_EMITTERS_FLAG)
_FLAGS_CHOSEN = "JAXNORM_TEST_XLA_FLAGS_CHOSEN"


def _accepted(flags: list[str]) -> bool:
    """This XLA knows every one of `flags` (an unknown flag in XLA_FLAGS aborts the process:
    probe them in a child process, unless this is jaxlib 0.10, which has them all)."""
    if has_classic_emitters():
        return set(flags) <= set(FAST_COMPILE_FLAGS)
    probe = "import jax.numpy as jnp; jnp.zeros(1).block_until_ready()"
    env = {**os.environ, "XLA_FLAGS": " ".join(flags), "JAX_PLATFORMS": "cpu"}
    child = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True)
    return child.returncode == 0


# Before jax makes its backend; chosen once by the main process, inherited by xdist's workers
# and by the subprocesses tests start.
if os.environ.get("JAXNORM_TEST_XLA_DEFAULTS") != "1" and _FLAGS_CHOSEN not in os.environ:
    flags = list(FAST_COMPILE_FLAGS)
    if not _accepted(flags):
        flags = [f for f in flags if _accepted([f])]
    os.environ["XLA_FLAGS"] = " ".join([os.environ.get("XLA_FLAGS", ""), *flags]).strip()
    os.environ[_FLAGS_CHOSEN] = "1"

# The command line keeps compiled programs in a persistent cache under the user's home: not
# for the suite's in-process runs (inherited by the subprocesses tests start).
os.environ.setdefault("JAXNORM_CACHE_DIR", "")

import jax  # noqa: E402
import pytest  # noqa: E402

import jaxnorm.renderer  # noqa: E402  (before any JAX computation: its allocator setting)

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")

RUN_DIR_ENV = "JAXNORM_TEST_RUN_DIR"
_made_run_dir = pytest.StashKey[str]()


def pytest_configure(config):
    if config.pluginmanager.hasplugin("xdist") and not hasattr(config, "workerinput"):
        config.pluginmanager.register(_SharedProgramsScheduling(), "jaxnorm-shared-programs")
    if not hasattr(config, "workerinput") and RUN_DIR_ENV not in os.environ:
        os.environ[RUN_DIR_ENV] = tempfile.mkdtemp(prefix="jaxnorm-tests-")
        config.stash[_made_run_dir] = os.environ[RUN_DIR_ENV]


def pytest_unconfigure(config):
    made = config.stash.get(_made_run_dir, None)
    if made is not None:
        shutil.rmtree(made, ignore_errors=True)
        del os.environ[RUN_DIR_ENV]


# Test files that compile the same fitting programs (`fitting.remez` compiles per function
# and degree): under `--dist loadfile` they run in one xdist worker as one unit, so that the
# programs are compiled once (see `_SharedProgramsScheduling`).
SHARED_PROGRAM_FILES = {
    "fitting programs": (
        "tests/fitting/",
        "tests/cli/test_cli_fit.py",
        "tests/cli/test_cli_formats.py",
        "tests/cli/test_cli_fitting_bad_input.py",
        "tests/testing/test_error_bound.py",
    ),
}


def scheduling_unit(nodeid: str) -> str:
    """The unit a test runs in under `--dist loadfile`: its group of `SHARED_PROGRAM_FILES`,
    else its file."""
    path = nodeid.split("::", 1)[0]
    for group, files in SHARED_PROGRAM_FILES.items():
        if path.startswith(files):
            return group
    return path


class _SharedProgramsScheduling:
    """An xdist plugin: `--dist loadfile`, with each group of `SHARED_PROGRAM_FILES` one unit."""

    @staticmethod
    def pytest_xdist_make_scheduler(config, log):
        if config.getvalue("dist") != "loadfile":
            return None
        from xdist.scheduler import LoadFileScheduling

        class Scheduling(LoadFileScheduling):
            def _split_scope(self, nodeid: str) -> str:
                return scheduling_unit(nodeid)

        return Scheduling(config, log)


# A process that keeps every compiled program of the units it ran grows to 3-4 GB over the
# suite, and on this project's CI machines (virtual machines whose host backs guest memory on
# first touch) the page faults of that growth cost more than recompiling: measured side by
# side on the 2-core CI machine, dropping the programs past this size took the suite's system
# time from 75 to 36 s and its wall time from 260 to 221 s.
DROP_PROGRAMS_ABOVE_BYTES = 3 * 2**29  # 1.5 GiB resident


def _resident_bytes() -> int | None:
    """This process's resident memory, where the system reports it (Linux)."""
    try:
        with open("/proc/self/statm") as statm:
            return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return None


@pytest.hookimpl(trylast=True)  # after pytest's teardown, so the unit's fixtures are freed too
def pytest_runtest_teardown(item, nextitem):
    # Between units only, so that the programs a unit shares are compiled once.
    if nextitem is not None and scheduling_unit(nextitem.nodeid) == scheduling_unit(item.nodeid):
        return
    resident = _resident_bytes()
    if resident is not None and resident > DROP_PROGRAMS_ABOVE_BYTES:
        # Freed memory the renderer's allocator setting keeps for reuse first: the compiled
        # programs are dropped only if they are what holds the memory.
        jaxnorm.renderer.release_freed_memory()
        resident = _resident_bytes()
    if resident is not None and resident > DROP_PROGRAMS_ABOVE_BYTES:
        jax.clear_caches()
        gc.collect()
        jaxnorm.renderer.release_freed_memory()


@pytest.fixture
def key():
    return jax.random.key(20061234)

# The jaxnorm pytest plugin is tested through pytester (tests/testing/test_plugin.py).
pytest_plugins = ["pytester"]
