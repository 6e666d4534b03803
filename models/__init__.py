"""Package data, not code: the SDF models and their ``package.xml`` (Drake package ``handover_drake``).

pyproject.toml maps this folder to ``handover_drake.models``, so an installed wheel carries it and
:mod:`handover_drake.paths` finds it with ``importlib.resources``.  This file only makes the folder
a regular package (a namespace package has no file-system path to hand to Drake's Parser).
"""
