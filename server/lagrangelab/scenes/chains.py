"""The generic drawing of a kinematic chain, from its DH rows or its joint screws.

A system with a ``chain`` and no drawing of its own (a YAML chain, the PUMA 560, the MLS
arm) is drawn link by link from the same transforms its derivation uses
(:func:`lagrangelab.mechanics.kinematics.link_frames`, ``joint_axes``). A system module
adds its details with a :class:`~lagrangelab.systems.look.ChainLook`.
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from ..mechanics.kinematics import joint_axes, link_frames
from ..mechanics.spec import SystemSpec
from ..systems.look import (
    COM,
    JOINT,
    LINK,
    LINK_2,
    MASS,
    RAIL,
    TORQUE,
    Arrow,
    ChainLook,
    Drag,
    FrameSpec,
    Look,
    Shape,
    aside,
    gravity_arrow,
    vec3,
)

__all__ = ["chain_look", "dh_chain", "poe_chain"]


def chain_look(spec: SystemSpec, details: ChainLook | None = None) -> Look | None:
    """The drawing of ``spec``'s chain by its convention (None: no chain to draw)."""
    details = details or ChainLook()
    convention = getattr(spec.chain, "convention", None)
    if convention == "dh":
        return dh_chain(spec, tool=details.tool)
    if convention == "poe":
        return poe_chain(spec, details.tip_home)
    return None


def dh_chain(spec: SystemSpec, *, tool: float = 0.08) -> Look:
    """A standard-DH chain (the PUMA 560) drawn from its DH rows and frames.

    ``T_world_link_i`` come from :func:`lagrangelab.mechanics.kinematics.link_frames`.
    Link i is the DH row ``A_i = Rz(θ) Tz(d_i) Tx(a_i) Rx(α_i)``: a piece of length d_i
    along z_{i-1} from o_{i-1} (drawn in frame i−1), then one of length a_i along x_i
    ending at o_i (drawn in frame i, from (−a_i, 0, 0)). Joint i turns about z_{i-1}
    through o_{i-1}: a cylinder in frame i−1. For the PUMA: pedestal d1, upper arm a2,
    shoulder offset d3 (across the arm), elbow offset a3, forearm d4, spherical wrist.
    """
    chain = spec.chain
    frames_T = link_frames(chain)
    names = ["base"] + [f"link{i + 1}" for i in range(chain.n)]
    base = sp.Matrix(chain.base)
    frames = [FrameSpec("base", vec3(*base[:3, 3]), base[:3, :3])]
    for i, T in enumerate(frames_T):
        frames.append(FrameSpec(names[i + 1], vec3(*T[:3, 3]), sp.Matrix(T[:3, :3])))
    shapes: list[Shape] = [
        Shape("floor_plate", "", "cylinder", (0.2, 0.02), RAIL, vec3(0, 0, 0.01), role="base")
    ]
    arrows: list[Arrow] = []
    widths = [0.09, 0.08, 0.06, 0.05, 0.04, 0.035, 0.03]
    for i, lk in enumerate(chain.links):
        row = lk.joint
        prev, cur = names[i], names[i + 1]
        w = widths[min(i, len(widths) - 1)]
        color = LINK if i % 2 == 0 else LINK_2
        d, a = sp.sympify(row.d), sp.sympify(row.a)
        if d != 0:
            shapes.append(
                Shape(f"d{i + 1}", prev, "cylinder", (w * 0.9, sp.Abs(d)), color, vec3(0, 0, d / 2))
            )
        if a != 0:
            shapes.append(
                Shape(
                    f"a{i + 1}",
                    cur,
                    "box",
                    (sp.Abs(a), w * 1.6, w * 1.2),
                    color,
                    vec3(-a / 2, 0, 0),
                )
            )
        shapes.append(
            Shape(f"joint{i + 1}", prev, "cylinder", (w * 1.15, w * 2.4), JOINT, role="joint")
        )
        shapes.append(Shape("axes", cur, "axes", (0.12,), JOINT, role="frame"))
        # the torque of joint i acts about z_{i-1}
        Tp = base if i == 0 else sp.Matrix(frames_T[i - 1])
        z, o = Tp[:3, 2], Tp[:3, 3]
        ui = spec.u[i] if i < len(spec.u) else sp.Integer(0)
        arrows.append(
            Arrow(
                f"input_{getattr(ui, 'name', i)}", vec3(*o), vec3(*(ui * z)), TORQUE, 0.02, "torque"
            )
        )
    last = names[-1]
    shapes.append(
        Shape("flange", last, "cylinder", (0.03, tool), JOINT, vec3(0, 0, tool / 2), role="tool")
    )
    shapes.append(Shape("tool", last, "sphere", (0.025,), MASS, vec3(0, 0, tool), role="tool"))
    T6 = sp.Matrix(frames_T[-1])
    tip = T6[:3, 3] + T6[:3, 2] * tool
    arrows.append(gravity_arrow(spec, aside((0.2, 0.0, 0.6), 1.8, False)))
    return Look(
        frames=tuple(frames),
        shapes=tuple(shapes),
        arrows=tuple(arrows),
        trace=vec3(*tip),
        drags=(Drag(f"{last}/tool", vec3(*tip), tuple(range(min(3, chain.n)))),)
        if chain.n >= 3
        else (),
        reach=1.8,
        center=(0.2, 0.0, 0.6),
    )


def poe_chain(spec: SystemSpec, tip_home: Sequence[sp.Expr] | None = None) -> Look:
    """A product-of-exponentials chain (the MLS elbow arm) drawn in its link frames.

    Joint j's axis ω_j and point p_j are given in the base frame at q = 0 and are fixed in
    link j; link i's frame at q = 0 is ``home_i``, so in link coordinates they are
    ``home_iᵀ (p, 1)``. Link i is drawn from joint i to joint i+1 (or ``tip_home`` for
    the last link), the joints as cylinders along their axes.
    """
    chain = spec.chain
    frames: list[FrameSpec] = []
    shapes: list[Shape] = []
    arrows: list[Arrow] = []
    bodies = {b.name: b for b in spec.bodies}
    n = chain.n
    names = [lk.name or f"link{i + 1}" for i, lk in enumerate(chain.links)]
    widths = [0.07, 0.05, 0.04, 0.035]
    for i, lk in enumerate(chain.links):
        b = bodies[names[i]]
        frames.append(FrameSpec(names[i], vec3(*b.position), b.rotation))
        H = sp.Matrix(lk.joint.home)
        Hinv = H.inv()
        joint = lk.joint

        def local(p, Hinv=Hinv):
            return (Hinv * sp.Matrix([*p, 1]))[:3, 0]

        a = local(joint.point)
        end_world = chain.links[i + 1].joint.point if i + 1 < n else tip_home
        w = widths[min(i, len(widths) - 1)]
        axis_local = Hinv[:3, :3] * sp.Matrix(joint.axis)
        shapes.append(
            Shape(
                f"joint{i + 1}",
                names[i],
                "cylinder",
                (w * 1.2, w * 2.4),
                JOINT,
                vec3(*a),
                vec3(*axis_local),
                role="joint",
            )
        )
        if end_world is not None:
            e = local(end_world)
            mid = (a + e) / 2
            length = sp.sqrt(sum((e - a).applyfunc(lambda x: x**2)))
            shapes.append(
                Shape(
                    "bar",
                    names[i],
                    "cylinder",
                    (w, length),
                    LINK if i % 2 == 0 else LINK_2,
                    vec3(*mid),
                    vec3(*(e - a)),
                )
            )
        shapes.append(Shape("com", names[i], "sphere", (w * 0.8,), COM, role="com"))
        ui = spec.u[i]
        z, o = joint_axes(chain)[i]
        arrows.append(Arrow(f"input_{ui.name}", vec3(*o), vec3(*(ui * z)), TORQUE, 0.05, "torque"))
    tip = None
    drags: tuple[Drag, ...] = ()
    if tip_home is not None:
        last = spec.bodies[-1]
        H = sp.Matrix(chain.links[-1].joint.home)
        e = (H.inv() * sp.Matrix([*tip_home, 1]))[:3, 0]
        tip = sp.Matrix(last.position) + sp.Matrix(last.rotation) * e
        shapes.append(Shape("tool", names[-1], "sphere", (0.04,), MASS, vec3(*e), role="tool"))
        drags = (Drag(f"{names[-1]}/tool", vec3(*tip), tuple(range(n))),)
    shapes.append(
        Shape("floor_plate", "", "cylinder", (0.15, 0.02), RAIL, vec3(0, 0, 0.01), role="base")
    )
    arrows.append(gravity_arrow(spec, aside((0.0, 0.4, 0.4), 1.6, False)))
    return Look(
        frames=tuple(frames),
        shapes=tuple(shapes),
        arrows=tuple(arrows),
        trace=vec3(*tip) if tip is not None else None,
        drags=drags,
        reach=1.6,
        center=(0.0, 0.4, 0.4),
    )
