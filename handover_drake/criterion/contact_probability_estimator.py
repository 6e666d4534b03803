"""ContactProbabilityEstimator: the paper's windowed contact probability as a Drake system."""

from __future__ import annotations

import math

import numpy as np

from handover_drake.criterion import estimator_kernel
from handover_drake.criterion.stats import CriterionParameters, RunningWindow, probabilities
from handover_drake.leaf_system import LeafSystem


class ContactProbabilityEstimator(LeafSystem):
    """P(true distance <= delta) over the last T_k samples of ||x - x^e|| (paper eq. 8).

    Every ``period`` seconds it measures r = ||system_position - agent_position||, pushes it into
    a running window kept in its discrete state (O(1) per tick) and updates its outputs, which
    are held between ticks.  A NaN in either input (a lost marker) is a missing sample; see
    :mod:`handover_drake.criterion.stats` for what the window does with it and for the three modes.

    Input ports (``inputs="positions"``, the paper's):
        ``system_position`` (size d): the robot's grasp points x (stacked).
        ``agent_position`` (size d): the object's grasp points x^e, as measured.
    Input port (``inputs="distance"``: a distance measurement of its own, e.g.
    :class:`~handover_drake.criterion.point_to_geometry_distance.PointToGeometryDistance`):
        ``distance`` (1): the measured distance r (NaN: a missing sample); the parameters'
        ``noise_model`` says how its noise enters (a norm or a signed distance).
    Output ports:
        ``contact_probability`` (1): P(D <= delta), upper-bound model (for making contact).
        ``separation_probability`` (1): P(D > delta), lower-bound model (for breaking contact).
        ``distance_measured`` (1): the latest r (NaN for a missing sample).
        ``distance_mean`` (1): window mean of r (NaN while the window is empty).
        ``distance_spread`` (1): window standard deviation of r (NaN below two samples).
        ``estimate`` (5): the five above, in that order (for a logger of several: one read).

    In the ``normal`` and ``chi`` modes a tick is one compiled call
    (:mod:`~handover_drake.criterion.estimator_kernel`, the same arithmetic as the statistics
    module, which the ``exact`` mode runs in Python).

    Parameters:
        parameters: the criterion (d, T_k, delta, sigma~, mode, spread, min_valid).
        period: tick [s]; match the sensor's sample time, so each sample enters once.

    The outputs are state, so a sample taken at tick k is seen downstream at tick k + 1.
    """

    INPUTS = ("positions", "distance")
    """What the estimator reads: two stacked positions, or a measured distance."""

    def __init__(self, parameters: CriterionParameters, period: float, inputs: str = "positions"):
        super().__init__()
        if not period > 0:
            raise ValueError(f"ContactProbabilityEstimator: period must be > 0, got {period!r}")
        if inputs not in self.INPUTS:
            raise ValueError(f"ContactProbabilityEstimator: inputs must be one of {self.INPUTS}, got {inputs!r}")
        self._params = parameters
        d = parameters.dimension
        self._distance = None
        if inputs == "distance":
            self._distance = self.DeclareVectorInputPort("distance", 1)
        else:
            self._system = self.DeclareVectorInputPort("system_position", d)
            self._agent = self.DeclareVectorInputPort("agent_position", d)
        # One state group: the window, then the outputs, so a tick touches the state once.
        window_state = RunningWindow.initial_state(parameters.window_size)
        self._first_output = window_state.size
        self._state = self.DeclareDiscreteState(np.concatenate([window_state, [0.0, 0.0, np.nan, np.nan, np.nan]]))
        for index, name in enumerate(self.OUTPUTS, start=self._first_output):
            self.DeclareVectorOutputPort(
                name,
                1,
                lambda context, output, index=index: output.SetAtIndex(
                    0, context.get_discrete_state(self._state).GetAtIndex(index)
                ),
                prerequisites_of_calc={self.discrete_state_ticket(self._state)},
            )
        # All five outputs in one port, for a logger of several of them: one call back into
        # Python per sample (the hand-over splits it in C++).
        self.DeclareVectorOutputPort(
            "estimate", len(self.OUTPUTS),
            lambda context, output: output.SetFromVector(
                context.get_discrete_state(self._state).value()[self._first_output:]),
            prerequisites_of_calc={self.discrete_state_ticket(self._state)},
        )
        # One window object whose state array is pointed at the Context's state each tick.
        self._window = RunningWindow(parameters.window_size)
        # The normal and chi modes tick in one compiled call (estimator_kernel); exact in Python.
        self._kernel_params = (estimator_kernel.pack_parameters(parameters, self._window.refresh_every)
                               if parameters.mode in estimator_kernel.MODE_CODES else None)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._tick)

    OUTPUTS = ("contact_probability", "separation_probability", "distance_measured", "distance_mean", "distance_spread")
    """Output port names, in the order of the outputs' state group and of the ``estimate`` port."""

    @property
    def parameters(self) -> CriterionParameters:
        """The criterion this estimator evaluates."""
        return self._params

    def _tick(self, context, discrete_state):
        state = discrete_state.get_mutable_value(self._state)
        if self._kernel_params is not None:
            if self._distance is not None:
                done = estimator_kernel.distance_tick(self._distance.Eval(context)[0], state, self._kernel_params)
            else:
                done = estimator_kernel.estimator_tick(self._system.Eval(context), self._agent.Eval(context), state,
                                                       self._kernel_params)
            if done == estimator_kernel.DONE:
                return
            # The window's exact refresh (rare): the sample is in, the outputs still to write.
            r = state[self._first_output + 2]
            window = self._window
            window.state = state
            window.refresh()
            self._write_outputs(state, r, *window.stats())
            return
        self._tick_in_python(context, state)

    def _tick_in_python(self, context, state) -> None:
        """The tick as the statistics module states it (the exact mode's path; the compiled
        tick does the same arithmetic)."""
        if self._distance is not None:
            r = float(self._distance.Eval(context)[0])
        else:
            # NaN propagates: a missing sample.  (math on lists beats numpy on 6-vectors here.)
            # A plain sum of squares in order, as the compiled tick sums (math.dist rounds
            # otherwise).
            total = 0.0
            for a, b in zip(self._system.Eval(context).tolist(), self._agent.Eval(context).tolist()):
                diff = a - b
                total += diff * diff
            r = math.sqrt(total)
        window = self._window
        window.state = state
        self._write_outputs(state, r, *window.push(r))

    def _write_outputs(self, state, r, n, mean, var, sum_sq) -> None:
        contact, separation = probabilities(n, mean, var, sum_sq, self._params)
        state[self._first_output :] = (
            contact,
            separation,
            r,
            mean,
            math.sqrt(var) if var == var else math.nan,
        )
