"""Workarounds for XLA's CPU backend, each in one place with what it works around.

The methods' and the renderer's programs are written for XLA on CPU (the backend they run
on; a GPU build would want other choices), where seven things measured here cost much more
than they should:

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
  array, and XLA's CPU backend does not merge the pads, so a backward pass over its `C` rows
  moves `C^2 N` numbers (twenty such pads took 1.2-1.8 ms each in a render's gradient at
  512²); a split transposes to one concatenate (no upstream issue found). Every component
  read of the methods and the renderer goes through it.
- `scaled`: the backward pass of `s[None] * v` with respect to `s` is a reduction over the
  component axis, which XLA's CPU backend hands to a library kernel an order of magnitude
  slower than the `C - 1` adds it amounts to (12-15 ms for `(3, 512²)` in a render's
  gradient); one product per component instead (no upstream issue found).

- `unfolded`: under `jit`, the arrays a caller closed over (a mesh's normals and faces,
  when a loss moves only its vertices) are constants of the program, and XLA's constant
  folding evaluates the work on them at compile time, element by element in its
  evaluator: 2.5-4.6 s compiling a gradient of an 81920-face mesh, for its normals'
  finiteness test alone (openxla/xla#1652, jax-ml/jax#14655). An optimization barrier on
  them (which XLA does not fold through) leaves that work to run time, where it takes
  microseconds.

- `retain_freed_memory`: XLA's CPU runtime allocates a program's temporary buffers afresh at
  every execution, with `malloc`, mostly on its worker threads. glibc serves an allocation
  above its mmap threshold (which adapts, but never past 32 MiB on 64-bit: `mallopt(3)`,
  `DEFAULT_MMAP_THRESHOLD_MAX`), and on a thread's own arena any above its 64 MiB heap,
  with a fresh `mmap`, and unmaps it on `free`. So a program with more temporaries than
  that (an antialiased 512² frame, every 1024² frame, any gradient at 512²) has the kernel
  zero-fill each of its 4 KiB pages again on every run (a 320-face icosphere: 9600 page
  faults an antialiased frame at 512², 38000 at 1024², 37000 a gradient at 512²), up to 3x
  the frame's time here. Keeping
  freed memory, in one arena, serves the next run from the same pages (no upstream issue
  found; jemalloc and tcmalloc, the usual `LD_PRELOAD` remedy, keep freed memory too).

- `classic_emitters`: XLA 0.10's CPU backend emits each fusion with its MLIR fusion emitters
  by default, which compile the renderer's programs in about twice the time its classic
  loop emitters take (a 5120-face frame at 512²: 5.6 against 3.7 s, its gradient 16.6
  against 10.3 s), and run the warm frame about as fast, or up to 1.5x slower. A process that
  runs its programs once (a command's image) asks for the classic ones; later XLA has only
  the fusion emitters (openxla/xla#48001) and aborts on the flag.

Everything here computes the same numbers as the plain JAX it replaces, but for
`classic_emitters`, whose programs compute the same operations in IEEE arithmetic (rounding
may differ where one emitter contracts a multiply-add the other does not).
"""

import contextlib
import ctypes
import ctypes.util
import functools
import importlib.metadata
import os
import platform

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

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


def scaled(s: Float[Array, "..."], v: Float[Array, "C ..."]) -> Float[Array, "C ..."]:
    """`s[None] * v`: each component of the component-first `v` times the per-vector scalar
    `s`, as one product per component (the same numbers), so that the derivative with
    respect to `s` is `C - 1` adds over `unstack(v)` rather than a reduction."""
    return jnp.stack([s * part for part in unstack(v)])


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


def unfolded(tree):
    """`tree` with its arrays passed through one `jax.lax.optimization_barrier`, so that XLA
    does not constant-fold the work on those that are constants of the program (see the
    module notes; under a trace, an array made from a closed-over value is a tracer that
    lowers to a constant, so every array goes through). For use under `jit`, where the
    barrier is part of the traced program; values and derivatives are unchanged."""
    leaves, structure = jax.tree_util.tree_flatten(tree)
    arrays = [
        k for k, leaf in enumerate(leaves)
        if isinstance(leaf, (jax.Array, np.ndarray)) and np.ndim(leaf) > 0
    ]
    if not arrays:
        return tree
    barred = jax.lax.optimization_barrier(tuple(jnp.asarray(leaves[k]) for k in arrays))
    for k, leaf in zip(arrays, barred):
        leaves[k] = leaf
    return jax.tree_util.tree_unflatten(structure, leaves)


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


# `mallopt(3)`'s parameters and the largest value it takes (an `int`).
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_M_ARENA_MAX = -8
_LARGEST_THRESHOLD = 2**31 - 1
RETAIN_ENV = "JAXNORM_RETAIN_FREED_MEMORY"


@functools.cache
def retain_freed_memory() -> bool:
    """Make glibc's `malloc` keep freed blocks of up to 2 GiB for reuse instead of returning
    them to the kernel, and serve every thread from one arena (`mallopt(3)`: the mmap and
    trim thresholds at 2 GiB, `M_ARENA_MAX` 1), once per process; whether it is in effect.

    `jaxnorm.renderer` calls it when imported. XLA's CPU runtime allocates every program's
    temporaries afresh at each execution, mostly on its worker threads; above glibc's 32 MiB
    cap, or a thread arena's 64 MiB heap, each execution then page-faults through fresh,
    zero-filled pages (see the module notes). The one arena applies to threads that have not
    allocated yet: import jaxnorm before running JAX computations (importing jax alone
    starts no thread). The cost: the process keeps the peak of its freed heap resident (as
    jemalloc and tcmalloc do) until it exits or `release_freed_memory` gives it back. Off with
    `JAXNORM_RETAIN_FREED_MEMORY=0`; a no-op (`False`) where the C library is not glibc."""
    if os.environ.get(RETAIN_ENV, "1") == "0":
        return False
    libc = _glibc()
    if libc is None:
        return False
    mallopt = libc.mallopt
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    return bool(
        mallopt(_M_MMAP_THRESHOLD, _LARGEST_THRESHOLD)
        and mallopt(_M_TRIM_THRESHOLD, _LARGEST_THRESHOLD)
        and mallopt(_M_ARENA_MAX, 1)
    )


def release_freed_memory() -> bool:
    """Give the freed memory that `retain_freed_memory` keeps back to the kernel now
    (`malloc_trim(3)`), for a long-lived process done with its large frames; whether glibc
    released any. The next large program then page-faults its temporaries in once more.
    `False` where the C library is not glibc."""
    libc = _glibc()
    if libc is None:
        return False
    libc.malloc_trim.argtypes = (ctypes.c_size_t,)
    libc.malloc_trim.restype = ctypes.c_int
    return bool(libc.malloc_trim(0))


@functools.cache
def _glibc() -> ctypes.CDLL | None:
    if platform.libc_ver()[0] != "glibc":
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        libc.mallopt, libc.malloc_trim  # noqa: B018 (both present: glibc)
    except (OSError, AttributeError):
        return None
    return libc


CLASSIC_EMITTERS_FLAG = "--xla_cpu_use_fusion_emitters=false"


def has_classic_emitters() -> bool:
    """Whether this XLA knows `CLASSIC_EMITTERS_FLAG` (jaxlib 0.10; newer XLA aborts the
    process on the unknown flag, openxla/xla#48001)."""
    return importlib.metadata.version("jaxlib").startswith("0.10.")


@contextlib.contextmanager
def classic_emitters():
    """Within the block, `XLA_FLAGS` asks for XLA's classic loop emitters where this XLA has
    them and the caller's `XLA_FLAGS` does not choose (see the module notes). XLA reads the
    variable once, when the process makes its CPU backend (its first computation), so this
    takes effect only for a block that makes it, as a command's process does; afterwards the
    variable is put back (processes started later see the caller's)."""
    previous = os.environ.get("XLA_FLAGS")
    chosen = previous is not None and "xla_cpu_use_fusion_emitters" in previous
    if not chosen and has_classic_emitters():
        os.environ["XLA_FLAGS"] = f"{previous or ''} {CLASSIC_EMITTERS_FLAG}".strip()
    try:
        yield
    finally:
        if previous is None:
            os.environ.pop("XLA_FLAGS", None)
        else:
            os.environ["XLA_FLAGS"] = previous
