"""The `jaxnorm` console script: one sub-command per module of this package.

Each sub-command module defines `add_parser(subparsers)` that registers its parser and sets
`func` (called with the parsed namespace, returns an exit code).
"""

import argparse
import importlib
import sys

# Sub-command modules, in the order `jaxnorm --help` lists them.
_COMMANDS = ("demo", "fit", "bounds", "claims", "render")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="jaxnorm",
        description="Fast unit normals for Phong shading: methods, fitting, rendering, claims.",
    )
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in _COMMANDS:
        importlib.import_module(f"{__name__}.{name}").add_parser(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ValueError as error:
        print(f"jaxnorm {args.command}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
