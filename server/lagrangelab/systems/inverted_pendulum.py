"""The inverted pendulum of the lecture: a mass on a massless rod, θ from upright.

The input is a horizontal force f on the mass; its generalized force follows from the input
power, ``f ẋ = τ θ̇`` with ``x = −l sin θ``, so ``τ = −f l cos θ`` (lecture L9).
"""

from __future__ import annotations

import sympy as sp

from ..mechanics.spec import Body, Coordinate, Input, SystemSpec, power_of_force
from ._common import gravity, length, mass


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
