"""The `jaxnorm` console script: one sub-command per module of this package.

Each sub-command module defines `add_parser(subparsers)` that registers its parser and sets
`func` (called with the parsed namespace, returns an exit code).

Error convention (the same for every command): a problem with the input or the environment is
reported as one line `jaxnorm <command>: error: <what is wrong and what to do>` on stderr, with
exit status 2 and no traceback. Commands signal it by raising `ValueError` (or `CommandError`,
a `ValueError` for problems found by the command-line layer itself) with a one-line message;
`OSError` (unreadable or unwritable files) and `MemoryError` are reported the same way. Usage
errors found by `argparse` follow the same format. Anything else is a bug in jaxnorm: it is
reported on one line as an internal error with exit status 1 (set `JAXNORM_TRACEBACK=1` to see
the traceback).

Compiled programs are kept between runs in JAX's persistent compilation cache, in
`$JAXNORM_CACHE_DIR` (default `$XDG_CACHE_HOME/jaxnorm/xla`, else `~/.cache/jaxnorm/xla`), so
that a second run of a command on a scene of a similar size compiles nothing; an empty
`JAXNORM_CACHE_DIR=` turns it off, and a cache folder already configured for JAX (for example
`JAX_COMPILATION_CACHE_DIR`) is left as it is.
"""

import argparse
import importlib
import os
import sys

# Sub-command modules, in the order `jaxnorm --help` lists them.
_COMMANDS = ("demo", "fit", "bounds", "claims", "render")

USAGE_ERROR = 2
INTERNAL_ERROR = 1


class CommandError(ValueError):
    """A problem with the command line itself (an option value, a combination of options)."""


class ArgumentParser(argparse.ArgumentParser):
    """`argparse.ArgumentParser` whose usage errors follow the one-line error convention."""

    def error(self, message: str):
        hint = f"see '{self.prog} --help'"
        if message.endswith("expected one argument"):
            # argparse takes a value such as `-1,1` for an option: it must be attached.
            option = message.split()[1].rstrip(":")
            hint = f"a value starting with '-' must be attached with '=', as in {option}=-1; {hint}"
        self.exit(USAGE_ERROR, f"{self.prog}: error: {one_line(message)}; {hint}\n")


def one_line(text: object) -> str:
    """`text` with every run of whitespace (newlines included) collapsed to one space."""
    return " ".join(str(text).split())


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(
        prog="jaxnorm",
        description="Fast unit normals for Phong shading: methods, fitting, rendering, claims.",
    )
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in _COMMANDS:
        importlib.import_module(f"{__name__}.{name}").add_parser(subparsers)
    return parser


def _describe(error: BaseException) -> str:
    if isinstance(error, OSError) and error.filename is not None:
        reason = error.strerror or type(error).__name__
        return f"{error.filename}: {reason}"
    if isinstance(error, MemoryError):
        return f"out of memory ({one_line(error) or 'no details'}); try a smaller problem"
    return one_line(error) or type(error).__name__


CACHE_ENV = "JAXNORM_CACHE_DIR"


def use_compilation_cache() -> None:
    """Point JAX's persistent compilation cache at the command line's cache folder (see the
    module notes), unless it is turned off or JAX already has one."""
    folder = os.environ.get(CACHE_ENV)
    if folder == "":
        return
    if folder is None:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        folder = os.path.join(base, "jaxnorm", "xla")
    import jax

    if jax.config.jax_compilation_cache_dir:
        return
    jax.config.update("jax_compilation_cache_dir", folder)
    # Every program of a command: a render's small programs add up to seconds too.
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)


# Options whose values are formulas or numbers, which may start with '-' (`--domain
# -pi/4,pi/4`, `--coeffs -0.5,1`): argparse would take such a value for an option.
_SIGNED_VALUES = ("--domain", "--coeffs", "--function", "--weight", "--fix", "--max-error")


def attach_signed_values(argv: list[str]) -> list[str]:
    """`["--domain", "-1,1"]` -> `["--domain=-1,1"]` for the options of `_SIGNED_VALUES`, so
    that both spellings work; a following `--option` is left alone."""
    out: list[str] = []
    k = 0
    while k < len(argv):
        token = argv[k]
        following = argv[k + 1] if k + 1 < len(argv) else None
        if (
            token in _SIGNED_VALUES
            and following is not None
            and following.startswith("-")
            and not following.startswith("--")
            and following != "-"
        ):
            out.append(f"{token}={following}")
            k += 2
            continue
        out.append(token)
        k += 1
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the `jaxnorm` command line; returns the exit status (0 success, 2 bad input or
    environment, 1 internal error, 130 interrupted)."""
    argv = attach_signed_values(sys.argv[1:] if argv is None else list(argv))
    args = build_parser().parse_args(argv)
    prefix = f"jaxnorm {args.command}: error:"
    try:
        use_compilation_cache()
        return int(args.func(args) or 0)
    except (ValueError, OSError, MemoryError) as error:
        print(f"{prefix} {_describe(error)}", file=sys.stderr)
        return USAGE_ERROR
    except KeyboardInterrupt:
        print(f"{prefix} interrupted", file=sys.stderr)
        return 130
    except Exception as error:
        if os.environ.get("JAXNORM_TRACEBACK"):
            raise
        print(
            f"{prefix} internal error ({type(error).__name__}: {one_line(error)[:300]}); this "
            "is a bug in jaxnorm: please report it with the command line (JAXNORM_TRACEBACK=1 "
            "shows the traceback)",
            file=sys.stderr,
        )
        return INTERNAL_ERROR


if __name__ == "__main__":
    sys.exit(main())
