"""The paper's claims C1-C10 as pytest items, for `pytest --jaxnorm-claims`.

One test item per claim of the paper, `jaxnorm-claims::C1` ... `::C10`, judged against the
installed jaxnorm by `jaxnorm.paper` (the same verdicts as `jaxnorm claims`):

- a claim about correctness or accuracy passes when it holds, fails when it does not (the
  failure shows what the paper states, what was measured and where the evidence is), and is
  skipped when it cannot be decided;
- a claim about speed is reported, not asserted: timings belong to benchmarks, so its item
  passes whatever the verdict (or is skipped without evidence) and the verdict is printed;
- the terminal summary prints every verdict in a table.

The evidence for the speed claims is read from `--jaxnorm-evidence DIR` (the `speed_c7.json`
... `speed_c10.json` that `experiments/speed_claims.py` writes) or else the default of
`jaxnorm.paper` (the evidence shipped with the package). Items are marked
`jaxnorm_claims` (`pytest --jaxnorm-claims -m jaxnorm_claims` runs only them), and each claim
computes only the evidence it needs (`-k "C2 or C4"` runs in seconds; C5-C6 re-fit eqs. 8-9,
about a minute).

Loaded by the plugin (`_jaxnorm_pytestplugin`) only when `--jaxnorm-claims` is given.
"""

import dataclasses
import re
from collections.abc import Callable

import pytest

MARKER = "jaxnorm_claims"
CLAIMS = tuple(f"C{k}" for k in range(1, 11))


@dataclasses.dataclass(frozen=True)
class _Group:
    """Claim rows computed together: `rows(speed_evidence)` -> list of row dicts
    (`ClaimRow.to_dict()`); `asserted` False for speed claims (reported only)."""

    name: str
    rows: Callable[[object], list[dict]]
    asserted: bool


def _recomputed_rows(speed_evidence) -> list[dict]:
    from jaxnorm.paper import computed_claims

    del speed_evidence
    return [row.to_dict() for row in computed_claims()]


def _speed_rows(speed_evidence) -> list[dict]:
    from jaxnorm.paper import speed_claims

    return [row.to_dict() for row in speed_claims(speed_evidence)]


def _fit_rows(speed_evidence) -> list[dict]:
    from jaxnorm.paper import claims_c5_c6

    del speed_evidence
    rows, _ = claims_c5_c6()
    return [row.to_dict() for row in rows]


GROUPS = {
    "recomputed": _Group("recomputed", _recomputed_rows, asserted=True),
    "speed": _Group("speed", _speed_rows, asserted=False),
    "fits": _Group("fits", _fit_rows, asserted=True),
}
# Which groups hold the rows of each claim (C9 has an identity and a speed part).
SOURCES = {
    "C1": ("recomputed",),
    "C2": ("recomputed",),
    "C3": ("recomputed",),
    "C4": ("recomputed",),
    "C5": ("fits",),
    "C6": ("fits",),
    "C7": ("speed",),
    "C8": ("speed",),
    "C9": ("recomputed", "speed"),
    "C10": ("speed",),
}


def claim_number(row_id: str) -> str:
    """`"C7 (vs classic normalization)"` -> `"C7"`."""
    match = re.match(r"C\d+", row_id)
    if match is None:
        raise ValueError(f"Claim row id {row_id!r} does not start with C<number>.")
    return match.group(0)


def _summary(row: dict) -> str:
    measured = row["measured"]
    if isinstance(measured, dict):
        measured = measured.get("summary", measured)
    return str(measured)


class ClaimFailed(AssertionError):
    """A claim about correctness or accuracy does not hold."""


class ClaimsPlugin:
    """Adds the claim items and prints the verdicts (registered by the jaxnorm plugin)."""

    def __init__(self, config):

        from jaxnorm.paper import DEFAULT_SPEED_EVIDENCE

        self.config = config
        folder = config.getoption("jaxnorm_evidence", default=None)
        self.speed_evidence = DEFAULT_SPEED_EVIDENCE if folder is None else folder
        self._computed: dict[str, list[dict]] = {}
        self.verdicts: list[tuple[str, str, bool, str]] = []  # id, verdict, asserted, summary

    def rows(self, group: str) -> list[dict]:
        if group not in self._computed:
            import jax

            with jax.enable_x64(True):  # the claims are judged in float64
                self._computed[group] = GROUPS[group].rows(self.speed_evidence)
        return self._computed[group]

    def pytest_configure(self, config):
        config.addinivalue_line("markers", f"{MARKER}: the paper's claims (--jaxnorm-claims)")

    @pytest.hookimpl(wrapper=True)
    def pytest_make_collect_report(self, collector):
        # The claims join the session's top-level collectors, so they are collected, counted,
        # selected (-k, -m) and reported like any other tests.
        report = yield
        if isinstance(collector, pytest.Session) and report.passed:
            report.result.append(
                ClaimsCollector.from_parent(
                    collector, name="jaxnorm-claims", nodeid="jaxnorm-claims", plugin=self
                )
            )
        return report

    def pytest_terminal_summary(self, terminalreporter):
        if not self.verdicts:
            return
        writer = terminalreporter
        writer.section("jaxnorm claims (the paper's claims against the installed jaxnorm)")
        width = max(len(row_id) for row_id, *_ in self.verdicts)
        for row_id, verdict, asserted, summary in self.verdicts:
            how = "" if asserted else " (speed: reported, not asserted)"
            line = f"{row_id:<{width}}  {verdict.upper()}{how}: {summary}"
            writer.line(line if len(line) <= 240 else line[:236] + " ...")


class ClaimsCollector(pytest.Collector):
    def __init__(self, *, plugin: ClaimsPlugin, **kwargs):
        super().__init__(**kwargs)
        self.plugin = plugin

    def collect(self):
        for claim in CLAIMS:
            item = ClaimItem.from_parent(self, name=claim, claim=claim, plugin=self.plugin)
            item.add_marker(MARKER)
            yield item


class ClaimItem(pytest.Item):
    def __init__(self, *, claim: str, plugin: ClaimsPlugin, **kwargs):
        super().__init__(**kwargs)
        self.claim = claim
        self.plugin = plugin

    def runtest(self):
        judged = []
        for name in SOURCES[self.claim]:
            group = GROUPS[name]
            for row in self.plugin.rows(name):
                if claim_number(row["id"]) == self.claim:
                    judged.append((row, group.asserted))
                    self.plugin.verdicts.append(
                        (row["id"], row["verdict"], group.asserted, _summary(row))
                    )
        if not judged:
            raise ClaimFailed(f"{self.claim}: jaxnorm.paper produced no verdict for this claim.")
        failed = [row for row, asserted in judged if asserted and row["verdict"] == "fails"]
        if failed:
            raise ClaimFailed("\n\n".join(_explain(row) for row in failed))
        undecided = [row for row, _ in judged if row["verdict"] == "cannot be decided"]
        if len(undecided) == len(judged):
            pytest.skip(f"{self.claim} cannot be decided: {_summary(undecided[0])}")

    def repr_failure(self, excinfo):
        if isinstance(excinfo.value, ClaimFailed):
            return str(excinfo.value)
        return super().repr_failure(excinfo)

    def reportinfo(self):
        return self.path, None, f"claim {self.claim} of the paper"


def _explain(row: dict) -> str:
    return "\n".join(
        [
            f"{row['id']} fails: {row['statement']}",
            f"  paper:    {row['paper']}",
            f"  measured: {_summary(row)}",
            f"  evidence: {row['evidence']}",
        ]
    )
