"""Compiling fitting's programs: `fast_compiling`, `eqx.filter_jit` with XLA's quick CPU
options, since compiling is most of the time of a first fit (the programs run in
milliseconds)."""

import dataclasses
import logging
from collections.abc import Callable

import equinox as eqx
import jax

# XLA's CPU options for fitting's programs: without LLVM optimisation and with the classic loop
# emitters the program compiles about 4x faster (1.2 s instead of 5 s for a degree-8 fit on a
# 2-core machine), which is most of a first fit's time, while it runs a few milliseconds
# slower; the same IEEE operations either way. A GPU or TPU backend ignores them.
_COMPILER_OPTIONS = {
    "xla_backend_optimization_level": 0,
    "xla_cpu_use_fusion_emitters": False,
}


def _quiet_callback(record: logging.LogRecord) -> bool:
    return record.getMessage() != "jax.pure_callback failed"


def fast_compiling(body: Callable) -> Callable:
    """`eqx.filter_jit(body)` with `_COMPILER_OPTIONS` on the CPU: array leaves of every
    argument are traced (a new domain, tolerance or random function of the same structure
    does not recompile), everything else is static."""

    def split(args):
        return eqx.partition(args, eqx.is_array)

    def run(dynamic, static):
        return body(*eqx.combine(dynamic, static.tree))

    compiled = {
        backend: jax.jit(run, static_argnums=1, **options)
        for backend, options in (
            ("cpu", {"compiler_options": _COMPILER_OPTIONS}),
            ("other", {}),
        )
    }

    def call(*args):
        dynamic, static = split(args)
        backend = "cpu" if jax.default_backend() == "cpu" else "other"
        # What `eqx.filter_jit` does for `error_if` under a plain `jax.jit`: the failed
        # callback is not logged, and the error is raised as an `EquinoxRuntimeError` with
        # the status's message only.
        logger = logging.getLogger("jax._src.callback")
        logger.addFilter(_quiet_callback)
        try:
            return compiled[backend](dynamic, _Static(static))
        except jax.errors.JaxRuntimeError as error:
            text = str(error)
            marker = "_EquinoxRuntimeError: "
            if marker not in text:
                raise
            message = text.split(marker, 1)[1].split("\n\n", 1)[0].strip()
            raise eqx.EquinoxRuntimeError(message) from None
        finally:
            logger.removeFilter(_quiet_callback)

    call.compiled = compiled
    return call


@dataclasses.dataclass(frozen=True)
class _Static:
    """The non-array part of the arguments as a hashable static argument (compared by the
    pytree's structure and leaves; functions by identity or their own equality)."""

    tree: object

    def _key(self):
        leaves, treedef = jax.tree_util.tree_flatten(self.tree, is_leaf=lambda x: x is None)
        return treedef, tuple(leaves)

    def __hash__(self):
        return hash(self._key())

    def __eq__(self, other):
        return isinstance(other, _Static) and self._key() == other._key()
