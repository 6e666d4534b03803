"""The package's one copy of each rotation conversion (``handover_drake/rotations.py``), plain and
compiled (``rotations_kernel``), against Drake's ``RotationMatrix``, ``Quaternion`` and
``AngleAxis``: on random rotations and on the corners, the identity, rotations near it, half
turns and rotations within 1e-9 rad of one, and non-unit quaternions."""

import math

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis, Quaternion
from pydrake.math import RotationMatrix

from handover_drake import rotations, rotations_kernel

# Both versions: the plain functions (what the systems' Python ticks call) and the kernels'
# (compiled by Numba, or the same plain functions with HANDOVER_DRAKE_KERNELS=reference).
VERSIONS = [pytest.param(rotations, id="numpy"), pytest.param(rotations_kernel, id="kernel")]

AXES = [np.eye(3)[k] for k in range(3)] + [np.array([1.0, -2.0, 0.5]) / math.sqrt(5.25)]
CORNER_ANGLES = [0.0, 1e-15, 1e-9, 1e-6, 0.5, math.pi / 2 - 1e-9, math.pi / 2, math.pi / 2 + 1e-9, 2.0,
                 math.pi - 1e-6, math.pi - 1e-9, math.pi]


def unit(q):
    return np.asarray(q, dtype=float) / np.linalg.norm(q)


def quaternion_of(angle, axis):
    return np.r_[math.cos(angle / 2), math.sin(angle / 2) * np.asarray(axis)]


def corner_quaternions():
    """Unit quaternions at every corner angle about every axis, both signs of the quaternion."""
    out = []
    for axis in AXES:
        for angle in CORNER_ANGLES:
            q = quaternion_of(angle, axis)
            out += [q, -q]
    return out


def random_quaternions(seed, n=500):
    rng = np.random.default_rng(seed)
    return [unit(rng.standard_normal(4)) for _ in range(n)]


def drake_matrix(q):
    return RotationMatrix(Quaternion(unit(q))).matrix()


def drake_rotation_vector(R):
    """angle * axis of R (3 x 3), angle in [0, pi], from Drake."""
    angle_axis = RotationMatrix(R).ToAngleAxis()
    return angle_axis.angle() * angle_axis.axis()


def rows(R):
    return np.ascontiguousarray(R).ravel()


@pytest.mark.parametrize("module", VERSIONS)
def test_quaternion_to_rotation_equals_drakes_matrix(module):
    """R(q / |q|) for any nonzero q: unit quaternions, and the same scaled by 1e-3 .. 1e3 (the
    function normalises; Drake's ``Quaternion`` takes unit ones only), to 2e-15 (9 roundings of
    1: the normalisation's add a few); the identity quaternion gives the identity exactly."""
    for q in random_quaternions(1) + corner_quaternions():
        expected = drake_matrix(q)
        for scale in (1.0, 1e-3, 0.7, 1e3):
            got = np.array(module.quaternion_to_rotation(scale * q)).reshape(3, 3)
            np.testing.assert_allclose(got, expected, rtol=0, atol=2e-15)
    assert module.quaternion_to_rotation(np.array([1.0, 0.0, 0.0, 0.0])) == (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    np.testing.assert_allclose(rotations.rotation_matrix(np.array([2.0, 0.0, 0.0, 2.0])),
                               RotationMatrix.MakeZRotation(math.pi / 2).matrix(), rtol=0, atol=1e-15)


@pytest.mark.parametrize("module", VERSIONS)
def test_rotation_to_quaternion_equals_drakes_canonical_one(module):
    """RotationMatrix.ToQuaternion (w >= 0) to 1e-15, on random rotations and on the ones that
    take each branch: near the identity, half turns about each axis (w = 0: the sign
    convention), and near-half turns either side of w = 0."""
    quaternions = random_quaternions(2) + corner_quaternions()
    for axis in AXES:
        quaternions.append(quaternion_of(math.pi + 1e-9, axis))
    for q in quaternions:
        R = RotationMatrix(Quaternion(unit(q)))
        got = np.array(module.rotation_to_quaternion(rows(R.matrix())))
        assert got[0] >= 0.0
        np.testing.assert_allclose(got, R.ToQuaternion().wxyz(), rtol=0, atol=1e-15)


@pytest.mark.parametrize("module", VERSIONS)
def test_rotation_error_is_drakes_angle_axis_of_the_relative_rotation(module):
    """rotation_error(R_desired, R) = angle * axis of R_desired R^T (Drake's AngleAxis), for
    random pairs and for relative rotations at every corner angle, including within 1e-9 of a
    half turn, where the skew part vanishes and the axis comes from the symmetric part (the IK's
    former acos copy returned about zero there).  Near the identity, exact to rounding relative
    to the angle, down to 1e-15 rad."""
    rng = np.random.default_rng(3)
    for trial, q_rel in enumerate(random_quaternions(4, 300) + corner_quaternions()):
        R = RotationMatrix(Quaternion(unit(rng.standard_normal(4)))).matrix()
        E = drake_matrix(q_rel)
        R_desired = E @ R
        got = np.array(module.rotation_error(rows(R_desired), rows(R)))
        expected = drake_rotation_vector(R_desired @ R.T)
        angle = np.linalg.norm(expected)
        assert np.linalg.norm(got) <= math.pi + 1e-15
        if angle > math.pi - 1e-12:
            # A half turn: axis * pi and -axis * pi are the same rotation.
            assert min(np.abs(got - expected).max(), np.abs(got + expected).max()) < 1e-12
        else:
            np.testing.assert_allclose(got, expected, rtol=0, atol=1e-14 + 1e-12 * angle)
            # The other way round, the opposite rotation.
            np.testing.assert_allclose(module.rotation_error(rows(R), rows(R_desired)), -got, rtol=0, atol=1e-14)
    # Near the identity, relative accuracy (about the x axis, where R_desired R^T is exact).
    for angle in (1e-15, 1e-12, 1e-9, 1e-6, 1e-3):
        R_desired = RotationMatrix.MakeXRotation(angle).matrix()
        got = module.rotation_error(rows(R_desired), rows(np.eye(3)))
        assert abs(got[0] - angle) <= 4e-16 * angle and got[1] == 0.0 and got[2] == 0.0
    assert tuple(module.rotation_error(rows(np.eye(3)), rows(np.eye(3)))) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("module", VERSIONS)
def test_quaternion_to_rotation_vector_equals_drakes_angle_axis(module):
    """The quaternion's log times 2, angle in [0, pi], for q and -q (the same rotation) and for
    non-unit q; the identity gives zero."""
    for q in random_quaternions(5) + corner_quaternions():
        expected = drake_rotation_vector(drake_matrix(q))
        angle = np.linalg.norm(expected)
        for scaled in (q, -q, 1e-3 * q, 1e3 * q):
            got = np.array(module.quaternion_to_rotation_vector(scaled))
            if angle > math.pi - 1e-12:
                assert min(np.abs(got - expected).max(), np.abs(got + expected).max()) < 1e-12
            else:
                np.testing.assert_allclose(got, expected, rtol=0, atol=1e-15 + 1e-13 * angle)
    assert tuple(module.quaternion_to_rotation_vector(np.array([1.0, 0.0, 0.0, 0.0]))) == (0.0, 0.0, 0.0)
    assert tuple(module.quaternion_to_rotation_vector(np.array([-2.0, 0.0, 0.0, 0.0]))) == (-0.0, -0.0, -0.0)


@pytest.mark.parametrize("module", VERSIONS)
def test_rotation_vector_to_quaternion_is_drakes_angle_axis_quaternion(module):
    """exp of axis * angle against Drake's AngleAxis.quaternion(), up to the quaternion's sign
    (angles up to pi sqrt(3) here; beyond pi, exp's w = cos(angle / 2) is negative, and Drake's
    sign may differ); zero gives the identity, and the log of the result is the vector back."""
    rng = np.random.default_rng(6)
    vectors = [rng.uniform(-math.pi, math.pi, 3) for _ in range(300)]
    vectors += [angle * axis for axis in AXES for angle in CORNER_ANGLES]
    for v in vectors:
        angle = np.linalg.norm(v)
        got = np.array(module.rotation_vector_to_quaternion(v))
        expected = AngleAxis(angle, v / angle).quaternion().wxyz() if angle > 0.0 else np.array([1.0, 0, 0, 0])
        if got @ expected < 0.0:  # q and -q: the same rotation
            expected = -expected
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-15)
        if angle < math.pi - 1e-6:
            np.testing.assert_allclose(module.quaternion_to_rotation_vector(got), v, rtol=0, atol=1e-15 + 1e-14 * angle)
    assert tuple(module.rotation_vector_to_quaternion(np.zeros(3))) == (1.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("module", VERSIONS)
def test_quaternion_product_is_drakes(module):
    """The Hamilton product is Drake's Quaternion.multiply (b first, then a, as rotations), and
    its rotation is the product of the matrices; the conjugate is Drake's."""
    qs = random_quaternions(7, 200)
    for a, b in zip(qs[::2], qs[1::2]):
        got = np.array(module.quaternion_multiply(a, b))
        np.testing.assert_allclose(got, Quaternion(a).multiply(Quaternion(b)).wxyz(), rtol=0, atol=1e-15)
        np.testing.assert_allclose(drake_matrix(got), drake_matrix(a) @ drake_matrix(b), rtol=0, atol=1e-14)
        assert rotations.quaternion_conjugate(a) == tuple(Quaternion(a).conjugate().wxyz())


def test_the_kernels_are_the_plain_functions_compiled():
    """rotations_kernel holds the same statements: equal to the plain functions to a few
    rounding errors (Numba's sin, cos and atan2 may round differently from the C library's)."""
    for q in random_quaternions(8, 100) + corner_quaternions():
        for name, argument in (("quaternion_to_rotation", q), ("quaternion_to_rotation_vector", q),
                               ("rotation_to_quaternion", rows(drake_matrix(q))),
                               ("rotation_vector_to_quaternion", q[1:] * 3.0)):
            plain = getattr(rotations, name)(argument)
            compiled = getattr(rotations_kernel, name)(argument)
            np.testing.assert_allclose(compiled, plain, rtol=0, atol=1e-15)
