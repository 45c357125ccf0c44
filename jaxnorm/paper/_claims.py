"""The claims table: one typed row per claim C1-C10 of the paper, with a verdict and its
evidence.

Each claim family contributes a *row producer*, a function of the evidence files returning
`(rows, recovered_domain)`: `rows` a list of `ClaimRow`, `recovered_domain` a dict or `None`
(C5-C6 give the interval of `z` recovered from the printed digits). To add claims, write a
producer and append it to `_PRODUCERS`; rows are sorted by claim number.

**Evidence files.** The timing claims (C7-C10) are judged from the JSON files that
`experiments/speed_claims.py` writes (`speed_c7.json` ... `speed_c10.json`);
`claims_table(speed_evidence=FOLDER)` names their folder. The documented default,
`DEFAULT_SPEED_EVIDENCE` (`default_speed_evidence()`), is the evidence shipped with the package
(a wheel carries the `speed_c*.json` of the source tree it was built from), or in a source
checkout that script's results (`experiments/results` beside the `jaxnorm` folder); nothing is
read from the working directory. Without the files those rows are "cannot be decided", saying
how to make them.
"""

import dataclasses
import os
from collections.abc import Callable, Sequence
from typing import Any

from ._rows import ClaimRow
from ._speed_registry import default_speed_evidence

DEFAULT_SPEED_EVIDENCE = default_speed_evidence()


@dataclasses.dataclass(frozen=True)
class ClaimsTable:
    """Every claim verdict, sorted by claim number.

    - `rows`: tuple of `ClaimRow`.
    - `recovered_domain`: the interval of `z` on which eqs. 8-9 were fitted, recovered from
      their printed digits (claims C5-C6), with the evidence per fitting method.
    """

    rows: tuple[ClaimRow, ...]
    recovered_domain: dict | None

    def row(self, id: str) -> ClaimRow:
        """The row of claim `id` (e.g. `"C6"`)."""
        for row in self.rows:
            if row.id == id:
                return row
        raise ValueError(f"No claim {id!r}; the table has {[r.id for r in self.rows]}.")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: `{"rows": [...], "recovered_domain": {...}}`."""
        return {
            "rows": [row.to_dict() for row in self.rows],
            "recovered_domain": self.recovered_domain,
        }


def _fitting_rows(*, speed_evidence, fine: bool) -> tuple[list[ClaimRow], dict | None]:
    """C5-C6: error bounds of eqs. 8-9 (computed with the `fitting` package)."""
    del speed_evidence
    from ._fit_claims import claims_c5_c6

    rows, domain = claims_c5_c6(fine=fine)
    return rows, domain


def _method_rows(*, speed_evidence, fine: bool) -> tuple[list[ClaimRow], dict | None]:
    """C1-C4 and the C9 identity, recomputed live (`jaxnorm.paper._method_claims`)."""
    del speed_evidence, fine
    from ._method_claims import computed_claims

    return computed_claims(), None


def _speed_rows(*, speed_evidence, fine: bool) -> tuple[list[ClaimRow], dict | None]:
    """C7-C10 from the evidence of experiments/speed_claims.py (`jaxnorm.paper._speed_claims`)."""
    del fine
    from ._method_claims import speed_claims

    return speed_claims(speed_evidence), None


# Producers in any order, each with the claims its rows are about; each takes the keywords
# `speed_evidence` and `fine`.
_PRODUCERS: list[tuple[tuple[str, ...], Callable[..., tuple[list[ClaimRow], dict | None]]]] = [
    (("C5", "C6"), _fitting_rows),
    (("C1", "C2", "C3", "C4", "C9"), _method_rows),
    (("C7", "C8", "C9", "C10"), _speed_rows),
]
CLAIMS: tuple[str, ...] = tuple(f"C{k}" for k in range(1, 11))


def _claim_of(row: ClaimRow) -> str:
    # "C7 (vs classic normalization)" -> "C7"
    number = _claim_number(row)[0]
    return f"C{number}"


def _claim_number(row: ClaimRow) -> tuple[int, str]:
    text = row.id.lstrip("C")
    digits = ""
    for ch in text:
        if not ch.isdigit():
            break
        digits += ch
    return (int(digits) if digits else 10**6, row.id)


def claims_table(
    *,
    speed_evidence: str | os.PathLike | None = DEFAULT_SPEED_EVIDENCE,
    fine: bool = False,
    claims: Sequence[str] | None = None,
) -> ClaimsTable:
    """Every claim verdict the toolkit can produce now.

    **Arguments:**

    - `speed_evidence`: the folder holding the JSON files `experiments/speed_claims.py`
      writes (full runs; a `--smoke` run is not evidence), judged for C7-C10. Default
      `DEFAULT_SPEED_EVIDENCE`; missing files leave those claims undecided.
    - `fine`: finer scans (slower), as the experiment scripts use.
    - `claims`: only these claims (`"C1"` ... `"C10"`; every row of each, e.g. both C9 rows),
      computing only their evidence; default every claim.

    **Returns:**

    A `ClaimsTable`. Raises `ValueError` for an unknown claim, or if a producer returns
    something other than `ClaimRow`s.

    Enable float64 first (`jax.config.update("jax_enable_x64", True)`) for the float64
    figures of C3, C4 and C9.
    """
    wanted = CLAIMS if claims is None else tuple(claims)
    unknown = [c for c in wanted if c not in CLAIMS]
    if unknown or not wanted:
        raise ValueError(f"Unknown claims {unknown or wanted!r}; the claims are {CLAIMS}.")
    rows: list[ClaimRow] = []
    domain = None
    for covered, producer in _PRODUCERS:
        if not set(covered) & set(wanted):
            continue
        produced, recovered = producer(speed_evidence=speed_evidence, fine=fine)
        for row in produced:
            if not isinstance(row, ClaimRow):
                raise ValueError(f"A claim producer returned {type(row).__name__}, not ClaimRow.")
        produced = [row for row in produced if _claim_of(row) in wanted]
        rows.extend(produced)
        domain = recovered if recovered is not None else domain
    rows.sort(key=_claim_number)
    return ClaimsTable(tuple(rows), domain)
