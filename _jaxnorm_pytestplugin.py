"""The jaxnorm pytest plugin (registered through the `pytest11` entry point).

Inert unless asked: loading it imports neither jax nor jaxnorm (pytest loads every installed
plugin in every session, so this module is top level and cheap, as hypothesis does with
`_hypothesis_pytestplugin`). jaxnorm is imported only when a test requests one of the
fixtures or `--jaxnorm-claims` is given.

Fixtures:

- `jaxnorm_mesh`: each built-in mesh (`jaxnorm.load_mesh`) at a small detail level; a test
  requesting it runs once per mesh.
- `jaxnorm_builtin_mesh`: a factory, `jaxnorm_builtin_mesh("torus:24")`, cached per session.
- `jaxnorm_camera`: a 32 x 32 perspective and an orthographic camera framing the built-in
  meshes (unit size, at the origin); a test requesting it runs once per camera.
- `jaxnorm_camera_factory`: `jaxnorm_camera_factory(width=64, height=48, orthographic=True)`.

Options:

- `--jaxnorm-claims`: also run the paper's claims C1-C10 against the installed jaxnorm as
  test items (`jaxnorm.testing.claims_suite`); every verdict is printed in the terminal
  summary.
- `--jaxnorm-evidence DIR`: the directory holding the speed evidence the speed claims are
  judged from (default: the evidence shipped with jaxnorm,
  `jaxnorm.paper.default_speed_evidence()`).

Disable it with `-p no:jaxnorm`.
"""

import functools

import pytest

CAMERA_KINDS = ("perspective", "orthographic")


def pytest_addoption(parser):
    group = parser.getgroup("jaxnorm", "jaxnorm: normals for Phong shading")
    group.addoption(
        "--jaxnorm-claims",
        action="store_true",
        default=False,
        help="run the paper's claims C1-C10 against the installed jaxnorm as tests "
        "(speed claims are reported, not asserted)",
    )
    group.addoption(
        "--jaxnorm-evidence",
        metavar="DIR",
        default=None,
        help="directory with the speed evidence (speed_c7.json ... speed_c10.json, written by "
        "experiments/speed_claims.py) the speed claims are judged from (default: the evidence "
        "shipped with jaxnorm)",
    )


def pytest_configure(config):
    if config.getoption("jaxnorm_claims", default=False):
        from jaxnorm.testing import claims_suite

        config.pluginmanager.register(claims_suite.ClaimsPlugin(config), "jaxnorm-claims")


def _parametrized_by_user(metafunc, name: str) -> bool:
    for marker in metafunc.definition.iter_markers("parametrize"):
        names = marker.args[0] if marker.args else marker.kwargs.get("argnames", ())
        if isinstance(names, str):
            names = [n.strip() for n in names.split(",")]
        if name in names:
            return True
    return False


def pytest_generate_tests(metafunc):
    # Parametrized here rather than in the fixture decorator so the list of built-in meshes
    # comes from jaxnorm, imported only for tests that use these fixtures. A test that
    # parametrizes the fixture itself keeps its own values.
    if "jaxnorm_mesh" in metafunc.fixturenames and not _parametrized_by_user(
        metafunc, "jaxnorm_mesh"
    ):
        from jaxnorm.testing import BUILTIN_MESH_SPECS

        specs = list(BUILTIN_MESH_SPECS)
        metafunc.parametrize("jaxnorm_mesh", specs, ids=specs, indirect=True, scope="session")
    if "jaxnorm_camera" in metafunc.fixturenames and not _parametrized_by_user(
        metafunc, "jaxnorm_camera"
    ):
        metafunc.parametrize(
            "jaxnorm_camera", CAMERA_KINDS, ids=CAMERA_KINDS, indirect=True, scope="session"
        )


@functools.cache
def _load(spec: str):
    import jaxnorm

    return jaxnorm.load_mesh(spec)


@pytest.fixture(scope="session")
def jaxnorm_builtin_mesh():
    """`spec -> jaxnorm.Mesh` for built-in specs such as `"icosphere:3"`, cached."""
    return _load


@pytest.fixture(scope="session")
def jaxnorm_mesh(request):
    """A built-in `jaxnorm.Mesh` at low detail (parametrized over every built-in mesh,
    `jaxnorm.testing.BUILTIN_MESH_SPECS`)."""
    return _load(request.param)


@pytest.fixture(scope="session")
def jaxnorm_camera_factory():
    """`jaxnorm.testing.framing_camera`: `(width=32, height=32, *, orthographic=False,
    **Camera options) -> jaxnorm.Camera` framing the built-in meshes."""
    from jaxnorm.testing import framing_camera

    return framing_camera


@pytest.fixture(scope="session")
def jaxnorm_camera(request):
    """A 32 x 32 `jaxnorm.Camera` framing the built-in meshes (parametrized: perspective with
    a 40 degree field of view; orthographic with half-height 1.25)."""
    from jaxnorm.testing import framing_camera

    return framing_camera(orthographic=request.param == "orthographic")
