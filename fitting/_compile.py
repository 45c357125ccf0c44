"""Compiling fitting's programs: `fast_compiling`, `eqx.filter_jit` with XLA's quick CPU
options, since compiling is most of the time of a first fit (the programs run in
milliseconds); and `evaluate`, a user's function at many points in one small program of its
own (the only program of a fit that depends on the function)."""

import functools
import os
from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

# XLA's CPU options for fitting's programs: without LLVM optimisation and with the classic loop
# emitters the program compiles about 4x faster (1.2 s instead of 5 s for a degree-8 fit on a
# 2-core machine), which is most of a first fit's time, while it runs a few milliseconds
# slower; the same IEEE operations either way. A GPU or TPU backend ignores them.
_COMPILER_OPTIONS = {
    "xla_backend_optimization_level": 0,
    "xla_cpu_use_fusion_emitters": False,
}


@functools.cache
def _cpu_options() -> dict:
    """The options of `_COMPILER_OPTIONS` this XLA knows, probed once on a tiny program.

    The one workaround left here: XLA's debug options are not a stable API (openxla/xla#17103,
    where XLA's maintainers say so of its performance flags); newer XLAs dropped the classic
    emitters' switch (jaxlib 0.12), and `jax.jit(..., compiler_options=)` with an option this
    XLA does not know fails the compilation rather than ignoring it, with an error type that
    varies by version. No public API lists the options an XLA knows, hence the probe."""
    known = {}
    for name, value in _COMPILER_OPTIONS.items():
        try:
            jax.jit(lambda x: x + 1, compiler_options={name: value}).lower(1.0).compile()
        except Exception:  # noqa: BLE001 - XLA's error type for an unknown option varies
            continue
        known[name] = value
    return known


def _backend() -> str:
    """`"cpu"` where the default backend is the CPU (the quick options apply), else `"other"`."""
    return "cpu" if jax.default_backend() == "cpu" else "other"


def _options(backend: str) -> dict:
    return {"compiler_options": _cpu_options()} if backend == "cpu" else {}


@functools.lru_cache(maxsize=64)
def _compiled_function(fn: Callable, backend: str) -> Callable:
    return jax.jit(fn, **_options(backend))


# Every evaluation of a user's function runs on float64 chunks of one of these lengths (the
# last one padded), so that the many evaluations of an exchange or a search share two
# programs: the short one for the many small evaluations of a search, the long one for grids.
EVALUATION_CHUNKS = (64, 2048)


def function_values(fn: Callable, x: np.ndarray) -> np.ndarray:
    """`fn` at float64 points `x` (1-D), as a numpy array of the same shape and `fn`'s own
    dtype (complex stays complex). A hashable JAX function (`fitting.Expr` is one) is compiled
    once per backend with the quick options, at two chunk lengths; another callable is called
    as it is on each chunk. Raises `ValueError` unless `fn` maps the chunk elementwise."""
    x = np.asarray(x, np.float64)
    n = x.shape[0]
    backend = _backend()
    try:
        compiled = _compiled_function(fn, backend)
    except TypeError:  # unhashable callable
        compiled = fn
    size = EVALUATION_CHUNKS[0] if n <= EVALUATION_CHUNKS[0] else EVALUATION_CHUNKS[1]
    pieces = []
    for start in range(0, max(n, 1), size):
        piece = x[start : start + size]
        padded = np.concatenate([piece, np.full(size - piece.shape[0], piece[-1] if n else 0.0)])
        out = np.asarray(compiled(jnp.asarray(padded, jnp.float64)))
        if out.shape != padded.shape:
            raise ValueError(
                f"`fn` must be scalar and elementwise: fn(x) for x of shape {padded.shape} gave "
                f"shape {out.shape}."
            )
        pieces.append(out[: piece.shape[0]])
    return np.concatenate(pieces)[:n]


def evaluate(fn: Callable, x: np.ndarray) -> np.ndarray:
    """`function_values(fn, x)` as float64; raises `ValueError` if `fn` returns complex
    values."""
    values = function_values(fn, x)
    if np.iscomplexobj(values):
        raise ValueError(f"f must be real; fn returned {values.dtype} values.")
    return values.astype(np.float64, copy=False)


def quick_jit(fn: Callable, **jit_options) -> Callable:
    """`jax.jit(fn, **jit_options)` with the quick CPU options where the default backend is
    the CPU: for functions of array pytrees only (no functions or other static leaves among
    the arguments), with less work per call than `fast_compiling`, for steps called many
    times per fit."""
    programs = {}

    def call(*args, **kwargs):
        backend = _backend()
        program = programs.get(backend)
        if program is None:
            program = programs[backend] = jax.jit(fn, **jit_options, **_options(backend))
        return program(*args, **kwargs)

    call.compiled = programs
    return call


@functools.cache
def _source_key() -> str:
    """A digest of this package's code and the JAX it runs on: exported programs from other
    code are never loaded."""
    import hashlib
    import pathlib

    import jaxlib

    digest = hashlib.sha256(f"{jax.__version__} {jaxlib.__version__}".encode())
    for path in sorted(pathlib.Path(__file__).parent.glob("*.py")):
        digest.update(path.name.encode() + path.read_bytes())
    return digest.hexdigest()[:16]


def _exports_folder():
    """Where exported step programs are kept: beside JAX's persistent compilation cache when
    one is configured (the `jaxnorm` commands configure one), else nowhere."""
    return _exports_folder_of(jax.config.jax_compilation_cache_dir)


@functools.cache
def _exports_folder_of(cache_dir):
    # Once per configured folder, not on every step call: the import and the path.
    import pathlib

    if not cache_dir:
        return None
    try:
        import flatbuffers  # noqa: F401 - JAX's serialization of exported programs needs it
    except ImportError:
        return None
    return pathlib.Path(cache_dir) / "fitting-steps"


def state_jit(fn: Callable) -> Callable:
    """`quick_jit(fn)` for a step `fn(state, *arrays) -> state` that returns a pytree of the
    structure of `state`. Where a persistent compilation cache is configured, the traced and
    lowered program is also kept there (`jax.export`, keyed by this package's code, JAX's
    version, the backend and the arguments' shapes), so that a new process loads it instead
    of tracing and lowering it again, which costs more than loading its compiled executable
    from the cache."""
    traced = quick_jit(fn)
    runners = {}

    def call(state, *arrays):
        folder = _exports_folder()
        if folder is None:
            return traced(state, *arrays)
        backend = _backend()
        leaves, treedef = jax.tree.flatten((state, arrays))
        state_tree = jax.tree.structure(state)
        avals = tuple((np.shape(leaf), str(_dtype(leaf))) for leaf in leaves)
        key = (backend, str(treedef), avals)
        runner = runners.get(key)
        if runner is None:
            runner = runners[key] = _exported_runner(fn, treedef, leaves, key, backend, folder)
        return jax.tree.unflatten(state_tree, runner(*leaves))

    call.compiled = traced.compiled
    return call


def _dtype(leaf) -> np.dtype:
    return leaf.dtype if hasattr(leaf, "dtype") else np.result_type(leaf)


def _exported_runner(fn, treedef, leaves, key, backend, folder) -> Callable:
    import hashlib

    def flat(*flat_leaves):
        state, arrays = jax.tree.unflatten(treedef, flat_leaves)
        return jax.tree.leaves(fn(state, *arrays))

    name = hashlib.sha256(f"{fn.__module__}.{fn.__qualname__} {key}".encode()).hexdigest()
    path = folder / f"{_source_key()}-{name[:24]}.jaxexport"
    exported = None
    if path.exists():
        try:
            exported = jax.export.deserialize(bytearray(path.read_bytes()))
        except Exception:  # noqa: BLE001 - a damaged or foreign file: export anew
            exported = None
    if exported is None:
        specs = [jax.ShapeDtypeStruct(np.shape(leaf), _dtype(leaf)) for leaf in leaves]
        exported = jax.export.export(jax.jit(flat))(*specs)
        try:
            folder.mkdir(parents=True, exist_ok=True)
            partial = path.with_suffix(f".{os.getpid()}.partial")
            partial.write_bytes(exported.serialize())
            partial.replace(path)
        except OSError:
            pass  # a read-only cache: this process keeps its export in memory
    return jax.jit(exported.call, **_options(backend))


def per_function(compute: Callable) -> Callable:
    """`compute(fn, *args)` memoised on its arguments (the last 32) while `fn` is hashable (a
    `fitting.Expr` is; a Python function by identity, as `jax.jit` caches its traces): the
    host's checks and samples of one function on one domain are the same for every degree,
    weight and tolerance fitted to it, and a degree search fits many. Arrays it returns are
    read-only."""
    cached = functools.lru_cache(maxsize=32)(compute)

    @functools.wraps(compute)
    def call(fn, *args):
        try:
            hash(fn)
        except TypeError:
            return compute(fn, *args)
        return cached(fn, *args)

    return call


def read_only(values: np.ndarray) -> np.ndarray:
    values.setflags(write=False)
    return values


def fast_compiling(body: Callable) -> Callable:
    """`eqx.filter_jit(body)` with `_COMPILER_OPTIONS` on the CPU (equinox passes
    `compiler_options` on to `jax.jit`): array leaves of every argument are traced (a new
    domain, tolerance or random function of the same structure does not recompile),
    everything else is static, and an `eqx.error_if` inside raises an
    `equinox.EquinoxRuntimeError` carrying its message, as under any `eqx.filter_jit`."""
    compiled = {}

    def call(*args):
        backend = _backend()
        program = compiled.get(backend)
        if program is None:
            program = compiled[backend] = eqx.filter_jit(body, **_options(backend))
        return program(*args)

    call.compiled = compiled
    return call
