"""The cart-pole of the lecture: a cart on a rail with an inverted pendulum on it.

Underactuated: the force f pushes the cart only, so the generalized forces are [f, 0]
(input power f ẋ).
"""

from __future__ import annotations

import sympy as sp

from ..mechanics.results import Derivation
from ..mechanics.spec import Body, Coordinate, Input, SystemSpec, power_of_force
from ._common import gravity, length, mass
from .look import (
    CART,
    JOINT,
    LINK,
    MASS,
    RAIL,
    X_AXIS,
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

ORDER = 30
"""Place in the list of systems (the order of the course)."""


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


def look(der: Derivation) -> Look:
    """A cart on a rail with a pole to the bob; the cart and the bob are both draggable."""
    spec = der.spec
    M, m = sym(spec, "M"), sym(spec, "m")
    cart, bob = body(spec, "cart"), body(spec, "bob")
    s = sp.cbrt(M)  # the cart grows with its mass, as a box of constant density
    return Look(
        frames=(body_frame(spec, "cart"), body_frame(spec, "bob")),
        segments=(SegmentSpec("pole", vec3(*cart.position), vec3(*bob.position)),),
        shapes=(
            Shape("rail", "", "cylinder", (0.01, 6.0), RAIL, vec3(0, -0.09 * 1, 0), X_AXIS, "rail"),
            Shape("body", "cart", "box", (0.3 * s, 0.15 * s, 0.15 * s), CART, role="cart"),
            Shape("hinge", "cart", "cylinder", (0.02, 0.18 * s), JOINT, role="joint"),
            Shape("pole", "pole", "rod", (0.01,), LINK, role="link"),
            Shape("ball", "bob", "sphere", (point_radius(m),), MASS, role="mass"),
        ),
        arrows=(
            input_force(spec, cart.position, X_AXIS),
            gravity_arrow(spec, aside((0.0, 0.2, 0.0), 2.5, True)),
        ),
        trace=vec3(*bob.position),
        drags=(
            Drag("cart/body", vec3(*cart.position), (0,)),
            Drag("bob/ball", vec3(*bob.position), (1,)),
        ),
        reach=2.5,
        center=(0.0, 0.2, 0.0),
        planar=True,
    )
