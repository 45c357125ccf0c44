"""jaxnorm.paper: the reproduction of Voitko & Romanyuk's claims, apart from the library.

- Claims C1-C10 as typed rows (`ClaimRow`, `Verdict`) with their evidence (`claims_table`).
- The worked example of eqs. 1-2 (`worked_example`).
- The accuracy table of every method against float64 SLERP (`accuracy_table`).
- Operation counts read from jaxprs (`count_ops`, `method_op_counts`, `PAPER_OP_COUNTS`), and
  a cost model pricing them with published instruction tables for the paper's CPUs and
  today's (`span_cost`, `point_cost`, `CPU_TABLES`).
- The error bounds of eqs. 8-9 (`claims_c5_c6`, `recovered_domain`).
- The metrics the claims and experiments use (`angle_degrees`, `psnr`) and the "average
  triangle" (`span_statistics`).
- The speed claims' contract (C7-C10): the registry of timed comparisons
  (`SPEED_COMPARISONS`, `SpeedComparison`, `speed_comparisons`, `speed_methods`), the rows
  judged from them (`SPEED_ROWS`), the evidence figure (`SpeedFigure`, `to_dict` /
  `from_dict`) and the evidence shipped with the package (`default_speed_evidence`); the
  timed kernels are `jaxnorm.paper.speed_kernels`.
- The one list of method variants (`INTERPOLATORS`, `NORMALIZERS`, `variant(label)`), and
  `NewtonPrinted`, eq. 4 exactly as printed (an erratum; not for shading).

`import jaxnorm` does not import this package; `import jaxnorm.paper` does.
"""

from .._methods.normalizers import NewtonPrinted as NewtonPrinted
from ..renderer import SpanStatistics as SpanStatistics
from ..renderer import span_statistics as span_statistics
from ._accuracy import AccuracyRow as AccuracyRow
from ._accuracy import accuracy_table as accuracy_table
from ._accuracy import format_table as format_table
from ._claims import DEFAULT_SPEED_EVIDENCE as DEFAULT_SPEED_EVIDENCE
from ._claims import ClaimsTable as ClaimsTable
from ._claims import claims_table as claims_table
from ._cost_model import CORE_2 as CORE_2
from ._cost_model import CPU_TABLES as CPU_TABLES
from ._cost_model import PENTIUM_4 as PENTIUM_4
from ._cost_model import SKYLAKE_AVX2 as SKYLAKE_AVX2
from ._cost_model import SKYLAKE_X_AVX512 as SKYLAKE_X_AVX512
from ._cost_model import CpuCostTable as CpuCostTable
from ._cost_model import InstructionCost as InstructionCost
from ._cost_model import SpanCost as SpanCost
from ._cost_model import point_cost as point_cost
from ._cost_model import predicted_speedup as predicted_speedup
from ._cost_model import price as price
from ._cost_model import span_cost as span_cost
from ._example import worked_example as worked_example
from ._example import worked_example_surface as worked_example_surface
from ._fit_claims import PRINTED_BOUNDS as PRINTED_BOUNDS
from ._fit_claims import claims_c5_c6 as claims_c5_c6
from ._fit_claims import judge as judge
from ._fit_claims import recovered_domain as recovered_domain
from ._method_claims import computed_claims as computed_claims
from ._method_claims import speed_claims as speed_claims
from ._metrics import angle_degrees as angle_degrees
from ._metrics import psnr as psnr
from ._opcount import PAPER_OP_COUNTS as PAPER_OP_COUNTS
from ._opcount import OpCounts as OpCounts
from ._opcount import count_ops as count_ops
from ._opcount import method_op_counts as method_op_counts
from ._opcount import paper_classic_normalize as paper_classic_normalize
from ._rows import ClaimRow as ClaimRow
from ._rows import Verdict as Verdict
from ._speed_claims import judge as judge_speedup
from ._speed_registry import POINT_BASELINE as POINT_BASELINE
from ._speed_registry import SPAN_BASELINE as SPAN_BASELINE
from ._speed_registry import SPEED_COMPARISONS as SPEED_COMPARISONS
from ._speed_registry import SPEED_ROWS as SPEED_ROWS
from ._speed_registry import SpeedComparison as SpeedComparison
from ._speed_registry import SpeedFigure as SpeedFigure
from ._speed_registry import SpeedRow as SpeedRow
from ._speed_registry import claim_labels as claim_labels
from ._speed_registry import default_speed_evidence as default_speed_evidence
from ._speed_registry import speed_comparisons as speed_comparisons
from ._speed_registry import speed_methods as speed_methods
from ._variants import INTERPOLATORS as INTERPOLATORS
from ._variants import NORMALIZERS as NORMALIZERS
from ._variants import variant as variant

__all__ = [
    "NewtonPrinted",
    "SpanStatistics",
    "span_statistics",
    "AccuracyRow",
    "accuracy_table",
    "format_table",
    "DEFAULT_SPEED_EVIDENCE",
    "ClaimsTable",
    "claims_table",
    "CORE_2",
    "CPU_TABLES",
    "PENTIUM_4",
    "SKYLAKE_AVX2",
    "SKYLAKE_X_AVX512",
    "CpuCostTable",
    "InstructionCost",
    "SpanCost",
    "point_cost",
    "predicted_speedup",
    "price",
    "span_cost",
    "worked_example",
    "worked_example_surface",
    "PRINTED_BOUNDS",
    "claims_c5_c6",
    "judge",
    "recovered_domain",
    "computed_claims",
    "speed_claims",
    "angle_degrees",
    "psnr",
    "PAPER_OP_COUNTS",
    "OpCounts",
    "count_ops",
    "method_op_counts",
    "paper_classic_normalize",
    "ClaimRow",
    "Verdict",
    "judge_speedup",
    "POINT_BASELINE",
    "SPAN_BASELINE",
    "SPEED_COMPARISONS",
    "SPEED_ROWS",
    "SpeedComparison",
    "SpeedFigure",
    "SpeedRow",
    "claim_labels",
    "default_speed_evidence",
    "speed_comparisons",
    "speed_methods",
    "INTERPOLATORS",
    "NORMALIZERS",
    "variant",
]
