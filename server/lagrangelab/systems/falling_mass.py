"""A falling point mass — the lecture's first example: L = ½ m ḣ² − m g h."""

from __future__ import annotations

import sympy as sp

from ..mechanics.results import Derivation
from ..mechanics.spec import Body, Coordinate, Input, SystemSpec, power_of_force
from ._common import gravity, mass
from .look import (
    MASS,
    RAIL,
    Z_AXIS,
    Drag,
    Look,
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

ORDER = 10
"""Place in the list of systems (the order of the course)."""


def spec() -> SystemSpec:
    h = sp.Symbol("h")
    m, g, F = sp.symbols("m g F")
    return SystemSpec(
        id="falling_mass",
        title="Falling point mass",
        description="A point mass moving on a vertical line under gravity; h is the height "
        "above the ground (up positive) and F an optional vertical force.",
        coordinates=(Coordinate("h", "h", "m", "height above the ground, up positive"),),
        parameters=(mass("m", "m", 1.0, "mass of the point"), gravity()),
        inputs=(Input("F", "F", "N", "vertical force on the mass, up positive", min=-30, max=30),),
        bodies=(Body("mass", m, (sp.Integer(0), sp.Integer(0), h)),),
        gravity=g,
        up=(0.0, 0.0, 1.0),
        power=power_of_force([0, 0, F], [0, 0, h], [h]),
        source="Lecture L9, 'A Simple Example'",
        notes=(
            "The lecture prints ∂L/∂q = mg and 'ma − mg = 0'; with h up and V = m g h, "
            "∂L/∂h = −m g, so the equation is m ḧ + m g = F (ḧ = −g when F = 0). The "
            "printed form holds if h is measured downwards.",
        ),
    )


def look(der: Derivation) -> Look:
    """A ball on a vertical rail; a student drags it up and down."""
    spec = der.spec
    m = sym(spec, "m")
    b = body(spec, "mass")
    return Look(
        frames=(body_frame(spec, "mass"),),
        shapes=(
            Shape("rail", "", "cylinder", (0.01, 4.0), RAIL, vec3(0, 0, 1.0), role="rail"),
            Shape("ball", "mass", "sphere", (point_radius(m),), MASS, role="mass"),
        ),
        arrows=(
            input_force(spec, b.position, Z_AXIS),
            gravity_arrow(spec, aside((0.0, 0.0, 1.0), 2.5, False)),
        ),
        trace=None,
        drags=(Drag("mass/ball", vec3(*b.position), (0,)),),
        reach=2.5,
        center=(0.0, 0.0, 1.0),
    )
