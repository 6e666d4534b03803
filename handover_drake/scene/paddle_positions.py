"""PaddlePositions: where the paddle contact points are, from the joint encoders."""

import numpy as np
from pydrake.systems.framework import LeafSystem


class PaddlePositions(LeafSystem):
    """Forward kinematics of the two ``paddle_contact`` frames: the robot's grasp points x.

    Input ports:
        ``arm_state`` (28): [q (14), v (14)], left joints 1..7 then right.
    Output ports:
        ``paddle_positions`` (6): left then right contact point in world [m].

    Parameters:
        arms_plant: the arms-only plant (``controller_plant.make_arms_plant``).
        paddle_frames: its (left, right) ``paddle_contact`` frames.
    """

    def __init__(self, arms_plant, paddle_frames):
        super().__init__()
        self._plant = arms_plant
        self._context = arms_plant.CreateDefaultContext()
        self._frames = tuple(paddle_frames)
        n = arms_plant.num_positions()
        self._state = self.DeclareVectorInputPort("arm_state", 2 * n)
        self._n = n
        self.DeclareVectorOutputPort("paddle_positions", 6, self._calc)

    def _calc(self, context, output):
        self._plant.SetPositions(self._context, self._state.Eval(context)[: self._n])
        output.SetFromVector(
            np.concatenate([frame.CalcPoseInWorld(self._context).translation() for frame in self._frames])
        )
