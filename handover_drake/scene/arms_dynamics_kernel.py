"""The two arms' dynamics terms in one compiled call: M(q), C(q, v) v - tau_g(q), and each paddle
frame's pose, spatial Jacobian and Jdot v.

Why not Drake's calls: the 1 kHz controllers asked the arms' ``MultibodyPlant`` for these terms
with about ten calls a tick (set the state, the mass matrix, the bias and gravity terms, two
Jacobians, two biases, two poses). Each call crosses pybind and allocates its result, and inside
the running hand-over, where the plant's step and the other systems evict that code from the
caches between two ticks, the calls cost several times their arithmetic. The arithmetic itself is
small: two chains of seven revolute joints.

Drake stays the source of the model and the oracle. :func:`arms_dynamics_model` reads the chains
off the arms' plant (each joint's frames and axis, each body's default spatial inertia, the
gravity vector), and the tests hold every term to Drake's on random states to 1e-12. What the
model cannot express is refused when it is read: joints other than revolute and weld, moving
bodies off the base-to-paddle chains (of any model instance), force elements other than gravity
(springs, bushings), gravity switched off for a model instance, joint damping, and reflected
rotor inertia. Masses and inertias are the plant's defaults, read once: a value changed later in
a Context is not seen.

The algorithm, per arm, in world coordinates: one pass over the joints gives each joint's axis
z_j and a point o_j on it, each body's angular velocity w and its velocity-product accelerations
(with qdd = 0); then for each body with mass m, centre of mass c and inertia I about c,

    M += m Jv^T Jv + Jw^T I Jw,        h += Jv^T m (a_c - g) + Jw^T (I alpha + w x I w),

with Jv's columns z_j x (c - o_j) and Jw's z_j for the joints j it hangs from, and a_c, alpha the
accelerations at qdd = 0. A paddle's Jacobian has columns [z_j; z_j x (p - o_j)], and its Jdot v
is [alpha; a_p] of the last body, Drake's ``CalcBiasSpatialAcceleration`` (the classical
acceleration of the frame's origin, measured and expressed in the world).

Its kernels follow :mod:`handover_drake.kernel_mode`'s pattern: constants through the arguments,
no other module's globals, runnable uncompiled (``HANDOVER_DRAKE_KERNELS=reference``); a cache
holding an edited callee's old code is deleted before use, and ``handover-drake compile``
deletes every cache first.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from handover_drake.kernel_mode import kernel
from handover_drake.rotations_kernel import rotation_to_quaternion
from handover_drake.small_linalg import matvec

__all__ = ["ArmsDynamicsModel", "arms_dynamics_model", "arms_dynamics_model_of", "arms_terms", "joint_impedance_torque",
           "paddle_kinematics", "paddle_positions", "NUM_ARM_JOINTS"]

NUM_ARM_JOINTS = 7
"""Revolute joints per arm."""


class ArmsDynamicsModel(NamedTuple):
    """The two chains as arrays, indexed [arm, joint] (arms in the plant's order, joints from the
    base out). Pass ``*model`` to :func:`arms_terms`."""

    joint_rotation: np.ndarray
    """(2, 7, 3, 3): R of joint j's parent-side frame F in the previous moving body (the world for j = 0)."""
    joint_position: np.ndarray
    """(2, 7, 3): p of frame F in the previous moving body."""
    axis: np.ndarray
    """(2, 7, 3): the joint's unit axis, in F (and in its child-side frame M)."""
    body_rotation: np.ndarray
    """(2, 7, 3, 3): R of the joint's moving body in frame M."""
    body_position: np.ndarray
    """(2, 7, 3): p of the moving body's origin in frame M."""
    mass: np.ndarray
    """(2, 7): the moving body's mass, with the bodies welded to it."""
    com: np.ndarray
    """(2, 7, 3): centre of mass in the moving body's frame."""
    inertia: np.ndarray
    """(2, 7, 3, 3): rotational inertia about the centre of mass, in the moving body's frame."""
    tool_rotation: np.ndarray
    """(2, 3, 3): R of the paddle frame in the last moving body."""
    tool_position: np.ndarray
    """(2, 3): p of the paddle frame in the last moving body."""
    gravity: np.ndarray
    """(3,): the gravity vector [m/s^2], world."""

    def packed(self) -> np.ndarray:
        """The model as the one flat array :func:`arms_terms` takes (fewer arguments to pass
        into compiled code: each costs the caller a type check)."""
        return np.concatenate([np.ravel(array) for array in self])


def _pose(transform) -> np.ndarray:
    """4 x 4 matrix of a RigidTransform."""
    return np.asarray(transform.GetAsMatrix4(), dtype=float)


def arms_dynamics_model(plant, paddle_frames) -> ArmsDynamicsModel:
    """Read the two chains (world weld, seven revolute joints, welds to each paddle frame) off a
    finalized arms ``plant`` whose velocities are [arm 0 joints 1..7, arm 1 joints 1..7].

    Raises ValueError, naming the part, for what :func:`arms_terms` does not model."""
    from pydrake.multibody.tree import BodyIndex, JointIndex

    if len(paddle_frames) != 2:
        raise ValueError(f"arms dynamics kernel: needs two paddle frames, got {len(paddle_frames)}")

    joints = [plant.get_joint(JointIndex(i)) for i in range(plant.num_joints())]
    by_child = {int(joint.child_body().index()): joint for joint in joints}
    world = int(plant.world_body().index())
    arrays = {name: [] for name in ArmsDynamicsModel._fields if name != "gravity"}
    on_chains = set()
    for arm, frame in enumerate(paddle_frames):
        chain, body = [], frame.body()
        while int(body.index()) != world:
            joint = by_child[int(body.index())]
            chain.append(joint)
            body = joint.parent_body()
        chain.reverse()
        # Walk out from the base, keeping each body's pose in the current moving body (the
        # child of the last revolute joint; the world before the first).
        pose_in_moving = {world: np.eye(4)}
        moving, revolute = [], []  # per revolute joint: its child body; the joint
        composite = {}  # moving body index -> [(mass, com in moving, inertia about com in moving)]
        for joint in chain:
            X_PF = pose_in_moving[int(joint.parent_body().index())] @ _pose(joint.frame_on_parent().GetFixedPoseInBodyFrame())
            X_CM = _pose(joint.frame_on_child().GetFixedPoseInBodyFrame())
            child = joint.child_body()
            if joint.type_name() == "weld":
                pose_in_moving[int(child.index())] = X_PF @ _pose(joint.X_FM()) @ np.linalg.inv(X_CM)
            elif joint.type_name() == "revolute":
                if joint.default_damping() != 0.0:
                    raise ValueError(f"arms dynamics kernel: joint {joint.name()} has damping")
                if joint.velocity_start() != NUM_ARM_JOINTS * arm + len(revolute):
                    raise ValueError("arms dynamics kernel: velocities are not [arm 0 joints, arm 1 joints]")
                X_MB = np.linalg.inv(X_CM)
                arrays["joint_rotation"].append(X_PF[:3, :3])
                arrays["joint_position"].append(X_PF[:3, 3])
                arrays["axis"].append(np.asarray(joint.revolute_axis(), dtype=float))
                arrays["body_rotation"].append(X_MB[:3, :3])
                arrays["body_position"].append(X_MB[:3, 3])
                revolute.append(joint)
                moving.append(int(child.index()))
                pose_in_moving = {int(child.index()): np.eye(4)}
            else:
                raise ValueError(f"arms dynamics kernel: joint {joint.name()} is {joint.type_name()}, "
                                 "only revolute and weld joints are modelled")
            if revolute:
                inertia = child.default_spatial_inertia()
                X = pose_in_moving[int(child.index())]
                com = X[:3, :3] @ np.asarray(inertia.get_com()) + X[:3, 3]
                about_com = inertia.Shift(inertia.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
                composite.setdefault(moving[-1], []).append(
                    (inertia.get_mass(), com, X[:3, :3] @ about_com @ X[:3, :3].T))
            on_chains.add(int(child.index()))
        if len(revolute) != NUM_ARM_JOINTS:
            raise ValueError(f"arms dynamics kernel: arm {arm} has {len(revolute)} revolute joints, "
                             f"not {NUM_ARM_JOINTS}")
        for body in moving:
            parts = composite[body]
            m = sum(p[0] for p in parts)
            c = sum(p[0] * p[1] for p in parts) / m if m > 0 else np.zeros(3)
            inertia = np.zeros((3, 3))
            for mass, com, about_com in parts:  # parallel axis theorem to the composite's centre
                d = com - c
                inertia += about_com + mass * (d @ d * np.eye(3) - np.outer(d, d))
            arrays["mass"].append(m)
            arrays["com"].append(c)
            arrays["inertia"].append(inertia)
        X_tool = pose_in_moving[int(frame.body().index())] @ _pose(frame.GetFixedPoseInBodyFrame())
        arrays["tool_rotation"].append(X_tool[:3, :3])
        arrays["tool_position"].append(X_tool[:3, 3])
    # Every other body must be welded to the world (it then adds nothing): a body that moves but
    # is not on a chain (a tool or camera welded to a link, in any model instance) would be
    # missing from M and h.
    for index in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(index))
        if index == world or index in on_chains:
            continue
        ancestor = body
        while int(ancestor.index()) != world:
            joint = by_child.get(int(ancestor.index()))
            if joint is None or joint.type_name() != "weld":
                raise ValueError(f"arms dynamics kernel: body {body.name()} moves but is off the "
                                 "base-to-paddle chains")
            ancestor = joint.parent_body()
    if plant.num_force_elements() != 1:
        raise ValueError("arms dynamics kernel: force elements other than gravity are not modelled")
    for instance in {plant.get_body(BodyIndex(index)).model_instance() for index in on_chains}:
        if not plant.gravity_field().is_enabled(instance):
            raise ValueError("arms dynamics kernel: gravity switched off for a model instance is not modelled")
    for index in range(plant.num_actuators()):
        from pydrake.multibody.tree import JointActuatorIndex

        if plant.get_joint_actuator(JointActuatorIndex(index)).default_reflected_inertia() != 0.0:
            raise ValueError("arms dynamics kernel: reflected rotor inertia is not modelled")
    shapes = {"mass": (2, NUM_ARM_JOINTS), "tool_rotation": (2, 3, 3), "tool_position": (2, 3)}
    packed = {}
    for name, values in arrays.items():
        shape = shapes.get(name, (2, NUM_ARM_JOINTS) + np.shape(values[0]))
        packed[name] = np.ascontiguousarray(np.reshape(np.asarray(values, dtype=float), shape))
    gravity = np.asarray(plant.gravity_field().gravity_vector(), dtype=float)
    return ArmsDynamicsModel(**packed, gravity=gravity)


def arms_dynamics_model_of(arms) -> np.ndarray:
    """``arms_dynamics_model(...).packed()`` for an :class:`~handover_drake.scene.controller_plant.ArmsPlant`."""
    return arms_dynamics_model(arms.plant, arms.paddle_frames).packed()


# -- compiled ---------------------------------------------------------------------------------


@kernel(inline="always")
def _cross(a0, a1, a2, b0, b1, b2):  # pragma: no cover (compiled)
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@kernel
def _unpack(data):  # pragma: no cover (compiled)
    """The fields of ArmsDynamicsModel, as views of ``ArmsDynamicsModel.packed()``."""
    n = NUM_ARM_JOINTS
    sizes = (9 * n, 3 * n, 3 * n, 9 * n, 3 * n, n, 3 * n, 9 * n, 9, 3)
    start = np.zeros(len(sizes) + 1, dtype=np.int64)
    for index in range(len(sizes)):
        start[index + 1] = start[index] + 2 * sizes[index]
    return (data[start[0]:start[1]].reshape((2, n, 3, 3)), data[start[1]:start[2]].reshape((2, n, 3)),
            data[start[2]:start[3]].reshape((2, n, 3)), data[start[3]:start[4]].reshape((2, n, 3, 3)),
            data[start[4]:start[5]].reshape((2, n, 3)), data[start[5]:start[6]].reshape((2, n)),
            data[start[6]:start[7]].reshape((2, n, 3)), data[start[7]:start[8]].reshape((2, n, 3, 3)),
            data[start[8]:start[9]].reshape((2, 3, 3)), data[start[9]:start[10]].reshape((2, 3)),
            data[start[10]:start[10] + 3])


@kernel
def arms_terms(model, q, v, M, h, J, bias, X):  # pragma: no cover (compiled)
    """Fill, for the arms at (q, v) (14 each, [arm 0, arm 1]) and ``model`` =
    ``ArmsDynamicsModel.packed()``:

    M (14 x 14): the mass matrix; h (14): C(q, v) v - tau_g(q) (Drake's ``CalcBiasTerm`` minus
    ``CalcGravityGeneralizedForces``); J (12 x 14): the paddle frames' spatial Jacobians
    [w; v] at their origins, [paddle 0; paddle 1]; bias (12): their Jdot v [alpha; a]; X
    (2, 3, 4): their poses [R | p]. Everything measured and expressed in the world.
    """
    (joint_rotation, joint_position, axis, body_rotation, body_position, mass, com, inertia,
     tool_rotation, tool_position, gravity) = _unpack(model)
    n = joint_rotation.shape[1]
    M[:, :] = 0.0
    h[:] = 0.0
    J[:, :] = 0.0
    z = np.empty((n, 3))  # joint axes, world
    o = np.empty((n, 3))  # a point on each axis, world
    # Scratch, allocated once per call (an allocation costs more than a 3 x 3 product here).
    RF, R_FM, RM, RI, Iw = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    pF, cw, pt = np.empty(3), np.empty(3), np.empty(3)
    Jv, Jw = np.empty((n, 3)), np.empty((n, 3))
    R, p, w, alpha, ao = np.empty((3, 3)), np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    for arm in range(2):
        offset = n * arm
        # The current moving body's rotation and origin (world); its angular velocity and angular
        # acceleration at qdd = 0; the acceleration (qdd = 0) of the last joint's point o.
        R[:, :] = 0.0
        R[0, 0] = R[1, 1] = R[2, 2] = 1.0
        p[:] = 0.0
        w[:] = 0.0
        alpha[:] = 0.0
        ao[:] = 0.0
        for i in range(n):
            # Joint frame F in the world; its axis and origin.
            for r in range(3):
                for c in range(3):
                    RF[r, c] = R[r, 0] * joint_rotation[arm, i, 0, c] + R[r, 1] * joint_rotation[arm, i, 1, c] \
                        + R[r, 2] * joint_rotation[arm, i, 2, c]
            for r in range(3):
                pF[r] = p[r] + R[r, 0] * joint_position[arm, i, 0] + R[r, 1] * joint_position[arm, i, 1] \
                    + R[r, 2] * joint_position[arm, i, 2]
            a = axis[arm, i]
            for r in range(3):
                z[i, r] = RF[r, 0] * a[0] + RF[r, 1] * a[1] + RF[r, 2] * a[2]
            if i > 0:  # o_i is a point of the previous moving body
                d0, d1, d2 = pF[0] - o[i - 1, 0], pF[1] - o[i - 1, 1], pF[2] - o[i - 1, 2]
                wd0, wd1, wd2 = _cross(w[0], w[1], w[2], d0, d1, d2)
                ad0, ad1, ad2 = _cross(alpha[0], alpha[1], alpha[2], d0, d1, d2)
                ww0, ww1, ww2 = _cross(w[0], w[1], w[2], wd0, wd1, wd2)
                ao[0], ao[1], ao[2] = ao[0] + ad0 + ww0, ao[1] + ad1 + ww1, ao[2] + ad2 + ww2
            o[i, 0], o[i, 1], o[i, 2] = pF[0], pF[1], pF[2]
            qi, vi = q[offset + i], v[offset + i]
            wz0, wz1, wz2 = _cross(w[0], w[1], w[2], z[i, 0], z[i, 1], z[i, 2])
            alpha[0], alpha[1], alpha[2] = alpha[0] + wz0 * vi, alpha[1] + wz1 * vi, alpha[2] + wz2 * vi
            w[0], w[1], w[2] = w[0] + z[i, 0] * vi, w[1] + z[i, 1] * vi, w[2] + z[i, 2] * vi
            # The moving body: R = RF R_FM(q) R_MB, p = pF + RF R_FM p_MB.
            cq, sq = np.cos(qi), np.sin(qi)
            ax, ay, az = a[0], a[1], a[2]
            t = 1.0 - cq
            R_FM[0, 0], R_FM[0, 1], R_FM[0, 2] = cq + t * ax * ax, t * ax * ay - sq * az, t * ax * az + sq * ay
            R_FM[1, 0], R_FM[1, 1], R_FM[1, 2] = t * ay * ax + sq * az, cq + t * ay * ay, t * ay * az - sq * ax
            R_FM[2, 0], R_FM[2, 1], R_FM[2, 2] = t * az * ax - sq * ay, t * az * ay + sq * ax, cq + t * az * az
            for r in range(3):
                for c in range(3):
                    RM[r, c] = RF[r, 0] * R_FM[0, c] + RF[r, 1] * R_FM[1, c] + RF[r, 2] * R_FM[2, c]
            for r in range(3):
                p[r] = pF[r] + RM[r, 0] * body_position[arm, i, 0] + RM[r, 1] * body_position[arm, i, 1] \
                    + RM[r, 2] * body_position[arm, i, 2]
                for c in range(3):
                    R[r, c] = RM[r, 0] * body_rotation[arm, i, 0, c] + RM[r, 1] * body_rotation[arm, i, 1, c] \
                        + RM[r, 2] * body_rotation[arm, i, 2, c]
            # This body's centre of mass and inertia in the world, and its forces at qdd = 0.
            m = mass[arm, i]
            for r in range(3):
                cw[r] = p[r] + R[r, 0] * com[arm, i, 0] + R[r, 1] * com[arm, i, 1] + R[r, 2] * com[arm, i, 2]
            for r in range(3):
                for c in range(3):
                    RI[r, c] = R[r, 0] * inertia[arm, i, 0, c] + R[r, 1] * inertia[arm, i, 1, c] \
                        + R[r, 2] * inertia[arm, i, 2, c]
            for r in range(3):
                for c in range(3):
                    Iw[r, c] = RI[r, 0] * R[c, 0] + RI[r, 1] * R[c, 1] + RI[r, 2] * R[c, 2]
            d0, d1, d2 = cw[0] - o[i, 0], cw[1] - o[i, 1], cw[2] - o[i, 2]
            ad0, ad1, ad2 = _cross(alpha[0], alpha[1], alpha[2], d0, d1, d2)
            wd0, wd1, wd2 = _cross(w[0], w[1], w[2], d0, d1, d2)
            ww0, ww1, ww2 = _cross(w[0], w[1], w[2], wd0, wd1, wd2)
            f0 = m * (ao[0] + ad0 + ww0 - gravity[0])
            f1 = m * (ao[1] + ad1 + ww1 - gravity[1])
            f2 = m * (ao[2] + ad2 + ww2 - gravity[2])
            Iw0 = Iw[0, 0] * w[0] + Iw[0, 1] * w[1] + Iw[0, 2] * w[2]
            Iw1 = Iw[1, 0] * w[0] + Iw[1, 1] * w[1] + Iw[1, 2] * w[2]
            Iw2 = Iw[2, 0] * w[0] + Iw[2, 1] * w[1] + Iw[2, 2] * w[2]
            g0, g1, g2 = _cross(w[0], w[1], w[2], Iw0, Iw1, Iw2)
            n0 = Iw[0, 0] * alpha[0] + Iw[0, 1] * alpha[1] + Iw[0, 2] * alpha[2] + g0
            n1 = Iw[1, 0] * alpha[0] + Iw[1, 1] * alpha[1] + Iw[1, 2] * alpha[2] + g1
            n2 = Iw[2, 0] * alpha[0] + Iw[2, 1] * alpha[1] + Iw[2, 2] * alpha[2] + g2
            # Jacobian columns of the centre of mass for the joints this body hangs from.
            for j in range(i + 1):
                e0, e1, e2 = cw[0] - o[j, 0], cw[1] - o[j, 1], cw[2] - o[j, 2]
                Jv[j, 0], Jv[j, 1], Jv[j, 2] = _cross(z[j, 0], z[j, 1], z[j, 2], e0, e1, e2)
                for r in range(3):
                    Jw[j, r] = Iw[r, 0] * z[j, 0] + Iw[r, 1] * z[j, 1] + Iw[r, 2] * z[j, 2]  # I z_j
                h[offset + j] += Jv[j, 0] * f0 + Jv[j, 1] * f1 + Jv[j, 2] * f2 \
                    + z[j, 0] * n0 + z[j, 1] * n1 + z[j, 2] * n2
            for j in range(i + 1):
                for k in range(j + 1):
                    value = m * (Jv[j, 0] * Jv[k, 0] + Jv[j, 1] * Jv[k, 1] + Jv[j, 2] * Jv[k, 2]) \
                        + z[j, 0] * Jw[k, 0] + z[j, 1] * Jw[k, 1] + z[j, 2] * Jw[k, 2]
                    M[offset + j, offset + k] += value
                    if k != j:
                        M[offset + k, offset + j] += value
        # The paddle frame on the last moving body.
        row = 6 * arm
        for r in range(3):
            pt[r] = p[r] + R[r, 0] * tool_position[arm, 0] + R[r, 1] * tool_position[arm, 1] \
                + R[r, 2] * tool_position[arm, 2]
            X[arm, r, 3] = pt[r]
            for c in range(3):
                X[arm, r, c] = R[r, 0] * tool_rotation[arm, 0, c] + R[r, 1] * tool_rotation[arm, 1, c] \
                    + R[r, 2] * tool_rotation[arm, 2, c]
        for j in range(n):
            e0, e1, e2 = pt[0] - o[j, 0], pt[1] - o[j, 1], pt[2] - o[j, 2]
            J[row, offset + j], J[row + 1, offset + j], J[row + 2, offset + j] = z[j, 0], z[j, 1], z[j, 2]
            J[row + 3, offset + j], J[row + 4, offset + j], J[row + 5, offset + j] = _cross(
                z[j, 0], z[j, 1], z[j, 2], e0, e1, e2)
        d0, d1, d2 = pt[0] - o[n - 1, 0], pt[1] - o[n - 1, 1], pt[2] - o[n - 1, 2]
        ad0, ad1, ad2 = _cross(alpha[0], alpha[1], alpha[2], d0, d1, d2)
        wd0, wd1, wd2 = _cross(w[0], w[1], w[2], d0, d1, d2)
        ww0, ww1, ww2 = _cross(w[0], w[1], w[2], wd0, wd1, wd2)
        bias[row], bias[row + 1], bias[row + 2] = alpha[0], alpha[1], alpha[2]
        bias[row + 3], bias[row + 4], bias[row + 5] = ao[0] + ad0 + ww0, ao[1] + ad1 + ww1, ao[2] + ad2 + ww2


@kernel
def _scratch(n):  # pragma: no cover (compiled)
    """M, h, J, bias, X buffers for :func:`arms_terms` with n joints in all."""
    return np.empty((n, n)), np.empty(n), np.empty((12, n)), np.empty(12), np.empty((2, 3, 4))


@kernel
def joint_impedance_torque(model, x, x_d, a_d, kp, kd):  # pragma: no cover (compiled)
    """Eq. (18) for the arms: M(q) (a_d - kd (v - v_d) - kp (q - q_d)) + C(q, v) v - tau_g(q),
    with x = [q; v] and x_d = [q_d; v_d] (28 each), a_d, kp, kd (14). Returns tau (14)."""
    n = kp.shape[0]
    M, h, J, bias, X = _scratch(n)
    arms_terms(model, x[:n], x[n:], M, h, J, bias, X)
    vdot = np.empty(n)
    for i in range(n):
        vdot[i] = a_d[i] - kd[i] * (x[n + i] - x_d[n + i]) - kp[i] * (x[i] - x_d[i])
    tau = matvec(M, vdot)
    for i in range(n):
        tau[i] += h[i]
    return tau


@kernel
def paddle_kinematics(model, q, v, J, bias, R, p, quat):  # pragma: no cover (compiled)
    """What the IK reads of the paddle frames at (q, v): J (12 x 14) and Jdot v (12) as
    :func:`arms_terms` gives them, and each frame's rotation R (2, 3, 3), position p (2, 3) and
    quaternion quat (2, 4) (w >= 0)."""
    M, h, _, _, X = _scratch(q.shape[0])
    arms_terms(model, q, v, M, h, J, bias, X)
    for i in range(2):
        for r in range(3):
            p[i, r] = X[i, r, 3]
            for c in range(3):
                R[i, r, c] = X[i, r, c]
        quat[i, 0], quat[i, 1], quat[i, 2], quat[i, 3] = rotation_to_quaternion(R[i].ravel())


@kernel
def paddle_positions(model, q, out):  # pragma: no cover (compiled)
    """The two paddle frames' origins at q, [left (3), right (3)], into ``out`` (6)."""
    n = q.shape[0]
    M, h, J, bias, X = _scratch(n)
    arms_terms(model, q, np.zeros(n), M, h, J, bias, X)
    for i in range(2):
        for r in range(3):
            out[3 * i + r] = X[i, r, 3]
