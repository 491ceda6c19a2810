"""The cart-pole of the lecture: a cart on a rail with an inverted pendulum on it.

Underactuated: the force f pushes the cart only, so the generalized forces are [f, 0]
(input power f ẋ).
"""

from __future__ import annotations

import sympy as sp

from ..mechanics.spec import Body, Coordinate, Input, SystemSpec, power_of_force
from ._common import gravity, length, mass


def spec() -> SystemSpec:
    x, th = sp.symbols("x theta")
    M, m, l, g, f = sp.symbols("M m l g f")
    return SystemSpec(
        id="cartpole",
        title="Cart-pole",
        description="A cart of mass M on a horizontal rail carries a pole with a point mass m "
        "at distance l (massless rod); θ from the upright, CCW; a force f pushes the cart.",
        coordinates=(
            Coordinate("x", "x", "m", "cart position on the rail"),
            Coordinate("theta", r"\theta", "rad", "pole angle from the upright"),
        ),
        parameters=(
            mass("M", "M", 1.0, "mass of the cart"),
            mass("m", "m", 0.1, "mass at the tip of the pole"),
            length("l", "l", 0.5, "length of the pole"),
            gravity(),
        ),
        inputs=(Input("f", "f", "N", "horizontal force on the cart", min=-10, max=10),),
        bodies=(
            Body("cart", M, (x, sp.Integer(0), sp.Integer(0))),
            Body("bob", m, (x - l * sp.sin(th), l * sp.cos(th), sp.Integer(0))),
        ),
        gravity=g,
        up=(0.0, 1.0, 0.0),
        power=power_of_force([f, 0, 0], [x, 0, 0], [x, th]),
        source="Lecture L9, 'Example: Cart Pole'",
        notes=(
            "The lecture's second equation, l θ̈ − g sin θ − ẍ cos θ = 0, is the engine's "
            "second equation divided by m l.",
        ),
    )
