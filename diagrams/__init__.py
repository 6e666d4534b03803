"""Package data, not code: the scenario files (``*.yaml``) that the builders and the command line read.

pyproject.toml maps this folder to ``handover_drake.diagrams``, so an installed wheel carries it and
:mod:`handover_drake.paths` finds it with ``importlib.resources``.  This file only makes the folder
a regular package (a namespace package has no file-system path to hand to Drake's YAML loader).
"""
