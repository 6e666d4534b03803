"""The ``handover-drake`` command line.

Each feature lives in its own module that exposes ``register(subparsers)``; this file only lists
those modules, so adding a command means adding one entry to ``COMMAND_MODULES``.  A command's
handler is stored as ``func`` on its sub-parser (``parser.set_defaults(func=...)``) and returns
the process exit code.
"""

import argparse
import importlib
import sys

# Modules providing ``register(subparsers)``.  Keep alphabetical.
COMMAND_MODULES = [
    "handover_drake.cli.bench",
    "handover_drake.cli.demo",
    "handover_drake.cli.draw",
    "handover_drake.cli.evaluate_recording",
    "handover_drake.cli.example_1d",
    "handover_drake.cli.robustness",
    "handover_drake.cli.run",
    "handover_drake.cli.show_scene",
    "handover_drake.cli.sweep",
]


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="handover-drake",
        description="Contact/non-contact transitions with confidence, in Drake.",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv=None) -> int:
    args = make_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
