"""TakeDetector: tells a person taking the presented box from a push, from positions alone."""

import math

import numpy as np

from handover_drake.handover.config import TakeDetectorConfig
from handover_drake.leaf_system import LeafSystem

# The state's layout: [take (0/1), time the box was first seen leaving along the take
# direction (NaN), time the taker's hand was first seen at the box (NaN), hand near (0/1),
# the smoothed displacement (3, NaN before the first sample)]
_TAKE, _LEAVING_SINCE, _NEAR_SINCE, _NEAR = range(4)
_DISPLACEMENT = slice(4, 7)


class TakeDetector(LeafSystem):
    """Latches ``take`` when a person is taking the box the robots present.

    The evidence, all from motion capture:

    - the box has left the contact controller's reference by more than delta: the separation
      probability of a :class:`~handover_drake.criterion.contact_probability_estimator.ContactProbabilityEstimator`
      over the 3-D distance between the measured and the desired box position (the paper's
      criterion with footnote 1's lower-bound model, so a noisy hold does not read as a
      departure), at least ``confidence``;
    - it has left towards the taker: the displacement, smoothed over ``direction_time`` (a
      first-order low-pass of the measured minus the desired position), lies within
      ``cone_deg`` of ``take_direction`` (a push from the side or from above does not; the
      smoothing keeps one noisy sample of a box returning from a push from pointing anywhere);
    - the taker holds it: with the taker's hand markers (``hand_position_measured`` connected),
      the hand has been within ``hand_reach`` of the box for ``grip_dwell`` s; without them, the
      two conditions above have held together for ``unmarked_dwell`` s, longer than a push lasts
      (paper Fig. 4 d-f: 0.3 s).

    It looks only while ``armed`` (the robots present the box); ``take`` stays 1 once set.  A
    lost sample (NaN) keeps the last judgement of the hand.  ``period`` is its tick [s] (the
    motion capture's).

    Input ports:
        ``separation_probability`` (1): P(box displacement > delta), the estimator's.
        ``box_position_measured`` (3), ``box_position_desired`` (3): world [m]; NaN: lost.
        ``hand_position_measured`` (3), optional: the taker's hand; NaN: lost.
        ``armed`` (1): >= 0.5 while the robots present the box.
    Output ports:
        ``take`` (1): 1 from the tick the take is detected.
    """

    def __init__(self, config: TakeDetectorConfig, period: float):
        super().__init__()
        config.validate()
        if not period > 0:
            raise ValueError(f"TakeDetector: period must be > 0, got {period!r}")
        self._config = config
        direction = np.asarray(config.take_direction, dtype=float)
        self._direction = (direction / np.linalg.norm(direction)).tolist()
        self._cos_cone = math.cos(math.radians(config.cone_deg))
        self._probability = self.DeclareVectorInputPort("separation_probability", 1)
        self._measured = self.DeclareVectorInputPort("box_position_measured", 3)
        self._desired = self.DeclareVectorInputPort("box_position_desired", 3)
        self._hand = self.DeclareVectorInputPort("hand_position_measured", 3)
        self._armed = self.DeclareVectorInputPort("armed", 1)
        self._smoothing = 1.0 - float(np.exp(-period / config.direction_time)) if config.direction_time > 0 else 1.0
        self._state = self.DeclareDiscreteState(np.array([0.0, np.nan, np.nan, 0.0, np.nan, np.nan, np.nan]))
        self._take = self.DeclareDiscreteState(np.zeros(1))  # its own group: served from the Context
        self.DeclareStateOutputPort("take", self._take)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def _smooth_displacement(self, context, s) -> list:
        """Advance the low-passed displacement by this tick's sample (a lost one: held)."""
        x, r = self._measured.Eval(context), self._desired.Eval(context)
        sample = [float(x[k] - r[k]) for k in range(3)]
        if sample[0] == sample[0] and sample[1] == sample[1] and sample[2] == sample[2]:
            if s[4] != s[4]:
                s[_DISPLACEMENT] = sample
            else:
                a = self._smoothing
                s[_DISPLACEMENT] = [s[4 + k] + a * (sample[k] - s[4 + k]) for k in range(3)]
        return s[_DISPLACEMENT].tolist()

    def _leaving(self, context, d) -> bool:
        """Confidently displaced, towards the taker (``d``: the smoothed displacement)."""
        if not self._probability.Eval(context)[0] >= self._config.confidence:
            return False
        norm = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        if not norm > 0.0:  # also a NaN sample: no direction to judge
            return False
        along = sum(d[k] * self._direction[k] for k in range(3))
        return along >= self._cos_cone * norm

    def _update(self, context, discrete_state):
        s = discrete_state.get_mutable_value(self._state)
        if s[_TAKE] >= 0.5:
            return
        t = context.get_time()
        if not self._armed.Eval(context)[0] >= 0.5:
            s[_LEAVING_SINCE] = s[_NEAR_SINCE] = math.nan
            s[_NEAR] = 0.0
            s[_DISPLACEMENT] = math.nan
            return
        c = self._config
        leaving = self._leaving(context, self._smooth_displacement(context, s))
        if not leaving:
            s[_LEAVING_SINCE] = math.nan
        elif s[_LEAVING_SINCE] != s[_LEAVING_SINCE]:
            s[_LEAVING_SINCE] = t
        if self._hand.HasValue(context):
            hand, box = self._hand.Eval(context), self._measured.Eval(context)
            gap = math.sqrt(sum(float(hand[k] - box[k]) ** 2 for k in range(3)))
            if gap == gap:  # both seen: judge afresh; else keep the last judgement
                s[_NEAR] = float(gap <= c.hand_reach)
            if s[_NEAR] < 0.5:
                s[_NEAR_SINCE] = math.nan
            elif s[_NEAR_SINCE] != s[_NEAR_SINCE]:
                s[_NEAR_SINCE] = t
            taken = leaving and s[_NEAR_SINCE] == s[_NEAR_SINCE] and t - s[_NEAR_SINCE] >= c.grip_dwell - 1e-9
        else:
            taken = leaving and t - s[_LEAVING_SINCE] >= c.unmarked_dwell - 1e-9
        if taken:
            s[_TAKE] = 1.0
            discrete_state.get_mutable_value(self._take)[0] = 1.0
