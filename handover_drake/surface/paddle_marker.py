"""PaddleMarker: where a paddle's pad face and its motion-capture marker are, from the encoders."""

import numpy as np

from handover_drake.leaf_system import LeafSystem


class PaddleMarker(LeafSystem):
    """Forward kinematics of one paddle's pad frame: its origin (the pad face centre) and a
    marker ``offset`` behind it along the face normal (the paper's markers are not on the
    contact surface; motion capture sees the marker, and the measurement subtracts the offset).

    Input ports:
        ``arm_state`` (28): [q (14), v (14)] in the arms plant's order.
    Output ports:
        ``pad_position`` (3): the pad face centre in world [m].
        ``marker_position`` (3): the marker in world [m] (true: a sensor adds the noise).
    """

    def __init__(self, arms_plant, pad_frame, offset: float):
        super().__init__()
        if not offset >= 0:
            raise ValueError(f"PaddleMarker: offset must be >= 0, got {offset!r}")
        self._plant, self._frame = arms_plant, pad_frame
        self._context = arms_plant.CreateDefaultContext()
        self._marker_F = np.array([0.0, 0.0, -float(offset)])
        self._state = self.DeclareVectorInputPort("arm_state", 28)
        deps = {self._state.ticket()}
        self.DeclareVectorOutputPort("pad_position", 3, lambda c, o: o.SetFromVector(self._pose(c).translation()), deps)
        self.DeclareVectorOutputPort("marker_position", 3,
                                     lambda c, o: o.SetFromVector(self._pose(c).multiply(self._marker_F)), deps)

    def _pose(self, context):
        self._plant.SetPositions(self._context, self._state.Eval(context)[:14])
        return self._frame.CalcPoseInWorld(self._context)
