"""The one JSON encoding of the project: strict JSON (RFC 8259), with one encoding of the numbers
JSON cannot hold.

JSON has no infinity or NaN, and Python's `json.dumps` writes them as the non-standard
`Infinity` / `NaN` that strict parsers reject. `to_json` instead writes every infinite or
undefined number as `null`, and gives the top-level object a key `"null_reasons"` mapping the
path of each such value (`"max_rel_error"`, `"extrema_errors[3]"`, `"figures[0].paper"`) to a
sentence saying why it has no finite value: by default its kind, `"+infinity"`, `"-infinity"` or
`"undefined (NaN)"`. A reader therefore sees `null` where there is no finite number, and can
tell why from `"null_reasons"`. The command line's `--json` outputs, the results' `to_dict()`
once encoded, and the experiments' result files all use it.
"""

import json
import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

NULL_REASONS = "null_reasons"


def to_python(value: Any, default: Callable[[Any], Any] | None = None) -> Any:
    """`value` as plain Python: numpy / JAX scalars to `int` / `float` / `bool`, arrays to
    (nested) lists, tuples to lists, mapping keys to `str`, recursively. Non-finite floats are
    kept (as `float`): `to_json` encodes them.

    **Arguments:**

    - `value`: any nesting of mappings, lists, tuples, arrays and scalars.
    - `default`: optional hook called first on every value; it returns a replacement (which is
      converted in turn) or `NotImplemented` to leave the value to the rules above.
    """
    if default is not None:
        replaced = default(value)
        if replaced is not NotImplemented:
            return to_python(replaced, default)
    if isinstance(value, Mapping):
        return {str(k): to_python(v, default) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_python(v, default) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if hasattr(value, "__array__") and not isinstance(value, str | bytes):
        return np.asarray(value).tolist()
    return value


def _kind(value: float) -> str:
    if math.isnan(value):
        return "undefined (NaN)"
    return "+infinity" if value > 0 else "-infinity"


def _significant(value: float, digits: int | None) -> float:
    return value if digits is None else float(f"{value:.{digits}g}")


def _strict(value, path: str, reasons: Mapping[str, str], found: dict, digits: int | None):
    if isinstance(value, float):
        if math.isfinite(value):
            return _significant(value, digits)
        key = path.split("[", 1)[0]
        found[path] = reasons.get(path) or reasons.get(key) or _kind(value)
        return None
    if isinstance(value, dict):
        return {
            k: _strict(v, f"{path}.{k}" if path else k, reasons, found, digits)
            for k, v in value.items()
        }
    if isinstance(value, list):
        return [_strict(v, f"{path}[{i}]", reasons, found, digits) for i, v in enumerate(value)]
    return value


def to_json(
    data: Mapping[str, Any],
    reasons: Mapping[str, str] | None = None,
    *,
    significant: int | None = None,
    **kwargs: Any,
) -> str:
    """`data` (a mapping) as strict JSON text: non-finite numbers become `null`, each explained
    under the top-level key `"null_reasons"` (present only when there is one).

    **Arguments:**

    - `data`: the output; values may be Python or numpy numbers, arrays, lists and mappings
      (see `to_python`). It must not have a key `"null_reasons"` of its own.
    - `reasons`: optional explanations, keyed by a value's path (`"max_rel_error"`) or, for
      every element of a list, by the list's key; a value without one is explained by its kind
      (`"+infinity"`, `"-infinity"`, `"undefined (NaN)"`).
    - `significant`: round every finite float to this many significant digits (default: keep
      every digit).
    - `kwargs`: passed to `json.dumps` (for example `indent=2`); `allow_nan` is always False.

    **Returns:**

    The JSON text. Raises `ValueError` if `data` already has a key `"null_reasons"`.
    """
    if NULL_REASONS in data:
        raise ValueError(f"`data` has its own key {NULL_REASONS!r}, which `to_json` writes.")
    found: dict[str, str] = {}
    out = _strict(to_python(dict(data)), "", reasons or {}, found, significant)
    if found:
        out[NULL_REASONS] = found
    return json.dumps(out, allow_nan=False, **kwargs)
