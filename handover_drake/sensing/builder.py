"""The motion-capture branch of the hand-over: the 240 Hz mocap of the box's markers and the
last valid box pose that the controllers act on.

Only the wiring: :func:`add_motion_capture` adds both to a diagram from a
:class:`~handover_drake.sensing.config.MocapConfig` (the scenario's ``mocap:`` entry).
"""

import numpy as np

from handover_drake.sensing.config import MocapConfig
from handover_drake.sensing.hold_last_valid import HoldLastValid
from handover_drake.sensing.mocap_sensor import MocapSensor
from handover_drake.slots import pick, require_ports


def add_motion_capture(builder, scene, box_state, paddle_positions, config: MocapConfig, seed: int,
                       initial_box_position, replace=None):
    """Add the ``mocap`` slot (a :class:`MocapSensor` unless replaced) and ``box_pose_held``.

    ``box_state`` (13) and ``paddle_positions`` (6) are the output ports it reads (the paddles
    occlude the markers as they close in); ``initial_box_position`` is what ``box_pose_held``
    reports until the first valid sample.  Returns ``(mocap, held_pose)``; their outputs are
    ``box_pose_measured`` (7, NaN while lost), ``marker_positions_measured`` (6) and ``held`` (7).
    """
    def in_box(frame):
        return np.asarray(frame.GetFixedPoseInBodyFrame().translation(), dtype=float)

    mocap = pick("mocap", replace, lambda: MocapSensor(
        config, [in_box(scene.marker_left), in_box(scene.marker_right)],
        [in_box(scene.grasp_left), in_box(scene.grasp_right)], seed=seed))
    builder.AddNamedSystem("mocap", mocap)
    require_ports("mocap", mocap, inputs={"box_state": 13, "paddle_positions": 6},
                  outputs={"box_pose_measured": 7, "marker_positions_measured": 6})
    builder.Connect(box_state, mocap.GetInputPort("box_state"))
    builder.Connect(paddle_positions, mocap.GetInputPort("paddle_positions"))

    initial_pose = np.concatenate([[1.0, 0.0, 0.0, 0.0], np.asarray(initial_box_position, dtype=float)])
    held_pose = builder.AddNamedSystem("box_pose_held", HoldLastValid(7, 1.0 / config.rate, initial_pose))
    builder.Connect(mocap.GetOutputPort("box_pose_measured"), held_pose.GetInputPort("value"))
    return mocap, held_pose
