"""The one result convention of `fitting`: every function returns a final `AbstractResult`.

A result is a frozen `equinox.Module` (a pytree: a result computed under `jit` or `vmap` keeps
its arrays, batched where the call was), read by attribute, and turned into JSON-ready Python
values by `to_dict()`. No function returns a dict, a tuple of numbers or a bare array.
"""

import dataclasses
from typing import Any

import equinox as eqx
import numpy as np

from ._status import RESULTS, status_names


def _plain(value: Any) -> Any:
    if isinstance(value, AbstractResult):
        return value.to_dict()
    if isinstance(value, RESULTS):
        names = status_names(value)
        return str(names[()]) if names.shape == () else names.tolist()
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "__array__") and not isinstance(value, (str, bytes)):
        return np.asarray(value).tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


class AbstractResult(eqx.Module):
    """Base of every result `fitting` returns (`MinimaxResult`, `ChebyshevFit`,
    `ErrorBounds`, `CertifiedBound`, `QuantizedFit`, `DomainRecovery`,
    `FormatEvaluation`, `FormatFit`, `LinearMinimax`)."""

    def to_dict(self) -> dict[str, Any]:
        """Every field as plain Python (arrays to lists or numbers, statuses to their names,
        nested results to dicts), ready for `json.dumps`."""
        return {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)}
