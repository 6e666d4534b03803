"""MocapSensor: a motion-capture system tracking the box (paper Section IV, Fig. 5)."""

import math

import numpy as np

from handover_drake.sensing.config import MocapConfig
from handover_drake.rotations import quaternion_multiply, quaternion_to_rotation, rotation_vector_to_quaternion
from handover_drake.sensing.seeded import SeededSystem


class MocapSensor(SeededSystem):
    """Samples the box's rigid-body pose at ``rate`` Hz (zero-order hold) as a mocap system would.

    Built from a :class:`~handover_drake.sensing.config.MocapConfig` (the fields named below are
    its; their defaults and ranges are there, checked here by its ``validate()``), the markers'
    and the grasp points' box-frame positions (2 x 3 each, left then right) and a seed.

    Each marker is triangulated on its own, so each gets independent Gaussian noise
    (``noise_std`` per axis); the rigid-body pose is the markers' fit: its position error is the
    mean of the two markers' errors, plus a small random rotation (``rotation_noise_std``).  The
    independence matters: a common error of both markers would cancel in the distance between
    two opposed paddles and two opposed markers.  The paper's markers sit inside the box,
    0.17 m from each grasp surface (Fig. 5); their box-frame positions are parameters.

    Imperfections, as the paper reports them ("obscured partly by the robots when it is close to
    them ... the measurements are not only noisy but also they might be wrong"):

    - dropouts: a sample is lost (NaN, ``valid`` = 0) with a probability that rises linearly from
      ``dropout_probability`` when both paddles are farther than ``occlusion_distance`` from
      their grasp points to ``occluded_dropout_probability`` when they touch;
    - forced dropouts: every sample inside one of the ``forced_dropouts`` time windows is lost
      (to reproduce a blackout at a chosen moment);
    - burst dropouts (off unless ``burst_dropout_fraction`` > 0): a two-state model of a marker
      hidden for a while.  After each *seen* sample a burst starts with probability p; a burst
      loses a whole number of consecutive samples L, drawn uniformly in ``burst_duration``
      (seconds, rounded to samples), and is followed by at least one seen sample.  The seen
      state is memoryless (geometric runs of mean 1 / p samples), so the long-run fraction lost
      is p E[L] / (1 + p E[L]); p is chosen to make it ``burst_dropout_fraction``
      (:meth:`burst_start_probability`).  Its random numbers come from
      the same seeded tick stream, drawn first and only when the model is on, so runs without it
      are unchanged bit for bit;
    - outliers: with ``outlier_probability`` one marker (either, at random) is wrong by
      ``outlier_magnitude`` in a random direction (a mislabelled marker), and so is the pose fit
      by half of that, but the sample is reported valid.

    Input ports:
        ``box_state`` (13): the box's floating-body state [qw qx qy qz x y z, w, v] as the
            plant's per-instance state output gives it.
        ``paddle_positions`` (6): the two paddle contact points in world (left, then right);
            read only when the occlusion model is on.
    Output ports (held between samples):
        ``box_pose_measured`` (7): [qw qx qy qz x y z] (the layout of a floating body's
            positions in Drake, so the true pose plugs into the same ports); NaN when lost.
        ``marker_positions_measured`` (6): the two markers in world (left, then right); NaN
            when lost.
        ``valid`` (1): 1 for a delivered sample, 0 for a lost one (and before the first).
    """

    def __init__(self, config: MocapConfig, marker_positions_in_box, grasp_positions_in_box, seed: int = 0):
        super().__init__(seed)
        config.validate()
        markers = np.asarray(marker_positions_in_box, dtype=float).reshape(2, 3)
        grasps = np.asarray(grasp_positions_in_box, dtype=float).reshape(2, 3)
        rate = config.rate
        self._markers = markers
        self._grasps = grasps
        self._marker_list = markers.tolist()  # box-frame points as floats (_sample)
        self._grasp_list = grasps.tolist()
        self._noise = float(config.noise_std)
        self._rotation_noise = float(config.rotation_noise_std)
        self._dropout = float(config.dropout_probability)
        self._occluded_dropout = float(config.occluded_dropout_probability)
        self._occlusion_distance = float(config.occlusion_distance)
        self._outlier = float(config.outlier_probability)
        self._outlier_magnitude = float(config.outlier_magnitude)
        self._windows = [(float(start), float(end)) for start, end in config.forced_dropouts]
        # Burst lengths in whole samples (at least one), and the per-sample start probability.
        self._burst_fraction = float(config.burst_dropout_fraction)
        self._burst_min = max(1, int(round(float(config.burst_duration[0]) * rate)))
        self._burst_max = max(self._burst_min, int(round(float(config.burst_duration[1]) * rate)))
        self._burst_start = self.burst_start_probability()
        self._box_state = self.DeclareVectorInputPort("box_state", 13)
        self._paddles = self.DeclareVectorInputPort("paddle_positions", 6)
        self._pose = self.DeclareDiscreteState(np.full(7, np.nan))
        self._marker_state = self.DeclareDiscreteState(np.full(6, np.nan))
        self._valid = self.DeclareDiscreteState(np.zeros(1))
        self._burst_left = self.DeclareDiscreteState(np.zeros(1))  # samples still to lose in this burst
        self.DeclareStateOutputPort("box_pose_measured", self._pose)
        self.DeclareStateOutputPort("marker_positions_measured", self._marker_state)
        self.DeclareStateOutputPort("valid", self._valid)
        self.DeclarePeriodicDiscreteUpdateEvent(1.0 / rate, 0.0, self._sample)

    @property
    def burst_samples(self) -> tuple[int, int]:
        """(shortest, longest) burst in samples."""
        return self._burst_min, self._burst_max

    def burst_start_probability(self) -> float:
        """p of the burst model: solves f = p E[L] / (1 + p E[L]) for the configured fraction f."""
        f = self._burst_fraction
        mean_length = 0.5 * (self._burst_min + self._burst_max)
        return f / (mean_length * (1.0 - f))

    def _burst_lost(self, rng, discrete_state) -> bool:
        """One step of the burst model: whether this sample falls in a burst."""
        left = discrete_state.get_mutable_value(self._burst_left)
        if left[0] > 0.0:
            left[0] -= 1.0
            return True
        # Seen: decide whether a burst takes the next samples.
        if rng.random() < self._burst_start:
            left[0] = float(rng.integers(self._burst_min, self._burst_max + 1))
        return False

    def dropout_probability(self, context, R_WB: np.ndarray, p_WB: np.ndarray) -> float:
        """The loss probability at a box pose (the occlusion model; reads ``paddle_positions``)."""
        if self._occluded_dropout == self._dropout:
            return self._dropout
        return self._dropout_probability_floats(context, tuple(np.asarray(R_WB).ravel().tolist()),
                                                np.asarray(p_WB).tolist())

    def _dropout_probability_floats(self, context, R, p) -> float:
        """:meth:`dropout_probability` with R (9 floats, row by row) and p (3 floats)."""
        if self._occluded_dropout == self._dropout:
            return self._dropout
        paddles = self._paddles.Eval(context).tolist()
        closest = min(math.dist(paddles[3 * i : 3 * i + 3], _transform(R, p, g)) for i, g in enumerate(self._grasp_list))
        nearness = min(max(1.0 - closest / self._occlusion_distance, 0.0), 1.0)
        return self._dropout + (self._occluded_dropout - self._dropout) * nearness

    def _sample(self, context, discrete_state):
        # Python floats for the 3- and 4-vector algebra (a numpy or Eigen call costs more than
        # its arithmetic); the random draws are the same calls in the same order as before.
        rng = self.tick_rng(context, discrete_state)
        x = self._box_state.Eval(context).tolist()
        n = math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3])
        q_true = (x[0] / n, x[1] / n, x[2] / n, x[3] / n)
        p_WB = x[4:7]
        R_true = quaternion_to_rotation(x[:4])  # it normalises as q_true is: one division, not two
        t = context.get_time()
        # The burst chain steps every sample (also inside forced windows), so its bursts do not
        # depend on the other dropout models.
        burst = self._burst_start > 0.0 and self._burst_lost(rng, discrete_state)
        lost = burst or any(start <= t < end for start, end in self._windows)
        if not lost:
            p_lost = self._dropout_probability_floats(context, R_true, p_WB)
            lost = p_lost > 0.0 and rng.random() < p_lost
        pose = discrete_state.get_mutable_value(self._pose)
        markers = discrete_state.get_mutable_value(self._marker_state)
        valid = discrete_state.get_mutable_value(self._valid)
        if lost:
            pose[:] = np.nan
            markers[:] = np.nan
            valid[0] = 0.0
            return
        errors = self._noise * rng.standard_normal((2, 3))
        if self._outlier > 0.0 and rng.random() < self._outlier:
            direction = rng.standard_normal(3)
            errors[rng.integers(2)] += self._outlier_magnitude * direction / np.linalg.norm(direction)
        e = errors.tolist()
        dq = rotation_vector_to_quaternion((self._rotation_noise * rng.standard_normal(3)).tolist())
        pose[:] = (
            *quaternion_multiply(dq, q_true),  # q_meas = dq q_true: the noise rotates in world axes
            p_WB[0] + (e[0][0] + e[1][0]) / 2,
            p_WB[1] + (e[0][1] + e[1][1]) / 2,
            p_WB[2] + (e[0][2] + e[1][2]) / 2,
        )
        m_0, m_1 = (_transform(R_true, p_WB, m) for m in self._marker_list)
        markers[:] = [c + d for c, d in zip(m_0 + m_1, e[0] + e[1])]
        valid[0] = 1.0


def _transform(R, p, v) -> list:
    """p + R v on floats (R row by row)."""
    return [p[0] + R[0] * v[0] + R[1] * v[1] + R[2] * v[2],
            p[1] + R[3] * v[0] + R[4] * v[1] + R[5] * v[2],
            p[2] + R[6] * v[0] + R[7] * v[1] + R[8] * v[2]]
