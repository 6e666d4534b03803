"""The criterion branch of a diagram: the windowed contact probability and the transition rule
that reads it (paper eqs. 2 and 9).

:func:`add_criterion` adds the ``estimator`` and ``selector`` slots, wired by port name: a
selector's inputs are matched to the estimator's outputs of the same names.
"""

from handover_drake.criterion.contact_probability_estimator import ContactProbabilityEstimator
from handover_drake.slots import connect_inputs_by_name, pick, ports, require_ports


def add_criterion(builder, estimator_config, selector_config, *, dimension: int, default_noise_std: float,
                  period: float, system_position, agent_position, replace=None):
    """Add the ``estimator`` and ``selector`` slots; returns ``(estimator, selector)``.

    ``estimator_config`` is a :class:`~handover_drake.criterion.config.ContactProbabilityEstimator`
    entry and ``selector_config`` any selector entry of :mod:`handover_drake.criterion.config`;
    ``system_position`` and ``agent_position`` are the output ports (size ``dimension``) of the
    robot's and the object's grasp points.  Both systems tick at ``period``.
    """
    criterion = estimator_config.parameters(dimension=dimension, default_noise_std=default_noise_std)
    estimator = pick("estimator", replace, lambda: ContactProbabilityEstimator(criterion, period))
    builder.AddNamedSystem("estimator", estimator)
    require_ports("estimator", estimator, inputs={"system_position": dimension, "agent_position": dimension})
    builder.Connect(system_position, estimator.GetInputPort("system_position"))
    builder.Connect(agent_position, estimator.GetInputPort("agent_position"))

    selector = pick("selector", replace, lambda: selector_config.build(
        contact_distance=criterion.contact_distance, period=period, noise_std=criterion.noise_std))
    builder.AddNamedSystem("selector", selector)
    require_ports("selector", selector, outputs={"mode": 1})
    connect_inputs_by_name(builder, "selector", selector, ports(estimator, "output"))
    return estimator, selector
