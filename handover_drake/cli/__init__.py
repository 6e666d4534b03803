"""The ``handover-drake`` command line: one module per sub-command, each with ``register(subparsers)``.

Exports ``main`` (the console entry point) and ``make_parser``; :mod:`handover_drake.cli.main` lists
the command modules.
"""

from handover_drake.cli.main import main, make_parser

__all__ = ["main", "make_parser"]
