"""What the controller sees (paper Sections III-IV): noisy positions, the 240 Hz motion capture of
the box's markers, and recorded motion capture.

Exports ``NoisySensor``, ``MocapSensor`` (and ``MocapConfig``, ``add_motion_capture``, its wiring),
``HoldLastValid``, ``BodyPoints``, the recording readers (``load_pose_csv``, ``load_wrench_csv``) and
``RecordingSource``.
"""

from handover_drake._exports import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "SeededSystem": "seeded",
    "NoisySensor": "noisy_sensor",
    "MocapSensor": "mocap_sensor",
    "HoldLastValid": "hold_last_valid",
    "BodyPoints": "body_points",
    "MocapConfig": "config",
    "add_motion_capture": "builder",
    "PoseRecording": "recording",
    "WrenchRecording": "recording",
    "load_pose_csv": "recording",
    "load_wrench_csv": "recording",
    "RecordingSource": "recording_source",
})
