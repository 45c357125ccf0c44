"""`check_grads` as `jax.test_util.check_grads` computes it (same directions, steps and
tolerances), with every function it evaluates compiled once as a whole program.

Called on eager functions, `check_grads` dispatches op by op and compiles one small XLA program
per primitive and shape (hundreds for a second-order check); under a plain `jax.jit` its
second-order programs take seconds each to optimise. Here each is compiled at the top level
with XLA's cheap CPU options (no LLVM optimisation, the classic loop emitters), which compile
several times faster and compute the same IEEE operations; an XLA without those options
compiles them with its defaults.

`compiles_recorded()` lists the programs jax compiles inside a block, for tests that count them.
"""

import contextlib
import functools
import logging

import jax
from jax.test_util import check_jvp, check_vjp

FAST_COMPILE = {"xla_backend_optimization_level": 0, "xla_cpu_use_fusion_emitters": False}
_UNKNOWN_OPTION = "No such compile option"
_fallback = []  # set once an XLA refuses the options


_programs: dict = {}  # derivation key -> compiled program, for check_grads


def compiled(f, key=None):
    """`f` compiled once (per shapes) as a top-level program with `FAST_COMPILE`.

    Calls with equal hashable `key`s return one compiled program (and so share its compiled
    executables per shapes): the key must name the computation `f` does."""
    if key is not None and key in _programs:
        return _programs[key]

    def program(*args):  # a fresh function: `f` need not be hashable (a method object)
        return f(*args)

    fast = jax.jit(program, compiler_options=FAST_COMPILE)
    plain = jax.jit(program)

    def call(*args):
        if not _fallback:
            try:
                return fast(*args)
            except Exception as error:
                if _UNKNOWN_OPTION not in str(error):
                    raise
                _fallback.append(True)
        return plain(*args)

    if key is not None:
        _programs[key] = call
    return call


@contextlib.contextmanager
def compiles_recorded():
    """Within the block, the list it yields collects jax's "Compiling ..." log message of
    every program compiled (`jax.log_compiles`)."""
    messages: list[str] = []

    class Recorder(logging.Handler):
        def emit(self, record):
            message = record.getMessage()
            if "Compiling" in message:
                messages.append(message)

    recorder = Recorder(logging.WARNING)
    logger = logging.getLogger("jax")
    logger.addHandler(recorder)
    try:
        with jax.log_compiles():
            yield messages
    finally:
        logger.removeHandler(recorder)


def _root_key(f):
    """A key naming `f`'s computation: `f` itself where it is hashable (equal method objects
    compute the same function), else a token of this one check."""
    try:
        hash(f)
    except TypeError:
        return object()
    return ("function", type(f), f)


def check_grads(f, args, order, modes=("fwd", "rev"), atol=None, rtol=None, eps=None):
    """`jax.test_util.check_grads(f, args, order, modes, atol, rtol, eps)`, compiled."""
    args = tuple(args)
    options = {"atol": atol, "rtol": rtol, **({"eps": eps} if eps else {})}

    # Each derived function is keyed by its derivation from `f`, so that a function the check
    # evaluates more than once (`f` in both modes, `f_jvp` at both orders), or that another
    # check of an equal function evaluated, is compiled once.
    def check(f, key, args, order, err_msg=""):
        if "fwd" in modes:
            fwd_msg = f"JVP of {err_msg}" if err_msg else "JVP"
            f_jvp = functools.partial(jax.jvp, f)
            jvp_key = ("jvp", key)
            check_jvp(compiled(f, key), compiled(f_jvp, jvp_key), args, err_msg=fwd_msg,
                      **options)
            if order > 1:
                check(f_jvp, jvp_key, (args, args), order - 1, fwd_msg)
        if "rev" in modes:
            rev_msg = f"VJP of {err_msg}" if err_msg else "VJP"
            value = compiled(f, key)
            pullback = compiled(lambda args, cotangent: jax.vjp(f, *args)[1](cotangent),
                                ("pullback", key))

            def f_vjp(*args):
                return value(*args), lambda cotangent: pullback(args, cotangent)

            check_vjp(value, f_vjp, args, err_msg=rev_msg, **options)
            if order > 1:

                def vjp_of_f(*args):
                    out, vjp = jax.vjp(f, *args)
                    return vjp(out)

                check(vjp_of_f, ("vjp of itself", key), args, order - 1, rev_msg)

    check(f, _root_key(f), args, order)
