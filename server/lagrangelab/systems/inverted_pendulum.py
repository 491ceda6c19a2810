"""The inverted pendulum of the lecture: a mass on a massless rod, θ from upright.

The input is a horizontal force f on the mass; its generalized force follows from the input
power, ``f ẋ = τ θ̇`` with ``x = −l sin θ``, so ``τ = −f l cos θ`` (lecture L9).
"""

from __future__ import annotations

import sympy as sp

from ..mechanics.results import Derivation
from ..mechanics.spec import Body, Coordinate, Input, SystemSpec, power_of_force
from ._common import gravity, length, mass
from .look import (
    JOINT,
    LINK,
    MASS,
    RAIL,
    X_AXIS,
    ZERO3,
    Drag,
    Look,
    SegmentSpec,
    Shape,
    aside,
    body,
    body_frame,
    gravity_arrow,
    input_force,
    point_radius,
    sym,
    vec3,
)

ORDER = 20
"""Place in the list of systems (the order of the course)."""


def spec() -> SystemSpec:
    th = sp.Symbol("theta")
    m, l, g, f = sp.symbols("m l g f")
    pos = (-l * sp.sin(th), l * sp.cos(th), sp.Integer(0))
    return SystemSpec(
        id="inverted_pendulum",
        title="Inverted pendulum",
        description="A point mass on a massless rod of length l, hinged at the origin; θ is "
        "measured from the upright, counter-clockwise positive, and a horizontal force f "
        "pushes the mass.",
        coordinates=(Coordinate("theta", r"\theta", "rad", "angle from the upright, CCW"),),
        parameters=(
            mass("m", "m", 1.0, "mass of the bob"),
            length("l", "l", 1.0, "length of the rod"),
            gravity(),
        ),
        inputs=(Input("f", "f", "N", "horizontal force on the mass, +x", min=-20, max=20),),
        bodies=(Body("bob", m, pos),),
        gravity=g,
        up=(0.0, 1.0, 0.0),
        power=power_of_force([f, 0, 0], pos, [th]),
        source="Lecture L9, 'Example: Inverted Pendulum'",
        notes=("The lecture prints m l θ̈ = −f cos θ + m g sin θ, i.e. the equation divided by l.",),
    )


def look(der: Derivation) -> Look:
    """A ball on a rod from a pivot on a base; the view is sized by the rod's length."""
    spec = der.spec
    m = sym(spec, "m")
    bob = body(spec, "bob")
    l0 = spec.parameter("l").default
    return Look(
        frames=(body_frame(spec, "bob"),),
        segments=(SegmentSpec("rod", ZERO3, vec3(*bob.position)),),
        shapes=(
            Shape("pivot", "", "cylinder", (0.03, 0.08), JOINT, role="joint"),
            Shape("base", "", "box", (0.3, 0.04, 0.1), RAIL, vec3(0, -0.05, 0), role="base"),
            Shape("rod", "rod", "rod", (0.012,), LINK, role="link"),
            Shape("ball", "bob", "sphere", (point_radius(m),), MASS, role="mass"),
        ),
        arrows=(
            input_force(spec, bob.position, X_AXIS),
            gravity_arrow(spec, aside((0.0, 0.3 * l0, 0.0), 2.2 * l0, True)),
        ),
        trace=vec3(*bob.position),
        drags=(Drag("bob/ball", vec3(*bob.position), (0,)),),
        reach=2.2 * l0,
        center=(0.0, 0.3 * l0, 0.0),
        planar=True,
    )
