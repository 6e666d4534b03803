"""handover_drake: switch controllers at contact/non-contact transitions with confidence.

Implements Mirrazavi Salehian et al., "Transitioning with confidence during contact/non-contact
scenarios", as Drake (pydrake) systems.  One subpackage per part of the paper, each with its
LeafSystems (one module per system), its pure helpers and the builder of its branch:

- :mod:`handover_drake.criterion` -- the statistics (pure numpy/scipy), the estimator, the
  selectors, ``ModeSwitch``, the batch criteria.
- :mod:`handover_drake.sensing` -- noisy sensors, the 240 Hz motion capture, recordings.
- :mod:`handover_drake.scene` -- the dual-arm plant, the iiwa facts, paddle kinematics, the
  contact monitor.
- :mod:`handover_drake.free_space` -- u2: planner, centralized IK, joint impedance.
- :mod:`handover_drake.contact` -- u1: grasp algebra, projected inverse dynamics.
- :mod:`handover_drake.handover` -- the person, the supervisor, the scenario, the diagram, metrics.
- :mod:`handover_drake.example_1d` -- the paper's 1-D example (eqs. 10-11, Fig. 2).
- :mod:`handover_drake.evaluation` -- Monte Carlo sweeps, recordings, benchmarks, figures.
- :mod:`handover_drake.cli` -- the ``handover-drake`` command line.

Shared helpers sit at the top: ``slots`` (swapping a component by name), ``scenario_file`` (YAML
loading), ``paths``, ``progress``, ``rotations`` (the one copy of each rotation conversion) and
``kernel_mode`` (the compiled kernels, or their plain statements).
"""

__version__ = "0.1.0"
