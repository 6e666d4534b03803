"""Public KUKA LBR iiwa 14 numbers (docs/design.md, 'Public iiwa numbers'), the single source in code.

``models/iiwa_style_arm.sdf`` is written from these numbers and ``tests/test_plant.py`` checks the
parsed SDF against them, so a typo in either place is caught.  Every joint axis is +z of its child
link frame and every product of inertia is zero.

This module deliberately imports nothing from Drake so it can be used by pure-numpy code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = [
    "LinkFacts",
    "JointFacts",
    "LINKS",
    "JOINTS",
    "NUM_ARM_JOINTS",
    "link_name",
    "joint_name",
    "total_link_mass",
    "position_limits",
    "velocity_limits",
    "effort_limits",
]


@dataclass(frozen=True)
class LinkFacts:
    """Mass properties of one iiwa 14 link, expressed in that link's frame."""

    mass: float
    """Link mass [kg]."""
    com: tuple[float, float, float]
    """Centre of mass position in the link frame [m]."""
    inertia_diag: tuple[float, float, float]
    """(Ixx, Iyy, Izz) about the centre of mass, in the link frame [kg m^2]."""


@dataclass(frozen=True)
class JointFacts:
    """One revolute joint: where its child link frame sits in the parent link frame, and limits."""

    xyz: tuple[float, float, float]
    """Translation of the child link frame in the parent link frame [m]."""
    rpy: tuple[float, float, float]
    """Roll-pitch-yaw (extrinsic x-y-z) of the child link frame in the parent frame [rad]."""
    position_limit: float
    """Symmetric position limit: q in [-position_limit, +position_limit] [rad]."""
    effort_limit: float
    """Symmetric torque limit [N m]."""
    velocity_limit: float
    """Symmetric speed limit [rad/s]."""


_PI = math.pi

# Links 0 (base) .. 7: docs/design.md, 'Public iiwa numbers'.
LINKS: tuple[LinkFacts, ...] = (
    LinkFacts(5.0, (-0.1, 0.0, 0.07), (0.05, 0.06, 0.03)),
    LinkFacts(5.76, (0.0, -0.03, 0.12), (0.033, 0.0333, 0.0123)),
    LinkFacts(6.35, (0.0003, 0.059, 0.042), (0.0305, 0.0304, 0.011)),
    LinkFacts(3.5, (0.0, 0.03, 0.13), (0.025, 0.0238, 0.0076)),
    LinkFacts(3.5, (0.0, 0.067, 0.034), (0.017, 0.0164, 0.006)),
    LinkFacts(3.5, (0.0001, 0.021, 0.076), (0.01, 0.0087, 0.00449)),
    LinkFacts(1.8, (0.0, 0.0006, 0.0004), (0.0049, 0.0047, 0.0036)),
    LinkFacts(1.2, (0.0, 0.0, 0.02), (0.001, 0.001, 0.001)),
)

# Joints 1 .. 7 (joint i connects link i-1 to link i): docs/design.md, 'Public iiwa numbers'.
JOINTS: tuple[JointFacts, ...] = (
    JointFacts((0.0, 0.0, 0.1575), (0.0, 0.0, 0.0), 2.96706, 320.0, 1.48353),
    JointFacts((0.0, 0.0, 0.2025), (_PI / 2, 0.0, _PI), 2.09440, 320.0, 1.48353),
    JointFacts((0.0, 0.2045, 0.0), (_PI / 2, 0.0, _PI), 2.96706, 176.0, 1.74533),
    JointFacts((0.0, 0.0, 0.2155), (_PI / 2, 0.0, 0.0), 2.09440, 176.0, 1.30900),
    JointFacts((0.0, 0.1845, 0.0), (-_PI / 2, _PI, 0.0), 2.96706, 110.0, 2.26893),
    JointFacts((0.0, 0.0, 0.2155), (_PI / 2, 0.0, 0.0), 2.09440, 40.0, 2.35619),
    JointFacts((0.0, 0.081, 0.0), (-_PI / 2, _PI, 0.0), 3.05433, 40.0, 2.35619),
)

NUM_ARM_JOINTS = len(JOINTS)
"""Seven revolute joints per arm."""


def link_name(i: int) -> str:
    """SDF name of link ``i`` (0 = base, 7 = flange link)."""
    return f"iiwa_link_{i}"


def joint_name(i: int) -> str:
    """SDF name of joint ``i`` (1-based, joint i moves link i)."""
    return f"iiwa_joint_{i}"


def total_link_mass() -> float:
    """Sum of the masses of links 0..7 [kg] (the paddle end-effector is not included)."""
    return sum(link.mass for link in LINKS)


def position_limits() -> tuple[list[float], list[float]]:
    """(lower, upper) joint position limits for joints 1..7 [rad]."""
    return [-j.position_limit for j in JOINTS], [j.position_limit for j in JOINTS]


def velocity_limits() -> list[float]:
    """Symmetric joint velocity limits for joints 1..7 [rad/s]."""
    return [j.velocity_limit for j in JOINTS]


def effort_limits() -> list[float]:
    """Symmetric joint torque limits for joints 1..7 [N m]."""
    return [j.effort_limit for j in JOINTS]
