"""CommandGuard: the last line before the robots; finite, clamped commands, and a hold on lost data."""

import logging
import math

import numpy as np

from handover_drake.hardware.config import LcmBoundaryConfig
from handover_drake.scene import iiwa_facts
from handover_drake.leaf_system import LeafSystem

LOG = logging.getLogger(__name__)


class CommandGuard(LeafSystem):
    """Pass the controller's torque command through while its inputs are fresh; hold otherwise.

    The command is in the iiwa's torque-mode convention (gravity compensation left out: the robot
    adds it).  It is passed through, clamped to the joints' effort limits, while the status of
    both arms and the box's motion capture are fresh and the command is finite.  Otherwise the
    guard *holds*, and logs it once per episode:

    - in contact mode it keeps sending the last good command, i.e. the last squeeze and pose;
      when the status is late (not lost: it still shows the arms moving) the free-space
      position hold below is added, braking the arms where they were while the squeeze stays;
    - in free space it holds the arms where they were when the hold began, by joint impedance
      ``M(q) (k (q_hold - q) - 2 sqrt(k) v)`` on the last accepted status (eq. 18's form, gravity
      left to the robot; scaling by the mass matrix keeps the light wrist joints as stable as the
      heavy shoulder ones at 1 kHz); for an arm with no status at all that is zero torque, the
      robot's own gravity compensation holding it.

    ``k`` is ``hold_stiffness`` and the tick ``command_period``, both of the boundary's
    :class:`~handover_drake.hardware.config.LcmBoundaryConfig`.

    The hold ends at the first tick with everything fresh again.  Every output is finite and
    within the effort limits, whatever the inputs.

    Input ports:
        ``tau`` (14): the controller's command, left 1..7 then right 1..7 [N m].
        ``mode`` (1): the selector's mode (0 free, 1 contact).
        ``status_ok`` (2): per arm, 1 while its status is fresh.
        ``mocap_ok`` (1): 1 while the box's motion capture is fresh.
        ``arm_state`` (28): [q_left, q_right, v_left, v_right] of the last accepted status.
        ``status_late`` (1, optional): 1 while the status arrives too late to act on
            (:class:`~handover_drake.hardware.status_paced_loop.StatusPacedLoop` sets it); a
            hold as for a lost status.  Unconnected: never late.
    Output ports:
        ``tau`` (14): the command to send [N m].
        ``holding`` (1): 1 while holding.
    """

    def __init__(self, arms_plant, config: LcmBoundaryConfig):
        super().__init__()
        config.validate()
        period = config.command_period
        self._limit = np.tile(np.asarray(iiwa_facts.effort_limits(), dtype=float), 2)
        self._negative_limit = -self._limit
        self._plant = arms_plant
        self._plant_context = arms_plant.CreateDefaultContext()
        self._k = float(config.hold_stiffness)
        self._d = 2.0 * np.sqrt(self._k)
        self._tau = self.DeclareVectorInputPort("tau", 14)
        self._mode = self.DeclareVectorInputPort("mode", 1)
        self._status_ok = self.DeclareVectorInputPort("status_ok", 2)
        self._mocap_ok = self.DeclareVectorInputPort("mocap_ok", 1)
        self._arm_state = self.DeclareVectorInputPort("arm_state", 28)
        self._status_late = self.DeclareVectorInputPort("status_late", 1)
        # [holding, last good command (14), hold position (14), hold episodes]
        self._state = self.DeclareDiscreteState(np.zeros(30))
        # Inputs and state only (not time): a clock tick alone does not invalidate the command.
        self.DeclareVectorOutputPort("tau", 14, self._calc_tau,
                                     {self.all_input_ports_ticket(), self.discrete_state_ticket(self._state)})
        self.DeclareVectorOutputPort(
            "holding", 1, lambda c, o: o.SetAtIndex(0, c.get_discrete_state(self._state).GetAtIndex(0)),
            {self.discrete_state_ticket(self._state)})
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def hold_torque(self, q_hold, q, v) -> np.ndarray:
        """M(q) (k (q_hold - q) - d v): the free-space position hold, gravity excluded [N m]."""
        q = np.nan_to_num(q)
        self._plant.SetPositions(self._plant_context, q)
        mass = self._plant.CalcMassMatrix(self._plant_context)
        return mass @ (self._k * (np.asarray(q_hold) - q) - self._d * np.nan_to_num(v))

    def _late(self, context) -> bool:
        return self._status_late.HasValue(context) and self._status_late.Eval(context)[0] >= 0.5

    def _fresh(self, context):
        """(everything fresh, the command if finite else None, why not fresh)."""
        tau = self._tau.Eval(context)
        status = self._status_ok.Eval(context)
        status_ok = status[0] >= 0.5 and status[1] >= 0.5
        late = status_ok and self._late(context)
        mocap_ok = self._mocap_ok.Eval(context)[0] >= 0.5
        finite = all(map(math.isfinite, tau.tolist()))  # (a third of numpy's .all() on 14 numbers)
        if status_ok and not late and mocap_ok and finite:  # every tick but a fault's: no strings
            return True, tau, ""
        reasons = [why for why, bad in (("status lost", not status_ok), ("status late", late),
                                        ("motion capture lost", not mocap_ok), ("non-finite command", not finite))
                   if bad]
        return False, (tau if finite else None), ", ".join(reasons)

    def _clamp(self, tau) -> np.ndarray:
        """``tau`` within the effort limits (np.clip costs twice as much on 14 numbers)."""
        return np.minimum(np.maximum(tau, self._negative_limit), self._limit)

    def _update(self, context, discrete_state):
        s = discrete_state.get_mutable_value(self._state)
        fresh, tau, why = self._fresh(context)
        if fresh:
            if s[0]:
                LOG.warning("boundary: hold ends at t = %.3f s", context.get_time())
            s[0] = 0.0
            s[1:15] = self._clamp(tau)
            return
        if not s[0]:
            s[0], s[29] = 1.0, s[29] + 1.0
            s[15:29] = self._arm_state.Eval(context)[:14]
            LOG.warning("boundary: holding at t = %.3f s (%s)", context.get_time(), why)

    def _calc_tau(self, context, output):
        s = context.get_discrete_state(self._state).get_value()
        fresh, tau, _ = self._fresh(context)
        if fresh and not s[0]:
            output.SetFromVector(self._clamp(tau))
            return
        if self._mode.Eval(context)[0] >= 0.5:
            held = s[1:15]  # the last squeeze and pose
            if self._late(context):  # a late status still shows the arms moving: brake them
                x = self._arm_state.Eval(context)
                held = held + self.hold_torque(s[15:29] if s[0] else x[:14], x[:14], x[14:])
        else:
            # Hold where the arms were; before the periodic update records that, where they are.
            x = self._arm_state.Eval(context)
            q_hold = s[15:29] if s[0] else x[:14]
            status = np.repeat(self._status_ok.Eval(context) >= 0.5, 7)
            held = np.where(status, self.hold_torque(q_hold, x[:14], x[14:]), 0.0)
        output.SetFromVector(self._clamp(np.nan_to_num(held)))
