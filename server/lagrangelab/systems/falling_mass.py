"""A falling point mass — the lecture's first example: L = ½ m ḣ² − m g h."""

from __future__ import annotations

import sympy as sp

from ..mechanics.spec import Body, Coordinate, Input, SystemSpec, power_of_force
from ._common import gravity, mass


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
