"""Problem flags of the renderer's compiled programs, checked outside them.

A check inside a compiled program (`eqx.error_if`) is a host callback, and a program with a
host callback cannot enter JAX's persistent compilation cache. So the programs of `render`
and `antialias` return their problems (capacity overflows) as boolean flags: called eagerly,
the caller raises a `ValueError` naming the counts; traced (inside the user's `jit`), the
flags go through `raise_flags`, a small program of its own that holds the callback.
"""

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Bool


def with_flag_errors(value: Array, flags: Bool[Array, " N"], messages: tuple[str, ...]) -> Array:
    """`value`, tied to an equinox runtime error that says `messages[k]` for the first set
    flag `k` of `flags` (`(N,)`, one message each)."""
    flag = eqx.branched_error_if(
        jnp.zeros((), value.dtype), jnp.any(flags), jnp.argmax(flags), list(messages)
    )
    # Tied to the value by a cheap scalar dependency, so that the check is not dropped.
    return value + 0 * flag


@eqx.filter_jit
def raise_flags(value: Array, flags: Bool[Array, " N"], messages: tuple[str, ...]) -> Array:
    """`with_flag_errors` as a small program of its own (under an outer `jit`, inlined there):
    eager callers of a traced value get one compile, not one per operation."""
    return with_flag_errors(value, flags, messages)
