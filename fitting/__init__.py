"""fitting: minimax (Remez) and Chebyshev polynomial fitting of scalar JAX functions, rigorous
error bounds, coefficient quantisation and recovery of an unstated fitting interval.

Independent of `jaxnorm`: it fits any scalar JAX-traceable function.
"""

from ._bounds import CertifiedBound as CertifiedBound
from ._bounds import ErrorBounds as ErrorBounds
from ._bounds import Float32Error as Float32Error
from ._bounds import certified_bound as certified_bound
from ._bounds import error_bounds as error_bounds
from ._bounds import float32_error as float32_error
from ._bounds import float32_grid as float32_grid
from ._chebyshev import ChebyshevFit as ChebyshevFit
from ._chebyshev import chebyshev_interpolant as chebyshev_interpolant
from ._chebyshev import chebyshev_series as chebyshev_series
from ._chebyshev import from_monomial as from_monomial
from ._chebyshev import to_monomial as to_monomial
from ._degree_search import DegreeSearch as DegreeSearch
from ._degree_search import search_degree as search_degree
from ._domain import RECOVERY_METHODS as RECOVERY_METHODS
from ._domain import DomainRecovery as DomainRecovery
from ._domain import recover_domain as recover_domain
from ._expr import Expr as Expr
from ._expr import parse_constant as parse_constant
from ._format_error import FormatEvaluation as FormatEvaluation
from ._format_error import format_error as format_error
from ._format_error import horner_rounding_bound as horner_rounding_bound
from ._formats import AbstractFloatingFormat as AbstractFloatingFormat
from ._formats import AbstractFormat as AbstractFormat
from ._formats import BFloat16 as BFloat16
from ._formats import Decimal as Decimal
from ._formats import Fixed as Fixed
from ._formats import Float16 as Float16
from ._formats import Float32 as Float32
from ._formats import Float64 as Float64
from ._formats import evaluation_format as evaluation_format
from ._formats import horner_source as horner_source
from ._fpminimax import FormatFit as FormatFit
from ._fpminimax import fpminimax as fpminimax
from ._json import to_json as to_json
from ._json import to_python as to_python
from ._linear_minimax import AbstractBasis as AbstractBasis
from ._linear_minimax import ChebyshevBasis as ChebyshevBasis
from ._linear_minimax import LinearMinimax as LinearMinimax
from ._linear_minimax import MonomialBasis as MonomialBasis
from ._linear_minimax import found_error as found_error
from ._linear_minimax import linear_minimax as linear_minimax
from ._polynomial import clenshaw_in_format as clenshaw_in_format
from ._polynomial import horner as horner
from ._polynomial import horner_in_format as horner_in_format
from ._polynomial import pointwise_errors as pointwise_errors
from ._polynomial import polynomial_values as polynomial_values
from ._quantize import QuantizedFit as QuantizedFit
from ._quantize import best_quantized as best_quantized
from ._rational import RationalMinimax as RationalMinimax
from ._rational import rational_minimax as rational_minimax
from ._remez import SEARCH_MAX_DEGREE as SEARCH_MAX_DEGREE
from ._remez import MinimaxResult as MinimaxResult
from ._remez import remez as remez
from ._remez import remez_batch as remez_batch
from ._result import AbstractResult as AbstractResult
from ._schemes import AbstractScheme as AbstractScheme
from ._schemes import Estrin as Estrin
from ._schemes import Horner as Horner
from ._schemes import Quotient as Quotient
from ._schemes import ShaderCode as ShaderCode
from ._schemes import evaluate_in_format as evaluate_in_format
from ._schemes import shader_code as shader_code
from ._singularity import Singularity as Singularity
from ._singularity import find_singularity as find_singularity
from ._singularity import on_domain as on_domain
from ._status import RESULTS as RESULTS
from ._status import status_names as status_names

__all__ = [
    "CertifiedBound",
    "ErrorBounds",
    "Float32Error",
    "certified_bound",
    "error_bounds",
    "float32_error",
    "float32_grid",
    "ChebyshevFit",
    "chebyshev_interpolant",
    "chebyshev_series",
    "from_monomial",
    "to_monomial",
    "RECOVERY_METHODS",
    "DegreeSearch",
    "search_degree",
    "DomainRecovery",
    "recover_domain",
    "Expr",
    "parse_constant",
    "FormatEvaluation",
    "clenshaw_in_format",
    "format_error",
    "horner_in_format",
    "horner_rounding_bound",
    "AbstractFloatingFormat",
    "AbstractFormat",
    "BFloat16",
    "Decimal",
    "Fixed",
    "Float16",
    "Float32",
    "Float64",
    "FormatFit",
    "fpminimax",
    "AbstractBasis",
    "ChebyshevBasis",
    "LinearMinimax",
    "MonomialBasis",
    "found_error",
    "linear_minimax",
    "to_json",
    "to_python",
    "horner",
    "pointwise_errors",
    "polynomial_values",
    "QuantizedFit",
    "best_quantized",
    "MinimaxResult",
    "RationalMinimax",
    "rational_minimax",
    "remez",
    "remez_batch",
    "AbstractResult",
    "AbstractScheme",
    "Estrin",
    "Horner",
    "Quotient",
    "evaluate_in_format",
    "ShaderCode",
    "shader_code",
    "Singularity",
    "find_singularity",
    "on_domain",
    "RESULTS",
    "status_names",
    "evaluation_format",
    "horner_source",
    "SEARCH_MAX_DEGREE",
]
