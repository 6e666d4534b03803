"""The motion capture's settings (the scenario's ``mocap:`` entry), with their defaults and checks.

:class:`MocapConfig` is what :class:`~handover_drake.sensing.mocap_sensor.MocapSensor` is built
from; its :meth:`~MocapConfig.validate` is the one place the ranges of its fields are checked.
"""

# No ``from __future__ import annotations``: MocapConfig is read by yaml_load_typed.
from dataclasses import dataclass, field
from typing import ClassVar

from handover_drake import scenario_file as sf

__all__ = ["MocapConfig"]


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

    LIMITS: ClassVar[dict] = {
        "rate": sf.above(0), "noise_std": sf.at_least(0), "rotation_noise_std": sf.at_least(0),
        "dropout_probability": sf.probability(), "occluded_dropout_probability": sf.probability(),
        "occlusion_distance": sf.above(0), "outlier_probability": sf.probability(),
        "outlier_magnitude": sf.at_least(0), "forced_dropouts": sf.time_windows(),
        "burst_dropout_fraction": sf.probability(), "burst_duration": sf.positive_range(),
    }
    """What each field accepts (checked by :meth:`validate`)."""

    def validate(self, path: str = "mocap") -> None:
        """Raise :class:`~handover_drake.errors.InputError` at the first field out of range,
        named by ``path`` (where the scenario keeps this entry): ``mocap.rate must be > 0, got 0.0``."""
        sf.check_limits(self, self.LIMITS, prefix=f"{path}.")
