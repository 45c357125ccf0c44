"""The statuses of `fitting`'s iterative fits, one enumeration that carries its messages.

`RESULTS` extends `optimistix.RESULTS` (itself a `lineax.RESULTS` subclass), as optimistix
extends lineax's: a status is an `equinox.Enumeration` item, so it lives inside `jit` and
`vmap` (batched where the call was), `RESULTS.where` combines statuses, and
`result.error_if(token, pred)` raises its message at run time from inside a compiled program,
which is how `throw=True` works.
"""

import warnings

import numpy as np
import optimistix as optx

_ADVICE_STEPS = (
    "raise max_steps, lower the degree, shorten the domain or fit the absolute instead of the "
    "relative error"
)
_ADVICE_FINITE = "choose a domain on which f is finite and bounded, or lower the degree"

# Two names of optimistix's own statuses get fitting's messages (what they mean for a Remez
# exchange and what to try); equinox warns that a subclass replaces a message, which is the
# point here.
with warnings.catch_warnings():
    warnings.simplefilter("ignore", UserWarning)

    class RESULTS(optx.RESULTS):  # pyright: ignore
        successful = ""
        nonlinear_max_steps_reached = (
            "The Remez exchange did not level the error within `max_steps` iterations; "
            f"{_ADVICE_STEPS}."
        )
        nonfinite = (
            "f, the weight or the levelled linear solve produced inf or NaN (f may be "
            f"unbounded between the samples); {_ADVICE_FINITE}."
        )
        too_few_alternations = (
            "The error of the levelled polynomial has fewer than degree + 2 alternating "
            "extrema on the sampling grid, so the exchange cannot go on (f may oscillate "
            f"faster than the grid resolves, or the solve failed); {_ADVICE_FINITE}."
        )
        worse_than_zero = (
            "The returned polynomial's weighted error max |w (f - p)| is above max |w f|, the "
            "error of p = 0, so it is no approximation: float64 cannot resolve this weighted "
            "problem (a weight spanning many orders of magnitude, such as 1/|f| for a "
            "fast-growing f on a long domain, makes the rounding of w (f - p) larger than w f "
            "itself); shorten the domain, lower the degree, fit the absolute error, or fit a "
            "rescaled function (log f, or f divided by a known factor)."
        )
        unbounded_between_samples = (
            "The levelled error is above every sampled |w f|, which proves that |w f| is "
            "larger between the samples than on them: a singularity or a spike narrower than "
            f"the sampling; {_ADVICE_FINITE}."
        )


def status_names(result: RESULTS) -> np.ndarray:
    """The names of a (possibly batched) status, as a numpy array of strings of its shape."""
    if not isinstance(result, RESULTS):
        raise ValueError(f"Expected a fitting.RESULTS status; got {result!r}.")
    names = {int(item._value): name for name, item in RESULTS._name_to_item.items()}
    values = np.asarray(result._value)
    return np.vectorize(lambda v: names.get(int(v), "unknown"), otypes=[object])(values)


def status_name(result: RESULTS) -> str:
    """The name of an unbatched status, e.g. `"successful"`."""
    names = status_names(result)
    if names.shape != ():
        raise ValueError(
            f"status_name needs an unbatched status; this one has shape {names.shape} (use "
            "status_names)."
        )
    return str(names[()])


def status_message(result: RESULTS) -> str:
    """The message of an unbatched status (empty for `successful`)."""
    status_name(result)  # checks that it is unbatched
    return RESULTS[result]
