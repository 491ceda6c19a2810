"""Spong Example 6.4.2: the planar elbow manipulator (two revolute joints).

q1 from +x, q2 relative to link 1, CCW; gravity −y; lc_i from joint i to the COM of link i;
I_i about the COM, axis out of the page. The lecture's two parametrizations of ``Y θ = τ``
are declared here as the *correct* ones; the transcript's misprints are listed in ``notes``.
"""

from __future__ import annotations

import sympy as sp

from ..mechanics.results import Derivation
from ..mechanics.spec import Body, Coordinate, Input, RegressorForm, SystemSpec
from ._common import gravity, inertia, length, mass, rot_z
from .look import (
    COM,
    FORCE_SCALE,
    JOINT,
    LINK,
    LINK_2,
    MASS,
    RAIL,
    TORQUE,
    ZERO3,
    Arrow,
    Drag,
    Look,
    Shape,
    aside,
    body,
    body_frame,
    gravity_arrow,
    sym,
    vec3,
)

ORDER = 50
"""Place in the list of systems (the order of the course)."""


def arm_parameters():
    return (
        mass("m1", "m_1", 1.0, "mass of link 1"),
        mass("m2", "m_2", 0.8, "mass of link 2"),
        length("l1", r"\ell_1", 1.0, "length of link 1"),
        length("l2", r"\ell_2", 0.8, "length of link 2"),
        length("lc1", r"\ell_{c1}", 0.5, "joint 1 to the centre of mass of link 1"),
        length("lc2", r"\ell_{c2}", 0.4, "joint 2 to the centre of mass of link 2"),
        inertia("I1", "I_1", 0.083, "inertia of link 1 about its centre of mass"),
        inertia("I2", "I_2", 0.043, "inertia of link 2 about its centre of mass"),
        gravity(),
    )


def spec() -> SystemSpec:
    q1, q2 = sp.symbols("q1 q2")
    m1, m2, l1, lc1, lc2, I1, I2, g = sp.symbols("m1 m2 l1 lc1 lc2 I1 I2 g")
    z = sp.Integer(0)
    com1 = (lc1 * sp.cos(q1), lc1 * sp.sin(q1), z)
    com2 = (l1 * sp.cos(q1) + lc2 * sp.cos(q1 + q2), l1 * sp.sin(q1) + lc2 * sp.sin(q1 + q2), z)
    return SystemSpec(
        id="planar_elbow",
        title="Planar elbow manipulator",
        description="Two revolute links in a vertical plane: q1 from the horizontal, q2 "
        "relative to link 1; joint torques τ1, τ2 (Spong Ex. 6.4.2).",
        coordinates=(
            Coordinate("q1", "q_1", "rad", "shoulder angle from +x"),
            Coordinate("q2", "q_2", "rad", "elbow angle relative to link 1"),
        ),
        parameters=arm_parameters(),
        inputs=(
            Input("tau1", r"\tau_1", "N m", "shoulder torque", min=-30, max=30),
            Input("tau2", r"\tau_2", "N m", "elbow torque", min=-10, max=10),
        ),
        bodies=(
            Body("link1", m1, com1, rot_z(q1), sp.diag(0, 0, I1)),
            Body("link2", m2, com2, rot_z(q1 + q2), sp.diag(0, 0, I2)),
        ),
        gravity=g,
        up=(0.0, 1.0, 0.0),
        regressor_forms=(
            RegressorForm(
                "lecture9",
                "the lecture's nine parameters θ1 … θ9",
                (
                    m1 * lc1**2,
                    m2 * l1**2,
                    m2 * lc2**2,
                    m2 * l1 * lc2,
                    I1,
                    I2,
                    m1 * lc1 * g,
                    m2 * l1 * g,
                    m2 * lc2 * g,
                ),
                "Lecture L9, 'Defining parameters θ1, …, θ9'",
            ),
            RegressorForm(
                "lecture6",
                "the lecture's six parameters (g kept in Y)",
                (
                    m1 * lc1**2 + m2 * l1**2 + I1,
                    m2 * lc2**2 + I2,
                    m2 * l1 * lc2,
                    m1 * lc1,
                    m2 * l1,
                    m2 * lc2,
                ),
                "Lecture L9, 'θ ∈ R^6 … on Spong paper'",
                known=("g",),
            ),
        ),
        source="Spong, Example 6.4.2; Lecture L9 (regressor)",
        notes=(
            "Spong 6.4.20 prints V2 = m2 g (l1 sin q1 + l2 sin(q1 + q2)); the height of the "
            "COM of link 2 uses lc2, not l2 (6.4.21–6.4.22 then use lc2, printed 'l2 c2').",
            "The transcript's 6-parameter form prints θ2 = m1 lc2² + m2 l1² + I1 and "
            "θ4 = m1 lc1; the equations need θ2 = m2 lc2² + I2 (the coefficient of q̈1 + q̈2), "
            "and θ4 = m1 lc1, θ5 = m2 l1 multiply the same column g cos q1.",
            "The transcript's y13 reads cos(q2)(2 q̇1 + q̇2); it is cos(q2)(2 q̈1 + q̈2).",
        ),
    )


def arm_look(der: Derivation) -> Look:
    """planar_elbow and planar_elbow_remote: links drawn in their body frames.

    Body i's frame is at its COM with x along the link (``R = Rz(angle)``), so joint i is
    at (−lc_i, 0, 0) and the far end at (l_i − lc_i, 0, 0) in it. The cross-section
    grows with m/l (constant density).
    """
    spec = der.spec
    m1, m2, l1, l2 = (sym(spec, n) for n in ("m1", "m2", "l1", "l2"))
    lc1, lc2 = sym(spec, "lc1"), sym(spec, "lc2")
    w1, w2 = 0.06 * sp.sqrt(m1 / l1), 0.06 * sp.sqrt(m2 / l2)
    b1, b2 = body(spec, "link1"), body(spec, "link2")
    R1, R2 = sp.Matrix(b1.rotation), sp.Matrix(b2.rotation)
    p1, p2 = sp.Matrix(b1.position), sp.Matrix(b2.position)
    elbow = p1 + R1 * sp.Matrix([l1 - lc1, 0, 0])  # far end of link 1, from its own pose
    tip = p2 + R2 * sp.Matrix([l2 - lc2, 0, 0])
    tau1, tau2 = spec.u
    reach = 1.3 * (spec.parameter("l1").default + spec.parameter("l2").default)
    return Look(
        frames=(body_frame(spec, "link1"), body_frame(spec, "link2")),
        shapes=(
            Shape("base", "", "box", (0.2, 0.08, 0.1), RAIL, vec3(0, -0.06, 0), role="base"),
            Shape(
                "joint1", "link1", "cylinder", (0.045, 0.12), JOINT, vec3(-lc1, 0, 0), role="joint"
            ),
            Shape("bar", "link1", "box", (l1, w1, w1), LINK, vec3(l1 / 2 - lc1, 0, 0)),
            Shape("com", "link1", "sphere", (0.7 * w1,), COM, role="com"),
            Shape(
                "joint2", "link2", "cylinder", (0.04, 0.11), JOINT, vec3(-lc2, 0, 0), role="joint"
            ),
            Shape("bar", "link2", "box", (l2, w2, w2), LINK_2, vec3(l2 / 2 - lc2, 0, 0)),
            Shape("com", "link2", "sphere", (0.7 * w2,), COM, role="com"),
            Shape("tip", "link2", "sphere", (0.035,), MASS, vec3(l2 - lc2, 0, 0), role="tool"),
        ),
        arrows=(
            Arrow("input_" + tau1.name, ZERO3, vec3(0, 0, tau1), TORQUE, FORCE_SCALE, "torque"),
            Arrow(
                "input_" + tau2.name, vec3(*elbow), vec3(0, 0, tau2), TORQUE, FORCE_SCALE, "torque"
            ),
            gravity_arrow(spec, aside((0.3, 0.0, 0.0), reach, True)),
        ),
        trace=vec3(*tip),
        drags=(
            Drag("link2/tip", vec3(*tip), (0, 1)),
            Drag("link2/joint2", vec3(*elbow), (0,)),
        ),
        reach=reach,
        center=(0.3, 0.0, 0.0),
        planar=True,
    )


look = arm_look
