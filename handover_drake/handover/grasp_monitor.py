"""GraspMonitor: is the two-paddle grasp centred and still, judged from positions only."""

import math

import numpy as np

from handover_drake.handover.config import GraspMonitorConfig
from handover_drake.rotations import quaternion_to_rotation
from handover_drake.leaf_system import LeafSystem

__all__ = ["GraspMonitor"]

# Discrete state layout: filtered paddle points in box axes (6), their values when contact mode
# began (6), filtered window-mean distance, its value when contact began, contact-mode flag (1:
# anchored), time the checks last failed, the four measures (lateral, gap, slip, creep).
_R, _R0, _D, _D0, _ON, _FAIL, _MEASURES = 0, 6, 12, 13, 14, 15, 16
_SIZE = 20


class GraspMonitor(LeafSystem):
    """Watches the grasp with what the robots measure: the motion-capture box pose, the paddle
    contact points from the arms' joint angles, and the estimator's window-mean distance.

    Each tick it expresses both paddle points in the measured box frame, low-passes them
    (``filter_time``) and compares them with the grasp faces (``face_centres``, ``face_normals``,
    box axes): how far each point lies along its face from the face centre (``lateral``), how
    far outside the face (``gap``: a paddle tilted onto its edge spheres no longer has its
    contact point on the face), and, from the tick contact mode began, how far each point has
    drifted along its face (``slip``) and how far the window-mean distance has risen
    (``creep``: what, past the criterion's delta, makes the selector declare separation).
    The grasp is stable once all four are within the config's limits for ``stable_time``
    without a break.  Before contact mode the grasp is not stable (there is none).

    Input ports:
        ``box_pose_measured`` (7): [qw qx qy qz x y z] (world), finite (hold the last valid sample).
        ``paddle_positions`` (6): the two paddle contact points, world [m].
        ``distance_mean`` (1): the estimator's window-mean distance [m].  Optional: unconnected,
            the creep check is skipped.
        ``mode`` (1): the selector's mode (1: contact).
    Output ports:
        ``grasp_stable`` (1): 1 when the grasp has passed every check for ``stable_time``.
        ``slip`` (1): 1 while any check fails in contact mode (a slipping or off-centre grasp).
        ``grasp_measures`` (4): [lateral, gap, slip, creep] [m], the worse paddle of each.
    """

    def __init__(self, config: GraspMonitorConfig, face_centres, face_normals, period: float):
        super().__init__()
        config.validate()
        if not period > 0:
            raise ValueError(f"GraspMonitor: period must be > 0, got {period!r}")
        centres = np.asarray(face_centres, dtype=float)
        normals = np.asarray(face_normals, dtype=float)
        if centres.shape != (2, 3) or normals.shape != (2, 3):
            raise ValueError(f"GraspMonitor: face_centres and face_normals must be 2 x 3, got "
                             f"{centres.shape} and {normals.shape}")
        lengths = np.linalg.norm(normals, axis=1)
        if not np.all(lengths > 0):
            raise ValueError("GraspMonitor: face_normals must be non-zero")
        self._config = config
        self._centres = centres
        self._normals = normals / lengths[:, None]
        self._period = float(period)
        # The low-pass gain of one tick (exact for a first-order filter).
        self._alpha = 1.0 - math.exp(-self._period / float(config.filter_time))
        self._limits = np.array([config.max_lateral_offset, config.max_gap, config.max_slip,
                                 config.max_distance_creep])
        self._pose = self.DeclareVectorInputPort("box_pose_measured", 7)
        self._paddles = self.DeclareVectorInputPort("paddle_positions", 6)
        self._distance = self.DeclareVectorInputPort("distance_mean", 1)
        self._mode = self.DeclareVectorInputPort("mode", 1)
        initial = np.zeros(_SIZE)
        initial[_R:_R0] = initial[_D] = np.nan  # the filters start at their first sample
        initial[_FAIL] = 0.0
        self._state = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)
        state = {self.discrete_state_ticket(self._state)}
        self.DeclareVectorOutputPort("grasp_stable", 1, self._calc_stable, state | {self.time_ticket()})
        self.DeclareVectorOutputPort("slip", 1, self._calc_slip, state)
        self.DeclareVectorOutputPort("grasp_measures", 4, self._calc_measures, state)

    @property
    def config(self) -> GraspMonitorConfig:
        return self._config

    def paddle_points_in_box(self, box_pose, paddle_positions) -> np.ndarray:
        """The two paddle points in box axes, relative to the box centre (2 x 3)."""
        R = np.array(quaternion_to_rotation(list(map(float, box_pose[:4])))).reshape(3, 3)
        p = np.asarray(box_pose[4:7], dtype=float)
        points = np.asarray(paddle_positions, dtype=float).reshape(2, 3)
        return (points - p) @ R  # rows: R^T (point - p)

    def measures(self, points, anchor, distance, distance_anchor) -> np.ndarray:
        """[lateral, gap, slip, creep] of paddle points (2 x 3, box axes) against the faces and
        against ``anchor`` (their values when contact began; NaN: no slip yet); creep is
        ``distance - distance_anchor`` (0 if either is NaN)."""
        offsets = points - self._centres
        normal = np.sum(offsets * self._normals, axis=1)
        along = offsets - normal[:, None] * self._normals
        drift = points - anchor
        drift_along = drift - np.sum(drift * self._normals, axis=1)[:, None] * self._normals
        slip = np.linalg.norm(drift_along, axis=1).max()
        creep = distance - distance_anchor
        return np.array([np.linalg.norm(along, axis=1).max(), normal.max(),
                         0.0 if slip != slip else slip, 0.0 if creep != creep else creep])

    def _update(self, context, discrete_state) -> None:
        s = discrete_state.get_mutable_value(self._state)
        t = context.get_time()
        points = self.paddle_points_in_box(self._pose.Eval(context), self._paddles.Eval(context)).ravel()
        distance = float(self._distance.Eval(context)[0]) if self._distance.HasValue(context) else math.nan
        a = self._alpha
        s[_R:_R0] = points if s[_R] != s[_R] else s[_R:_R0] + a * (points - s[_R:_R0])
        if distance == distance:
            s[_D] = distance if s[_D] != s[_D] else s[_D] + a * (distance - s[_D])
        in_contact = self._mode.Eval(context)[0] >= 0.5
        if not in_contact:
            s[_ON], s[_FAIL] = 0.0, t
            s[_R0:_D] = np.nan
            s[_D0] = np.nan
            s[_MEASURES:] = 0.0
            return
        if s[_ON] < 0.5:
            # Contact mode begins: what the grasp looks like now is the reference for slip.
            s[_ON] = 1.0
            s[_R0:_D], s[_D0] = s[_R:_R0], s[_D]
        filtered = s[_R:_R0].reshape(2, 3)
        m = self.measures(filtered, s[_R0:_D].reshape(2, 3), s[_D], s[_D0])
        s[_MEASURES:] = m
        if np.any(m > self._limits):
            s[_FAIL] = t

    def _calc_stable(self, context, output) -> None:
        s = context.get_discrete_state(self._state).get_value()
        stable = s[_ON] >= 0.5 and context.get_time() - s[_FAIL] >= self._config.stable_time - 1e-9
        output.SetAtIndex(0, float(stable))

    def _calc_slip(self, context, output) -> None:
        s = context.get_discrete_state(self._state).get_value()
        output.SetAtIndex(0, float(s[_ON] >= 0.5 and bool(np.any(s[_MEASURES:] > self._limits))))

    def _calc_measures(self, context, output) -> None:
        output.SetFromVector(context.get_discrete_state(self._state).get_value()[_MEASURES:])
