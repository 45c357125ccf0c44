"""Plumbing shared by the experiment scripts: the common command line, and writing results.

Each experiment is run as a script (`python experiments/NAME.py`), so this module is importable
as `_common` from the script's own directory. It holds no maths: every number an experiment
reports comes from the public `jaxnorm` / `fitting` API.
"""

import argparse
import csv
import datetime
import math
import os
from collections.abc import Sequence
from typing import Any

import fitting

DEFAULT_OUT = os.path.join("experiments", "results")

# The lab notebook line every result file carries about the hardware situation of this project.
SHARED_MACHINE_NOTE = (
    "CPU only (no GPU was available in the session that produced these files); the 2 cores were "
    "shared with other processes, so absolute times are noisy; ratios come from paired runs "
    "(`_timing.time_paired`: every kernel timed between two samples of its baseline in every "
    "round, the speed-up the median of the per-round ratios)."
)


def parser(description: str) -> argparse.ArgumentParser:
    """The command line every experiment accepts: `--smoke`, `--out`, `--seed`."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument(
        "--smoke", action="store_true", help="tiny sizes (seconds), for the test suite and CI"
    )
    p.add_argument(
        "--out", default=DEFAULT_OUT, help=f"directory for results (default {DEFAULT_OUT})"
    )
    p.add_argument("--seed", type=int, default=20061234, help="seed of every random draw")
    return p


def prepare_out(path: str) -> str:
    os.makedirs(path, exist_ok=True)
    return path


def write_json(path: str, payload: dict[str, Any]) -> None:
    """`payload` as strict JSON (`fitting.to_json`: a non-finite number is `null`, explained
    under `"null_reasons"`), every float to 6 significant digits (ample for every result here),
    stamped with the time it was written."""
    payload = dict(payload)
    payload.setdefault(
        "generated_utc", datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
    )
    with open(path, "w") as f:
        f.write(fitting.to_json(payload, significant=6, indent=1) + "\n")


def _csv_cell(value: Any) -> Any:
    # CSV has no types: a non-finite float is written as Python spells it ("inf", "nan"),
    # which numpy and pandas read back; finite ones to 6 significant digits, as in the JSON.
    if isinstance(value, float) and math.isfinite(value):
        return float(f"{value:.6g}")
    return value


def write_csv(path: str, rows: Sequence[dict[str, Any]]) -> None:
    if not rows:
        raise ValueError(f"No rows to write to {path}.")
    fields = list(rows[0])
    for row in rows[1:]:
        fields += [k for k in row if k not in fields]
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _csv_cell(v) for k, v in fitting.to_python(row).items()})


def _cell(value: Any, digits: int) -> str:
    if isinstance(value, float):
        if not math.isfinite(value):
            return str(value)
        if value != 0 and (abs(value) < 10 ** -(digits - 1) or abs(value) >= 1e6):
            return f"{value:.{digits - 1}e}"
        return f"{value:.{digits}g}"
    return str(value)


def markdown_table(
    rows: Sequence[dict[str, Any]], columns: Sequence[str] | None = None, digits: int = 4
) -> str:
    if not rows:
        return "(no rows)\n"
    columns = list(columns or rows[0])
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for row in rows:
        lines.append("| " + " | ".join(_cell(row.get(c, ""), digits) for c in columns) + " |")
    return "\n".join(lines) + "\n"


def write_markdown(path: str, title: str, sections: Sequence[tuple[str, str]]) -> None:
    """`sections`: (heading, Markdown body) pairs."""
    with open(path, "w") as f:
        f.write(f"# {title}\n\n")
        for heading, body in sections:
            if heading:
                f.write(f"## {heading}\n\n")
            f.write(body.rstrip() + "\n\n")


def pyplot():
    """matplotlib.pyplot with the file-only Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str, dpi: int = 110) -> None:
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
