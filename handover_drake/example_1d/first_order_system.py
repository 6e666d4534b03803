"""FirstOrderSystem: x' = a x + b u + c, the plant and agent of the paper's 1-D example."""

from pydrake.systems.framework import BasicVector

from handover_drake.leaf_system import LeafSystem


class FirstOrderSystem(LeafSystem):
    """Scalar continuous system x' = a x + b u + c with a default initial state x0.

    Paper eqs. (10)-(11): the plant is (a, b, c, x0) = (1, 1, 0, 0.1) and the agent
    (0, 0, 0.1, 0).  With b = 0 there is no input port.

    Input ports:
        ``u`` (1): only when b != 0.
    Output ports:
        ``x`` (1): the state.
    """

    def __init__(self, a: float, b: float, c: float, x0: float):
        super().__init__()
        self._a, self._b, self._c = float(a), float(b), float(c)
        self._u = self.DeclareVectorInputPort("u", 1) if b != 0 else None
        state = self.DeclareContinuousState(BasicVector([float(x0)]))
        self.DeclareStateOutputPort("x", state)

    def DoCalcTimeDerivatives(self, context, derivatives):
        x = context.get_continuous_state_vector().GetAtIndex(0)
        xdot = self._a * x + self._c
        if self._u is not None:
            xdot += self._b * self._u.Eval(context)[0]
        derivatives.get_mutable_vector().SetAtIndex(0, xdot)
