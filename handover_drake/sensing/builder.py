"""The motion-capture branch of the hand-over: the 240 Hz mocap of the box's markers and the
last valid box pose that the controllers act on.

:func:`add_motion_capture` adds both to a diagram from a :class:`MocapConfig` (the scenario's
``mocap:`` entry).
"""

from dataclasses import dataclass, field

import numpy as np

from handover_drake.sensing.hold_last_valid import HoldLastValid
from handover_drake.sensing.mocap_sensor import MocapSensor
from handover_drake.slots import pick, require_ports


@dataclass
class MocapConfig:
    """The motion-capture system (see :class:`~handover_drake.sensing.mocap_sensor.MocapSensor`)."""

    rate: float = 240.0
    """Sample rate [Hz] (the paper's OptiTrack: 240 Hz)."""
    noise_std: float = 0.002
    """Noise of each marker, per axis [m] (independent between markers)."""
    rotation_noise_std: float = 0.005
    """Orientation noise [rad] (a random rotation vector per sample)."""
    dropout_probability: float = 0.005
    """Chance to lose a sample with the paddles far away."""
    occluded_dropout_probability: float = 0.05
    """Chance to lose a sample with the paddles on the box (they hide markers)."""
    occlusion_distance: float = 0.1
    """Paddle-to-grasp distance below which the occlusion grows [m]."""
    outlier_probability: float = 0.0
    """Chance that a delivered sample is wrong by ``outlier_magnitude``."""
    outlier_magnitude: float = 0.05
    """Size of an outlier [m]."""
    forced_dropouts: list[list[float]] = field(default_factory=list)
    """[start, end] time windows [s] in which every sample is lost."""
    burst_dropout_fraction: float = 0.0
    """Long-run fraction of samples lost in bursts (the two-state burst model of MocapSensor;
    e.g. 0.01); 0 turns the model off and leaves every other random draw as it was."""
    burst_duration: list[float] = field(default_factory=lambda: [0.02, 0.1])
    """[shortest, longest] burst [s]; each burst's length is uniform over the whole samples in it."""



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

    m = config
    mocap = pick("mocap", replace, lambda: MocapSensor(
        [in_box(scene.marker_left), in_box(scene.marker_right)],
        [in_box(scene.grasp_left), in_box(scene.grasp_right)],
        rate=m.rate, noise_std=m.noise_std, rotation_noise_std=m.rotation_noise_std,
        dropout_probability=m.dropout_probability, occluded_dropout_probability=m.occluded_dropout_probability,
        occlusion_distance=m.occlusion_distance, outlier_probability=m.outlier_probability,
        outlier_magnitude=m.outlier_magnitude, forced_dropouts=m.forced_dropouts,
        burst_dropout_fraction=m.burst_dropout_fraction, burst_duration=m.burst_duration, seed=seed,
    ))
    builder.AddNamedSystem("mocap", mocap)
    require_ports("mocap", mocap, inputs={"box_state": 13, "paddle_positions": 6},
                  outputs={"box_pose_measured": 7, "marker_positions_measured": 6})
    builder.Connect(box_state, mocap.GetInputPort("box_state"))
    builder.Connect(paddle_positions, mocap.GetInputPort("paddle_positions"))

    initial_pose = np.concatenate([[1.0, 0.0, 0.0, 0.0], np.asarray(initial_box_position, dtype=float)])
    held_pose = builder.AddNamedSystem("box_pose_held", HoldLastValid(7, 1.0 / m.rate, initial_pose))
    builder.Connect(mocap.GetOutputPort("box_pose_measured"), held_pose.GetInputPort("value"))
    return mocap, held_pose
