"""Spong Example 6.4.3: the elbow arm with both motors at the base (absolute angles).

p1 = q1, p2 = q1 + q2. Because motor 2 drives link 2 through a belt, its torque is the
generalized force of p2, and D(p) loses the cos q2 terms of its diagonal.
"""

from __future__ import annotations

import sympy as sp

from ..mechanics.spec import Body, Coordinate, Input, SystemSpec
from ._common import rot_z
from .planar_elbow import arm_look, arm_parameters

ORDER = 60
"""Place in the list of systems (the order of the course)."""

look = arm_look
"""Drawn as the planar elbow: each link in its body frame (the frames follow p1, p2)."""


def spec() -> SystemSpec:
    p1, p2 = sp.symbols("p1 p2")
    m1, m2, l1, lc1, lc2, I1, I2, g = sp.symbols("m1 m2 l1 lc1 lc2 I1 I2 g")
    z = sp.Integer(0)
    com1 = (lc1 * sp.cos(p1), lc1 * sp.sin(p1), z)
    com2 = (l1 * sp.cos(p1) + lc2 * sp.cos(p2), l1 * sp.sin(p1) + lc2 * sp.sin(p2), z)
    return SystemSpec(
        id="planar_elbow_remote",
        title="Elbow manipulator with remotely driven link",
        description="The planar elbow arm with both motors at the base: p1 and p2 are the "
        "absolute angles of the links, driven by base torques τ1, τ2 (Spong Ex. 6.4.3).",
        coordinates=(
            Coordinate("p1", "p_1", "rad", "absolute angle of link 1"),
            Coordinate("p2", "p_2", "rad", "absolute angle of link 2"),
        ),
        parameters=arm_parameters(),
        inputs=(
            Input("tau1", r"\tau_1", "N m", "base motor 1 torque", min=-30, max=30),
            Input(
                "tau2",
                r"\tau_2",
                "N m",
                "base motor 2 torque (through the belt)",
                min=-10,
                max=10,
            ),
        ),
        bodies=(
            Body("link1", m1, com1, rot_z(p1), sp.diag(0, 0, I1)),
            Body("link2", m2, com2, rot_z(p2), sp.diag(0, 0, I2)),
        ),
        gravity=g,
        up=(0.0, 1.0, 0.0),
        source="Spong, Example 6.4.3",
        notes=(
            "Spong 6.4.25 prints v_c2 with l_c1 in its first column; the elbow moves with "
            "l1, so v_c2 = [−l1 sin p1, −lc2 sin p2; l1 cos p1, lc2 cos p2; 0, 0] ṗ — 6.4.28 "
            "(m2 l1 lc2 cos(p2 − p1)) is consistent with l1.",
            "6.4.27 prints K = ṗᵀ D(p) ṗ; it is ½ ṗᵀ D(p) ṗ.",
        ),
    )
