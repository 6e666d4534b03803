"""The arms' joint angles that grasp the box: both paddles on its grasp frames, by inverse
kinematics (:func:`grasp_configuration`), and the hand-over zone's held box
(:func:`held_box_at_the_zone`), where the contact benches and the kernels' warm-up tick.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve

from handover_drake.contact.min_jerk_pose_trajectory import pose_to_vector
from handover_drake.scene.plant import PoseConfig, SceneConfig, arm_position_indices, make_scene_diagram

__all__ = ["grasp_configuration", "held_box_at_the_zone"]


def grasp_configuration(
    scene_config: SceneConfig | None = None,
    penetration: float = 0.0,
    tolerance: float = 1e-6,
    angle_tolerance: float | None = None,
) -> np.ndarray:
    """Arm joint angles (14, left then right) with both paddle contact frames on the grasp
    frames of the box at ``scene_config.box_pose`` (z axes aligned), each moved ``penetration``
    [m] along its z axis into the box; closest to the scene's q0, within joint limits.
    ``tolerance``: each position coordinate's [m]; ``angle_tolerance``: between the z axes [rad]
    (None: 10 x ``tolerance``)."""
    angle_tolerance = 10 * tolerance if angle_tolerance is None else angle_tolerance
    diagram, scene = make_scene_diagram(scene_config)
    plant = scene.plant
    plant_context = plant.GetMyContextFromRoot(diagram.CreateDefaultContext())
    ik = InverseKinematics(plant, plant_context, with_joint_limits=True)
    q = ik.q()
    for paddle, grasp_frame in [
        (scene.left_paddle_contact, scene.grasp_left),
        (scene.right_paddle_contact, scene.grasp_right),
    ]:
        target = np.array([0.0, 0.0, penetration])
        ik.AddPositionConstraint(
            paddle, [0, 0, 0], grasp_frame, target - tolerance, target + tolerance
        )
        ik.AddAngleBetweenVectorsConstraint(
            grasp_frame, [0, 0, 1], paddle, [0, 0, 1], 0.0, angle_tolerance
        )
    iq = arm_position_indices(plant, scene.arm_instances)
    q_start = plant.GetPositions(plant_context)
    box_q = np.setdiff1d(np.arange(plant.num_positions()), iq)
    prog = ik.get_mutable_prog()
    prog.AddBoundingBoxConstraint(q_start[box_q], q_start[box_q], q[box_q])
    prog.AddQuadraticErrorCost(np.eye(len(iq)), scene.q0, q[iq])
    result = Solve(prog, q_start)
    if not result.is_success():
        raise RuntimeError(f"grasp IK failed: {result.get_solution_result()}")
    return result.GetSolution(q)[iq]


def held_box_at_the_zone():
    """(scene_config, q, box): the box at the hand-over zone, the arms' grasp of it (1.5 mm
    into the faces) and the box pose as a 7-vector: the state the controller benches and the
    kernels' compile tick at."""
    scene_config = SceneConfig()
    scene_config.box_pose = PoseConfig(xyz=list(scene_config.handover_zone_centre))
    q = grasp_configuration(scene_config, 0.0015)
    return scene_config, q, pose_to_vector(scene_config.box_pose.to_rigid_transform())
