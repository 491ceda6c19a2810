"""Murray–Li–Sastry Example 4.3: the three-link elbow manipulator (Lecture L9, "Robot Arm").

Base frame z up, gravity −z. At θ = 0 the arm stands on the base and reaches along +y:
joint 1 turns about +z through the origin; joints 2 and 3 turn about −x through
(0, 0, l0) and (0, l1, l0), so θ2, θ3 > 0 lower the arm. The centres of mass are at
(0, 0, r0), (0, r1, l0) and (0, l1 + r2, l0) at θ = 0, where each link's principal axes are
parallel to the base axes (inertias I_xi, I_yi, I_zi).

The arm is described as a product of exponentials (MLS 3.2): twists ξ_i = (−ω_i × q_i, ω_i)
with the link frames at the centres of mass, ``g_sl_i(0) = (𝟙, COM_i(0))``, and the
inertia matrix is the lecture's ``M(θ) = Σ J_iᵀ 𝔐_i J_i`` (MLS 4.19). The transcript's
misprints are listed in ``notes``; the golden tests use the corrected forms.
"""

from __future__ import annotations

import sympy as sp

from ..mechanics.kinematics import Chain, Link, Screw, chain_bodies, trans
from ..mechanics.results import Derivation
from ..mechanics.spec import Coordinate, Input, SystemSpec
from ._common import gravity, inertia, length, mass
from .look import ChainLook, sym

ORDER = 70
"""Place in the list of systems (the order of the course)."""


def arm_chain() -> Chain:
    """The elbow arm as a PoE chain in the symbols θ1…θ3, m1…, Iz3 (MLS Example 4.3)."""
    th = sp.symbols("theta1 theta2 theta3")
    m1, m2, m3, l0, l1, r0, r1, r2 = sp.symbols("m1 m2 m3 l0 l1 r0 r1 r2")
    I = [sp.diag(*sp.symbols(f"Ix{i} Iy{i} Iz{i}")) for i in (1, 2, 3)]
    z = sp.Integer(0)
    # axis ω_i and a point q_i on it, at θ = 0 (MLS Example 3.?: ω1 = e_z, ω2 = ω3 = −e_x)
    joints = (
        Screw.of((0, 0, 1), (0, 0, 0), trans(z, z, r0)),
        Screw.of((-1, 0, 0), (0, 0, l0), trans(z, r1, l0)),
        Screw.of((-1, 0, 0), (0, l1, l0), trans(z, l1 + r2, l0)),
    )
    links = tuple(
        Link.of(j, "R", m, (0, 0, 0), In, name=f"link{k + 1}")
        for k, (j, m, In) in enumerate(zip(joints, (m1, m2, m3), I, strict=True))
    )
    return Chain(th, links)


def _parameters():
    out = [
        mass("m1", "m_1", 2.0, "mass of link 1 (base column)"),
        mass("m2", "m_2", 1.5, "mass of link 2 (upper arm)"),
        mass("m3", "m_3", 1.0, "mass of link 3 (forearm)"),
        length("l0", "l_0", 0.5, "height of the shoulder (joints 2) above the base"),
        length("l1", "l_1", 0.6, "length of link 2, shoulder to elbow"),
        length("l2", "l_2", 0.5, "length of link 3 (drawn; it does not enter the dynamics)"),
        length("r0", "r_0", 0.25, "height of the centre of mass of link 1"),
        length("r1", "r_1", 0.3, "shoulder to the centre of mass of link 2"),
        length("r2", "r_2", 0.25, "elbow to the centre of mass of link 3"),
    ]
    defaults = {
        1: (0.02, 0.02, 0.01),
        2: (0.05, 0.004, 0.045),
        3: (0.025, 0.002, 0.022),
    }
    for i, vals in defaults.items():
        for axis, v in zip("xyz", vals, strict=True):
            out.append(
                inertia(
                    f"I{axis}{i}",
                    f"I_{{{axis}{i}}}",
                    v,
                    f"principal inertia of link {i} about its {axis}-axis (COM)",
                )
            )
    out.append(gravity())
    return tuple(out)


def spec() -> SystemSpec:
    chain = arm_chain()
    return SystemSpec(
        id="mls_3link",
        title="Three-link elbow manipulator (Murray–Li–Sastry)",
        description="A spatial elbow arm: a base rotation θ1 about the vertical and two "
        "parallel horizontal joints θ2 (shoulder) and θ3 (elbow); joint torques τ1…τ3 "
        "(MLS Example 4.3, Lecture L9).",
        coordinates=(
            Coordinate("theta1", r"\theta_1", "rad", "base rotation about +z"),
            Coordinate("theta2", r"\theta_2", "rad", "shoulder, about −x (positive lowers)"),
            Coordinate("theta3", r"\theta_3", "rad", "elbow, about −x, relative to link 2"),
        ),
        parameters=_parameters(),
        inputs=(
            Input("tau1", r"\tau_1", "N m", "base torque", min=-5, max=5),
            Input("tau2", r"\tau_2", "N m", "shoulder torque", min=-30, max=30),
            Input("tau3", r"\tau_3", "N m", "elbow torque", min=-10, max=10),
        ),
        bodies=chain_bodies(chain),
        gravity=sp.Symbol("g"),
        up=(0.0, 0.0, 1.0),
        chain=chain,
        source="Murray, Li & Sastry, A Mathematical Introduction to Robotic Manipulation, "
        "Example 4.3; Lecture L9, 'Robot Arm'",
        notes=(
            "The transcript's gravity vector drops a g: its second entry reads "
            "−(m2 g r1 + m3 g l1) cos θ2 − m3 r2 cos(θ2 + θ3); it is "
            "−(m2 g r1 + m3 g l1) cos θ2 − m3 g r2 cos(θ2 + θ3) (the third entry, "
            "−m3 g r2 cos(θ2 + θ3), has it).",
            "The transcript writes M^b = Σ J_i^b 𝔐_i^b J_i^b; the product is "
            "Σ (J_i^b)ᵀ 𝔐_i^b J_i^b (a 6×n by 6×6 by 6×n product needs the transpose).",
        ),
    )


def look(der: Derivation) -> ChainLook:
    """The generic drawing of the PoE chain, the forearm drawn out to its far end (l2 is
    drawn only; it does not enter the dynamics), where the tool is."""
    l0, l1, l2 = (sym(der.spec, n) for n in ("l0", "l1", "l2"))
    return ChainLook(tip_home=(0, l1 + l2, l0))
