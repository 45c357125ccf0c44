"""The one result convention of `fitting`: every function returns a final `AbstractResult`.

A result is a frozen `equinox.Module` (a pytree: a result computed under `jit` or `vmap` keeps
its arrays, batched where the call was), read by attribute, and turned into JSON-ready Python
values by `to_dict()`. No function returns a dict, a tuple of numbers or a bare array.
"""

import dataclasses
from typing import Any

import equinox as eqx

from ._json import to_python
from ._status import RESULTS, status_names


def _result_value(value: Any) -> Any:
    # `to_python`'s hook: nested results to dicts, statuses to their names.
    if isinstance(value, AbstractResult):
        return value.to_dict()
    if isinstance(value, RESULTS):
        names = status_names(value)
        return str(names[()]) if names.shape == () else names.tolist()
    return NotImplemented


class AbstractResult(eqx.Module):
    """Base of every result `fitting` returns (`MinimaxResult`, `ChebyshevFit`,
    `ErrorBounds`, `CertifiedBound`, `QuantizedFit`, `DomainRecovery`,
    `FormatEvaluation`, `FormatFit`, `LinearMinimax`)."""

    def to_dict(self) -> dict[str, Any]:
        """Every field as plain Python (arrays to lists or numbers, statuses to their names,
        nested results to dicts; non-finite numbers stay floats), ready for `fitting.to_json`
        (strict JSON, non-finite numbers as `null` with their reasons)."""
        return {
            f.name: to_python(getattr(self, f.name), _result_value)
            for f in dataclasses.fields(self)
        }
