"""PaddlePositions: where the paddle contact points are, from the joint encoders."""

import numpy as np

from handover_drake.scene.arms_dynamics_kernel import arms_dynamics_model, paddle_positions
from handover_drake.leaf_system import LeafSystem


class PaddlePositions(LeafSystem):
    """Forward kinematics of the two ``paddle_contact`` frames: the robot's grasp points x.

    Input ports:
        ``arm_state`` (28): [q (14), v (14)], left joints 1..7 then right.
    Output ports:
        ``paddle_positions`` (6): left then right contact point in world [m]; depends on
            ``arm_state`` only.

    Parameters:
        arms_plant: the arms-only plant (``controller_plant.make_arms_plant``).
        paddle_frames: its (left, right) ``paddle_contact`` frames.

    The kinematics are the compiled ones of :mod:`~handover_drake.scene.arms_dynamics_kernel`
    (equal to the plant's frame poses to rounding), not three plant queries.
    """

    def __init__(self, arms_plant, paddle_frames):
        super().__init__()
        self._frames = tuple(paddle_frames)
        n = arms_plant.num_positions()
        self._model = arms_dynamics_model(arms_plant, self._frames).packed()
        self._positions = np.empty(6)
        self._state = self.DeclareVectorInputPort("arm_state", 2 * n)
        self._n = n
        self.DeclareVectorOutputPort("paddle_positions", 6, self._calc, {self._state.ticket()})

    def _calc(self, context, output):
        paddle_positions(self._model, self._state.Eval(context)[: self._n], self._positions)
        output.SetFromVector(self._positions)
