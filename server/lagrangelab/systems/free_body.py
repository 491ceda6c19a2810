"""The free rigid body of the lecture ("Example: Single-Object Dynamics").

A rigid body moved only by a force–torque pair (the body wrench f_b, τ_b about the centre of
mass, body components) and, optionally, by gravity along −z of the world. Pose: the COM
position p = (x, y, z) and the unit quaternion (qw, qx, qy, qz) of R_world_body; velocity:
the body twist ξ = (v_b, ω_b) (symbols ``vx_b … wz_b``, see
:mod:`lagrangelab.mechanics.free_body`, which derives the Newton–Euler equations).

>>> s = spec()
>>> s.kind, s.n, [p.name for p in s.parameters]
('free_body', 7, ['m', 'Ixx', 'Iyy', 'Izz', 'Ixy', 'Iyz', 'Ixz', 'g'])
>>> s.defaults()["g"]
0.0
"""

from __future__ import annotations

import sympy as sp

from ..mechanics.free_body.pose import body_velocity_latex
from ..mechanics.results import Derivation
from ..mechanics.spec import Coordinate, Input, Parameter, SystemSpec
from ._common import gravity, inertia, mass
from .look import (
    FORCE,
    JOINT,
    LINK_2,
    MOMENTUM,
    OMEGA,
    TORQUE,
    Arrow,
    FrameSpec,
    Look,
    Shape,
    aside,
    gravity_arrow,
    sym,
    vec3,
)

ORDER = 90
"""Place in the list of systems (the order of the course)."""


def _product_of_inertia(name: str, latex: str, axes: str) -> Parameter:
    return Parameter(
        name,
        latex,
        0.0,
        -0.5,
        0.5,
        "kg m^2",
        f"product of inertia {axes} (tensor entry, about the COM, body axes)",
    )


def spec() -> SystemSpec:
    return SystemSpec(
        id="free_body",
        title="Free rigid body",
        description="A rigid body in space, moved by a force f_b and a torque τ_b about its "
        "centre of mass (body components); pose p and unit quaternion, velocity (v_b, ω_b) "
        "in body axes. Gravity along −z of the world is off by default (g = 0), as in the "
        "lecture.",
        coordinates=(
            Coordinate("x", "p_x", "m", "centre of mass, world x"),
            Coordinate("y", "p_y", "m", "centre of mass, world y"),
            Coordinate("z", "p_z", "m", "centre of mass, world z (up)"),
            Coordinate("qw", "q_w", "-", "unit quaternion of R_world_body, scalar part"),
            Coordinate("qx", "q_x", "-", "unit quaternion, x"),
            Coordinate("qy", "q_y", "-", "unit quaternion, y"),
            Coordinate("qz", "q_z", "-", "unit quaternion, z"),
        ),
        parameters=(
            mass("m", "m", 2.0, "mass of the body"),
            inertia("Ixx", "I_{xx}", 0.1, "moment of inertia about the body x axis (COM)"),
            inertia("Iyy", "I_{yy}", 0.2, "moment of inertia about the body y axis (COM)"),
            inertia("Izz", "I_{zz}", 0.3, "moment of inertia about the body z axis (COM)"),
            _product_of_inertia("Ixy", "I_{xy}", "xy"),
            _product_of_inertia("Iyz", "I_{yz}", "yz"),
            _product_of_inertia("Ixz", "I_{xz}", "xz"),
            gravity(0.0),
        ),
        inputs=(
            Input("fx", "f_x", "N", "force on the body, body x", min=-5, max=5),
            Input("fy", "f_y", "N", "force on the body, body y", min=-5, max=5),
            Input("fz", "f_z", "N", "force on the body, body z", min=-5, max=5),
            Input("tx", r"\tau_x", "N m", "torque about the COM, body x", min=-1, max=1),
            Input("ty", r"\tau_y", "N m", "torque about the COM, body y", min=-1, max=1),
            Input("tz", r"\tau_z", "N m", "torque about the COM, body z", min=-1, max=1),
        ),
        gravity=sp.Symbol("g"),
        up=(0.0, 0.0, 1.0),
        kind="free_body",
        symbol_latex=body_velocity_latex(),
        source="Lecture L9, 'Example: Single-Object Dynamics'; Modern Robotics §8.2",
        notes=(
            "The transcript's spatial-frame slide prints ∂L/∂ω^s = I^b ω^s; in world velocities "
            "the angular momentum is I^s ω^s with I^s = R I^b Rᵀ (its τ^s line then uses I^s).",
            "The transcript first writes the Lagrange equation as d/dt ∂L/∂ξ̇ = F; ξ is already "
            "the velocity, so it is d/dt ∂L/∂ξ = F (as the next slide has it).",
            "In the body-frame τ line the middle term reads d/dt I^b ω^{b(t)}; the momentum "
            "has to be taken in the frozen frame b(t₀), d/dt (R_{b(t₀)b(t)} I^b ω^{b(t)}), "
            "which is what produces [ω^b] I^b ω^b (as in the f line).",
            "The spatial τ line ends with I^{s_0} d/dt ω^{s(t)}; it is I^{s(t₀)} ω̇^{s(t₀)}.",
        ),
    )


def look(der: Derivation) -> Look:
    """The body's pose is q itself: the COM position and the quaternion map ``R(𝐪)`` of
    its derivation (``body_form["rotation"]``). The box is the solid box of the same mass
    and inertia; ω_s = R ω_b and the angular momentum L_s = R I_b ω_b are drawn at the
    COM, the wrench (f_b, τ_b) turned into world axes."""
    spec = der.spec
    q, v = spec.q, tuple(der.q_dot)
    R = sp.Matrix(der.body_form["rotation"])
    Ib = sp.Matrix(der.body_form["body_inertia"])
    p = vec3(*q[:3])
    w_b = sp.Matrix(v[3:6])
    f_b = sp.Matrix(spec.u[:3])
    t_b = sp.Matrix(spec.u[3:6])
    inertia = tuple(sym(spec, n) for n in ("Ixx", "Iyy", "Izz", "Ixy", "Iyz", "Ixz"))
    return Look(
        frames=(FrameSpec("body", p, R),),
        shapes=(
            Shape("box", "body", "inertia_box", (sym(spec, "m"), *inertia), LINK_2, opacity=0.85),
            Shape("axes", "body", "axes", (0.3,), JOINT, role="frame"),
        ),
        arrows=(
            Arrow("omega", p, vec3(*(R * w_b)), OMEGA, 0.25, "omega"),
            Arrow("momentum", p, vec3(*(R * Ib * w_b)), MOMENTUM, 1.0, "momentum"),
            Arrow("input_force", p, vec3(*(R * f_b)), FORCE, 0.1, "force"),
            Arrow("input_torque", p, vec3(*(R * t_b)), TORQUE, 0.3, "torque"),
            gravity_arrow(spec, aside((0.0, 0.0, 0.0), 2.2, False)),
        ),
        trace=p,
        reach=2.2,
        center=(0.0, 0.0, 0.0),
    )
