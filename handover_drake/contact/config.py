"""The contact branch's settings (the scenario's ``contact:`` entry), with their defaults and checks.

:class:`ContactControllerConfig` is what
:class:`~handover_drake.contact.projected_inverse_dynamics_controller.ProjectedInverseDynamicsController`
is built from; its :meth:`~ContactControllerConfig.validate` is the one place the ranges of its
fields are checked (the controller calls it).
"""

# No ``from __future__ import annotations``: yaml_load_typed reads the dataclass field types at
# run time and cannot resolve string annotations.
from dataclasses import dataclass, field
from typing import ClassVar

from handover_drake import scenario_file as sf
from handover_drake.errors import InputError

__all__ = ["ContactControllerConfig", "BOX_INERTIA_DIAG", "SOLVERS", "COSTS"]

BOX_INERTIA_DIAG = [0.0407760, 0.0276510, 0.0423854]
"""Principal inertia of models/box.sdf about its centre, box axes [kg m^2]."""

SOLVERS = ("dedicated", "clarabel", "osqp")
"""How eq. (27)'s program may be solved (see :attr:`ContactControllerConfig.solver`)."""
COSTS = ("internal_wrench", "squeeze_torque", "constrained_torque")
"""What eq. (27)'s program may minimise (see :attr:`ContactControllerConfig.cost`)."""


@dataclass
class ContactControllerConfig:
    """Parameters of
    :class:`~handover_drake.contact.projected_inverse_dynamics_controller.ProjectedInverseDynamicsController`
    (plain types: YAML-loadable)."""

    translational_stiffness: float = 800.0
    """K_d, box position [N/m] (eq. 26); a 20 N push moves the held box about 2.5 cm."""
    rotational_stiffness: float = 60.0
    """K_d, box orientation [N m/rad]."""
    translational_damping: float = 150.0
    """D_d, box linear velocity [N s/m]; near critical for the ~7-10 kg apparent mass."""
    rotational_damping: float = 8.0
    """D_d, box angular velocity [N m s/rad]."""
    null_space_damping: float = 2.0
    """Joint damping [N m s/rad] acting only in the null space of the box task (elbows)."""
    mu: float = 0.6
    """Paddle-box friction coefficient assumed by the controller; 0.6 is the pair's dynamic
    coefficient, the one Drake's SAP solver uses (the static 0.8 would promise too much)."""
    friction_safety_factor: float = 1.25
    """The cone used is mu / friction_safety_factor (>= 1): the planned squeeze is this many
    times the friction minimum for the predicted load."""
    disturbance_reserve: float = 10.0
    """Tangential force [N] the two contacts together keep in reserve for an unmeasured push:
    each cone becomes |f_xy| <= (mu / safety) f_z - reserve / 2.  A push reaches the contacts at
    once but shows in the motion (hence in the estimate below) only tens of ms later."""
    min_normal_force: float = 5.0
    """Smallest planned normal force per paddle [N], whatever the load (keeps the contact)."""
    max_normal_force: float = 150.0
    """Largest planned normal force per paddle [N] (do not crush); if the program is infeasible
    within it, the last feasible internal wrench is kept."""
    torsional_coefficient: float = 0.02
    """gamma [m]: |m_z| <= gamma f_z.  The five pad spheres (4 at 92 mm from the centre) give
    about mu * 0.07 m of torsional friction; 0.02 m leaves a margin."""
    cop_half_sizes: list[float] = field(default_factory=lambda: [0.065, 0.065])
    """(d_x, d_y) [m]: the centre of pressure stays inside +-d_x, +-d_y of the paddle_contact
    origin.  The paddle plate is 0.15 x 0.15 m but it touches only through its pad spheres at
    +-0.065 m, so the support polygon is 0.13 x 0.13 m."""
    solver: str = "dedicated"
    """How eq. (27)'s program is solved.  "dedicated": its own active-set/Newton solver
    (``contact/internal_wrench_solver.py``; the same second-order-cone program as "clarabel",
    ~10x faster); "clarabel": Drake's ClarabelSolver on the SOCP; "osqp": an inscribed friction
    pyramid (a QP) for OSQP."""
    solver_steps_per_tick: int = 8
    """The dedicated solver's work bound per 1 kHz tick: Newton and interior-point steps
    (~0.1 ms each) beyond the compiled fast path.  When a tick's program does not certify within
    them, the tick keeps the last certified internal wrench and the search goes on in the next
    ticks (``DedicatedContactSolver``).  0: unbounded (the whole search in one tick, 2-10 ms)."""
    search_between_ticks: bool = True
    """Run the bounded search's steps in the controller's periodic update, after the tick's
    command, instead of in the next ticks' torque computation (which then only tries the fast
    path and Newton on the remembered active sets): on real arms the search is off the path
    from a status to its command (docs/design.md, 'u1: contact').  False: in the ticks."""
    pyramid_facets: int = 8
    """Facets of the inscribed friction pyramid used with "osqp" (>= 3)."""
    cost: str = "internal_wrench"
    """"internal_wrench": minimise |xi_f|^2 + |xi_m / l|^2, the internal force and moment (l =
    the larger CoP half-size), so the squeeze is the least the cones allow and the centre of
    pressure stays central.  "squeeze_torque": minimise |J^T N xi|^2, the joint torque spent on
    the internal wrench.  "constrained_torque": the paper's literal u^T (I - P) u.  See the
    module docstring."""
    estimate_external_wrench: bool = True
    """Treat the impedance's restoring wrench as balancing an unmodelled push on the box when
    predicting the contact wrenches (no force sensor; see the module docstring)."""
    box_mass: float = 2.5
    """Mass of the box model [kg] (models/box.sdf)."""
    box_inertia: list[float] = field(default_factory=lambda: list(BOX_INERTIA_DIAG))
    """Principal moments of inertia of the box about its centre, box axes [kg m^2]."""

    LIMITS: ClassVar[dict] = {
        **{name: sf.at_least(0) for name in (
            "translational_stiffness", "rotational_stiffness", "translational_damping", "rotational_damping",
            "null_space_damping", "disturbance_reserve", "min_normal_force", "torsional_coefficient")},
        "mu": sf.above(0), "friction_safety_factor": sf.at_least(1), "max_normal_force": sf.above(0),
        "cop_half_sizes": sf.vector(2, sf.at_least(0)), "solver": sf.one_of(*SOLVERS),
        "pyramid_facets": sf.integer_at_least(3), "solver_steps_per_tick": sf.integer_at_least(0), "cost": sf.one_of(*COSTS), "box_mass": sf.above(0),
        "box_inertia": sf.vector(3, sf.above(0)),
    }
    """What each field accepts (checked by :meth:`validate`)."""

    def validate(self, path: str = "contact") -> None:
        """Raise :class:`~handover_drake.errors.InputError` at the first bad field, named by
        ``path``: ``contact.mu must be > 0, got 0.0``."""
        sf.check_limits(self, self.LIMITS, prefix=f"{path}.")
        if not self.max_normal_force > self.min_normal_force:
            raise InputError(f"{path}.max_normal_force must exceed {path}.min_normal_force "
                             f"({self.min_normal_force!r}), got {self.max_normal_force!r}")
