"""The ``handover-drake`` command line.

Each feature lives in its own module that exposes ``register(subparsers)``; this file only lists
those modules, so adding a command means adding one entry to ``COMMAND_MODULES``.  A command's
handler is stored as ``func`` on its sub-parser (``parser.set_defaults(func=...)``) and returns
the process exit code.

Errors are handled here, once for every command.  Bad input is reported as one line on stderr,
``handover-drake COMMAND: error: MESSAGE``, with exit status 2 and no traceback (``--debug``, before
or after the command, adds the traceback).  Bad input means (:data:`BAD_INPUT`):

- a command-line argument argparse refuses (a wrong choice or type);
- :class:`~handover_drake.errors.InputError`, raised where input is parsed or checked: a scenario
  file's syntax, fields, types, component tags and ranges, a recording's columns and numbers, a
  value a command checks itself;
- the OSErrors of opening a path the user gave: FileNotFoundError, PermissionError,
  IsADirectoryError, NotADirectoryError, FileExistsError (they name the file).
- an unknown ``HANDOVER_DRAKE_KERNELS`` (:mod:`~handover_drake.kernel_mode`), checked before
  the commands' modules are imported (``handover-drake: error: ...``).

Any other exception, including a bare ValueError, ZeroDivisionError or RuntimeError from deep
inside a simulation, keeps its traceback and exit status 1: it is a bug, or an input check still
to add, and a one-line message would hide where it happened.
"""

import argparse
import importlib
import sys
import traceback

from handover_drake.errors import InputError

# Modules providing ``register(subparsers)``.  Keep alphabetical.
COMMAND_MODULES = [
    "handover_drake.cli.bench",
    "handover_drake.cli.compile",
    "handover_drake.cli.control",
    "handover_drake.cli.demo",
    "handover_drake.cli.draw",
    "handover_drake.cli.evaluate_recording",
    "handover_drake.cli.example_1d",
    "handover_drake.cli.replay_log",
    "handover_drake.cli.robustness",
    "handover_drake.cli.run",
    "handover_drake.cli.show_scene",
    "handover_drake.cli.station",
    "handover_drake.cli.sweep",
]

BAD_INPUT = (InputError, FileNotFoundError, PermissionError, IsADirectoryError, NotADirectoryError, FileExistsError)
"""Exceptions that mean the user's input is wrong (see the module docstring)."""

USAGE_ERROR = 2
"""Exit status for bad input (argparse's own, for a wrong argument)."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse with one-line errors: ``PROG: error: MESSAGE (see PROG --help)``, exit status 2.

    ``add_subparsers`` makes the sub-parsers of the same class, so every command gets it.
    """

    def error(self, message):
        self.exit(USAGE_ERROR, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def make_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(
        prog="handover-drake",
        description="Contact/non-contact transitions with confidence, in Drake.",
    )
    parser.add_argument("--debug", action="store_true",
                        help="on bad input, show the traceback too (also accepted after the command)")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    for command in subparsers.choices.values():
        # SUPPRESS: the sub-parser sets args.debug only when the flag is given after the command,
        # so it never overwrites a --debug given before it.
        command.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                             help="on bad input, show the traceback too")
    return parser


def one_line(error: BaseException) -> str:
    """The message of ``error`` on one line; an OSError as ``FILE: reason``."""
    if isinstance(error, OSError) and error.filename is not None and error.strerror:
        text = f"{error.filename}: {error.strerror}"
    else:
        text = str(error) or type(error).__name__
    return " ".join(text.split())


def main(argv=None) -> int:
    """Run ``handover-drake`` with ``argv`` (default: ``sys.argv[1:]``); return the exit status."""
    try:  # HANDOVER_DRAKE_KERNELS is read at this import; the parser's modules import kernels
        import handover_drake.kernel_mode  # noqa: F401
    except InputError as error:
        print(f"handover-drake: error: {one_line(error)}", file=sys.stderr)
        return USAGE_ERROR
    args = make_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except BAD_INPUT as error:
        if args.debug:
            traceback.print_exc()
        print(f"handover-drake {args.command}: error: {one_line(error)}", file=sys.stderr)
        return USAGE_ERROR
    except KeyboardInterrupt:
        if args.debug:
            traceback.print_exc()
        print(f"handover-drake {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
