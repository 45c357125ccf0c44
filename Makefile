# Two commands do everything on a fresh machine with only python3:
#   make demo   create .venv, install, run the main job on built-in data
#   make test   create .venv if missing, install with test extras, run pytest
# and, for the newest JAX stack (jax >= 0.11 needs Python >= 3.12):
#   make test-py313   the same suite on Python 3.13 with the newest jax, in .venv313
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
# python3.13 from PATH, else pyenv's newest 3.13 (its shim needs the version selected)
PYTHON313 ?= $(shell command -v python3.13 >/dev/null && python3.13 -V >/dev/null 2>&1 \
	&& echo python3.13 || PYENV_VERSION=$$(pyenv versions --bare 2>/dev/null | grep '^3\.13' \
	| tail -1) pyenv which python3.13 2>/dev/null || echo python3.13)
VENV313 := .venv313
# The suite runs on every core (pytest-xdist), each test file in one worker so that its
# module fixtures and compiled programs are made once; PYTEST_WORKERS=0 runs it in one process.
# The 15 slowest tests are listed at the end (where the suite's time goes).
PYTEST_WORKERS ?= auto
PYTEST_PARALLEL := -n $(PYTEST_WORKERS) --dist loadfile --durations=15
PY313 := $(VENV313)/bin/python

.PHONY: demo test test-py313 lint clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

$(VENV)/.demo-installed: pyproject.toml | $(PY)
	$(PY) -m pip install --quiet -e ".[pictures]"
	touch $@

$(VENV)/.test-installed: pyproject.toml | $(PY)
	$(PY) -m pip install --quiet -e ".[test]"
	touch $@

demo: $(VENV)/.demo-installed
	$(VENV)/bin/jaxnorm demo

# The renderer's tests run a second time on its pure-JAX rasterizer (the reference and the
# fallback where the native kernel cannot be built), the first run having used the native one.
REFERENCE_PATH_TESTS := tests/renderer/test_raster.py tests/renderer/test_render.py \
	tests/renderer/test_antialias.py tests/renderer/test_camera.py \
	tests/renderer/test_render_grad.py tests/renderer/test_render_colours.py

test: $(VENV)/.test-installed
	$(PY) -m pytest $(PYTEST_PARALLEL)
	JAXNORM_NATIVE=0 $(PY) -m pytest $(PYTEST_PARALLEL) $(REFERENCE_PATH_TESTS)

$(PY313):
	$(PYTHON313) -m venv $(VENV313)
	$(PY313) -m pip install --quiet --upgrade pip

# --upgrade: the newest jax (and equinox, optimistix, ...) the pins allow on this Python
$(VENV313)/.test-installed: pyproject.toml | $(PY313)
	$(PY313) -m pip install --quiet --upgrade -e ".[test]"
	touch $@

# On Python 3.13 every package's tests run, compiled with XLA's default options (make test uses
# its cheap compile options: tests/conftest.py); left to the full run on the default python3: the
# experiment scripts' smoke runs, the float64 finite-difference checks through silhouettes,
# the slowest compilations of the suite, the plain install (a fresh virtual environment), and
# the silhouette gradients against supersampled coverage but for their float64 case (each
# case compiles a supersampled render and a batch of gradients), the sub-pixel coverage
# scenes' conservation cases (their vertical motion, outline and forward cases run here) and
# the deeper blend prefixes of the jit without capacities (its first prefixes run here):
# 2-3 minutes each under XLA's defaults.
PY313_SUBSET := --ignore=tests/experiments \
	-k "not finite_differences and not through_silhouettes and not plain_install \
	and (not silhouette_gradients or float64) \
	and not (subpixel_coverage and (tapering or parallax or growing or opening)) \
	and not (jit_without_capacities_equals_the_eager_render and (middle or whole or deep))"

test-py313: $(VENV313)/.test-installed
	$(PY313) -c "import jax, sys; print('Python', sys.version.split()[0], 'jax', jax.__version__)"
	JAXNORM_TEST_XLA_DEFAULTS=1 $(PY313) -m pytest $(PYTEST_PARALLEL) $(PY313_SUBSET)
	JAXNORM_NATIVE=0 JAXNORM_TEST_XLA_DEFAULTS=1 $(PY313) -m pytest $(PYTEST_PARALLEL) \
		$(REFERENCE_PATH_TESTS) $(PY313_SUBSET)

lint: $(VENV)/.test-installed
	$(VENV)/bin/ruff check .

clean:
	rm -rf $(VENV) $(VENV313) build dist *.egg-info
