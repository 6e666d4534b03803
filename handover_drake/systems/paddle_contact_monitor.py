"""PaddleContactMonitor: the true contact state from Drake's contact results (ground truth)."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import LeafSystem


class PaddleContactMonitor(LeafSystem):
    """Which paddles touch the box, how hard, and whether the box touches anything else.

    This is what the estimator is judged against: it reads the plant's contact results, which no
    controller here may use (they stand in for the force sensors the robots do not have).

    Input ports:
        ``contact_results`` (abstract ContactResults): the plant's contact results output.
    Output ports:
        ``paddle_in_contact`` (2): 1 where the left / right paddle touches the box.
        ``paddle_normal_force`` (2): magnitude of the normal force of each paddle on the box [N]
            (sum over its contact points).
        ``box_on_support`` (1): 1 when the box touches something that is not a paddle (the
            table, an arm link).

    Parameters:
        box_body_index: the box's BodyIndex.
        paddle_body_indices: (left, right) paddle BodyIndex values.
    """

    def __init__(self, box_body_index, paddle_body_indices):
        super().__init__()
        self._box = box_body_index
        self._paddles = tuple(paddle_body_indices)
        self._results = self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        self.DeclareVectorOutputPort("paddle_in_contact", 2, lambda c, o: o.SetFromVector(self._evaluate(c)[0]))
        self.DeclareVectorOutputPort("paddle_normal_force", 2, lambda c, o: o.SetFromVector(self._evaluate(c)[1]))
        self.DeclareVectorOutputPort("box_on_support", 1, lambda c, o: o.SetAtIndex(0, self._evaluate(c)[2]))

    def _evaluate(self, context):
        results = self._results.Eval(context)
        touching = np.zeros(2)
        force = np.zeros(2)
        support = 0.0
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            a, b = info.bodyA_index(), info.bodyB_index()
            if self._box not in (a, b):
                continue
            other = b if a == self._box else a
            if other in self._paddles:
                k = self._paddles.index(other)
                touching[k] = 1.0
                normal = info.point_pair().nhat_BA_W
                force[k] += abs(float(np.dot(info.contact_force(), normal)))
            else:
                support = 1.0
        return touching, force, support
