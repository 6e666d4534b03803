"""HumanCarrier: the person who brings the box, holds it while the robots close in, lets go."""

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import BasicVector, NumericParameterIndex

from handover_drake.handover.recorded_path import RecordedPath
from handover_drake.rotations import quaternion_to_rotation_vector
from handover_drake.leaf_system import LeafSystem


def advance_release_timers(timers, t: float, in_contact, release_delay: float) -> None:
    """One tick of the hand-over protocol's clock, in place.

    ``timers`` = [time contact mode began, time the person began letting go] (NaN: not yet).
    The person begins letting go once contact mode has held ``release_delay`` s without a
    break; letting go is irreversible.  ``in_contact()`` reads the mode, only while it matters.
    The simulated person (:class:`HumanCarrier`) and a controller that has to assume the
    protocol (:class:`~handover_drake.hardware.assumed_release.AssumedRelease`) share it.
    """
    if timers[1] == timers[1]:
        return  # already letting go: irreversible
    if in_contact():
        if timers[0] != timers[0]:
            timers[0] = t
        elif t - timers[0] >= release_delay:
            timers[1] = t
    else:
        timers[0] = np.nan


BOX_LARGEST_INERTIA = 0.04
"""The box's largest principal inertia [kg m^2] (about 0.04): a hand's rotational impedance is
critically damped with it."""


def check_hand_arguments(who: str, config, box_mass: float, update_period: float, recorded_path) -> tuple:
    """The checks a simulated person's constructor shares (``who``: the class name; ``config``
    validated, with a ``path``), then the hand's critically damped gains ``(k, d, k_r, d_r)`` for
    the box mass: translational and rotational stiffness and damping."""
    config.validate()
    if config.has_recorded_path() != (recorded_path is not None):
        raise ValueError(f"{who}: give recorded_path exactly when config.path.file is set "
                         f"(path.file = {config.path.file!r}, recorded_path = {recorded_path!r})")
    if not box_mass > 0:
        raise ValueError(f"{who}: box_mass must be > 0, got {box_mass!r}")
    if not update_period > 0:
        raise ValueError(f"{who}: update_period must be > 0, got {update_period!r}")
    k, k_r = float(config.stiffness), float(config.rotational_stiffness)
    return k, 2.0 * math.sqrt(k * float(box_mass)), k_r, 2.0 * math.sqrt(k_r * BOX_LARGEST_INERTIA)


def minimum_jerk(s: float) -> tuple[float, float, float]:
    """Minimum-jerk profile and its first two derivatives at normalised time s in [0, 1]."""
    if s <= 0.0:
        return 0.0, 0.0, 0.0
    if s >= 1.0:
        return 1.0, 0.0, 0.0
    return (
        10 * s**3 - 15 * s**4 + 6 * s**5,
        30 * s**2 - 60 * s**3 + 30 * s**4,
        60 * s - 180 * s**2 + 120 * s**3,
    )


def recorded_path(config, handover_position, base_dir=None):
    """The :class:`~handover_drake.handover.recorded_path.RecordedPath` the person of ``config``
    (a CarrierConfig) follows, ending at ``handover_position`` (with ``align: auto``), or None
    without one (``config.path.file`` empty).  A relative file name is looked up in ``base_dir``,
    the working directory, then the packaged ``diagrams/`` folder
    (:func:`~handover_drake.handover.recorded_path.resolve_path_file`); a bad file is a one-line
    :class:`~handover_drake.errors.InputError` naming ``carrier.path.file`` or the file."""
    if not config.has_recorded_path():
        return None
    return RecordedPath.from_config(config.path, handover_position, base_dir=base_dir)


def start_position(config, seed: int, path=None) -> np.ndarray:
    """Where the person of ``config`` (a CarrierConfig) picks the box up in the run ``seed``.

    Without a recorded path: ``start_position`` plus a uniform offset in +-``start_jitter`` per
    axis, drawn from ``default_rng(seed)`` (what ``--seed`` has always meant).  With one
    (``config.path.file`` set): the first sample of ``path``, the RecordedPath built from it
    (:func:`recorded_path`), the same for every seed (no jitter: the recording says where the
    hand starts).  ``path`` is required then, since placing the path needs the hand-over position.
    """
    if config.has_recorded_path():
        if path is None:
            raise ValueError("start_position: the carrier follows a recorded path (carrier.path.file is set); "
                             "pass the RecordedPath built from it (recorded_path(config, handover_position))")
        return np.array(path.start_position, dtype=float)
    offset = np.random.default_rng(int(seed)).uniform(-1, 1, 3) * config.start_jitter
    return np.asarray(config.start_position, dtype=float) + offset


class HumanCarrier(LeafSystem):
    """A person moving the box by a spatial force, as a compliant hand would.

    The hand tracks a human-like path: a minimum-jerk approach from the start position (the
    config's ``start_position`` plus this run's random offset, :func:`start_position`) to
    ``handover_position`` over ``approach_duration`` seconds, starting at ``start_time`` (with an
    optional stop on the way: ``pause_fraction``, ``pause_duration``; and an optional
    ``drift_velocity`` the hand keeps after it, passing the hand-over point), plus a slow sway
    (``sway_amplitude`` at ``sway_frequency``, along ``sway_axes``) that never stops while the
    person holds the box.  The force is an impedance (``stiffness``, critically damped with the
    box mass) on that path plus the box weight and the path's feed-forward acceleration; a
    rotational impedance keeps the box upright.

    With a ``recorded_path`` (a :class:`~handover_drake.handover.recorded_path.RecordedPath`,
    built from the config's ``path`` by :func:`recorded_path`), the hand replays it instead of
    the minimum-jerk approach: from ``start_time`` the target is ``recorded_path.at(t -
    start_time)`` (position, and velocity and acceleration as feed-forward), before it the
    path's first sample, after its end its last sample, held until the person lets go.  The
    start position is the path's first sample for every seed (no start jitter:
    ``start_position``, ``start_jitter`` and ``approach_duration`` of the config are unused);
    the sway is added on top as configured (``sway_amplitude: 0`` replays the path as recorded).

    The person lets go only after the robots' ``mode`` has been 1 (contact) without a break for
    ``release_delay`` seconds; the whole force then ramps linearly to zero over
    ``release_duration`` and stays zero.  ``released`` turns 1 when the ramp has finished.

    A second person pushes once (paper Fig. 4d-f): ``push_force`` [N, world frame] for
    ``push_duration`` seconds, ``push_delay`` seconds after the release finished (no push when
    ``push_force`` is zero).

    The run's seed is a numeric parameter (:meth:`set_seed`; ``seed`` is its default): one
    built diagram serves every seed.  The box must start where the person holds it:
    :meth:`start_position` gives that point for a Context (HandoverDiagram.new_context sets the
    plant's box pose to it).

    Parameters:
        config: the person (:class:`~handover_drake.handover.scenario.CarrierConfig`, checked
            by its ``validate()``).
        box_body_index, box_mass: the box's body in the plant and its mass [kg].
        handover_position: where the hand brings the box (box centre, world) [m]; unused with a
            ``recorded_path``, which is placed when it is built.
        gravity: [m/s^2]; update_period: how often the person looks at the mode [s].
        recorded_path: the hand's path when ``config.path.file`` is set (required then, and
            only then): the system reads no file itself.

    Input ports:
        ``box_state`` (13): [qw qx qy qz x y z, w (3), v (3)] of the box.
        ``mode`` (1): the robots' transition mode (0 free, 1 contact).
    Output ports:
        ``spatial_forces`` (abstract list of ExternallyAppliedSpatialForce): for the plant's
            ``applied_spatial_force`` input.
        ``released`` (1): 1 once the person has let go completely.
        ``hand_force`` (3): the person's force on the box [N] (for plots; push excluded).
    """

    def __init__(self, config, box_body_index, box_mass: float, handover_position, *,
                 gravity: float = 9.81, update_period: float = 1e-3, seed: int = 0, recorded_path=None):
        super().__init__()
        self._k, self._d, self._kr, self._dr = check_hand_arguments(
            "HumanCarrier", config, box_mass, update_period, recorded_path)
        self._recorded = recorded_path
        c = config
        self._config = config
        self._body = box_body_index
        self._mass = float(box_mass)
        self._p1 = np.asarray(handover_position, dtype=float)
        self._seed_index = self.DeclareNumericParameter(BasicVector([float(seed)]))
        self._paths = {}  # seed -> (start, the approach's step) as float lists: a pure function of the seed
        self._t0 = float(c.start_time)
        self._T = float(c.approach_duration)
        self._sway = float(c.sway_amplitude)
        self._omega = 2 * math.pi * float(c.sway_frequency)
        self._sway_axes = tuple(float(v) for v in c.sway_axes)
        self._drift = tuple(float(v) for v in c.drift_velocity) if any(c.drift_velocity) else None
        self._pause_fraction, self._pause_duration = float(c.pause_fraction), float(c.pause_duration)
        self._release_delay = float(c.release_delay)
        self._release_duration = float(c.release_duration)
        self._push = np.asarray(c.push_force, dtype=float)
        self._push_delay = float(c.push_delay)
        self._push_duration = float(c.push_duration)
        self._g = float(gravity)
        self._box_state = self.DeclareVectorInputPort("box_state", 13)
        self._mode = self.DeclareVectorInputPort("mode", 1)
        # [time contact mode began (NaN if not in contact), time the release began (NaN: not yet)]
        self._timers = self.DeclareDiscreteState(np.array([np.nan, np.nan]))
        self.DeclarePeriodicDiscreteUpdateEvent(update_period, 0.0, self._watch_mode)
        # The hand's wrench depends on time, the box state and the release timers only (not on
        # ``mode``, which only the periodic update reads).  Each output computes it itself: the
        # plant reads ``spatial_forces`` at every step and ``hand_force`` is only logged, so a
        # shared cache entry would be one more call back into Python per step, not one less.
        wrench_deps = {self.time_ticket(), self.discrete_state_ticket(self._timers), self._box_state.ticket(),
                       self.numeric_parameter_ticket(NumericParameterIndex(self._seed_index))}
        self._has_push = bool(np.any(self._push))
        self._applied = ExternallyAppliedSpatialForce()  # reused: set_value copies it
        self._applied.body_index = self._body
        self._applied.p_BoBq_B = np.zeros(3)
        released = ExternallyAppliedSpatialForce()  # the output once let go, outside a push
        released.body_index = self._body
        released.p_BoBq_B = np.zeros(3)
        released.F_Bq_W = SpatialForce(np.zeros(6))
        self._released_forces = [released]
        self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_forces,
            prerequisites_of_calc=wrench_deps,
        )
        self.DeclareVectorOutputPort("released", 1, self._calc_released,
                                     prerequisites_of_calc={self.time_ticket(), self.discrete_state_ticket(self._timers)})
        self.DeclareVectorOutputPort("hand_force", 3, self._calc_hand_force, prerequisites_of_calc=wrench_deps)

    def set_seed(self, context, seed: int) -> None:
        """Set the run's seed in ``context`` (this system's): it draws the start offset."""
        context.get_mutable_numeric_parameter(self._seed_index).SetAtIndex(0, float(seed))

    def get_seed(self, context) -> int:
        """The run's seed in ``context``."""
        return int(context.get_numeric_parameter(self._seed_index).GetAtIndex(0))

    def start_position(self, context) -> np.ndarray:
        """Where the person picks the box up in ``context``'s run [m]."""
        return np.array(self._path_ends(context)[0])

    def _path_ends(self, context):
        """(start, hand-over - start) of ``context``'s run, as float lists."""
        seed = self.get_seed(context)
        ends = self._paths.get(seed)
        if ends is None:
            start = start_position(self._config, seed, self._recorded)
            step = self._p1 - start
            if self._drift is not None:
                step = step - 0.5 * self._T * np.array(self._drift)  # the drift covers the rest
            ends = self._paths[seed] = (start.tolist(), step.tolist())
        return ends

    def hand_path(self, context, t: float):
        """Position, velocity and acceleration of the hand's target at time t in ``context``'s run."""
        return tuple(np.array(c) for c in self._hand_path_floats(context, t))

    def _hand_path_floats(self, context, t: float):
        """:meth:`hand_path` as three lists of floats (the same operations, element by element;
        numpy on 3-vectors costs more than the arithmetic)."""
        if self._recorded is not None:
            p_path, v_path, a_path = (c.tolist() for c in self._recorded.at(t - self._t0))
        else:
            p0_list, delta_list = self._path_ends(context)
            s, v_scale, a_scale = self._approach_progress(t - self._t0)
            p_path = [p0 + s * d for p0, d in zip(p0_list, delta_list)]
            v_path = [v_scale * d for d in delta_list]
            a_path = [a_scale * d for d in delta_list]
            if self._drift is not None:
                # The drift's velocity ramps in with a minimum jerk over the approach; its
                # position is that ramp's integral, T / 2 at the approach's end, which the
                # approach's own step takes out (_path_ends), so the path still ends at the
                # hand-over point, moving at the drift velocity.
                T, u = self._T, (t - self._t0) / self._T
                ramp, ramp_rate, _ = minimum_jerk(u)
                if u <= 0.0:
                    travelled = 0.0
                elif u < 1.0:
                    travelled = T * u**4 * (2.5 - 3.0 * u + u * u)
                else:
                    travelled = T * (u - 0.5)
                p_path = [c + travelled * v for c, v in zip(p_path, self._drift)]
                v_path = [c + ramp * v for c, v in zip(v_path, self._drift)]
                a_path = [c + ramp_rate / T * v for c, v in zip(a_path, self._drift)]
        w, sway = self._omega, self._sway
        wx, wy, wz = self._sway_axes
        sin_0, sin_1, sin_2 = math.sin(1.3 * w * t), math.sin(w * t), math.sin(0.7 * w * t)
        cos_0, cos_1, cos_2 = math.cos(1.3 * w * t), math.cos(w * t), math.cos(0.7 * w * t)
        sway_p = (sway * (wx * sin_0), sway * (wy * sin_1), sway * (wz * sin_2))
        sway_v = ((sway * w) * (1.3 * wx * cos_0), (sway * w) * (wy * cos_1), (sway * w) * (0.7 * wz * cos_2))
        sway_a = ((-sway * w * w) * (1.69 * wx * sin_0), (-sway * w * w) * (wy * sin_1),
                  (-sway * w * w) * (0.49 * wz * sin_2))
        p = [c + e for c, e in zip(p_path, sway_p)]
        v = [c + e for c, e in zip(v_path, sway_v)]
        a = [c + e for c, e in zip(a_path, sway_a)]
        return p, v, a

    def _approach_progress(self, elapsed: float):
        """(s, ds/dt, d2s/dt2) of the minimum-jerk approach ``elapsed`` s after its start: one
        leg over ``approach_duration``, or with a stop (``pause_fraction`` > 0, ``pause_duration``)
        a leg to that fraction of the way, the pause, and a leg over the rest, each leg taking its
        share of the duration."""
        T, f, pause = self._T, self._pause_fraction, self._pause_duration
        if f == 0.0 or pause == 0.0:
            s, ds, dds = minimum_jerk(elapsed / T)
            return s, ds / T, dds / T**2
        first = f * T
        if elapsed < first:
            s, ds, dds = minimum_jerk(elapsed / first)
            return f * s, f * ds / first, f * dds / first**2
        second = (1.0 - f) * T
        s, ds, dds = minimum_jerk((elapsed - first - pause) / second)
        return f + (1.0 - f) * s, (1.0 - f) * ds / second, (1.0 - f) * dds / second**2

    def grip_scale(self, context) -> float:
        """1 while holding, ramping to 0 during the release, 0 afterwards."""
        release_start = context.get_discrete_state(self._timers).GetAtIndex(1)
        if release_start != release_start:
            return 1.0
        return max(0.0, 1.0 - (context.get_time() - release_start) / self._release_duration)

    def release_end_time(self, context) -> float:
        """When the person has let go completely (NaN before the release began)."""
        return context.get_discrete_state(self._timers).GetAtIndex(1) + self._release_duration

    def _watch_mode(self, context, discrete_state):
        advance_release_timers(discrete_state.get_mutable_value(self._timers), context.get_time(),
                               lambda: self._mode.Eval(context)[0] >= 0.5, self._release_delay)

    def _wrench(self, context) -> list:
        """[torque (3), force (3)] of the hand on the box (push excluded), world [N m, N]."""
        grip = self.grip_scale(context)
        if grip == 0.0:
            # Let go (most of a run): the hand's wrench is zero; skip the path and the impedance.
            return [0.0] * 6
        x = self._box_state.Eval(context).tolist()
        p_d, v_d, a_d = self._hand_path_floats(context, context.get_time())
        k, d, m = self._k, self._d, self._mass
        gravity = (0.0, 0.0, self._g)
        force = [k * (p_d[i] - x[4 + i]) + d * (v_d[i] - x[10 + i]) + m * (a_d[i] + gravity[i]) for i in range(3)]
        # Keep the box upright: torque along the rotation vector back to the identity (angle in
        # [0, pi], as Eigen's AngleAxis of the quaternion).
        tilt = quaternion_to_rotation_vector(x[:4])
        kr, dr = self._kr, self._dr
        torque = [-kr * tilt[i] - dr * x[7 + i] for i in range(3)]
        return [grip * c for c in torque + force]

    def _hand_wrench(self, context):
        """(force, torque) of the hand on the box (push excluded)."""
        wrench = self._wrench(context)
        return np.array(wrench[3:]), np.array(wrench[:3])

    def _calc_hand_force(self, context, output):
        output.SetFromVector(self._wrench(context)[3:])

    def _calc_released(self, context, output):
        end = self.release_end_time(context)
        output.SetAtIndex(0, 1.0 if end == end and context.get_time() >= end else 0.0)

    def _calc_forces(self, context, output):
        pushing = False
        if self._has_push:
            end = self.release_end_time(context)
            if end == end:
                start = end + self._push_delay
                pushing = start <= context.get_time() < start + self._push_duration
        if not pushing and self.grip_scale(context) == 0.0:
            output.set_value(self._released_forces)  # let go, no push: a zero wrench, prebuilt
            return
        wrench = np.array(self._wrench(context))
        if pushing:
            wrench[3:] += self._push
        self._applied.F_Bq_W = SpatialForce(wrench)
        output.set_value([self._applied])
