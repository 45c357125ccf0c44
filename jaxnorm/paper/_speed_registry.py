"""The speed claims' contract: which comparisons are timed, what each evidence figure holds, and
where the evidence is.

`experiments/speed_claims.py` times the comparisons of `SPEED_COMPARISONS` and writes one
`SpeedFigure.to_dict()` per comparison into `speed_c7.json` ... `speed_c10.json`;
`jaxnorm claims` (through `speed_claim_rows`) reads them back with `SpeedFigure.from_dict` and
judges the rows of `SPEED_ROWS`. Both sides take the keys, the methods compared and the paper's
figures from here, so neither can drift from the other; a figure whose comparison is not the
registry's (other methods, another paper figure) is not evidence for it.

Every comparison is `t(slow) / t(fast)`, float32. Its `slow` and `fast` are labels of
`speed_methods(geometry)`: for `"span"` the interpolators timed on spans of the measured average
triangle, for `"point"` single normals of a span (the midpoint, the dichotomy's n-th halving).
The spans' baseline is `linear[unscaled]`, the paper's classic lerp + normalize as eq. 2 writes
it (`Linear(scaled=False)`): the library's default `Linear()` scales before squaring for
robustness, which costs 2-3x in registers on XLA CPU and would flatter every method compared
against it.

Evidence ships with the package: a wheel carries the `speed_c*.json` of `experiments/results`
(`pyproject.toml`), so an installed copy judges C7-C10 from the figures of the source tree it was
built from; a source checkout reads `experiments/results` itself (`default_speed_evidence`).
"""

import dataclasses
import importlib.resources
import math
import pathlib
from collections.abc import Callable, Mapping
from typing import Any, Literal

import jax.numpy as jnp

import jaxnorm

from ._cost_model import CPU_TABLES, point_cost, span_cost
from ._variants import INTERPOLATORS

Geometry = Literal["span", "point"]
GEOMETRIES: tuple[str, ...] = ("span", "point")
SPEED_CLAIMS: tuple[str, ...] = ("C7", "C8", "C9", "C10")

HALVINGS = 6  # the dichotomy's default depth: N_(1/2^6)
SPAN_BASELINE = jaxnorm.Linear(scaled=False).label  # "linear[unscaled]"
POINT_BASELINE = "classic midpoint normalize(Nl + Nr)"
_CHAIN = f"N_(1/2^{HALVINGS})"

# Where a wheel puts the evidence (pyproject.toml) and where a checkout keeps it.
PACKAGED_EVIDENCE = "speed_evidence"
CHECKOUT_EVIDENCE = pathlib.Path("experiments") / "results"


def default_speed_evidence() -> pathlib.Path:
    """The folder the speed claims are judged from by default: the evidence shipped in this
    package (`jaxnorm/paper/speed_evidence/`, copied from `experiments/results` when the wheel is
    built), or, in a source checkout without it, the checkout's `experiments/results`."""
    packaged = importlib.resources.files(__package__) / PACKAGED_EVIDENCE
    if packaged.is_dir():
        return pathlib.Path(str(packaged))
    return pathlib.Path(__file__).resolve().parents[2] / CHECKOUT_EVIDENCE


def evidence_file(claim: str) -> str:
    """The evidence file's name of `claim` (`"C7"` -> `"speed_c7.json"`)."""
    if claim not in SPEED_CLAIMS:
        raise ValueError(f"No speed claim {claim!r}; the speed claims are {SPEED_CLAIMS}.")
    return f"speed_{claim.lower()}.json"


# ------------------------------------------------------------------------------ the methods
def _midpoint(factor: jaxnorm.AbstractFactor) -> Callable:
    # eq. 11's midpoint (Nl + Nr) / sqrt(2 + z), z = 2 Nl.Nr: the library's bisector, as printed
    # (no antiparallel guard; neither has the classic normalize(Nl + Nr) it is compared with)
    bisector = jaxnorm.Quadratic(factor).bisector

    def normal(na, nb):
        z = 2 * (na[0] * nb[0] + na[1] * nb[1] + na[2] * nb[2])
        return bisector(na, nb, z, antiparallel=False)[0]

    return normal


def _at_chain_end(method: jaxnorm.AbstractInterpolator) -> Callable:
    # the normal at t = 1/2^HALVINGS of the span: where the dichotomy's halving chain ends
    def normal(na, nb):
        return method(na, nb, jnp.full(na.shape[1:], 2.0**-HALVINGS, na.dtype))

    return normal


def speed_methods(geometry: Geometry) -> dict[str, Any]:
    """label -> method, for the comparisons of `geometry`.

    - `"span"`: every interpolator of `jaxnorm.paper.INTERPOLATORS` by its own label, the
      baseline `linear[unscaled]` (`Linear(scaled=False)`) in place of the library's `linear`.
    - `"point"`: `normal(na, nb)` functions, component-first `(3, S) -> (3, S)`: the classic
      midpoint `normalize(Nl + Nr)` (eq. 2 as printed), eq. 11's midpoint with the exact factor
      and with eq. 9, and the normal at `t = 1/2^6` of the dichotomy (exact, eq. 9) and of
      `linear[unscaled]` (labels `"<method label> N_(1/2^6)"`).
    """
    if geometry == "span":
        methods = {}
        for method in INTERPOLATORS:
            if method.label == jaxnorm.Linear().label:
                method = jaxnorm.Linear(scaled=False)
            methods[method.label] = method
        return methods
    if geometry == "point":
        exact = jaxnorm.Exact(scaled=False)  # eq. 2 as the paper writes it
        chain = (
            jaxnorm.Dichotomy(depth=HALVINGS),
            jaxnorm.Dichotomy(jaxnorm.EQ9, depth=HALVINGS),
            jaxnorm.Linear(scaled=False),
        )
        return {
            POINT_BASELINE: lambda na, nb: exact(na + nb),
            "eq. 11 midpoint": _midpoint(jaxnorm.ExactFactor()),
            "eq. 11 midpoint[eq9]": _midpoint(jaxnorm.EQ9),
            **{f"{m.label} {_CHAIN}": _at_chain_end(m) for m in chain},
        }
    raise ValueError(f"`geometry` must be one of {GEOMETRIES}; got {geometry!r}.")


# -------------------------------------------------------------------------- the comparisons
def _number(value: Any, name: str) -> float | None:
    # A number of the evidence: JSON numbers, or null where it had no finite value.
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"`{name}` must be a number or null; got {value!r}.")
    return float(value) if math.isfinite(value) else None


def _pair(value: Any, name: str) -> tuple[float | None, float | None] | None:
    if value is None:
        return None
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise ValueError(f"`{name}` must be a pair of numbers; got {value!r}.")
    return _number(value[0], name), _number(value[1], name)


def _field(data: Mapping[str, Any], name: str) -> Any:
    if name not in data:
        raise ValueError(f"the figure has no `{name}`")
    return data[name]


@dataclasses.dataclass(frozen=True)
class SpeedComparison:
    """One timed comparison `t(slow) / t(fast)` of a speed claim.

    - `key`: the comparison's name in its claim's evidence file (unique within the claim: C10
      repeats comparisons of C7 and C8 against its own figure).
    - `claim`: the claim it belongs to, `"C7"` ... `"C10"`.
    - `name`: what it compares, in words.
    - `paper`: the paper's speed-up for it (a ratio, > 0).
    - `slow`, `fast`: labels of `speed_methods(geometry)`.
    - `geometry`: `"span"` (spans of the average triangle) or `"point"` (single normals).
    """

    key: str
    claim: str
    name: str
    paper: float
    slow: str
    fast: str
    geometry: Geometry

    def __post_init__(self):
        if self.claim not in SPEED_CLAIMS:
            raise ValueError(f"`claim` must be one of {SPEED_CLAIMS}; got {self.claim!r}.")
        if self.geometry not in GEOMETRIES:
            raise ValueError(f"`geometry` must be one of {GEOMETRIES}; got {self.geometry!r}.")
        if not (isinstance(self.paper, int | float) and self.paper > 0):
            raise ValueError(f"`paper` must be a positive speed-up; got {self.paper!r}.")

    def methods(self) -> tuple[Any, Any]:
        """The slow and the fast method (`speed_methods(geometry)`)."""
        methods = speed_methods(self.geometry)
        return methods[self.slow], methods[self.fast]

    def predicted(self, m: int) -> dict[str, dict[str, Any]]:
        """The cost model's speed-up `t(slow) / t(fast)` on every CPU table of
        `jaxnorm.paper.CPU_TABLES`, by table name: `{"era", "speedup", "cycles_per_pixel":
        [slow, fast], "speedup_throughput_bound", "speedup_latency_bound"}`, for spans of `m`
        pixels (`"span"`) or single normals (`"point"`, `m` unused)."""
        slow, fast = self.methods()
        out = {}
        for cpu in CPU_TABLES:
            if self.geometry == "span":
                a, b = span_cost(slow, m, cpu), span_cost(fast, m, cpu)
            else:
                a, b = point_cost(slow, cpu), point_cost(fast, cpu)
            out[cpu.name] = {
                "era": cpu.era,
                "speedup": a.cycles_per_pixel / b.cycles_per_pixel,
                "cycles_per_pixel": [a.cycles_per_pixel, b.cycles_per_pixel],
                "speedup_throughput_bound": a.throughput_cycles / b.throughput_cycles,
                "speedup_latency_bound": a.latency_cycles / b.latency_cycles,
            }
        return out

    def to_dict(self) -> dict[str, Any]:
        """The comparison as it is written into each evidence figure."""
        return {
            "key": self.key,
            "claim": self.claim,
            "comparison": self.name,
            "paper": self.paper,
            "slow": self.slow,
            "fast": self.fast,
            "geometry": self.geometry,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "SpeedComparison":
        """The comparison of an evidence figure (`to_dict`'s keys); raises `ValueError` naming a
        missing or malformed field."""
        paper = _number(_field(data, "paper"), "paper")
        return cls(
            str(_field(data, "key")),
            str(_field(data, "claim")),
            str(_field(data, "comparison")),
            paper if paper is not None else math.nan,
            str(_field(data, "slow")),
            str(_field(data, "fast")),
            _field(data, "geometry"),
        )


def _c10(key: str, label: str) -> SpeedComparison:
    return SpeedComparison(
        f"average_linear_vs_{key}",
        "C10",
        f"average triangle, {SPAN_BASELINE} vs {label}",
        1.7,
        SPAN_BASELINE,
        label,
        "span",
    )


SPEED_COMPARISONS: tuple[SpeedComparison, ...] = (
    SpeedComparison(
        "chain_exact_vs_eq9",
        "C7",
        f"halving chain {_CHAIN}, exact 1/sqrt vs eq. 9",
        2.5,
        f"dichotomy {_CHAIN}",
        f"dichotomy[eq9] {_CHAIN}",
        "point",
    ),
    SpeedComparison(
        "chain_linear_vs_eq9",
        "C7",
        f"{_CHAIN}, classic lerp + normalize vs eq. 9",
        2.5,
        f"{SPAN_BASELINE} {_CHAIN}",
        f"dichotomy[eq9] {_CHAIN}",
        "point",
    ),
    SpeedComparison(
        "average_exact_vs_eq9",
        "C7",
        "average triangle, dichotomy exact vs eq. 9",
        2.5,
        "dichotomy",
        "dichotomy[eq9]",
        "span",
    ),
    SpeedComparison(
        "average_linear_vs_dichotomy_eq9",
        "C7",
        f"average triangle, classic lerp + normalize ({SPAN_BASELINE}) vs dichotomy[eq9]",
        2.5,
        SPAN_BASELINE,
        "dichotomy[eq9]",
        "span",
    ),
    SpeedComparison(
        "midpoint_classic_vs_eq11_eq9",
        "C8",
        "midpoint, normalize(Nl + Nr) vs eq. 11 with eq. 9",
        2.5,
        POINT_BASELINE,
        "eq. 11 midpoint[eq9]",
        "point",
    ),
    SpeedComparison(
        "midpoint_eq11_exact_vs_eq9",
        "C8",
        "midpoint, eq. 11 exact vs eq. 11 with eq. 9",
        2.5,
        "eq. 11 midpoint",
        "eq. 11 midpoint[eq9]",
        "point",
    ),
    SpeedComparison(
        "average_linear_vs_quadratic_eq9",
        "C8",
        f"average triangle, {SPAN_BASELINE} vs quadratic[eq9]",
        2.8,
        SPAN_BASELINE,
        "quadratic[eq9]",
        "span",
    ),
    SpeedComparison(
        "average_direct_vs_recurrence",
        "C9",
        "average triangle, eq. 12 direct vs eq. 13 recurrence",
        1.7,
        "spherical",
        "spherical_recurrence",
        "span",
    ),
    _c10("quadratic_eq9", "quadratic[eq9]"),
    _c10("dichotomy_eq9", "dichotomy[eq9]"),
    _c10("spherical_recurrence", "spherical_recurrence"),
)


def speed_comparisons(claim: str) -> tuple[SpeedComparison, ...]:
    """The comparisons of one speed claim, in the registry's order."""
    evidence_file(claim)  # validates the claim
    return tuple(c for c in SPEED_COMPARISONS if c.claim == claim)


def speed_comparison(claim: str, key: str) -> SpeedComparison:
    """The registry's comparison `key` of `claim`."""
    for c in speed_comparisons(claim):
        if c.key == key:
            return c
    known = [c.key for c in speed_comparisons(claim)]
    raise ValueError(f"No speed comparison {key!r} in {claim}; it has {known}.")


def claim_labels(claim: str, geometry: Geometry) -> list[str]:
    """The method labels of `geometry` that `claim`'s comparisons time, sorted."""
    comparisons = [c for c in speed_comparisons(claim) if c.geometry == geometry]
    return sorted({c.slow for c in comparisons} | {c.fast for c in comparisons})


@dataclasses.dataclass(frozen=True)
class SpeedRow:
    """One row of the claims table judged from one comparison: `id` (`"C7"`, `"C8
    (midpoint)"`), the comparison's `claim` and `key`, the paper's `statement`, and the
    `definition` of the measured ratio in words. C10 is judged from all of its claim's
    comparisons (`C10_STATEMENT`)."""

    id: str
    claim: str
    key: str
    statement: str
    definition: str

    @property
    def comparison(self) -> SpeedComparison:
        return speed_comparison(self.claim, self.key)


SPEED_ROWS: tuple[SpeedRow, ...] = (
    SpeedRow(
        "C7",
        "C7",
        "chain_exact_vs_eq9",
        "with eq. 9 the time to compute N_(1/2^n) in the dichotomy drops 2.5x against the classic "
        "implementation",
        "t(dichotomy, exact 1/sqrt(2 + z)) / t(dichotomy, eq. 9), the halving chain to N_(1/2^6)",
    ),
    SpeedRow(
        "C7 (vs classic normalization)",
        "C7",
        "average_linear_vs_dichotomy_eq9",
        "with eq. 9 the dichotomy computes normals 2.5x faster than classic lerp + normalize",
        f"t({SPAN_BASELINE}) / t(dichotomy, eq. 9), spans of the measured average triangle",
    ),
    SpeedRow(
        "C8 (midpoint)",
        "C8",
        "midpoint_classic_vs_eq11_eq9",
        "with a degree-2 polynomial factor the midpoint normal of eq. 11 is more than 2.5x faster "
        "than the classic implementation",
        "t(normalize(Nl + Nr)) / t((Nl + Nr) p(z), eq. 11 with eq. 9)",
    ),
    SpeedRow(
        "C8 (average triangle)",
        "C8",
        "average_linear_vs_quadratic_eq9",
        "quadratic interpolation computes the normals of an average triangle 2.8x faster than the "
        "classic implementation",
        f"t({SPAN_BASELINE}) / t(quadratic, eq. 9 factor), spans of the measured average triangle",
    ),
    SpeedRow(
        "C9 (speed)",
        "C9",
        "average_direct_vs_recurrence",
        "the recurrence (eq. 13) is 1.7x faster per average triangle than evaluating the angular "
        "interpolation directly (eq. 12)",
        "t(spherical, eq. 12) / t(spherical_recurrence, eq. 13), average-triangle spans",
    ),
)
C10_STATEMENT = (
    "the best methods (quadratic, spherical-angular, dichotomy) speed normal computation up "
    "1.7-2.8x against classic normalization"
)


# ------------------------------------------------------------------------------ the figures
@dataclasses.dataclass(frozen=True)
class SpeedFigure:
    """The evidence of one comparison: its three readings, as one evidence figure.

    - `comparison`: the `SpeedComparison` measured.
    - `m`: span length in pixels (1 for single normals).
    - `compute_bound_speedup`, `compute_bound_quartiles`: the paired speed-up with the normals
      consumed in registers (the verdict's reading): median and quartiles over the rounds of
      the per-round ratio; None where it had no finite value.
    - `memory_bound_speedup`, `memory_bound_quartiles`: the same with every normal stored.
    - `model`: the cost model's prediction per CPU table name: `{"era": "then" | "now",
      "speedup": float, ...}` (further keys kept as written).
    - `renderer`: the readings inside the renderer (`frame_speedup`, `normal_stage_speedup`,
      `normal_stage_share_of_frame`, ...), or None where the renderer did not run both.
    - `timing`: what else the run recorded about the timing (rounds, milliseconds, ...).
    """

    comparison: SpeedComparison
    m: int
    compute_bound_speedup: float | None
    compute_bound_quartiles: tuple[float | None, float | None] | None
    memory_bound_speedup: float | None
    memory_bound_quartiles: tuple[float | None, float | None] | None
    model: dict[str, dict[str, Any]]
    renderer: dict[str, Any] | None = None
    timing: dict[str, Any] = dataclasses.field(default_factory=dict)

    def model_speedups(self, era: str) -> dict[str, float]:
        """CPU table name -> predicted speed-up, for the tables of `era` (`"then"`: the
        paper's CPUs, `"now"`: today's)."""
        return {cpu: v["speedup"] for cpu, v in self.model.items() if v.get("era") == era}

    def to_dict(self) -> dict[str, Any]:
        """The figure as written into the evidence file (non-finite numbers are left to the
        strict encoder, `fitting.to_json`, which writes them as null)."""
        out = {
            **self.comparison.to_dict(),
            "m": self.m,
            "compute_bound_speedup": self.compute_bound_speedup,
            "compute_bound_quartiles": _list(self.compute_bound_quartiles),
            "memory_bound_speedup": self.memory_bound_speedup,
            "memory_bound_quartiles": _list(self.memory_bound_quartiles),
            **self.timing,
            "model": self.model,
        }
        if self.renderer is not None:
            out["renderer"] = self.renderer
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "SpeedFigure":
        """The figure of an evidence file; raises `ValueError` naming a missing or malformed
        field. Numbers written as null (no finite value) read as None."""
        comparison = SpeedComparison.from_dict(data)
        model = _field(data, "model")
        if not isinstance(model, Mapping) or not all(
            isinstance(v, Mapping) and "era" in v and "speedup" in v for v in model.values()
        ):
            raise ValueError(f"`model` must map CPU names to {{era, speedup}}; got {model!r}")
        model = {
            str(cpu): {**v, "speedup": _number(v["speedup"], f"model[{cpu}].speedup")}
            for cpu, v in model.items()
        }
        renderer = data.get("renderer")
        if renderer is not None:
            if not isinstance(renderer, Mapping):
                raise ValueError(f"`renderer` must be a mapping; got {renderer!r}")
            renderer = dict(renderer)
            for key in ("frame_speedup", "normal_stage_speedup", "normal_stage_share_of_frame"):
                if key in renderer:
                    renderer[key] = _number(renderer[key], f"renderer.{key}")
        known = {f.name for f in dataclasses.fields(cls)} | set(comparison.to_dict())
        m = _field(data, "m")
        if isinstance(m, bool) or not isinstance(m, int) or m < 1:
            raise ValueError(f"`m` must be a positive int; got {m!r}")
        return cls(
            comparison,
            m,
            _number(_field(data, "compute_bound_speedup"), "compute_bound_speedup"),
            _pair(data.get("compute_bound_quartiles"), "compute_bound_quartiles"),
            _number(_field(data, "memory_bound_speedup"), "memory_bound_speedup"),
            _pair(data.get("memory_bound_quartiles"), "memory_bound_quartiles"),
            model,
            renderer,
            {k: v for k, v in data.items() if k not in known},
        )


def _list(pair):
    return None if pair is None else list(pair)
