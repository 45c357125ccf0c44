"""Strict test configuration: float64 available, no silent rank promotion, seeded keys.

The main pytest process (xdist's controller when the suite runs in parallel) makes one folder
shared by every process of the run, before any worker starts, and removes it at the end: its
path is in the environment variable `JAXNORM_TEST_RUN_DIR` (the experiment smoke runs use it;
see tests/experiments/smoke_runs.py)."""

import os
import shutil
import tempfile

import jax
import pytest

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")

RUN_DIR_ENV = "JAXNORM_TEST_RUN_DIR"


def pytest_configure(config):
    if not hasattr(config, "workerinput") and RUN_DIR_ENV not in os.environ:
        os.environ[RUN_DIR_ENV] = tempfile.mkdtemp(prefix="jaxnorm-tests-")
        config.stash[_made_run_dir] = os.environ[RUN_DIR_ENV]


def pytest_unconfigure(config):
    made = config.stash.get(_made_run_dir, None)
    if made is not None:
        shutil.rmtree(made, ignore_errors=True)
        del os.environ[RUN_DIR_ENV]


_made_run_dir = pytest.StashKey[str]()


@pytest.fixture
def key():
    return jax.random.key(20061234)

# The jaxnorm pytest plugin is tested through pytester (tests/testing/test_plugin.py).
pytest_plugins = ["pytester"]
