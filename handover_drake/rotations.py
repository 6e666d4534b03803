"""Quaternions, rotation matrices and rotation vectors: the package's one copy of each conversion.

Conventions (Drake's): a quaternion is (w, x, y, z), Hamilton product, the rotation of a unit
quaternion q is ``RotationMatrix(Quaternion(q))``; a rotation matrix is passed and returned as
its 9 entries row by row (R[3 r + c]); a rotation vector is axis * angle with the angle in
[0, pi].  ``tests/test_rotations.py`` holds every function to Drake's ``RotationMatrix``,
``Quaternion`` and ``AngleAxis`` on random rotations, near the identity and near half turns.

Every function takes sequences (tuples, lists, 1-D numpy arrays) and returns a tuple of floats,
and is written in scalar arithmetic for two reasons: the systems' Python ticks call these on
Python floats, where a numpy call on a 3- or 4-vector costs more than its arithmetic; and the
same statements compile with Numba for the kernels, as :mod:`handover_drake.rotations_kernel`
(:mod:`handover_drake.kernel_mode`'s pattern: no globals, nothing Numba-only).
:func:`rotation_matrix` is the one numpy convenience, a 3 x 3 array.
"""

from __future__ import annotations

import math

import numpy as np


def quaternion_multiply(a, b) -> tuple:
    """The Hamilton product a b (the rotation b, then a)."""
    aw, ax, ay, az = a[0], a[1], a[2], a[3]
    bw, bx, by, bz = b[0], b[1], b[2], b[3]
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def quaternion_conjugate(q) -> tuple:
    """(w, -x, -y, -z): the inverse rotation of a unit quaternion."""
    return (q[0], -q[1], -q[2], -q[3])


def quaternion_to_rotation(q) -> tuple:
    """The rotation matrix of q / |q| (any nonzero q), row by row as 9 floats."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    w, x, y, z = q[0] / n, q[1] / n, q[2] / n, q[3] / n
    return (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))


def rotation_to_quaternion(R) -> tuple:
    """The unit quaternion of the rotation matrix R (9 floats, row by row), with w >= 0 (the
    canonical sign Drake's ``RotationMatrix.ToQuaternion`` returns).  Of the four ways to read
    it off R, the one whose component is largest (the trace's, or a diagonal entry's), so that
    no component is recovered from a small difference."""
    trace = R[0] + R[4] + R[8]
    if trace >= R[0] and trace >= R[4] and trace >= R[8]:
        w, x, y, z = 1.0 + trace, R[7] - R[5], R[2] - R[6], R[3] - R[1]
    elif R[0] >= R[4] and R[0] >= R[8]:
        w, x, y, z = R[7] - R[5], 1.0 - (trace - 2.0 * R[0]), R[1] + R[3], R[2] + R[6]
    elif R[4] >= R[8]:
        w, x, y, z = R[2] - R[6], R[1] + R[3], 1.0 - (trace - 2.0 * R[4]), R[5] + R[7]
    else:
        w, x, y, z = R[3] - R[1], R[2] + R[6], R[5] + R[7], 1.0 - (trace - 2.0 * R[8])
    scale = 1.0 / math.sqrt(x * x + y * y + z * z + w * w)
    if w < 0.0:
        scale = -scale
    return (w * scale, x * scale, y * scale, z * scale)


def rotation_error(R_desired, R) -> tuple:
    """The rotation vector e, in world axes, of E = R_desired R^T: the rotation that carries R to
    R_desired (exp([e]x) R = R_desired), the error a controller of R towards R_desired feeds
    back.  Both matrices 9 floats, row by row; the other way round, ``rotation_error(R,
    R_desired)`` is -e.

    The angle is atan2(|vee(E - E^T)| / 2, (trace E - 1) / 2), accurate to rounding at every
    angle (an acos of the trace would lose half the angle's digits near 0 and near pi).  Within
    a quarter turn the axis is the skew part's direction; beyond it, the skew part (sin(angle) axis)
    vanishes towards a half turn, and the axis is read off the symmetric part instead,
    (E + E^T) / 2 - cos(angle) I = (1 - cos(angle)) axis axis^T, with the skew part's sign (at an
    exact half turn, +axis and -axis are the same rotation)."""
    a, b = R_desired, R
    # E_ij = row i of R_desired . row j of R.
    E00 = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    E01 = a[0] * b[3] + a[1] * b[4] + a[2] * b[5]
    E02 = a[0] * b[6] + a[1] * b[7] + a[2] * b[8]
    E10 = a[3] * b[0] + a[4] * b[1] + a[5] * b[2]
    E11 = a[3] * b[3] + a[4] * b[4] + a[5] * b[5]
    E12 = a[3] * b[6] + a[4] * b[7] + a[5] * b[8]
    E20 = a[6] * b[0] + a[7] * b[1] + a[8] * b[2]
    E21 = a[6] * b[3] + a[7] * b[4] + a[8] * b[5]
    E22 = a[6] * b[6] + a[7] * b[7] + a[8] * b[8]
    vx, vy, vz = 0.5 * (E21 - E12), 0.5 * (E02 - E20), 0.5 * (E10 - E01)  # sin(angle) axis
    s = math.sqrt(vx * vx + vy * vy + vz * vz)
    c = 0.5 * (E00 + E11 + E22 - 1.0)  # cos(angle)
    if c >= 0.0:
        if not s > 1e-12:
            return (vx, vy, vz)  # angle ~ s: the skew part is the rotation vector already
        k = math.atan2(s, c) / s
        return (k * vx, k * vy, k * vz)
    # Beyond a quarter turn: the axis from the symmetric part's largest diagonal entry.
    one_minus_c = 1.0 - c
    d0, d1, d2 = E00 - c, E11 - c, E22 - c  # (1 - c) axis_i^2
    if d0 >= d1 and d0 >= d2:
        ux, uy, uz = d0, 0.5 * (E01 + E10), 0.5 * (E02 + E20)
    elif d1 >= d2:
        ux, uy, uz = 0.5 * (E01 + E10), d1, 0.5 * (E12 + E21)
    else:
        ux, uy, uz = 0.5 * (E02 + E20), 0.5 * (E12 + E21), d2
    n = math.sqrt(ux * ux + uy * uy + uz * uz)  # (1 - c) |axis_k| axis, up to rounding
    if ux * vx + uy * vy + uz * vz < 0.0:
        n = -n
    k = math.atan2(s, c) / n
    return (k * ux, k * uy, k * uz)


def quaternion_to_rotation_vector(q) -> tuple:
    """The rotation vector (angle in [0, pi]) of q / |q| (any nonzero q): the quaternion's log,
    times 2.  Scale-invariant as written (atan2 of two of q's magnitudes, its vector part over
    its own length), so q need not be normalised."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    if w < 0.0:  # q and -q are the same rotation; this sign gives the angle in [0, pi]
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    # 2 atan2(s, w) / s tends to 2 / w as s / w -> 0 (and the division by s is lost to rounding).
    k = 2.0 / w if s <= 1e-12 * w else 2.0 * math.atan2(s, w) / s
    return (k * x, k * y, k * z)


def rotation_vector_to_quaternion(v) -> tuple:
    """The unit quaternion of the rotation vector v (axis * angle): the exponential map."""
    angle = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if angle < 1e-12:  # sin(angle / 2) / angle = 1/2 and cos(angle / 2) = 1 to rounding
        return (1.0, 0.5 * v[0], 0.5 * v[1], 0.5 * v[2])
    s = math.sin(0.5 * angle) / angle
    return (math.cos(0.5 * angle), s * v[0], s * v[1], s * v[2])


def rotation_matrix(q) -> np.ndarray:
    """:func:`quaternion_to_rotation` as a 3 x 3 numpy array."""
    return np.array(quaternion_to_rotation(q)).reshape(3, 3)
