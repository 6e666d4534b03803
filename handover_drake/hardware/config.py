"""Settings of the LCM boundary between the hand-over controller and a robot station."""

from dataclasses import dataclass, field
from typing import ClassVar

from handover_drake import scenario_file as sf
from handover_drake.errors import InputError


@dataclass
class LcmBoundaryConfig:
    """Channels, ids, rates and safety limits of the LCM boundary (the scenario's ``hardware:``).

    Channel names follow Drake's hardware stations: ``IIWA_STATUS_<SUFFIX>`` and
    ``IIWA_COMMAND_<SUFFIX>`` per arm, ``OPTITRACK_FRAMES`` for the motion capture.
    """

    arm_suffixes: list[str] = field(default_factory=lambda: ["LEFT", "RIGHT"])
    """Channel suffixes of the (left, right) arm."""
    optitrack_channel: str = "OPTITRACK_FRAMES"
    """Channel of ``optitrack_frame_t`` messages."""
    box_rigid_body_id: int = 1
    """OptiTrack rigid-body id of the box; its first two markers are the grasp markers (left, right)."""
    hand_rigid_body_id: int = 2
    """OptiTrack rigid-body id of the taker's hand markers (read when ``take.hand_markers``)."""
    presenting_channel: str = "HANDOVER_PRESENTING"
    """``lcmt_scope`` with 1 while the robots present the box (``task.finish: present``): what
    they signal to the person who is to take it."""
    mode_channel: str = "HANDOVER_MODE"
    """``lcmt_scope`` with the controller's mode (0 free, 1 contact): what the robots signal to the
    person, who lets go once they hold."""
    command_period: float = 1e-3
    """Period of IIWA_COMMAND (the iiwa's FRI runs at 1 kHz) [s]."""
    status_period: float = 1e-3
    """Period of the station's IIWA_STATUS [s] (Drake's simulated driver uses 5 ms; the paper's
    robots ran at 1 kHz, and so does our controller)."""
    status_timeout: float = 0.05
    """The controller holds when no valid status has arrived for this long [s]."""
    mocap_timeout: float = 0.05
    """The controller holds when no valid box frame has arrived for this long [s]."""
    max_status_latency: float = 0.01
    """Paced by status (``control``), the controller holds while a status arrives more than this
    later than the session's quickest one (its one-way delay against the least seen) [s]: a
    command computed on a state 20 ms old drives the stiff grasp unstable, while a 5 ms stall is
    best ridden out by the controller itself (a hold at the first touch made a false contact)."""
    position_margin: float = 0.1
    """A status more than this beyond a joint's position limit is rejected [rad]."""
    velocity_factor: float = 1.5
    """A status faster than this times a joint's velocity limit is rejected."""
    torque_factor: float = 1.5
    """A status whose measured torque exceeds this times a joint's effort limit is rejected."""
    hold_stiffness: float = 100.0
    """k of the free-space position hold M(q) (k e - 2 sqrt(k) v) [1/s^2] (eq. 18's form)."""
    station_status_blackouts: list[list[float]] = field(default_factory=list)
    """Test hook of the simulated station: [start, end] windows [s] in which no new status goes out."""
    station_status_nan_windows: list[list[float]] = field(default_factory=list)
    """Test hook of the simulated station: [start, end] windows [s] in which the status is NaN."""

    LIMITS: ClassVar[dict] = {
        **{name: sf.above(0) for name in ("command_period", "status_period", "status_timeout", "mocap_timeout",
                                          "max_status_latency",
                                          "velocity_factor", "torque_factor", "hold_stiffness")},
        "position_margin": sf.at_least(0),
        "station_status_blackouts": sf.time_windows(), "station_status_nan_windows": sf.time_windows(),
    }
    """What each field accepts (checked by :meth:`validate`)."""

    def suffixes(self) -> tuple[str, str]:
        """The (left, right) channel suffixes; InputError unless they are two non-empty names."""
        suffixes = self.arm_suffixes
        if len(suffixes) != 2 or not all(isinstance(s, str) and s for s in suffixes):
            raise InputError(f"LcmBoundaryConfig.arm_suffixes needs two non-empty names, got {suffixes!r}")
        return suffixes[0], suffixes[1]

    def validate(self, path: str = "LcmBoundaryConfig") -> None:
        """Raise InputError naming a bad field by ``path`` (the settings are a file of their own,
        so the default names the class): ``LcmBoundaryConfig.status_timeout must be > 0, got 0.0``."""
        self.suffixes()
        sf.check_limits(self, self.LIMITS, prefix=f"{path}.")
        if self.hand_rigid_body_id == self.box_rigid_body_id:
            raise InputError(f"{path}.hand_rigid_body_id must differ from box_rigid_body_id, "
                             f"both {self.box_rigid_body_id!r}")
