"""handover_drake: switch controllers at contact/non-contact transitions with confidence.

Implements Mirrazavi Salehian et al., "Transitioning with confidence during contact/non-contact
scenarios", as Drake (pydrake) systems.  Layout:

- :mod:`handover_drake.stats` -- pure numpy statistics (no Drake import): chi moments, the
  running window, the contact probability in its three modes, and the batch path.
- :mod:`handover_drake.systems` -- one ``LeafSystem`` per module (sensor, estimator, selectors,
  switch, ...).
- :mod:`handover_drake.scenario` -- scenario dataclasses loaded from ``diagrams/*.yaml``.
- :mod:`handover_drake.example_1d` -- the paper's 1-D example (eqs. 10-11, Fig. 2).
- :mod:`handover_drake.cli` -- the ``handover-drake`` command line.
"""

__version__ = "0.1.0"
