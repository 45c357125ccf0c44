"""Workarounds for XLA's CPU backend, each in one place with what it works around.

The renderer's programs are written for XLA on CPU (the backend they run on; a GPU build
would want other choices), where four things measured here cost much more than they should:

- `materialize`: XLA fuses a producer into each consumer that gathers from it and
  recomputes the producer per gathered element (a span's ends per fragment, a fragment's
  chain of gathers per pixel); `jax.lax.optimization_barrier` does not hold as a fusion
  barrier on the CPU pipeline (see openxla/xla#20440 and jax-ml/jax#25399 on barriers
  there), so a scatter that writes nothing stands in for it.
- `running_sum`: `jax.lax.associative_scan` compiles to dozens of kernels (one per level of
  its tree; compile time, which a first frame waits for, grows with the kernels), and
  `jnp.cumsum` is slow on long arrays on CPU (jax-ml/jax#28097): two levels of short
  cumsums instead.
- `gather`: a 2-D gather of rows or columns plus the transpose the component-first layout
  needs is 2-3x slower than one 1-D take per row, whose transpose in turn is one scatter-add
  per row, several times slower than one scatter of rows: the forward takes per row, the
  derivative gathers rows (measured here; no upstream issue found).
- `unstack`: the transpose of indexing one row of a `(C, N)` array is a pad of the whole
  array, so a backward pass over its `C` rows moves `C^2 N` numbers; a split transposes to one
  concatenate (no upstream issue found).

Everything here computes the same numbers as the plain JAX it replaces.
"""

import jax
import jax.numpy as jnp
from jaxtyping import Array, Int

# Block length of `running_sum`'s two levels.
_SUM_BLOCK = 128


def running_sum(values: Int[Array, " n"]) -> Int[Array, " n"]:
    """The inclusive running sum of integer `values` (`jnp.cumsum`, the same numbers).

    In two levels: running sums within blocks of 128 values, plus each block's offset (the
    running sum of the block totals). On XLA's CPU backend this is no slower than
    `jnp.cumsum` on long arrays and, unlike `jax.lax.associative_scan` (a few dozen kernels,
    one per level of its tree), compiles to about ten kernels: compile time, which a first
    frame waits for, grows with the kernels of a program."""
    n = values.shape[0]
    if n <= _SUM_BLOCK:
        return jnp.cumsum(values)
    rows = -(-n // _SUM_BLOCK)
    blocks = jnp.pad(values, (0, rows * _SUM_BLOCK - n)).reshape(rows, _SUM_BLOCK)
    within = jnp.cumsum(blocks, axis=1)
    totals = within[:, -1]
    offsets = jnp.cumsum(totals) - totals
    return (within + offsets[:, None]).reshape(-1)[:n]


def unstack(array: Array, axis: int = 0) -> list[Array]:
    """The slices of `array` along `axis`, as a list (`list(array)` for `axis=0`).

    Done with one split, whose transpose is one concatenate; indexing each row instead
    transposes to a pad of the whole array per row."""
    return [
        jnp.squeeze(part, axis) for part in jnp.split(array, array.shape[axis], axis=axis)
    ]


def materialize(tree):
    """The arrays of `tree`, computed into memory at this point of the program.

    A fusion barrier: XLA otherwise fuses a producer into each consumer that gathers from
    it and recomputes the producer per gathered element (a span's ends per fragment, a
    fragment's depth chain per pixel). `jax.lax.optimization_barrier` does not hold on
    XLA's CPU backend (jax 0.10 removes it before fusion), so each array goes through a
    scatter that writes nothing (one index past the end, dropped), which XLA keeps as a
    materialized buffer. Values and derivatives are the identity; scalars pass unchanged."""

    def barrier(leaf):
        if not isinstance(leaf, jax.Array) or leaf.ndim == 0:
            return leaf
        return leaf.at[leaf.shape[0]].set(jnp.zeros((), leaf.dtype), mode="drop")

    return jax.tree_util.tree_map(barrier, tree)


def gather(table: Array, index: Int[Array, " n"]) -> Array:
    """`table[..., index]` for a component-first table `(..., N)`: shape `(..., n)`
    (indices clipped into range, as `jnp.take(..., mode="clip")`).

    Forward: one 1-D `take` per row, which XLA fuses into the consumers (a 2-D gather of
    rows or columns and the transpose the component-first layout needs are 2-3x slower on
    XLA's CPU backend, and the fused takes cost almost nothing). Derivative: a 2-D gather
    of the tangent's rows, whose transpose is one scatter-add of `C`-wide rows; the takes'
    own transpose is `C` separate scatter-adds of `n` values each, which this backend runs
    about 6x slower (36 rows of a million pixels: 900 ms against 140 ms). The same numbers
    either way (each sum is added in index order)."""
    if not jnp.issubdtype(table.dtype, jnp.inexact):
        return _takes(table, index)
    return _gather_rows(table, index)


def _takes(table: Array, index: Array) -> Array:
    flat = table.reshape(-1, table.shape[-1])
    rows = [jnp.take(row, index, mode="clip") for row in unstack(flat)]
    return jnp.stack(rows).reshape(table.shape[:-1] + index.shape)


@jax.custom_jvp
def _gather_rows(table: Array, index: Array) -> Array:
    return _takes(table, index)


@_gather_rows.defjvp
def _gather_rows_jvp(primals, tangents):
    table, index = primals
    tangent, _ = tangents
    flat = tangent.reshape(-1, tangent.shape[-1])
    rows = jnp.take(flat.T, index, axis=0, mode="clip")  # (*index, C): a gather of rows
    return _takes(table, index), jnp.moveaxis(rows, -1, 0).reshape(
        table.shape[:-1] + index.shape
    )
