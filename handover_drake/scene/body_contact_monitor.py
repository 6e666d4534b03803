"""BodyContactMonitor: whether one body touches another, and how hard (Drake's contact results)."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults

from handover_drake.leaf_system import LeafSystem


class BodyContactMonitor(LeafSystem):
    """The true contact between a body and a set of others: what a criterion is judged against
    (no controller may read it: it stands in for the force sensor the robot does not have).

    Input ports:
        ``contact_results`` (abstract ContactResults): the plant's contact results.
    Output ports:
        ``contact`` (2): [1 if the body touches any of the others, the magnitude of the normal
            force between them, summed over the contact points [N]], computed from the contact
            results when read.

    Parameters:
        body_index: the body's BodyIndex (a paddle).
        other_body_indices: the BodyIndex values it may touch (the table's).
    """

    def __init__(self, body_index, other_body_indices):
        super().__init__()
        self._body = int(body_index)
        self._others = {int(i) for i in other_body_indices}
        if not self._others:
            raise ValueError("BodyContactMonitor: give at least one other body")
        self._results = self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        self.DeclareVectorOutputPort("contact", 2, self._calc, {self._results.ticket()})

    def _calc(self, context, output):
        results = self._results.Eval(context)
        touching, force = 0.0, 0.0
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            a, b = int(info.bodyA_index()), int(info.bodyB_index())
            if (a == self._body and b in self._others) or (b == self._body and a in self._others):
                touching = 1.0
                force += abs(float(np.dot(info.contact_force(), info.point_pair().nhat_BA_W)))
        output.SetFromVector([touching, force])
