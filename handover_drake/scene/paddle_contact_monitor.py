"""PaddleContactMonitor: the true contact state from Drake's contact results (ground truth)."""

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults

from handover_drake.leaf_system import LeafSystem


class PaddleContactMonitor(LeafSystem):
    """Which paddles touch the box, how hard, and whether the box touches anything else.

    This is what the estimator is judged against: it reads the plant's contact results, which no
    controller here may use (they stand in for the force sensors the robots do not have).

    Input ports:
        ``contact_results`` (abstract ContactResults): the plant's contact results output.
        ``mode`` (1), only with ``time_step``, optional: the hybrid mode (>= 0.5: contact).  When
            connected, the per-step read is skipped (a zero is recorded) while u1 holds the box:
            ``paddle_normal_force_peak`` watches what u2 presses with, and reading every contact
            of a held box at 1 kHz in Python costs about as much as a controller.
        ``arm_contact_forces`` (``arm_contact_force_size``), only with ``time_step`` and that
            size, optional: the arms' generalized contact forces (the plant's
            ``generalized_contact_forces`` of each arm, stacked).  When connected and exactly
            zero (neither arm touches anything, e.g. the box resting on the table after the
            hand-over), the per-step read records a zero without going through the contacts
            one by one.
    Output ports:
        ``paddle_in_contact`` (2): 1 where the left / right paddle touches the box.
        ``paddle_normal_force`` (2): magnitude of the normal force of each paddle on the box [N]
            (sum over its contact points).
        ``box_on_support`` (1): 1 when the box touches something that is not a paddle (the
            table, an arm link).
        ``support_normal_force`` (1): the magnitude of the normal force of those contacts on
            the box, summed [N] (the table's, when the box is put down).
        ``contact_summary`` (6): the four above in one vector [in contact (2), normal force
            (2), on support (1), support normal force (1)].
        ``paddle_force_on_box`` (3): the paddles' net contact force on the box (both summed,
            so an even squeeze cancels), world [N]: what resists a person pulling the box away;
            read when the contact outputs are (held with ``time_step``, as they are).
        ``paddle_normal_force_peak`` (2), only with ``time_step``: the largest
            ``paddle_normal_force`` of each paddle over the last ``peak_window`` seconds, read at
            every plant step [N].  A paddle meeting the box gives a force spike of 1-2 plant steps,
            which a log sampled at the 240 Hz motion-capture rate misses more often than not;
            logged at that rate, this output still sees every step (steps in contact mode count
            as zero when ``mode`` is connected).

    When the four contact outputs are read: without ``time_step``, on demand, from the contact
    results of the moment they are read.  With ``time_step`` they are held state, read at plant
    steps only: the last step before each multiple of ``summary_period`` (the log's sample
    instants), the step at t whose (t, t + time_step] holds it, writes the contact results it
    reads (those of the interval from t on).  A log at that instant sees them (Drake publishes
    at an instant before it runs that instant's updates), without asking the plant for contact
    results between its steps: with Drake's unsampled output ports (our scene's default),
    contact results read at another instant than the step's, after the time moved, make the
    plant solve its contact problem once more (88-257 µs in the hand-over), for a log that
    samples at 240 Hz on a 1 kHz plant 200 times a second.

    Parameters:
        box_body_index: the box's BodyIndex.
        paddle_body_indices: (left, right) paddle BodyIndex values.
        time_step: the plant's step [s]; given, the monitor reads the contact results at every
            step (a periodic update) for ``paddle_normal_force_peak``, and holds the contact
            outputs as above.
        peak_window: how far back ``paddle_normal_force_peak`` looks [s]; at least the period the
            output is sampled at (default: that of 240 Hz).
        summary_period: with ``time_step``, the instants (its multiples) whose plant steps the
            contact outputs show [s]; default ``peak_window``.
    """

    def __init__(self, box_body_index, paddle_body_indices, time_step: float | None = None,
                 peak_window: float = 1.0 / 240.0, arm_contact_force_size: int | None = None,
                 summary_period: float | None = None):
        super().__init__()
        self._box = box_body_index
        self._paddles = tuple(paddle_body_indices)
        self._results = self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        # Plain ints: comparing BodyIndex objects goes through pybind (~10x slower).
        self._box_int = int(box_body_index)
        self._paddle_ints = tuple(int(i) for i in self._paddles)
        if time_step is None:
            # On demand: one pass over the contacts per change of the contact results, as one
            # port [touching (2), force (2), support (1)] (Drake caches its value): a logger of all
            # three reads one call back into Python per sample (the hand-over splits it in C++),
            # and the three outputs of those names read slices of it.
            self._summary_port = self.DeclareVectorOutputPort("contact_summary", 6, self._calc_summary,
                                                              {self._results.ticket()})
            self.DeclareVectorOutputPort("paddle_force_on_box", 3, lambda c, o: o.SetFromVector(self._evaluate(c)[3]),
                                         {self._results.ticket()})
        else:
            # Held: written by the per-step update below (served without a call into Python).
            self._summary_state = self.DeclareDiscreteState(6)
            self._summary_port = self.DeclareStateOutputPort("contact_summary", self._summary_state)
            self._net_state = self.DeclareDiscreteState(3)
            self.DeclareStateOutputPort("paddle_force_on_box", self._net_state)
        deps = {self._summary_port.cache_entry().ticket()}
        self.DeclareVectorOutputPort("paddle_in_contact", 2, lambda c, o: o.SetFromVector(self._summary(c)[0:2]), deps)
        self.DeclareVectorOutputPort("paddle_normal_force", 2, lambda c, o: o.SetFromVector(self._summary(c)[2:4]), deps)
        self.DeclareVectorOutputPort("box_on_support", 1, lambda c, o: o.SetAtIndex(0, self._summary(c)[4]), deps)
        self.DeclareVectorOutputPort("support_normal_force", 1, lambda c, o: o.SetAtIndex(0, self._summary(c)[5]), deps)
        if time_step is not None:
            if not time_step > 0.0 or not peak_window >= time_step:
                raise ValueError(f"need 0 < time_step <= peak_window, got {time_step} and {peak_window}")
            # A ring of the last n per-step forces (left, right), n steps spanning the window plus
            # the step the window starts in; the output is its maximum.
            # The slot of a step is its index modulo n (from the time: no stored cursor).
            self._time_step = float(time_step)
            self._ring_steps = int(math.ceil(peak_window / time_step - 1e-9)) + 1
            self._ring = self.DeclareDiscreteState(np.zeros(2 * self._ring_steps))
            self._mode = self.DeclareVectorInputPort("mode", 1)
            self._arm_forces = (None if arm_contact_force_size is None else
                                self.DeclareVectorInputPort("arm_contact_forces", int(arm_contact_force_size)))
            self._summary_period = float(peak_window if summary_period is None else summary_period)
            if not self._summary_period >= time_step:
                raise ValueError(f"need summary_period >= time_step, got {self._summary_period} and {time_step}")
            self.DeclarePeriodicDiscreteUpdateEvent(time_step, 0.0, self._record_step)
            # The held outputs at t = 0 (the initial state's contacts, e.g. a box on the table).
            self.DeclareInitializationDiscreteUpdateEvent(lambda c, d: self._record_summary(c, d) and None)
            self.DeclareVectorOutputPort("paddle_normal_force_peak", 2, self._calc_peak,
                                         {self.discrete_state_ticket(self._ring)})

    def _record_step(self, context, discrete_state) -> None:
        t = context.get_time()
        h = self._time_step
        # Is this the last step before a summary instant k * period, in (t, t + h]?  Drake
        # publishes (the logs) at an instant before it runs that instant's updates, so a log at
        # t + h still sees what this step writes.
        k = math.floor(t / self._summary_period + 1e-9) + 1
        summary_step = k * self._summary_period <= t + h * (1.0 + 1e-9)
        summary = None
        if summary_step:
            summary = self._record_summary(context, discrete_state)
        # Zero while u1 holds the box, and on the free-space steps where nothing touches (most of
        # them: then the count is all that is read; the summary costs ~40 µs a step in place).
        in_contact_mode = self._mode.HasValue(context) and self._mode.Eval(context)[0] >= 0.5
        if in_contact_mode:
            force = (0.0, 0.0)
        elif summary is not None:
            force = summary[2:4]
        elif (self._results.Eval(context).num_point_pair_contacts() == 0
                or (self._arm_forces is not None and self._arm_forces.HasValue(context)
                    and not self._arm_forces.Eval(context).any())):
            force = (0.0, 0.0)
        else:
            force = self._evaluate_summary(context)[2:4]
        ring = discrete_state.get_mutable_vector(self._ring).get_mutable_value()
        n = self._ring_steps
        slot = int(round(t / h)) % n
        ring[slot] = force[0]
        ring[n + slot] = force[1]

    def _record_summary(self, context, discrete_state) -> list:
        """Hold the contact outputs of ``context``'s contact results; returns the summary (6)."""
        touching, force, support, net, support_force = self._evaluate(context)
        summary = [touching[0], touching[1], force[0], force[1], support, support_force]
        discrete_state.get_mutable_vector(self._summary_state).SetFromVector(summary)
        discrete_state.get_mutable_vector(self._net_state).SetFromVector(net)
        return summary

    def _calc_peak(self, context, output) -> None:
        ring = context.get_discrete_state(self._ring).get_value().tolist()  # a few floats: cheaper
        n = self._ring_steps                                                # than numpy's max
        output.SetFromVector([_max_or_nan(ring[:n]), _max_or_nan(ring[n:])])

    def _summary(self, context) -> np.ndarray:
        return self._summary_port.Eval(context)

    def _calc_summary(self, context, output) -> None:
        output.SetFromVector(self._evaluate_summary(context))

    def _evaluate_summary(self, context) -> list:
        """[touching (2), normal force (2), support, support force] from the contact results, as floats."""
        touching, force, support, _, support_force = self._evaluate(context)
        return [touching[0], touching[1], force[0], force[1], support, support_force]

    def _evaluate(self, context):
        """(touching (2), normal force (2), support, the paddles' net force on the box (3), the
        supports' normal force) from the contact results."""
        results = self._results.Eval(context)
        box, paddles = self._box_int, self._paddle_ints
        touching = [0.0, 0.0]
        force = [0.0, 0.0]
        support = support_force = 0.0
        net = [0.0, 0.0, 0.0]
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            a, b = int(info.bodyA_index()), int(info.bodyB_index())
            if a == box:
                other, sign = b, -1.0  # contact_force() is the force on B: on the box, its opposite
            elif b == box:
                other, sign = a, 1.0
            else:
                continue
            fx, fy, fz = info.contact_force().tolist()
            nx, ny, nz = info.point_pair().nhat_BA_W.tolist()
            if other in paddles:
                k = paddles.index(other)
                touching[k] = 1.0
                force[k] += abs(fx * nx + fy * ny + fz * nz)
                net[0] += sign * fx
                net[1] += sign * fy
                net[2] += sign * fz
            else:
                support = 1.0
                support_force += abs(fx * nx + fy * ny + fz * nz)
        return np.array(touching), np.array(force), support, net, support_force


def _max_or_nan(values: list) -> float:
    """max(values), NaN if any is NaN (as numpy's max; Python's max ignores a NaN unless first)."""
    return max(values) if all(v == v for v in values) else math.nan
