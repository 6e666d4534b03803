"""NoisySensor: a sampled, noisy, sometimes missing copy of a vector signal."""

from __future__ import annotations

import numpy as np

from handover_drake.sensing.seeded import SeededSystem


class NoisySensor(SeededSystem):
    """Samples its input every ``period`` seconds (zero-order hold) and adds Gaussian noise.

    With probability ``dropout_probability`` a sample is lost: the output becomes NaN and
    ``valid`` 0, as a motion-capture system reports a lost marker.

    Input ports:
        ``value`` (size n): the true signal.
    Output ports (held between samples):
        ``measured`` (size n): the last sample plus noise; NaN before the first sample and on
            dropout.
        ``valid`` (size 1): 1 for a good sample, 0 for a lost one (and before the first).

    Parameters:
        size: n, the signal length.
        period: sample time [s] (> 0); the first sample is taken at t = 0.
        noise_std: standard deviation of the noise, a scalar or one value per element (>= 0).
        dropout_probability: chance that a sample is lost, in [0, 1).
        seed: default random seed, a parameter of the Context (:meth:`set_seed`); sample k's
            noise comes from a generator seeded with (seed, k) (see :class:`SeededSystem`).
        forced_dropouts: time windows [start, end) [s] in which every sample is lost (a
            blackout at a chosen moment); the random draws are made as without them.
    """

    def __init__(self, size: int, period: float, noise_std=0.0, dropout_probability: float = 0.0, seed: int = 0,
                 forced_dropouts=()):
        super().__init__(seed)
        self._windows = [(float(start), float(end)) for start, end in forced_dropouts]
        if any(not end > start for start, end in self._windows):
            raise ValueError(f"NoisySensor: each forced dropout must be [start, end] with end > start, got "
                             f"{list(forced_dropouts)!r}")
        if size < 1:
            raise ValueError(f"NoisySensor: size must be >= 1, got {size!r}")
        if not period > 0:
            raise ValueError(f"NoisySensor: period must be > 0, got {period!r}")
        std = np.broadcast_to(np.asarray(noise_std, dtype=float), (size,)).copy()
        if np.any(~np.isfinite(std)) or np.any(std < 0):
            raise ValueError(f"NoisySensor: noise_std must be finite and >= 0, got {noise_std!r}")
        if not 0.0 <= dropout_probability < 1.0:
            raise ValueError(f"NoisySensor: dropout_probability must lie in [0, 1), got {dropout_probability!r}")
        self._size = size
        self._std = std
        self._dropout = float(dropout_probability)
        self._input = self.DeclareVectorInputPort("value", size)
        self._measured = self.DeclareDiscreteState(np.full(size, np.nan))
        self._valid = self.DeclareDiscreteState(np.zeros(1))
        self.DeclareStateOutputPort("measured", self._measured)
        self.DeclareStateOutputPort("valid", self._valid)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._sample)

    def _sample(self, context, discrete_state):
        rng = self.tick_rng(context, discrete_state)
        lost = self._dropout > 0.0 and rng.random() < self._dropout
        t = context.get_time()
        lost = lost or any(start <= t < end for start, end in self._windows)
        measured = discrete_state.get_mutable_value(self._measured)
        if lost:
            measured[:] = np.nan
            discrete_state.get_mutable_value(self._valid)[0] = 0.0
            return
        measured[:] = self._input.Eval(context) + self._std * rng.standard_normal(self._size)
        discrete_state.get_mutable_value(self._valid)[0] = 1.0
