"""`jaxnorm demo`: the main job on built-in data.

Prints every method, the accuracy of each against float64 SLERP on a sweep of angles, and the
paper's worked example (claim C1) with exact figures beside the printed ones.
"""

import argparse


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("demo", help="run the main job on built-in data")
    parser.set_defaults(func=run)


def print_methods() -> None:
    import jaxnorm

    print("methods:")
    for info in jaxnorm.methods():
        print(f"  {info.name:<22} eq. {info.equation:<12} {info.description}")


def print_accuracy() -> None:
    from jaxnorm._accuracy import accuracy_table, format_table

    print()
    print("accuracy against float64 SLERP (psi = 0..90 deg, 101 values of t; degrees):")
    print(format_table(accuracy_table()))


def print_worked_example() -> None:
    from jaxnorm._example import worked_example

    example = worked_example()
    computed, printed = example["computed"], example["printed"]
    print()
    print("worked example (eqs. 1-2): V(s, t) = [2s, t^2, 4 + 2st] at s = 2, t = 1")
    print(f"  {'':<12} {'computed (float64)':<44} printed")
    for key in ("point", "normal", "length", "unit_normal"):
        value = computed[key]
        if isinstance(value, tuple):
            text = "(" + ", ".join(f"{x:.6f}" for x in value) + ")"
        else:
            text = f"{value:.6f}"
        print(f"  {key:<12} {text:<44} {printed[key]}")
    print(
        f"  the printed unit normal has length {example['printed_unit_length']:.6f}: it was "
        f"divided by the rounded length 9.8, not sqrt(96) = {computed['length']:.6f}"
    )


def run(args: argparse.Namespace) -> int:
    import jax

    jax.config.update("jax_enable_x64", True)
    import jaxnorm

    print("jaxnorm", jaxnorm.__version__)
    print_methods()
    print_accuracy()
    print_worked_example()
    return 0
