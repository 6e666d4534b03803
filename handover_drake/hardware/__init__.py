"""The boundary to real arms (the paper ran on two iiwas at 1 kHz with a 240 Hz OptiTrack): the
controller and the robot station as two diagrams that talk over LCM, as Drake's hardware stations do.

Exports ``build_controller``, ``build_station``, ``simulate_lcm_loopback`` (both on one in-process
bus), ``LcmBoundaryConfig``, and the boundary's systems (``IiwaStatusMonitor``, ``CommandGuard``,
``GravityTorques``, ``OptitrackFrameSender``, ``OptitrackBoxReceiver``, ``OptitrackHandReceiver``,
``AssumedRelease``), and a session's LCM traffic for offline replay (``SessionRecorder``,
``read_session``).
"""

from handover_drake._exports import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "LcmBoundaryConfig": "config",
    "build_controller": "controller",
    "build_station": "station",
    "build_loopback": "loopback",
    "simulate_lcm_loopback": "loopback",
    "IiwaStatusMonitor": "iiwa_status_monitor",
    "CommandGuard": "command_guard",
    "GravityTorques": "gravity_torques",
    "OptitrackFrameSender": "optitrack_frame_sender",
    "OptitrackBoxReceiver": "optitrack_box_receiver",
    "OptitrackHandReceiver": "optitrack_hand_receiver",
    "SessionRecorder": "session_log",
    "RecordedSession": "session_log",
    "read_session": "session_log",
    "AssumedRelease": "assumed_release",
    "ScopeReceiver": "scope_receiver",
    "MessageAge": "message_age",
    "StatusFaults": "status_faults",
})
