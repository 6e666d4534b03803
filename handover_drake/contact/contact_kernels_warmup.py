"""Loading the contact branch's compiled kernels before a simulation needs them.

:func:`compile_contact_kernels` runs a few :class:`ProjectedInverseDynamicsController` ticks at a
grasp: the controller's tick algebra (:mod:`~handover_drake.contact.projected_id_kernel`) and
the solver's fast path (:mod:`~handover_drake.contact.fast_path_kernel`), with the argument
types of a diagram, and the solver's general Newton
(:meth:`~handover_drake.contact.internal_wrench_solver.DedicatedContactSolver.compile_kernels`),
so Numba compiles them (or loads them from its cache) now.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.analysis import Simulator

from handover_drake.contact.grasp_ik import held_box_at_the_zone
from handover_drake.contact.config import ContactControllerConfig
from handover_drake.contact.projected_inverse_dynamics_controller import ProjectedInverseDynamicsController

__all__ = ["compile_contact_kernels"]


def compile_contact_kernels() -> None:
    """Compile, or load from Numba's cache, the contact branch's compiled kernels (the
    controller's tick algebra and the solver's fast path) by running a few controller ticks at
    a grasp: the same code path as in a diagram, so the same argument types and the same
    machine code.  A simulation would otherwise compile them at its first contact tick (about
    15 s, once per install; ``handover-drake compile``)."""
    scene_config, q, box = held_box_at_the_zone()
    period = 1e-3
    controller = ProjectedInverseDynamicsController(ContactControllerConfig(), scene_config, update_period=period)
    context = controller.CreateDefaultContext()
    controller.GetInputPort("box_pose_desired").FixValue(context, box)
    controller.GetInputPort("box_pose_measured").FixValue(context, box)
    # The first tick has no warm start (interior point); the later ones start from the memory
    # the periodic update saved (in the Context) and take the fast path.
    simulator = Simulator(controller, context)
    for k in range(3):
        controller.GetInputPort("arm_state").FixValue(context, np.concatenate((q, np.full(14, 1e-4 * k))))
        simulator.AdvanceTo(k * period)
        controller.GetOutputPort("tau").Eval(context)
    if hasattr(controller.program_solver, "compile_kernels"):  # the dedicated solver's (not Clarabel's)
        controller.program_solver.compile_kernels()
