"""The Markdown and the figure of the speed claims: per claim (`speed_c7.md` ...), the README
table of every claim (`speed_claims.md`), and the span-length sweep (`speed_sweep.md/.png`).
Each claim's figures are read back through the contract (`jaxnorm.paper.SpeedFigure`)."""

import json
import os

from _common import markdown_table, pyplot, save_figure, write_json, write_markdown

from jaxnorm.paper import SPAN_BASELINE, SPEED_ROWS, SpeedFigure, judge_speedup, speed_comparisons


def _x(value) -> str:
    return "-" if value is None else f"{value:.2f}"


def _span(values) -> str:
    values = [v for v in values if v is not None]
    return f"{min(values):.2f}-{max(values):.2f}" if values else "-"


def figures_of(payload: dict) -> list[SpeedFigure]:
    """The figures of one claim's payload, read back through the contract."""
    return [SpeedFigure.from_dict(f) for f in payload.get("figures", [])]


def _hardware(mi: dict, loads, *, devices: bool = False, during: str = "the runs") -> str:
    """The machine of a payload, in words, with the load average around its runs."""
    backend = f"backend {mi['backend']}"
    if devices:
        backend += f" ({', '.join(mi['devices'])})"
    return (
        f"{mi['cpu']}, {mi['cores']} cores, {backend}, jax {mi['jax']}; 1-minute load average "
        f"{min(loads):.1f}-{max(loads):.1f} during {during}"
    )


def claim_markdown(payload: dict) -> list[tuple[str, str]]:
    mi = payload["machine"]
    hardware = _hardware(mi, mi["load_average_1min"], devices=True)
    rows = []
    for f in figures_of(payload):
        r = f.renderer or {}
        rows.append(
            {
                "comparison": f.comparison.name,
                "paper": f.comparison.paper,
                "compute-bound": f.compute_bound_speedup,
                "compute quartiles": "-".join(map(_x, f.compute_bound_quartiles or (None, None))),
                "memory-bound": f.memory_bound_speedup,
                "normal stage": r.get("normal_stage_speedup", ""),
                "frame": r.get("frame_speedup", ""),
                "model then": _span(f.model_speedups("then").values()),
                "model now": _span(f.model_speedups("now").values()),
            }
        )
    return [
        ("Hardware", hardware),
        (
            "Speed-ups (t_slow / t_fast, same run; model: Pentium 4 / Core 2 then, AVX2 / "
            "AVX-512 now)",
            markdown_table(rows),
        ),
        (
            "Kernels",
            markdown_table(
                payload["kernels"],
                [
                    "section",
                    "method",
                    "reading",
                    "m",
                    "median_ms",
                    "mnormals_per_s",
                    "baseline",
                    "speedup_vs_baseline",
                    "speedup_q1",
                    "speedup_q3",
                ],
            ),
        ),
    ]


def claims_summary(payloads: dict) -> str:
    """The README's speed-claims table from the claims' payloads `{claim: payload}`: one row per
    claim row of `jaxnorm.paper.SPEED_ROWS` and one per C10 comparison, verdicts by its rule."""

    def pair(values):
        return ", ".join(f"{_x(v)}x" for v in values)

    def row(name, figure: SpeedFigure):
        then = list(figure.model_speedups("then").values())
        now = list(figure.model_speedups("now").values())
        r = figure.renderer or {}
        q1, q3 = figure.compute_bound_quartiles or (None, None)
        stage = "-"
        if r.get("normal_stage_speedup") is not None:
            share = r.get("normal_stage_share_of_frame")
            stage = f"{_x(r['normal_stage_speedup'])}x" + (
                f" ({100 * share:.0f} %)" if share is not None else ""
            )
        frame = f"{_x(r['frame_speedup'])}x" if r.get("frame_speedup") is not None else "-"
        paper = figure.comparison.paper
        worst_then = None if not then or None in then else min(then)
        return (
            f"| {name} | {paper}x | {_x(figure.compute_bound_speedup)}x "
            f"({_x(q1)}-{_x(q3)}) | {_x(figure.memory_bound_speedup)}x | {stage} | {frame}"
            f" | {pair(then)} | {pair(now)} | "
            f"{judge_speedup(figure.compute_bound_speedup, paper)} | "
            f"{judge_speedup(worst_then, paper)} |"
        )

    lines = [
        "| claim | paper | compute-bound (quartiles) | memory-bound | normal stage (share of "
        "frame) | frame | model then: Pentium 4, Core 2 | model now: AVX2, AVX-512 | verdict "
        "here | on the paper's hardware (model) |",
        "|" + "---|" * 10,
    ]
    figures = {
        (claim, f.comparison.key): f for claim, p in payloads.items() for f in figures_of(p)
    }
    for spec in SPEED_ROWS:
        if (spec.claim, spec.key) in figures:
            lines.append(row(spec.id, figures[(spec.claim, spec.key)]))
    for c in speed_comparisons("C10"):
        if ("C10", c.key) in figures:
            lines.append(row(f"C10: {c.fast}", figures[("C10", c.key)]))
    return "\n".join(lines) + "\n"


def plot_sweep(payload: dict, path: str) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(17, 4.8), sharey=True)
    rows = payload["kernels"]
    methods = list(dict.fromkeys(r["method"] for r in rows))
    for ax, reading, title in (
        (axes[0], "compute", "compute-bound (consumed in registers), measured"),
        (axes[1], "memory", "memory-bound (every normal stored), measured"),
    ):
        for i, label in enumerate(methods):
            pts = sorted(
                (r["m"], r["speedup_vs_linear"])
                for r in rows
                if r["method"] == label
                and r["reading"] == reading
                and r["speedup_vs_linear"] is not None
            )
            if pts:
                style = ("k", "--") if label.startswith("lerp alone") else (f"C{i % 10}", "-")
                ax.plot(*zip(*pts), marker="o", ms=3, color=style[0], ls=style[1], label=label)
        ax.set_title(title, fontsize=10)
    model = payload["model"]
    for i, label in enumerate(methods):
        for cpu_era, style in (("then", "--"), ("now", ":")):
            cpus = [r["cpu"] for r in model if r["era"] == cpu_era]
            if not cpus:
                continue
            cpu = cpus[0]
            pts = sorted(
                (r["m"], r["speedup_vs_linear"])
                for r in model
                if r["method"] == label and r["cpu"] == cpu
            )
            if pts:
                axes[2].plot(*zip(*pts), style, color=f"C{i % 10}")
    axes[2].set_title(
        "cost model: Pentium 4 scalar SSE (dashed), Skylake AVX2 (dotted)", fontsize=10
    )
    for ax in axes:
        ax.set_xscale("log", base=2)
        ax.set_yscale("log", base=2)
        ax.axhline(1, color="k", lw=0.8)
        ax.set_xlabel("span length m (pixels)")
        if m := payload.get("average_triangle_m"):
            ax.axvline(m, color="grey", lw=0.8, ls="-.")
    axes[0].set_ylabel(f"speed-up vs {SPAN_BASELINE} (t_{SPAN_BASELINE} / t_method)")
    axes[0].legend(fontsize=7, ncol=2)
    mi = payload["machine"]
    fig.suptitle(
        f"float32; measured on {mi['cpu']} ({mi['cores']} cores, {mi['backend']}); "
        "dash-dot: the measured average triangle",
        fontsize=9,
    )
    save_figure(fig, path)


def sweep_title(payload: dict) -> str:
    lengths = payload["config"]["lengths"]
    forms = ", ".join(payload["config"].get("forms", []))
    return (
        f"Every method against {SPAN_BASELINE}, span lengths {', '.join(map(str, lengths))} "
        f"(compute-bound form: {forms})"
    )


def quartiles(row) -> str:
    if not row or row.get("speedup_q1") is None:
        return ""
    return f"{row['speedup_q1']:.2f}-{row['speedup_q3']:.2f}"


def sweep_markdown(payload: dict) -> list[tuple[str, str]]:
    mi = payload["machine"]
    hardware = _hardware(mi, mi["load_average_1min"], during="the run")
    table = []
    by = {}
    for r in payload["kernels"]:
        by.setdefault((r["method"], r["m"]), {})[r["reading"]] = r
    predicted = {(r["cpu"], r["method"], r["m"]): r["speedup_vs_linear"] for r in payload["model"]}
    cpus = list(dict.fromkeys(r["cpu"] for r in payload["model"]))
    short = {cpu: cpu.split(" (")[0].replace("Intel ", "") for cpu in cpus}
    for (label, m), readings in by.items():
        c, mem = readings.get("compute"), readings.get("memory")
        row = {
            "method": label,
            "m": m,
            "compute Mnormals/s": c["mnormals_per_s"] if c else "",
            f"compute vs {SPAN_BASELINE}": c["speedup_vs_linear"] if c else "",
            "quartiles": quartiles(c),
            "memory Mnormals/s": mem["mnormals_per_s"] if mem else "",
            f"memory vs {SPAN_BASELINE}": mem["speedup_vs_linear"] if mem else "",
            "quartiles ": quartiles(mem),
        }
        for cpu in cpus:
            row[f"model {short[cpu]}"] = predicted.get((cpu, label, m), "")
        table.append(row)
    return [
        ("Hardware", hardware),
        (
            f"Speed-up against {SPAN_BASELINE} (the classic lerp + normalize): measured here "
            "(float32, one paired run per span length, medians of the per-round ratios with their "
            "quartiles; compute-bound = normals consumed in registers, memory-bound = every "
            "normal stored) and predicted by the cost model for each CPU",
            markdown_table(table),
        ),
    ]



def write_summary(out: str, payloads: dict) -> None:
    """`speed_claims.md`: the README table of the claims in `payloads`, with the machine."""
    mi = next(iter(payloads.values()))["machine"]
    loads = [x for p in payloads.values() for x in p["machine"]["load_average_1min"]]
    write_markdown(
        os.path.join(out, "speed_claims.md"),
        f"Speed claims {', '.join(payloads)}: the README table",
        [
            ("Hardware", _hardware(mi, loads)),
            ("", claims_summary(payloads)),
        ],
    )


def read_payloads(out: str, claims) -> tuple[dict, dict | None]:
    """The evidence already in `out`: `({claim: payload}, sweep payload or None)`."""

    def read(name):
        path = os.path.join(out, name)
        if not os.path.exists(path):
            return None
        with open(path) as f:
            return json.load(f)

    payloads = {c: read(f"speed_{c.lower()}.json") for c in claims}
    return {c: p for c, p in payloads.items() if p is not None}, read("speed_sweep.json")


def write_sweep_reports(out: str, payload: dict, *, json_too: bool = True) -> None:
    """The sweep's `speed_sweep.json` (unless `json_too` is False), `.md` and `.png`."""
    if json_too:
        write_json(os.path.join(out, "speed_sweep.json"), payload)
    write_markdown(
        os.path.join(out, "speed_sweep.md"), sweep_title(payload), sweep_markdown(payload)
    )
    plot_sweep(payload, os.path.join(out, "speed_sweep.png"))


def write_claim_reports(out: str, payloads: dict, *, json_too: bool = True) -> None:
    """Per claim `speed_cN.json` (unless `json_too` is False) and `speed_cN.md`, then the
    README table `speed_claims.md`; each figure is printed in one line."""
    for claim, payload in payloads.items():
        name = f"speed_{claim.lower()}"
        if json_too:
            write_json(os.path.join(out, name + ".json"), payload)
        write_markdown(
            os.path.join(out, name + ".md"),
            f"Claim {claim}: speed, three readings",
            claim_markdown(payload),
        )
        for f in figures_of(payload):
            q1, q3 = f.compute_bound_quartiles or (None, None)
            print(
                f"{claim} {f.comparison.name}: compute-bound {_x(f.compute_bound_speedup)}x "
                f"(quartiles {_x(q1)}-{_x(q3)}), memory-bound {_x(f.memory_bound_speedup)}x "
                f"(paper {f.comparison.paper}x)",
                flush=True,
            )
    write_summary(out, payloads)
