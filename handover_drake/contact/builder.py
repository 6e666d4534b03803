"""The contact phase's wiring: the projected inverse dynamics controller u1 in a diagram.

- :func:`make_contact_branch`: the u1 branch as a sub-Diagram (full plant state, box pose
  measured and desired in; ``tau`` for the 14 arm actuators out), to sit beside the free-space
  branch u2 in the hand-over diagram.
- :func:`add_contact_branch`: adds that branch to the hand-over diagram, wired to the task
  supervisor.
- :func:`box_pose_selector`: the true box pose out of the plant state.

The hold test bench is :mod:`~handover_drake.contact.hold_bench`, the grasp's joint angles
:mod:`~handover_drake.contact.grasp_ik`, the kernels' warm-up
:mod:`~handover_drake.contact.contact_kernels_warmup`.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, MatrixGain

from handover_drake.scene.controller_plant import ArmsPlant, make_arms_plant
from handover_drake.scene.plant import Scene, arm_state_selector
from handover_drake.contact.config import ContactControllerConfig
from handover_drake.contact.projected_inverse_dynamics_controller import ProjectedInverseDynamicsController
from handover_drake.slots import pick, ports, require_ports

__all__ = ["box_pose_selector", "make_contact_branch", "add_contact_branch"]


def box_pose_selector(scene: Scene) -> np.ndarray:
    """Matrix (7 x nx) picking the box's floating positions ``[qw, qx, qy, qz, x, y, z]`` out of
    the full plant state: the true box pose, in the layout of ``box_pose_measured``."""
    plant = scene.plant
    start = plant.GetBodyByName("box", scene.box).floating_positions_start()
    S = np.zeros((7, plant.num_multibody_states()))
    S[np.arange(7), start + np.arange(7)] = 1.0
    return S


def make_contact_branch(
    scene: Scene,
    config: ContactControllerConfig | None = None,
    arms: ArmsPlant | None = None,
) -> Diagram:
    """The contact-phase branch u1 as a Diagram named ``contact_branch``.

    Input ports: ``plant_state`` (the full scene plant's state), ``box_pose_measured`` (7),
    ``box_pose_desired`` (7), ``box_velocity_desired`` (6), ``box_acceleration_desired`` (6)
    (the last two may stay unconnected: zero), ``active`` (1, optional: the mode; while it is 0
    the controller's solver memory is left as it is), ``impedance_scale`` (6, optional: ones;
    factors on the box impedance, see the controller).  Output ports: ``tau`` (14, left joints 1..7 then
    right 1..7: the arms-plant order; map to the plant's actuation with
    ``arm_actuation_matrix``), ``contact_wrenches_planned`` (12), ``solver_ok`` (1).
    The controller system inside is named ``projected_inverse_dynamics``.
    """
    arms = arms if arms is not None else make_arms_plant(scene.config)
    builder = DiagramBuilder()
    select = builder.AddNamedSystem(
        "arm_state_selector", MatrixGain(arm_state_selector(scene.plant, scene.arm_instances))
    )
    controller = builder.AddNamedSystem(
        "projected_inverse_dynamics",
        ProjectedInverseDynamicsController(config, scene.config, arms),
    )
    builder.Connect(select.get_output_port(), controller.GetInputPort("arm_state"))
    builder.ExportInput(select.get_input_port(), "plant_state")
    for name in ("box_pose_measured", "box_pose_desired", "box_velocity_desired",
                 "box_acceleration_desired", "active", "impedance_scale"):
        builder.ExportInput(controller.GetInputPort(name), name)
    for name in ("tau", "contact_wrenches_planned", "solver_ok"):
        builder.ExportOutput(controller.GetOutputPort(name), name)
    diagram = builder.Build()
    diagram.set_name("contact_branch")
    return diagram



def add_contact_branch(builder, scene: Scene, arms: ArmsPlant, config: ContactControllerConfig, plant_state,
                       box_pose_held, supervisor, replace=None):
    """Add the ``contact`` slot (u1) of the hand-over and wire it to the task supervisor.

    The default is :func:`make_contact_branch`.  It reads the plant state, the last valid box
    pose (``box_pose_held``), and the supervisor's desired box pose, velocity and acceleration:
    its ``box_reference`` output (19 = pose | velocity | acceleration) through a
    ``Demultiplexer`` where it has one, else its three outputs of those names.  Returns the
    branch; its output is ``tau`` (14).
    """
    nx = scene.plant.num_multibody_states()
    contact = pick("contact", replace, lambda: make_contact_branch(scene, config, arms))
    builder.AddNamedSystem("contact", contact)
    require_ports("contact", contact, inputs={"plant_state": nx, "box_pose_measured": 7, "box_pose_desired": 7,
                                              "box_velocity_desired": 6, "box_acceleration_desired": 6},
                  outputs={"tau": 14})
    builder.Connect(plant_state, contact.GetInputPort("plant_state"))
    builder.Connect(box_pose_held, contact.GetInputPort("box_pose_measured"))
    names = ("box_pose_desired", "box_velocity_desired", "box_acceleration_desired")
    reference = ports(supervisor, "output").get("box_reference")
    if reference is not None and reference.size() == 19:
        # One Python call a tick for the whole reference, split in C++ (three output ports
        # were three calls back into Python at every step of the hold, plus the cache's).
        split = builder.AddNamedSystem("box_reference_split", Demultiplexer([7, 6, 6]))
        builder.Connect(reference, split.get_input_port())
        for index, name in enumerate(names):
            builder.Connect(split.get_output_port(index), contact.GetInputPort(name))
    else:
        for name in names:
            builder.Connect(supervisor.GetOutputPort(name), contact.GetInputPort(name))
    scale = ports(supervisor, "output").get("impedance_scale")
    if scale is not None and "impedance_scale" in ports(contact, "input"):
        # The compliant hold: the supervisor softens u1's box impedance while the person holds.
        builder.Connect(scale, contact.GetInputPort("impedance_scale"))
    return contact
