"""The criterion branch of a diagram: the windowed contact probability and the transition rule
that reads it (paper eqs. 2 and 9).

:func:`add_criterion` adds the ``estimator`` and ``selector`` slots, wired by port name: a
selector's inputs are matched to the estimator's outputs of the same names.
"""

from handover_drake.criterion.contact_probability_estimator import ContactProbabilityEstimator
from handover_drake.errors import InputError
from handover_drake.slots import connect_inputs_by_name, pick, ports, require_ports


def add_criterion(builder, estimator_config, selector_config, *, dimension: int, default_noise_std: float,
                  period: float, system_position, agent_position, replace=None, object_pose=None,
                  object_size=None):
    """Add the ``estimator`` and ``selector`` slots; returns ``(estimator, selector)``.

    ``estimator_config`` is a :class:`~handover_drake.criterion.config.ContactProbabilityEstimator`
    entry and ``selector_config`` any selector entry of :mod:`handover_drake.criterion.config`;
    ``system_position`` and ``agent_position`` are the output ports (size ``dimension``) of the
    robot's and the object's grasp points.  Both systems tick at ``period``.

    With a signed-distance measurement (``estimator_config.measurement``) a
    ``distance_measurement`` system measures the robot's points against the surface and the
    estimator reads its ``distance``; a measured surface's pose is ``object_pose`` (the object's
    pose as the motion capture gives it, [qw qx qy qz x y z]) and an unsized shape is
    ``object_size``.
    """
    criterion = estimator_config.parameters(dimension=dimension, default_noise_std=default_noise_std)
    measurement = estimator_config.measurement.build(dimension // 3, default_size=object_size)
    if measurement is None:  # the paper's point-to-point norm, measured by the estimator itself
        estimator = pick("estimator", replace, lambda: ContactProbabilityEstimator(criterion, period))
        builder.AddNamedSystem("estimator", estimator)
        require_ports("estimator", estimator, inputs={"system_position": dimension, "agent_position": dimension})
        builder.Connect(system_position, estimator.GetInputPort("system_position"))
        builder.Connect(agent_position, estimator.GetInputPort("agent_position"))
    else:
        builder.AddNamedSystem("distance_measurement", measurement)
        builder.Connect(system_position, measurement.GetInputPort("points"))
        if measurement.HasInputPort("geometry_pose"):
            if object_pose is None:
                raise InputError("estimator.measurement: the surface's pose is to be measured, but the motion "
                                 "capture tracks no object here: give its pose")
            builder.Connect(object_pose, measurement.GetInputPort("geometry_pose"))
        estimator = pick("estimator", replace, lambda: ContactProbabilityEstimator(criterion, period, inputs="distance"))
        builder.AddNamedSystem("estimator", estimator)
        require_ports("estimator", estimator, inputs={"distance": 1})
        builder.Connect(measurement.GetOutputPort("distance"), estimator.GetInputPort("distance"))

    selector = pick("selector", replace, lambda: selector_config.build(
        contact_distance=criterion.contact_distance, period=period, noise_std=criterion.noise_std))
    builder.AddNamedSystem("selector", selector)
    require_ports("selector", selector, outputs={"mode": 1})
    connect_inputs_by_name(builder, "selector", selector, ports(estimator, "output"))
    return estimator, selector
