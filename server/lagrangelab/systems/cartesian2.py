"""Spong Example 6.4.1: the two-link Cartesian manipulator (two prismatic joints)."""

from __future__ import annotations

import sympy as sp

from ..mechanics.spec import Body, Coordinate, Input, SystemSpec
from ._common import gravity, mass


def spec() -> SystemSpec:
    q1, q2 = sp.symbols("q1 q2")
    m1, m2, g = sp.symbols("m1 m2 g")
    return SystemSpec(
        id="cartesian2",
        title="Two-link Cartesian manipulator",
        description="Link 1 slides vertically (q1, up); link 2 slides horizontally (q2, +x) "
        "on link 1. Joint forces f1, f2 are the generalized forces (Spong Ex. 6.4.1).",
        coordinates=(
            Coordinate("q1", "q_1", "m", "vertical joint, up"),
            Coordinate("q2", "q_2", "m", "horizontal joint, +x"),
        ),
        parameters=(
            mass("m1", "m_1", 1.0, "mass of link 1"),
            mass("m2", "m_2", 0.5, "mass of link 2"),
            gravity(),
        ),
        inputs=(
            Input("f1", "f_1", "N", "force of joint 1", min=-40, max=40),
            Input("f2", "f_2", "N", "force of joint 2", min=-10, max=10),
        ),
        bodies=(
            Body("link1", m1, (sp.Integer(0), sp.Integer(0), q1)),
            Body("link2", m2, (q2, sp.Integer(0), q1)),
        ),
        gravity=g,
        up=(0.0, 0.0, 1.0),
        source="Spong, Example 6.4.1",
    )
