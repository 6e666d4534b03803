"""Lazy package exports: a package names what it exports without importing it up front.

Each subpackage's ``__init__`` maps its public names to the module that defines them.  Nothing is
imported until a name is used, so ``import handover_drake.criterion.stats`` stays free of Drake
(the estimator next to it imports pydrake), and the command line starts without loading every
part of the toolbox.
"""

import importlib


def lazy_exports(package: str, exports: dict[str, str]):
    """``(__getattr__, __dir__, __all__)`` for ``package``; ``exports`` maps name -> module."""

    def __getattr__(name):
        module = exports.get(name)
        if module is None:
            try:  # a submodule not imported yet, e.g. ``handover.metrics``
                return importlib.import_module(f"{package}.{name}")
            except ModuleNotFoundError as error:
                if error.name != f"{package}.{name}":
                    raise
                raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        return getattr(importlib.import_module(f"{package}.{module}"), name)

    def __dir__():
        return sorted(exports)

    return __getattr__, __dir__, sorted(exports)
