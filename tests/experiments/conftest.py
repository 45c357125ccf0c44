"""Start the experiment scripts' smoke runs in the background right after collection and move
the smoke tests to the end of the session (see `smoke_runs`)."""

import os

import pytest
from smoke_runs import SMOKE_FILE, start_smoke_runs, stop_smoke_runs


# trylast: after `-k`/`-m` deselection, so that only the selected scripts start
@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(session, config, items):
    smoke = [item for item in items if item.path.name == SMOKE_FILE]
    if not smoke:
        return
    items[:] = [item for item in items if item.path.name != SMOKE_FILE] + smoke
    if not config.option.collectonly:
        # only the scripts whose tests were selected (test_NAME checks NAME.py), one
        # background runner per pytest run (the first xdist worker's; the others join when
        # only their smoke tests are left)
        first = os.environ.get("PYTEST_XDIST_WORKER", "gw0") == "gw0"
        scripts = {item.originalname.removeprefix("test_") + ".py" for item in smoke}
        start_smoke_runs(scripts, workers=1 if first else 0)


def pytest_unconfigure(config):
    stop_smoke_runs()
