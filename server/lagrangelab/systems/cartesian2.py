"""Spong Example 6.4.1: the two-link Cartesian manipulator (two prismatic joints)."""

from __future__ import annotations

import sympy as sp

from ..mechanics.results import Derivation
from ..mechanics.spec import Body, Coordinate, Input, SystemSpec
from ._common import gravity, mass
from .look import (
    CART,
    LINK,
    MASS,
    RAIL,
    X_AXIS,
    Z_AXIS,
    Drag,
    Look,
    Shape,
    aside,
    body,
    body_frame,
    gravity_arrow,
    input_force,
    sym,
    vec3,
)

ORDER = 40
"""Place in the list of systems (the order of the course)."""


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


def look(der: Derivation) -> Look:
    """A carriage on a column (q1) carrying a horizontal beam (q2) with a tool at its end."""
    spec = der.spec
    m1, m2 = sym(spec, "m1"), sym(spec, "m2")
    b1, b2 = body(spec, "link1"), body(spec, "link2")
    arm = 1.2  # drawn length of the horizontal link (it does not enter the dynamics)
    s1, s2 = sp.cbrt(m1), sp.cbrt(m2)
    return Look(
        frames=(body_frame(spec, "link1"), body_frame(spec, "link2")),
        shapes=(
            Shape("column", "", "box", (0.06, 0.06, 3.0), RAIL, vec3(0, 0, 1.0), role="rail"),
            Shape("carriage", "link1", "box", (0.16 * s1, 0.16 * s1, 0.2 * s1), CART, role="link"),
            Shape(
                "beam",
                "link2",
                "box",
                (arm, 0.05 * s2, 0.05 * s2),
                LINK,
                vec3(-arm / 2, 0, 0),
                role="link",
            ),
            Shape("tool", "link2", "sphere", (0.05,), MASS, role="tool"),
        ),
        arrows=(
            input_force(spec, b1.position, Z_AXIS, 0),
            input_force(spec, b2.position, X_AXIS, 1),
            gravity_arrow(spec, aside((0.3, 0.0, 1.0), 2.5, False)),
        ),
        trace=vec3(*b2.position),
        drags=(
            Drag("link2/tool", vec3(*b2.position), (0, 1)),
            Drag("link1/carriage", vec3(*b1.position), (0,)),
        ),
        reach=2.5,
        center=(0.3, 0.0, 1.0),
    )
