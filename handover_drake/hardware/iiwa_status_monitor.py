"""IiwaStatusMonitor: accept only fresh, finite, in-range iiwa status, and say when it is stale."""

import logging
import math

import numpy as np

from handover_drake.hardware.config import LcmBoundaryConfig
from handover_drake.scene import iiwa_facts
from handover_drake.leaf_system import LeafSystem

LOG = logging.getLogger(__name__)


class IiwaStatusMonitor(LeafSystem):
    """The last valid status of one arm, from an ``IiwaStatusReceiver``'s outputs.

    Every ``period`` it looks at the decoded status.  A status is *new* when ``time_measured``
    (the message's utime) differs from the last one seen; Drake's receiver reads zero until the
    first message arrives, so a message stamped exactly 0 is taken for "nothing yet" (a real
    driver stamps wall-clock microseconds).  A new status is accepted when every number is
    finite and within the arm's limits (position within ``position_margin`` of the limits,
    velocity within ``velocity_factor`` and torque within ``torque_factor`` times the limits);
    otherwise it is rejected and logged.  ``status_ok`` is 1 while the last accepted status is at
    most ``status_timeout`` old (by the Context's clock).  The margin, the factors and the timeout
    are the boundary's :class:`~handover_drake.hardware.config.LcmBoundaryConfig`; ``name`` labels
    the log lines, ``initial_position`` (7) is reported until the first accepted status.

    Input ports:
        ``time_measured`` (1), ``position_measured`` (7), ``velocity_estimated`` (7),
        ``torque_measured`` (7): an ``IiwaStatusReceiver``'s outputs of the same names.
    Output ports:
        ``state`` (14): [q, v] of the last accepted status [rad, rad/s]; before the first,
        ``initial_position`` at rest (the controller's branches initialise from it, so the arms
        must start there, as in the simulated station; ``status_ok`` stays 0 meanwhile).
        ``status_ok`` (1): 1 while the accepted status is fresh, else 0.
        ``rejected`` (1): number of status messages rejected so far.
    """

    def __init__(self, name: str, config: LcmBoundaryConfig, period: float, initial_position):
        super().__init__()
        config.validate()
        if not period > 0:
            raise ValueError(f"IiwaStatusMonitor: period must be > 0, got {period!r}")
        self._name = name
        self._timeout = float(config.status_timeout)
        lower, upper = iiwa_facts.position_limits()
        self._q_max = np.asarray(upper) + config.position_margin
        self._q_min = np.asarray(lower) - config.position_margin
        self._v_max = np.asarray(iiwa_facts.velocity_limits()) * config.velocity_factor
        self._tau_max = np.asarray(iiwa_facts.effort_limits()) * config.torque_factor
        # All 21 bounds as one box, for one comparison per status (NaN fails it too).
        self._low = np.concatenate([self._q_min, -self._v_max, -self._tau_max])
        self._high = np.concatenate([self._q_max, self._v_max, self._tau_max])
        self._bounds = list(zip(self._low.tolist(), self._high.tolist()))  # for the per-status check
        self._stamp = self.DeclareVectorInputPort("time_measured", 1)
        self._q = self.DeclareVectorInputPort("position_measured", 7)
        self._v = self.DeclareVectorInputPort("velocity_estimated", 7)
        self._tau = self.DeclareVectorInputPort("torque_measured", 7)
        # Three groups, so that ``state`` and ``rejected`` are served from the state by Drake (no
        # Python call per tick): [q (7), v (7)] of the last accepted status; the rejected count;
        # [last stamp seen, context time of the last accepted status (-inf before the first)].
        self._accepted = self.DeclareDiscreteState(
            np.concatenate([np.asarray(initial_position, dtype=float), np.zeros(7)]))
        self._rejected = self.DeclareDiscreteState(1)
        self._seen = self.DeclareDiscreteState(np.array([0.0, -math.inf]))
        self.DeclareStateOutputPort("state", self._accepted)
        self.DeclareVectorOutputPort(
            "status_ok", 1,
            lambda c, o: o.SetAtIndex(0, float(c.get_time() - self._last_seen(c)[1] <= self._timeout)),
            {self.time_ticket(), self.discrete_state_ticket(self._seen)})  # the only one that ages
        self.DeclareStateOutputPort("rejected", self._rejected)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def _last_seen(self, context):
        return context.get_discrete_state(self._seen).get_value()

    def problem(self, q, v, tau) -> str:
        """Why a status is rejected ('' when it is valid)."""
        values = q.tolist() + v.tolist() + tau.tolist()
        for x, (low, high) in zip(values, self._bounds):
            if not low <= x <= high:  # NaN fails it too
                break
        else:  # the common case (on floats: numpy's per-call cost is most of it); reasons only for a bad status
            return ""
        q, v, tau = np.asarray(q), np.asarray(v), np.asarray(tau)
        if not np.all(np.isfinite(values)):
            return "non-finite values"
        if np.any(q > self._q_max) or np.any(q < self._q_min):
            return f"position out of range: {np.round(q, 3).tolist()}"
        if np.any(np.abs(v) > self._v_max):
            return f"velocity out of range: {np.round(v, 3).tolist()}"
        if np.any(np.abs(tau) > self._tau_max):
            return f"torque out of range: {np.round(tau, 1).tolist()}"
        return ""

    def _update(self, context, discrete_state):
        seen = discrete_state.get_mutable_value(self._seen)
        stamp = self._stamp.Eval(context)[0]
        if stamp == seen[0] or stamp == 0.0:
            return  # nothing new
        seen[0] = stamp
        q, v, tau = self._q.Eval(context), self._v.Eval(context), self._tau.Eval(context)
        problem = self.problem(q, v, tau)
        if problem:
            discrete_state.get_mutable_value(self._rejected)[0] += 1.0
            LOG.warning("%s: status rejected at t = %.3f s (%s)", self._name, context.get_time(), problem)
            return
        accepted = discrete_state.get_mutable_value(self._accepted)
        accepted[:7], accepted[7:] = q, v
        seen[1] = context.get_time()
