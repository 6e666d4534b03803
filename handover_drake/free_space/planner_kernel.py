"""The virtual-object planner's tick, compiled with Numba (eqs. 14-16 and the approach).

:class:`~handover_drake.free_space.virtual_object_planner.VirtualObjectPlanner` documents what a
tick computes; this module is how: the motion-capture filter's sample (:func:`measure`) and the
tick (:func:`planner_tick`) on the planner's discrete state, in place, one call each.  Written
as Python on floats the tick cost about 0.35 ms at each 240 Hz frame, a third of the work a
1 kHz controller has between two statuses then; compiled, a few µs plus the call.

Its kernels follow :mod:`handover_drake.kernel_mode`'s pattern: the planner's numbers come packed
(:func:`pack_planner_constants`, the approach's in
:func:`~handover_drake.free_space.normal_approach.pack_approach_constants`), and the same
statements run uncompiled with ``HANDOVER_DRAKE_KERNELS=reference``.
"""

from __future__ import annotations

import math

import numpy as np

from handover_drake.free_space.normal_approach import (
    approach_step,
    dodge_offset,
    face_errors,
    keep_out_offset,
    relative_velocity_step,
)
from handover_drake.kernel_mode import kernel
from handover_drake.rotations_kernel import (
    quaternion_multiply,
    quaternion_to_rotation,
    quaternion_to_rotation_vector,
    rotation_vector_to_quaternion,
)

# Indices into pack_planner_constants' array.
H, A1, A2, A1R, A2R, RADIUS, SHARPNESS, STANDOFF, HAS_APPROACH = 0, 1, 2, 3, 4, 5, 6, 7, 8
X_I, Q_I, Q_I_CONJ = 9, 12, 16  # 3, 4, 4 values
GRASPS, GRASP_SIZE = 20, 16  # per grasp: p_BG (3), z_BG (3), q_BG (4), x_BG (3), y_BG (3)
PREGRASP_STANDOFF, CLEARANCE_GAIN, LOOKAHEAD, DODGE_SPEED, DODGE_HORIZON = 52, 53, 54, 55, 56
RELATIVE_SPEED_TIME, KEEP_OUT_HALF = 57, 58  # KEEP_OUT_HALF: 3 values
FILTER_PERIOD, FILTER_GAINS, DELAY = 61, 62, 65  # FILTER_GAINS: alpha, beta / T, 2 gamma / T^2
SIZE = 66
CLOSE = 1.0  # normal_approach.CLOSE (a kernel reads only its own module's constants)


def pack_planner_constants(h, a1, a2, a1r, a2r, radius, sharpness, standoff, x_i, q_i, grasps, approach,
                           keep_out_half, filter_period, filter_gains, delay) -> np.ndarray:
    """The ``const`` argument of the kernels (indices above).  ``grasps``: per grasp frame
    (p_BG, z_BG, q_BG, x_BG, y_BG); ``approach``: the
    :class:`~handover_drake.free_space.normal_approach.NormalApproachParameters` or None
    (``keep_out_half`` then unused); ``dodge_speed`` None is packed as NaN."""
    const = np.zeros(SIZE)
    const[:X_I] = (h, a1, a2, a1r, a2r, radius, sharpness, standoff, 0.0 if approach is None else 1.0)
    const[X_I:X_I + 3], const[Q_I:Q_I + 4] = x_i, q_i
    const[Q_I_CONJ:Q_I_CONJ + 4] = (q_i[0], -q_i[1], -q_i[2], -q_i[3])
    for i, grasp in enumerate(grasps):
        const[GRASPS + GRASP_SIZE * i:GRASPS + GRASP_SIZE * (i + 1)] = np.concatenate(grasp)
    if approach is not None:
        const[PREGRASP_STANDOFF:KEEP_OUT_HALF] = (
            approach.pregrasp_standoff, approach.clearance_gain, approach.clearance_lookahead,
            math.nan if approach.dodge_speed is None else approach.dodge_speed, approach.dodge_horizon,
            approach.relative_speed_time)
        const[KEEP_OUT_HALF:KEEP_OUT_HALF + 3] = keep_out_half
    const[FILTER_PERIOD] = filter_period
    const[FILTER_GAINS:FILTER_GAINS + 3] = filter_gains
    const[DELAY] = delay
    return const


@kernel
def _triple(a, i):
    return (a[i], a[i + 1], a[i + 2])


@kernel
def _rotate(R, b):
    """R b, R row by row (9)."""
    return (R[0] * b[0] + R[1] * b[1] + R[2] * b[2], R[3] * b[0] + R[4] * b[1] + R[5] * b[2],
            R[6] * b[0] + R[7] * b[1] + R[8] * b[2])


@kernel
def _rotate_transposed(R, w):
    """R^T w, R row by row (9)."""
    return (R[0] * w[0] + R[3] * w[1] + R[6] * w[2], R[1] * w[0] + R[4] * w[1] + R[7] * w[2],
            R[2] * w[0] + R[5] * w[1] + R[8] * w[2])


@kernel
def filter_step(T, k0, k1, k2, f, y0, y1, y2, valid):
    """One sample of the alpha-beta-gamma filter (see
    :class:`~handover_drake.free_space.virtual_object_planner.AlphaBetaGammaFilter`), ``f`` (p,
    v, a: 9) in place: predict at constant acceleration over ``T``, then, if ``valid``, correct
    by the gains (k0, k1, k2) times the innovation y - p."""
    half_T2 = 0.5 * T * T
    for k in range(3):
        p = f[k] + T * f[3 + k] + half_T2 * f[6 + k]
        v = f[3 + k] + T * f[6 + k]
        a = f[6 + k]
        if valid:
            r = (y0, y1, y2)[k] - p
            p, v, a = p + k0 * r, v + k1 * r, a + k2 * r
        f[k], f[3 + k], f[6 + k] = p, v, a


@kernel
def measure(const, y, t, filt, meta, quat):
    """The alpha-beta-gamma filter's sample ``y`` (the box pose, 7: quaternion then position; NaN:
    no measurement, predict only) at time ``t``: ``filt`` (p, v, a: 9), ``meta`` (the sample's
    capture time, initialized flag) and ``quat`` (the last orientation) updated in place."""
    valid = True
    for k in range(7):
        if y[k] != y[k]:
            valid = False
    if meta[1] == 0.0:
        if not valid:
            return
        for k in range(3):
            filt[k], filt[3 + k], filt[6 + k] = y[4 + k], 0.0, 0.0
        meta[1] = 1.0
    else:
        filter_step(const[FILTER_PERIOD], const[FILTER_GAINS], const[FILTER_GAINS + 1], const[FILTER_GAINS + 2], filt,
                    y[4], y[5], y[6], valid)
    meta[0] = t - const[DELAY]  # the sample's capture time
    if valid:
        norm = math.sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2] + y[3] * y[3])
        if norm > 0.0:
            for k in range(4):
                quat[k] = y[k] / norm


@kernel
def coordination(x, v, a, radius, sharpness):
    """gamma = exp(-c s^2), s = max(0, |x| - r), and its time derivatives for the object at x
    (relative to the intercept point) moving with v, a (3-tuples); see
    :func:`~handover_drake.free_space.virtual_object_planner.coordination`."""
    d = math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
    s = d - radius
    if s <= 0.0 or d == 0.0:
        return 1.0, 0.0, 0.0
    gamma = math.exp(-sharpness * s * s)
    u = (x[0] / d, x[1] / d, x[2] / d)
    sdot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
    f = -2.0 * sharpness * s * gamma  # d gamma / d s
    gamma_dot = f * sdot
    fdot = -2.0 * sharpness * (sdot * gamma + s * gamma_dot)
    udot = ((v[0] - u[0] * sdot) / d, (v[1] - u[1] * sdot) / d, (v[2] - u[2] * sdot) / d)
    sddot = (udot[0] * v[0] + udot[1] * v[1] + udot[2] * v[2]) + (u[0] * a[0] + u[1] * a[1] + u[2] * a[2])
    return gamma, gamma_dot, fdot * sdot + f * sddot


@kernel
def grasp_kinematics(const, q_v, w_v, alpha_v, offsets, out):
    """Per grasp point i, into ``out[i]`` (13): its offset r_i from the box centre (world), its
    velocity and acceleration relative to the centre, and the desired paddle quaternion, for
    the virtual box at q_v turning at w_v, alpha_v; ``offsets[i]`` = (c, c_dot, c_ddot), the
    grasp point's offset out along its face normal."""
    R = quaternion_to_rotation(q_v)
    wx, wy, wz = w_v
    ax, ay, az = alpha_v
    for i in range(2):
        g = GRASPS + GRASP_SIZE * i
        px, py, pz = const[g], const[g + 1], const[g + 2]
        zx, zy, zz = const[g + 3], const[g + 4], const[g + 5]
        c, c_dot, c_ddot = offsets[i, 0], offsets[i, 1], offsets[i, 2]
        rx, ry, rz = _rotate(R, (px - c * zx, py - c * zy, pz - c * zz))
        nx, ny, nz = _rotate(R, (zx, zy, zz))
        dx, dy, dz = -c_dot * nx, -c_dot * ny, -c_dot * nz  # rdot_body
        ux, uy, uz = wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx  # w x r
        q = quaternion_multiply(q_v, (const[g + 6], const[g + 7], const[g + 8], const[g + 9]))
        row = out[i]
        row[0], row[1], row[2] = rx, ry, rz
        row[3], row[4], row[5] = ux + dx, uy + dy, uz + dz
        row[6] = (ay * rz - az * ry) + (wy * uz - wz * uy) + 2.0 * (wy * dz - wz * dy) - c_ddot * nx
        row[7] = (az * rx - ax * rz) + (wz * ux - wx * uz) + 2.0 * (wz * dx - wx * dz) - c_ddot * ny
        row[8] = (ax * ry - ay * rx) + (wx * uy - wy * ux) + 2.0 * (wx * dy - wy * dx) - c_ddot * nz
        row[9], row[10], row[11], row[12] = q


@kernel
def _blend(const, phi, g, g_dot, g_ddot):
    """The virtual box's orientation exp(g phi) R_I, its angular velocity and acceleration."""
    q = quaternion_multiply(rotation_vector_to_quaternion((g * phi[0], g * phi[1], g * phi[2])),
                            (const[Q_I], const[Q_I + 1], const[Q_I + 2], const[Q_I + 3]))
    return q, (g_dot * phi[0], g_dot * phi[1], g_dot * phi[2]), (g_ddot * phi[0], g_ddot * phi[1], g_ddot * phi[2])


@kernel
def _approach_tick(const, ap, t, x_e, v_e, q_e, seen, phi, gamma, gamma_dot, opening, ee_p, ee_v, state, relative,
                   report, now, after):
    """Advance the along-the-normal approach by one tick: ``state`` (6), ``relative`` (the
    low-passed paddle-minus-box velocities and their started flag, 7) and ``report`` (the
    ``approach_state`` output, 12) in place; the grasp points' offsets (c, c_dot, c_ddot) at t
    into ``now`` and at t + h into ``after`` (2 x 3).  ``x_e`` is relative to x_I."""
    h = const[H]
    before = (state[2], state[3], state[4], state[5])
    R = quaternion_to_rotation(q_e)
    errors = np.empty((2, 5))
    tc = const[RELATIVE_SPEED_TIME]
    for i in range(2):
        g = GRASPS + GRASP_SIZE * i
        r_e, n_e = _rotate(R, _triple(const, g)), _rotate(R, _triple(const, g + 3))
        face = (const[X_I] + x_e[0] + r_e[0], const[X_I + 1] + x_e[1] + r_e[1], const[X_I + 2] + x_e[2] + r_e[2])
        # The gate judges the paddle's velocity relative to the box low-passed (the box
        # estimate's noise is not relative motion): paddle velocity = box + filtered relative.
        w = (ee_v[3 * i] - v_e[0], ee_v[3 * i + 1] - v_e[1], ee_v[3 * i + 2] - v_e[2])
        if seen:
            if relative[6] != 0.0:
                w = relative_velocity_step(_triple(relative, 3 * i), w, h, tc)
            relative[3 * i], relative[3 * i + 1], relative[3 * i + 2] = w
        v_paddle = (v_e[0] + relative[3 * i], v_e[1] + relative[3 * i + 1], v_e[2] + relative[3 * i + 2])
        err = face_errors(_triple(ee_p, 3 * i), v_paddle, face, n_e, _rotate(R, _triple(const, g + 10)),
                          _rotate(R, _triple(const, g + 13)), v_e)
        for k in range(5):
            errors[i, k] = err[k] if seen else math.inf  # no box yet: nothing to align with, nothing to clear
    if seen:
        relative[6] = 1.0
    orientation_error = (1.0 - gamma) * math.sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2])
    acc = approach_step(ap, state, t, h, errors, orientation_error, gamma,
                        const[PREGRASP_STANDOFF] + opening * (1.0 - gamma), -opening * gamma_dot)
    report[0], report[1], report[2], report[3], report[4] = state[0], state[2], state[4], state[3], state[5]
    if seen:
        report[5], report[6] = errors[0, 0], errors[1, 0]
        report[7], report[8] = math.hypot(errors[0, 1], errors[0, 2]), math.hypot(errors[1, 1], errors[1, 2])
        report[9], report[10], report[11] = errors[0, 3], errors[1, 3], orientation_error
    else:
        report[5:] = math.nan
    for i in range(2):
        now[i, 0], now[i, 1], now[i, 2] = before[2 * i], before[2 * i + 1], acc[i]
        after[i, 0], after[i, 1], after[i, 2] = state[2 + 2 * i], state[3 + 2 * i], acc[i]


@kernel
def _keep_out_tick(const, x_e, v_e, q_e, seen, closing, x_v, grasps, ee_p, state, now, after):
    """Advance the keep-out shifts of the two targets (``state``: shifts and rates, 12, world)
    by one tick through a critically damped filter; (shift, rate, acceleration) per paddle at t
    into ``now`` and at t + h into ``after`` (2 x 9).  No shift while closing or before the box
    is seen (see :func:`~handover_drake.free_space.normal_approach.keep_out_offset`)."""
    h, k, ahead, dodge = const[H], const[CLEARANCE_GAIN], const[LOOKAHEAD], const[DODGE_SPEED]
    half = _triple(const, KEEP_OUT_HALF)
    x_i = _triple(const, X_I)
    x_box = (x_e[0] + ahead * v_e[0], x_e[1] + ahead * v_e[1], x_e[2] + ahead * v_e[2])  # where the box will be
    kk, k2 = k * k, 2.0 * k
    R = quaternion_to_rotation(q_e)  # row by row
    # A fast box: both paddles clear its path sideways (the box's axes: the columns of R).
    fast = dodge == dodge and v_e[0] * v_e[0] + v_e[1] * v_e[1] + v_e[2] * v_e[2] > dodge * dodge
    axes = ((R[0], R[3], R[6]), (R[1], R[4], R[7]), (R[2], R[5], R[8]))
    for i in range(2):
        desired = (0.0, 0.0, 0.0)
        if seen and not closing:
            r = (grasps[i, 0], grasps[i, 1], grasps[i, 2])
            if fast:
                paddle_w = (ee_p[3 * i] - x_i[0] - x_e[0], ee_p[3 * i + 1] - x_i[1] - x_e[1],
                            ee_p[3 * i + 2] - x_i[2] - x_e[2])
                target_w = (x_v[0] + r[0] - x_e[0], x_v[1] + r[1] - x_e[1], x_v[2] + r[2] - x_e[2])
                desired = dodge_offset(paddle_w, target_w, v_e, axes, half, const[DODGE_HORIZON], r)
            else:
                paddle = (ee_p[3 * i] - x_i[0] - x_box[0], ee_p[3 * i + 1] - x_i[1] - x_box[1],
                          ee_p[3 * i + 2] - x_i[2] - x_box[2])
                target = (x_v[0] + r[0] - x_box[0], x_v[1] + r[1] - x_box[1], x_v[2] + r[2] - x_box[2])
                s = keep_out_offset(_rotate_transposed(R, paddle), _rotate_transposed(R, target), half)
                desired = _rotate(R, s)
        for j in range(3):
            pos, rate = state[3 * i + j], state[6 + 3 * i + j]
            acc = kk * (desired[j] - pos) - k2 * rate
            rate1 = rate + h * acc
            pos1 = pos + h * rate1
            state[3 * i + j], state[6 + 3 * i + j] = pos1, rate1
            now[i, j], now[i, 3 + j], now[i, 6 + j] = pos, rate, acc
            after[i, j], after[i, 3 + j], after[i, 6 + j] = pos1, rate1, acc


@kernel
def _shift(grasps, shifts):
    """Each grasp point's kinematics (``grasps`` rows: r, v, a, ...) moved by its keep-out
    (shift, rate, acceleration), in place."""
    for i in range(2):
        for j in range(9):
            grasps[i, j] += shifts[i, j]


@kernel
def _paper_offsets(const, opening, gamma, gamma_dot, gamma_ddot, out):
    """The paper's offsets along both normals into ``out`` (2 x 3: c, c_dot, c_ddot):
    ``standoff + opening (1 - gamma)`` and its derivatives."""
    for i in range(2):
        out[i, 0] = const[STANDOFF] + opening * (1.0 - gamma)
        out[i, 1] = -opening * gamma_dot
        out[i, 2] = -opening * gamma_ddot


@kernel
def planner_tick(const, ap, t, ee_p, ee_v, ee_a, filt, filt_meta, quat, vo, vo_meta, approach, keep_out, relative,
                 report, out_p, out_q, out_v, out_a, out_gamma):
    """One tick of eqs. (14)-(16) (see the planner's class docstring) after its first: the box
    estimate from the filter's state (``filt``, ``filt_meta``, ``quat``), the end-effectors'
    commanded states ``ee_p``, ``ee_v``, ``ee_a`` (6 each); the virtual object ``vo`` (6), the
    approach's ``approach``, ``keep_out``, ``relative``, ``report`` and the outputs updated in
    place.  ``ap``: the approach's constants (unused without an approach)."""
    h, a1, a2, a1r, a2r = const[H], const[A1], const[A2], const[A1R], const[A2R]
    radius, sharpness = const[RADIUS], const[SHARPNESS]
    has_approach = const[HAS_APPROACH] != 0.0
    opening = vo_meta[1]
    x_i = _triple(const, X_I)

    # The box estimate, extrapolated from the filter's last update to t.
    seen = filt_meta[1] != 0.0
    if seen:
        dt = t - filt_meta[0]
        half_dt2 = 0.5 * dt * dt
        x_e = (filt[0] + dt * filt[3] + half_dt2 * filt[6] - x_i[0], filt[1] + dt * filt[4] + half_dt2 * filt[7] - x_i[1],
               filt[2] + dt * filt[5] + half_dt2 * filt[8] - x_i[2])
        v_e = (filt[3] + dt * filt[6], filt[4] + dt * filt[7], filt[5] + dt * filt[8])
        a_e = (filt[6], filt[7], filt[8])
        q_e = (quat[0], quat[1], quat[2], quat[3])
        gamma, gd, gdd = coordination(x_e, v_e, a_e, radius, sharpness)
    else:  # no measurement yet: wait at the intercept point
        x_e = v_e = a_e = (0.0, 0.0, 0.0)
        q_e = (const[Q_I], const[Q_I + 1], const[Q_I + 2], const[Q_I + 3])
        gamma, gd, gdd = 0.0, 0.0, 0.0
    # Orientation: geodesic blend from the intercept orientation towards the measured one.
    phi = quaternion_to_rotation_vector(
        quaternion_multiply(q_e, (const[Q_I_CONJ], const[Q_I_CONJ + 1], const[Q_I_CONJ + 2], const[Q_I_CONJ + 3])))

    x_v = (vo[0] - x_i[0], vo[1] - x_i[1], vo[2] - x_i[2])
    v_v = (vo[3], vo[4], vo[5])
    q_v, w_v, al_v = _blend(const, phi, gamma, gd, gdd)
    offsets, offsets1 = np.empty((2, 3)), np.empty((2, 3))
    if has_approach:
        _approach_tick(const, ap, t, x_e, v_e, q_e, seen, phi, gamma, gd, opening, ee_p, ee_v, approach, relative,
                       report, offsets, offsets1)
    else:
        _paper_offsets(const, opening, gamma, gd, gdd, offsets)
    grasps = np.empty((2, 13))
    grasp_kinematics(const, q_v, w_v, al_v, offsets, grasps)
    shifts, shifts1 = np.empty((2, 9)), np.empty((2, 9))
    if has_approach:
        _keep_out_tick(const, x_e, v_e, q_e, seen, approach[0] == CLOSE, x_v, grasps, ee_p, keep_out, shifts, shifts1)
        _shift(grasps, shifts)

    # Eq. (15) at the reference point, eq. (14).
    u_sum = [0.0, 0.0, 0.0]
    for i in range(2):
        for k in range(3):
            j = 3 * i + k
            x_vi = x_v[k] + x_i[k] + grasps[i, k]
            v_vi = v_v[k] + grasps[i, 3 + k]
            u_sum[k] += (ee_a[j] - grasps[i, 6 + k]) + a2r * (v_vi - ee_v[j]) + a1r * (x_vi - ee_p[j])
    two_gd = 2.0 * gd
    acc_v = [0.0, 0.0, 0.0]
    for k in range(3):
        acc_v[k] = (gamma * a_e[k] + two_gd * v_e[k] + gdd * x_e[k] + a2 * (v_v[k] - gd * x_e[k] - gamma * v_e[k])
                    + a1 * (x_v[k] - gamma * x_e[k]) + u_sum[k]) / 3.0

    # Integrate the virtual object to the next tick (semi-implicit Euler).
    v_v = (v_v[0] + h * acc_v[0], v_v[1] + h * acc_v[1], v_v[2] + h * acc_v[2])
    x_v = (x_v[0] + h * v_v[0], x_v[1] + h * v_v[1], x_v[2] + h * v_v[2])
    for k in range(3):
        vo[k], vo[3 + k] = x_v[k] + x_i[k], v_v[k]

    # The references for the NEXT tick (a reader sees them one tick late): the grasp points,
    # orientations and eq. (16) at t + h, the object estimate and the end-effectors predicted to
    # t + h at constant acceleration.
    half_h2 = 0.5 * h * h
    if seen:
        x_e1 = (x_e[0] + h * v_e[0] + half_h2 * a_e[0], x_e[1] + h * v_e[1] + half_h2 * a_e[1],
                x_e[2] + h * v_e[2] + half_h2 * a_e[2])
        v_e1 = (v_e[0] + h * a_e[0], v_e[1] + h * a_e[1], v_e[2] + h * a_e[2])
        g1, gd1, gdd1 = coordination(x_e1, v_e1, a_e, radius, sharpness)
    else:
        g1, gd1, gdd1 = 0.0, 0.0, 0.0
    q_v1, w_v1, al_v1 = _blend(const, phi, g1, gd1, gdd1)
    if not has_approach:
        _paper_offsets(const, opening, g1, gd1, gdd1, offsets1)
    grasp_kinematics(const, q_v1, w_v1, al_v1, offsets1, grasps)
    if has_approach:
        _shift(grasps, shifts1)
    for i in range(2):
        for k in range(3):
            j = 3 * i + k
            ee_p1 = ee_p[j] + h * ee_v[j] + half_h2 * ee_a[j]
            ee_v1 = ee_v[j] + h * ee_a[j]
            x_vi = x_v[k] + x_i[k] + grasps[i, k]
            v_vi = v_v[k] + grasps[i, 3 + k]
            out_p[j] = x_vi
            out_v[6 * i + k], out_v[6 * i + 3 + k] = w_v1[k], v_vi
            out_a[6 * i + k] = al_v1[k]
            out_a[6 * i + 3 + k] = acc_v[k] + grasps[i, 6 + k] - a2r * (v_vi - ee_v1) - a1r * (x_vi - ee_p1)
        for k in range(4):
            out_q[4 * i + k] = grasps[i, 9 + k]
    out_gamma[0], out_gamma[1], out_gamma[2] = gamma, gd, gdd
