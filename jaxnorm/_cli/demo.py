"""`jaxnorm demo`: the main job on built-in data."""

import argparse


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("demo", help="run the main job on built-in data")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import jaxnorm

    print("jaxnorm", jaxnorm.__version__)
    print("methods:")
    for info in jaxnorm.methods():
        print(f"  {info.name:<22} eq. {info.equation:<6} {info.description}")
    return 0
