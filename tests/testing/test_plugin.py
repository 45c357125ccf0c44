"""The pytest plugin, run through pytester: fixtures for the built-in meshes and cameras,
inert unless asked (no jax import for a session that uses none of it)."""

import pytest

from jaxnorm.testing import BUILTIN_MESH_SPECS


def test_fixtures_give_every_builtin_mesh_and_both_cameras(pytester):
    pytester.makepyfile(
        """
        import jaxnorm

        def test_mesh(jaxnorm_mesh):
            assert isinstance(jaxnorm_mesh, jaxnorm.Mesh) and jaxnorm_mesh.num_faces > 0

        def test_camera(jaxnorm_camera):
            assert isinstance(jaxnorm_camera, jaxnorm.Camera)
            assert (jaxnorm_camera.width, jaxnorm_camera.height) == (32, 32)

        def test_factories(jaxnorm_builtin_mesh, jaxnorm_camera_factory):
            assert jaxnorm_builtin_mesh("icosphere:1") is jaxnorm_builtin_mesh("icosphere:1")
            camera = jaxnorm_camera_factory(48, 16, orthographic=True)
            assert camera.orthographic and (camera.width, camera.height) == (48, 16)

        import pytest

        @pytest.mark.parametrize("jaxnorm_mesh", ["box"], indirect=True)
        def test_own_parametrization(jaxnorm_mesh):
            assert jaxnorm_mesh.num_faces == 12
        """
    )
    # In a subprocess: the fixtures load meshes (trimesh, scipy, ...), and modules first imported
    # by an in-process run are dropped from sys.modules afterwards; compiled extensions among
    # them (numpy.fft's) cannot be imported a second time, which broke later tests.
    result = pytester.runpytest_subprocess("-v", "-p", "no:cacheprovider")
    result.assert_outcomes(passed=len(BUILTIN_MESH_SPECS) + 2 + 1 + 1)
    result.stdout.fnmatch_lines([f"*test_mesh[[]{spec}[]] PASSED*" for spec in BUILTIN_MESH_SPECS])
    result.stdout.fnmatch_lines(["*test_camera[[]orthographic[]] PASSED*"])


def test_inert_unless_asked(pytester):
    pytester.makepyfile(
        """
        import sys

        def test_nothing_heavy_was_imported():
            assert "jax" not in sys.modules and "jaxnorm" not in sys.modules
        """
    )
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider")
    result.assert_outcomes(passed=1)
    result.stdout.fnmatch_lines(["plugins:*jaxnorm*"])  # loaded, and did nothing


@pytest.mark.parametrize("flag", ["--jaxnorm-claims", "--jaxnorm-evidence"])
def test_options_are_documented(pytester, flag):
    result = pytester.runpytest_inprocess("--help")
    result.stdout.fnmatch_lines([f"*{flag}*"])


def _row(id, verdict, summary="measured"):
    return {
        "id": id,
        "statement": f"statement of {id}",
        "paper": f"paper's {id}",
        "measured": {"summary": summary},
        "verdict": verdict,
        "evidence": f"evidence {id}",
    }


FAKE_ROWS = {
    "recomputed": [
        _row("C1", "fails", "off by 1.7e-4"),
        _row("C2", "holds"),
        _row("C3", "cannot be decided", "no data"),
        _row("C4", "holds"),
        _row("C9 (identity)", "holds"),
    ],
    "fits": [_row("C5", "fails"), _row("C6", "holds")],
    "speed": [
        _row("C7", "fails", "0.62x"),
        _row("C8", "holds"),
        _row("C9 (speed)", "fails"),
        _row("C10", "cannot be decided", "no speed evidence"),
    ],
}


def test_claims_become_tests_with_every_verdict_in_the_summary(pytester, monkeypatch):
    from jaxnorm.testing import claims_suite

    computed = []

    def fake(name):
        def rows(speed_evidence):
            del speed_evidence
            computed.append(name)
            return FAKE_ROWS[name]

        return claims_suite._Group(name, rows, claims_suite.GROUPS[name].asserted)

    monkeypatch.setattr(claims_suite, "GROUPS", {name: fake(name) for name in FAKE_ROWS})
    pytester.makepyfile("def test_own():\n    pass\n")
    result = pytester.runpytest_inprocess("--jaxnorm-claims", "-v", "-p", "no:cacheprovider")
    # C1, C5 fail (asserted); C3 cannot be decided (skipped); speed claims C7, C8, C10 are
    # reported, not asserted (C10 has no evidence: skipped); C9's speed part fails unasserted.
    result.assert_outcomes(passed=7 - 1 + 1, failed=2, skipped=2)
    result.stdout.fnmatch_lines(
        [
            "*collected 11 items",
            "*jaxnorm-claims::C1 FAILED*",
            "*jaxnorm-claims::C7 PASSED*",
            "*jaxnorm-claims::C9 PASSED*",
            "*jaxnorm-claims::C10 SKIPPED (C10 cannot be decided: no speed evidence)*",
        ]
    )
    result.stdout.fnmatch_lines(
        [
            "C1 fails: statement of C1",
            "  paper:    paper's C1",
            "  measured: off by 1.7e-4",
            "  evidence: evidence C1",
        ]
    )
    result.stdout.fnmatch_lines(
        [
            "*jaxnorm claims (the paper's claims against the installed jaxnorm)*",
            "C1 * FAILS: off by 1.7e-4",
            "C2 * HOLDS: measured",
            "C3 * CANNOT BE DECIDED: no data",
            "C4 * HOLDS: measured",
            "C5 * FAILS: measured",
            "C6 * HOLDS: measured",
            "C7 * FAILS (speed: reported, not asserted): 0.62x",
            "C8 * HOLDS (speed: reported, not asserted): measured",
            "C9 (identity) * HOLDS: measured",
            "C9 (speed) * FAILS (speed: reported, not asserted): measured",
            "C10 * CANNOT BE DECIDED (speed: reported, not asserted): no speed evidence",
        ]
    )
    assert sorted(computed) == ["fits", "recomputed", "speed"]  # each group computed once

    # Selecting claims computes only the evidence they need; -m selects only the claims.
    computed.clear()
    result = pytester.runpytest_inprocess(
        "--jaxnorm-claims", "-m", "jaxnorm_claims", "-k", "C2 or C4", "-p", "no:cacheprovider"
    )
    result.assert_outcomes(passed=2, deselected=9)
    assert computed == ["recomputed"]


def test_without_the_flag_there_are_no_claims(pytester):
    pytester.makepyfile("def test_own():\n    pass\n")
    result = pytester.runpytest_inprocess("-p", "no:cacheprovider")
    result.assert_outcomes(passed=1)
    assert "jaxnorm claims" not in result.stdout.str()
