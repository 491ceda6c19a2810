"""A system's 3D look, as data: the vocabulary a system module declares its drawing in.

A system module may define ``look(der) -> Look`` next to its ``spec()``: the frames that
move with it, the shapes fixed in them, the arrows and what a student may drag, all as
sympy expressions of the *derivation's own* symbols (a body's COM position and
``R_world_body`` from ``spec.bodies``, the free body's ``R(𝐪)`` from its derivation):
nothing here is a second forward kinematics. :mod:`lagrangelab.scenes` draws any
:class:`Look` (and a system that declares none: YAML ``visual:``, a kinematic chain, or
a ball per body). A chain that is drawn the generic way but with a detail of its own
declares a :class:`ChainLook` instead.

* **frames** move with the system: ``position`` and ``R_system_frame`` in q and the
  parameters;
* **segments**: frames spanned between two points (a massless rod from the pivot to the
  bob); their z axis points from the start to the end and their length is measured;
* **shapes** (boxes, cylinders, spheres, axes) fixed in a frame, with sizes and offsets as
  expressions of the parameters — a slider for ``l1`` lengthens the drawn link, a mass
  slider grows a sphere as ``m^(1/3)`` (constant density);
* **arrows**: vectors in q, the velocities, the inputs u and the parameters (the applied
  force or torque, gravity, the free body's ω and angular momentum);
* a **trace** point (the bob, the end effector) and **drags**: which shape a student may
  grab to set which coordinates;
* ``reach`` and ``center``: the size of the drawing (m) at the default parameters and
  where the camera looks; ``planar``: the camera looks along −z of the system.

>>> import lagrangelab as ll
>>> look = ll.systems.look_of("inverted_pendulum")(ll.derive(ll.load_system("inverted_pendulum")))
>>> [s.key for s in look.shapes]
['pivot', 'base', 'rod/rod', 'bob/ball']
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import sympy as sp

from ..mechanics.spec import Body, SystemSpec

__all__ = [
    "Arrow",
    "ChainLook",
    "Drag",
    "FrameSpec",
    "Look",
    "SegmentSpec",
    "Shape",
    "aside",
    "body",
    "body_frame",
    "gravity_arrow",
    "input_force",
    "point_radius",
    "sym",
    "vec3",
]

RGB = tuple[int, int, int]
Expr3 = tuple[sp.Expr, sp.Expr, sp.Expr]
ShapeKind = Literal["box", "cylinder", "sphere", "axes", "rod", "inertia_box"]

# Colours by role, so every system reads the same way.
LINK: RGB = (70, 110, 170)
LINK_2: RGB = (95, 150, 200)
JOINT: RGB = (60, 60, 66)
MASS: RGB = (220, 120, 40)
COM: RGB = (20, 20, 20)
RAIL: RGB = (150, 150, 150)
CART: RGB = (120, 90, 160)
FORCE: RGB = (220, 40, 40)
TORQUE: RGB = (200, 40, 170)
GRAVITY: RGB = (40, 160, 60)
OMEGA: RGB = (20, 170, 200)
MOMENTUM: RGB = (230, 180, 0)

FORCE_SCALE = 0.05
"""Drawn length of a force arrow per newton (m/N), of a torque arrow per N m."""
GRAVITY_SCALE = 0.03
"""Drawn length of the gravity arrow per m/s² (9.81 → about 0.3 m)."""
MASS_RADIUS = 0.1
"""Radius of a 1 kg point mass (m); a mass m is drawn with radius 0.1 m · m^(1/3)."""


def vec3(*xs) -> Expr3:
    """Three numbers or expressions as a tuple of sympy expressions."""
    return tuple(sp.sympify(x) for x in xs)  # type: ignore[return-value]


ZERO3 = vec3(0, 0, 0)
Z_AXIS = vec3(0, 0, 1)
X_AXIS = vec3(1, 0, 0)
Y_AXIS = vec3(0, 1, 0)


@dataclass(frozen=True)
class FrameSpec:
    """A moving frame: ``position`` (3 expressions) and ``rotation`` ``R_system_frame``
    (3×3, ``None`` for the identity) in q and the parameters."""

    name: str
    position: Expr3
    rotation: sp.Matrix | None = None


@dataclass(frozen=True)
class SegmentSpec:
    """A frame at ``start`` whose z axis points to ``end`` (both 3 expressions in q and
    the parameters); shapes of kind ``rod`` on it span its measured length."""

    name: str
    start: Expr3
    end: Expr3


@dataclass(frozen=True)
class Shape:
    """Something drawn in a frame (``frame=""``: fixed in the system's coordinates).

    ``size`` by kind: box ``(dx, dy, dz)`` along the frame's axes; cylinder ``(radius,
    height)`` along ``axis``; sphere ``(radius,)``; axes ``(length,)``; rod ``(radius,)``
    (height = the segment's length); inertia_box ``(m, Ixx, Iyy, Izz, Ixy, Iyz, Ixz)`` —
    the solid box with that mass and inertia about its centre, along its principal axes.
    All entries are expressions of the parameters only.
    """

    name: str
    frame: str
    kind: ShapeKind
    size: tuple[sp.Expr, ...]
    color: RGB = LINK
    position: Expr3 = ZERO3
    axis: Expr3 = Z_AXIS
    role: str = "link"
    opacity: float | None = None

    @property
    def key(self) -> str:
        """``frame/name`` (just ``name`` for fixed shapes): unique in a description."""
        return f"{self.frame}/{self.name}" if self.frame else self.name


@dataclass(frozen=True)
class Arrow:
    """A vector drawn from ``origin``: ``vector`` in q, velocities, inputs and parameters.

    Its drawn length is ``scale`` × the vector (so a 10 N force is 0.5 m long); arrows
    shorter than 1 mm are hidden.
    """

    name: str
    origin: Expr3
    vector: Expr3
    color: RGB
    scale: float = FORCE_SCALE
    role: str = "force"


@dataclass(frozen=True)
class Drag:
    """Grabbing ``shape`` moves ``point`` (3 expressions in q, params) and sets the
    coordinates with the indices ``coordinates`` (the others stay)."""

    shape: str
    point: Expr3
    coordinates: tuple[int, ...]


@dataclass(frozen=True)
class Look:
    """What a system looks like in 3D (see the module doc); the view adds the system's
    coordinates, parameters, ``up`` and camera from its spec."""

    frames: tuple[FrameSpec, ...] = ()
    segments: tuple[SegmentSpec, ...] = ()
    shapes: tuple[Shape, ...] = ()
    arrows: tuple[Arrow, ...] = ()
    trace: Expr3 | None = None
    drags: tuple[Drag, ...] = ()
    reach: float = 1.0
    """Size of the scene in metres at the default parameters (camera distance, grid)."""
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Where the camera looks, in system coordinates."""
    planar: bool = False
    """Motion in the system's xy plane: the camera looks along −z of the system."""


@dataclass(frozen=True)
class ChainLook:
    """Draw the system as its kinematic chain (the generic DH or product-of-exponentials
    drawing of :mod:`lagrangelab.scenes.chains`), with these details.

    ``tip_home``: for a PoE chain, where the far end of the last link is at q = 0 (base
    coordinates); the last link is drawn up to it, with a tool a student can drag.
    ``tool``: for a DH chain, the length of the flange along the last z axis.
    """

    tip_home: Sequence[sp.Expr] | None = None
    tool: float = 0.08


# --- helpers a look is written with --------------------------------------------------------
def sym(spec: SystemSpec, name: str) -> sp.Symbol:
    """The symbol of the parameter ``name``."""
    return spec.parameter(name).symbol


def body(spec: SystemSpec, name: str) -> Body:
    """The body ``name`` of the spec (``KeyError`` naming the system if none)."""
    for b in spec.bodies:
        if b.name == name:
            return b
    raise KeyError(f"{spec.id} has no body {name!r}")


def body_frame(spec: SystemSpec, name: str) -> FrameSpec:
    """The frame of body ``name``: at its COM, turned by its ``R_world_body``."""
    b = body(spec, name)
    return FrameSpec(name, vec3(*b.position), b.rotation)


def point_radius(m: sp.Expr) -> sp.Expr:
    """Sphere radius ∝ m^(1/3): the size of a ball of constant density."""
    return MASS_RADIUS * sp.cbrt(m)


def aside(center: Sequence[float], reach: float, planar: bool) -> tuple[float, float, float]:
    """A point beside the system, to the right of the viewer and a little up: where the
    gravity arrow stands clear of the motion (the camera looks along −z of a planar
    system, from (+x, −y) onto a 3D one)."""
    cx, cy, cz = center
    if planar:
        return (cx + 0.45 * reach, cy + 0.25 * reach, 0.0)
    return (cx + 0.36 * reach, cy + 0.29 * reach, cz + 0.3 * reach)


def gravity_arrow(spec: SystemSpec, at: Sequence[float], scale: float = GRAVITY_SCALE) -> Arrow:
    """The arrow of g, along −``spec.up``, standing at ``at``."""
    g = spec.gravity if spec.gravity is not None else sp.Integer(0)
    down = [-c for c in spec.up]
    return Arrow("gravity", vec3(*at), vec3(*(g * c for c in down)), GRAVITY, scale, "gravity")


def input_force(spec: SystemSpec, origin: Expr3, direction: Expr3, k: int = 0) -> Arrow:
    """The input ``u_k`` drawn as a force along ``direction`` at ``origin``."""
    u = spec.u[k]
    return Arrow(
        f"input_{u.name}", origin, vec3(*(u * c for c in direction)), FORCE, FORCE_SCALE, "force"
    )
