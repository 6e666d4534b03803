"""SurfaceTaskPlanner: the paddle's path onto a surface, along it and off it (paper Fig. 1)."""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix

from handover_drake.handover.human_carrier import minimum_jerk
from handover_drake.rotations import quaternion_multiply, quaternion_to_rotation_vector, rotation_vector_to_quaternion
from handover_drake.surface.config import SurfaceTaskConfig
from handover_drake.leaf_system import LeafSystem


class SurfacePhase(IntEnum):
    """The task's phases, in order (the ``phase`` output)."""

    MOVE = 0  # free: from home to above the contact point, face down
    DESCEND = 1  # free: towards the surface at the approach speed, until contact mode
    PRESS = 2  # contact: the push ramps up, then holds still
    WIPE = 3  # contact: along the surface, pushing
    HOLD = 4  # contact: pressing still after the wipe
    UNLOAD = 5  # contact: the push ramps down, then the pad lifts off, until free mode
    LIFT = 6  # free: up to the lift height and stay


class SurfaceTaskPlanner(LeafSystem):
    """The pad's desired pose and velocity and the normal force, phase by phase.

    It never decides contact: DESCEND turns into PRESS when the selector's ``mode`` becomes 1,
    and UNLOAD into LIFT when it turns 0 again (the criterion confirms the break).  Everything
    is in the *believed* surface's frame S (its z axis the outward normal): the pad comes down
    along -z_S at ``approach_speed`` onto ``contact_point``, wipes along the surface, and lifts
    off along +z_S.  The pad face looks along -z_S throughout, after the first move.

    In contact the tangential reference starts where the pad is at the switch (``pad_position``,
    from the encoders), so u1 takes over without a jump; the normal axis is the force's (the
    ``normal_force`` output, [N], positive into the surface), and in UNLOAD, once the push is
    gone, a velocity off the surface (``lift_speed``).

    Input ports:
        ``mode`` (1): the selector's mode (1 contact).
        ``pad_position`` (3): the pad face centre in world, from the encoders [m].
    Output ports:
        ``pose_desired`` (7): [qw qx qy qz x y z] of the pad frame in world.
        ``velocity_desired`` (6): [omega; v] in world.
        ``normal_force`` (1): the push on the surface [N].
        ``phase`` (1): the :class:`SurfacePhase`.

    Parameters:
        config: the task.
        surface: the believed surface's pose in world (a ``RigidTransform``; its z = 0 plane).
        home_pose: the pad frame's pose at home (the start of the first move).
        period: the phase logic's tick [s].
    """

    def __init__(self, config: SurfaceTaskConfig, surface: RigidTransform, home_pose: RigidTransform,
                 period: float = 1e-3):
        super().__init__()
        config.validate()
        self._c = config
        # Copies: RotationMatrix.col() is a view into the matrix, which does not outlive it.
        R_WS = surface.rotation().matrix().copy()
        self._normal = R_WS[:, 2].copy()
        # The contact point: world (x, y) of the task, on the surface's plane (straight below or
        # above along the vertical, as far as the plane is from level).
        cx, cy = config.contact_point
        p_S = surface.inverse().multiply([cx, cy, 0.0])
        contact = surface.multiply([p_S[0], p_S[1], 0.0])
        # Positions in world: above the contact point, and the descent's end below the surface.
        self._contact = contact
        self._above = contact + config.approach_height * self._normal
        self._below = contact - config.press_depth * self._normal
        direction = np.asarray(config.wipe_direction, dtype=float)
        direction = direction - (direction @ self._normal) * self._normal
        self._wipe = config.wipe_length * direction / np.linalg.norm(direction)
        # Face down: the pad frame's z along -z_S, its x along the wipe's direction.
        x = self._wipe / np.linalg.norm(self._wipe) if config.wipe_length > 0 else R_WS[:, 0]
        z = -self._normal
        R_face = np.column_stack([x, np.cross(z, x), z])
        self._q_face = RotationMatrix(R_face).ToQuaternion().wxyz()
        self._q_home = home_pose.rotation().ToQuaternion().wxyz()
        self._p_home = home_pose.translation().copy()
        self._descent = (config.approach_height + config.press_depth) / config.approach_speed
        self._mode = self.DeclareVectorInputPort("mode", 1)
        self._pad = self.DeclareVectorInputPort("pad_position", 3)
        # [phase, phase start time, anchor (3): the pad where contact began or the break came]
        self._state = self.DeclareDiscreteState(np.zeros(5))
        self._phase_state = self.DeclareDiscreteState(np.zeros(1))
        self.DeclareStateOutputPort("phase", self._phase_state)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        deps = {self.time_ticket(), self.discrete_state_ticket(self._state)}
        self._reference = self.DeclareVectorOutputPort("reference", 14, self._calc_reference, deps)
        ref = {self._reference.cache_entry().ticket()}
        self.DeclareVectorOutputPort("pose_desired", 7, lambda c, o: o.SetFromVector(self._reference.Eval(c)[:7]), ref)
        self.DeclareVectorOutputPort("velocity_desired", 6, lambda c, o: o.SetFromVector(self._reference.Eval(c)[7:13]), ref)
        self.DeclareVectorOutputPort("normal_force", 1, lambda c, o: o.SetAtIndex(0, self._reference.Eval(c)[13]), ref)

    def wipe_middle_pose(self) -> RigidTransform:
        """The pad's pose halfway along the wipe, face down on the surface."""
        return RigidTransform(Quaternion(self._q_face), self._contact + 0.5 * self._wipe)

    @property
    def normal(self) -> np.ndarray:
        """The believed surface's outward normal in world."""
        return self._normal.copy()

    def _slerp(self, x):
        """The orientation a fraction x of the way from home to face down, and the whole turn's
        rotation vector (world axes)."""
        rotation = np.array(quaternion_to_rotation_vector(quaternion_multiply(self._q_face, _conjugate(self._q_home))))
        q = np.array(quaternion_multiply(rotation_vector_to_quaternion(x * rotation), self._q_home))
        return q, rotation

    def _update(self, context, discrete_state):
        s = discrete_state.get_mutable_value(self._state)
        phase, start = int(s[0]), s[1]
        t = context.get_time()
        c = self._c
        following = None
        if phase == SurfacePhase.MOVE and t - start >= c.move_duration:
            following = SurfacePhase.DESCEND
        elif phase == SurfacePhase.DESCEND and self._mode.Eval(context)[0] >= 0.5:
            following = SurfacePhase.PRESS
            s[2:5] = self._pad.Eval(context)
        elif phase == SurfacePhase.PRESS and t - start >= c.force_ramp + c.dwell:
            following = SurfacePhase.WIPE
        elif phase == SurfacePhase.WIPE and t - start >= c.wipe_duration:
            following = SurfacePhase.HOLD
        elif phase == SurfacePhase.HOLD and t - start >= c.dwell:
            following = SurfacePhase.UNLOAD
        elif phase == SurfacePhase.UNLOAD and not self._mode.Eval(context)[0] >= 0.5:
            following = SurfacePhase.LIFT
            s[2:5] = self._pad.Eval(context)
        if following is not None:
            s[0], s[1] = float(following), t
            discrete_state.get_mutable_value(self._phase_state)[0] = float(following)

    def _calc_reference(self, context, output):
        s = context.get_discrete_state(self._state).get_value()
        phase, elapsed, anchor = int(s[0]), context.get_time() - s[1], s[2:5]
        c = self._c
        q, w = self._q_face, np.zeros(3)
        v, force = np.zeros(3), 0.0
        if phase == SurfacePhase.MOVE:
            x, dx, _ = minimum_jerk(elapsed / c.move_duration)
            p = self._p_home + x * (self._above - self._p_home)
            v = dx / c.move_duration * (self._above - self._p_home)
            q, w = self._slerp(x)
            w = dx / c.move_duration * w
        elif phase == SurfacePhase.DESCEND:
            x = min(elapsed / self._descent, 1.0)
            p = self._above + x * (self._below - self._above)
            v = (self._below - self._above) / self._descent if x < 1.0 else v
        elif phase == SurfacePhase.LIFT:
            x, dx, _ = minimum_jerk(elapsed / c.move_duration)
            top = anchor + (c.lift_height - (anchor - self._contact) @ self._normal) * self._normal
            p = anchor + x * (top - anchor)
            v = dx / c.move_duration * (top - anchor)
        else:  # in contact: along the surface from the anchor; across it, the force
            p = anchor.copy()
            ramp = min(elapsed / c.force_ramp, 1.0)
            force = c.normal_force
            if phase == SurfacePhase.PRESS:
                force = ramp * c.normal_force
            elif phase == SurfacePhase.WIPE:
                x, dx, _ = minimum_jerk(elapsed / c.wipe_duration)
                p = anchor + x * self._wipe
                v = dx / c.wipe_duration * self._wipe
            elif phase in (SurfacePhase.HOLD, SurfacePhase.UNLOAD):
                p = anchor + self._wipe
                if phase == SurfacePhase.UNLOAD:  # let go of the push, then lift off
                    force = (1.0 - ramp) * c.normal_force
                    if ramp >= 1.0:
                        v = c.lift_speed * self._normal
        output.SetFromVector(np.concatenate([q, p, w, v, [force]]))


def _conjugate(q) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]])
