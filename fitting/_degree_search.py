"""The degree search: fit at increasing degree until the error meets a target. One loop for
`remez(..., max_error=)`, `fpminimax(..., max_error=)` and the command line's searches in a
shader's format (which measure the error in that format)."""

import dataclasses
from collections.abc import Callable, Iterable
from typing import Any


@dataclasses.dataclass(frozen=True)
class DegreeSearch:
    """What `search_degree` found.

    - `met`: the first fit whose error is at most `max_error` (`None` if none did).
    - `best`, `best_error`: the fit of smallest error (the lowest degree of those tied) and
      its error (`None`, `inf` where every step was skipped by its lower bound).
    - `rows`: `(degree, error, how)` per step in order, `how` `"fit"` or `"lower bound"` (a
      step skipped because a lower bound on its error is above `max_error`).
    """

    met: Any
    best: Any
    best_error: float
    rows: tuple[tuple[int, float, str], ...]


def search_degree(
    steps: Iterable,
    fit: Callable[[Any], Any],
    *,
    error: Callable[[Any], float],
    degree: Callable[[Any, Any], int],
    max_error: float | None = None,
    lower_bound: Callable[[Any], float] | None = None,
    stop: Callable[[Any], bool] | None = None,
    progress: Callable[[int, float, str, float], None] | None = None,
) -> DegreeSearch:
    """Fit each of `steps` in turn (increasing degree: degrees, or growing lists of allowed
    monomials) until one's error is at most `max_error` (`None`: fit every step).

    **Arguments:**

    - `steps`: the candidates, lowest degree first.
    - `fit(step)`: the fit at that step; `error(fit)`: its error (a float).
    - `degree(step, fit)`: the degree a row reports (`fit` is `None` for a skipped step).
    - `lower_bound(step)`: optional; a step whose bound is above `max_error` is not fitted.
    - `stop(fit)`: optional; `True` where no higher step can do better (the error is at
      float64 rounding level), ending the search.
    - `progress(degree, error, how, fraction done)`: called after each row.
    """
    steps = list(steps)
    rows: list[tuple[int, float, str]] = []
    best, best_error = None, float("inf")

    def record(row, i):
        rows.append(row)
        if progress is not None:
            progress(*row, (i + 1) / len(steps))

    for i, step in enumerate(steps):
        if lower_bound is not None and max_error is not None:
            bound = float(lower_bound(step))
            if bound > max_error:
                record((degree(step, None), bound, "lower bound"), i)
                continue
        result = fit(step)
        value = float(error(result))
        record((degree(step, result), value, "fit"), i)
        if best is None or value < best_error:
            best, best_error = result, value
        if max_error is not None and value <= max_error:
            return DegreeSearch(result, best, best_error, tuple(rows))
        if stop is not None and stop(result):
            break
    return DegreeSearch(None, best, best_error, tuple(rows))
