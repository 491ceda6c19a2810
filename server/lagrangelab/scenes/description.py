"""What to draw for a system, as data: a :class:`SceneDescription` from its derivation.

A system module declares its look (:mod:`lagrangelab.systems.look`: frames, shapes,
arrows, a trace, drags, as sympy expressions of the derivation's own symbols);
:func:`describe` joins it with what the view needs of the system itself — its
coordinates, velocities, inputs and parameters (the arguments of every expression), its
``up``, its camera and its units. A system that declares no look is drawn the generic
way: its YAML ``visual:`` shapes, its kinematic chain (:mod:`.chains`), or a ball per
point mass and a rod through the bodies.

A description contains no viser object, so it can be tested on its own.
:mod:`.compiled` lambdifies it once; :mod:`.viser_scene` draws it. Everything is in the
system's own coordinates; ``root_wxyz`` turns them so that the system's ``up`` is viser's
+z.

>>> import lagrangelab as ll
>>> desc = describe(ll.derive(ll.load_system("inverted_pendulum")))
>>> desc.system_id, [f.name for f in desc.look.frames], desc.look.planar
('inverted_pendulum', ['bob'], True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..mechanics.spec import TIME, Camera, SystemSpec
from ..systems import look_of
from ..systems.look import (
    COM,
    GRAVITY_SCALE,
    JOINT,
    LINK,
    MASS,
    ZERO3,
    Arrow,
    ChainLook,
    Drag,
    FrameSpec,
    Look,
    SegmentSpec,
    Shape,
    aside,
    gravity_arrow,
    point_radius,
    vec3,
)
from .chains import chain_look
from .rotations import quat_from_z

__all__ = [
    "Arrow",
    "Drag",
    "FrameSpec",
    "SceneDescription",
    "SegmentSpec",
    "Shape",
    "describe",
]


@dataclass(frozen=True)
class SceneDescription:
    """Everything :mod:`lagrangelab.scenes.viser_scene` draws for one system (see module doc)."""

    system_id: str
    q: tuple[sp.Symbol, ...]
    v: tuple[sp.Symbol, ...]
    u: tuple[sp.Symbol, ...]
    params: tuple[sp.Symbol, ...]
    up: tuple[float, float, float]
    look: Look
    """What to draw: the system's declared look, or its generic drawing."""
    camera: Camera | None = None
    """The camera the system declares (YAML ``camera:``); the view uses it if present."""
    units: tuple[str, ...] = ()
    """The coordinates' units ("rad", "m", "-"): the ranges :mod:`.framing` samples."""

    @property
    def root_wxyz(self) -> np.ndarray:
        """The rotation of system coordinates into viser's world, which is z-up."""
        return quat_from_z(np.asarray(self.up, float))[0] * np.array([1, -1, -1, -1])

    def frame_names(self) -> set[str]:
        return {f.name for f in self.look.frames} | {s.name for s in self.look.segments}


# --- the generic drawings -------------------------------------------------------------------
def _extent(spec: SystemSpec, points) -> tuple[tuple[float, float, float], float]:
    """Centre and reach of a drawing from its points at the starting state, and at the
    state with its angles mirrored (a swing goes both ways), at the default parameters: a
    20 cm finger and a 3 m pendulum both fill the view."""
    q0 = np.array(spec.initial_q or (0.0,) * spec.n, float)
    mirror = np.where([c.unit == "rad" for c in spec.coordinates], -q0, q0)
    values = {p.symbol: p.default for p in spec.parameters}
    pts = [np.zeros(3)]
    for q in (q0, mirror):
        subs = {**dict(zip(spec.q, q, strict=True)), **values}
        for p in points:
            try:
                xyz = [
                    float(sp.N(c.xreplace(subs))) if isinstance(c, sp.Basic) else float(c)
                    for c in p
                ]
            except (TypeError, ValueError):
                continue
            pts.append(np.array(xyz))
    xyz = np.array(pts)
    lo, hi = xyz.min(axis=0), xyz.max(axis=0)
    center = (lo + hi) / 2
    reach = float(np.clip(1.4 * np.max(np.linalg.norm(xyz - center, axis=1)) + 0.1, 0.3, 10.0))
    return (float(center[0]), float(center[1]), float(center[2])), reach


def _declared(spec: SystemSpec) -> Look:
    """A system whose file declares its shapes (``visual:`` in YAML): spheres and boxes
    at points, rods between points; the trace follows the last body."""
    frames, shapes, segments = [], [], []
    for k, vis in enumerate(spec.visual):
        color = vis.color or (MASS if vis.kind == "sphere" else LINK)
        if vis.kind == "rod":
            seg = f"seg{k}_{vis.name}"
            segments.append(SegmentSpec(seg, vec3(*vis.start), vec3(*vis.end)))
            shapes.append(Shape(vis.name, seg, "rod", vis.size, color))
            continue
        frame = f"at{k}_{vis.name}"
        rotation = None
        if vis.angle is not None:
            c, s_ = sp.cos(vis.angle), sp.sin(vis.angle)
            rotation = sp.Matrix([[c, -s_, 0], [s_, c, 0], [0, 0, 1]])
        frames.append(FrameSpec(frame, vec3(*vis.at), rotation))
        role = "mass" if vis.kind == "sphere" else "link"
        shapes.append(Shape(vis.name, frame, vis.kind, vis.size, color, role=role))
    planar = spec.up == (0.0, 1.0, 0.0)
    last = spec.bodies[-1].position if spec.bodies else None
    points = [p for vis in spec.visual for p in (vis.at, vis.start, vis.end) if p is not None]
    center, reach = _extent(spec, [*points, *(b.position for b in spec.bodies)])
    return Look(
        frames=tuple(frames),
        segments=tuple(segments),
        shapes=tuple(shapes),
        # the arrow of g in proportion to the drawing (GRAVITY_SCALE suits a 3 m view)
        arrows=(gravity_arrow(spec, aside(center, reach, planar), GRAVITY_SCALE * reach / 3),),
        trace=vec3(*last) if last is not None else None,
        reach=reach,
        center=center,
        planar=planar,
    )


def _generic(spec: SystemSpec) -> Look:
    """Any other system with bodies: a sphere per point mass, axes for rigid bodies, and
    a rod from the origin through the bodies in order."""
    if spec.visual:
        return _declared(spec)
    frames, shapes, segments = [], [], []
    prev = ZERO3
    for b in spec.bodies:
        frames.append(FrameSpec(b.name, vec3(*b.position), b.rotation))
        if b.inertia is None:
            shapes.append(
                Shape("ball", b.name, "sphere", (point_radius(b.mass),), MASS, role="mass")
            )
        else:
            shapes.append(Shape("axes", b.name, "axes", (0.15,), JOINT, role="frame"))
            shapes.append(Shape("com", b.name, "sphere", (0.03,), COM, role="com"))
        segments.append(SegmentSpec(f"rod_{b.name}", prev, vec3(*b.position)))
        shapes.append(Shape(f"rod_{b.name}", f"rod_{b.name}", "rod", (0.01,), LINK))
        prev = vec3(*b.position)
    last = spec.bodies[-1].position if spec.bodies else None
    return Look(
        frames=tuple(frames),
        segments=tuple(segments),
        shapes=tuple(shapes),
        arrows=(gravity_arrow(spec, aside((0.0, 0.0, 0.0), 3.0, spec.up == (0.0, 1.0, 0.0))),),
        trace=vec3(*last) if last is not None else None,
        reach=3.0,
        planar=spec.up == (0.0, 1.0, 0.0),
    )


def describe(der) -> SceneDescription:
    """The visual description of a derived system (see the module doc).

    A system module's ``look(der)`` gives its hand-chosen layout (which shapes, colours,
    which body a student may drag); the geometry always comes from the spec's
    kinematics. Other systems get the generic drawing (chains: the DH or PoE drawing).
    """
    spec: SystemSpec = der.spec
    declared = look_of(spec.id)
    look = declared(der) if declared is not None else None
    if look is None or isinstance(look, ChainLook):
        chain = chain_look(spec, look)
        if chain is None and look is not None:
            raise ValueError(f"{spec.id}: its look is a ChainLook, but it has no DH or PoE chain")
        look = chain if chain is not None else _generic(spec)
    return SceneDescription(
        system_id=spec.id,
        q=spec.q,
        v=tuple(der.q_dot),
        u=spec.u,
        # a driven system's shapes move with the time: t is their last parameter, as in
        # the compiled model (CompiledModel.params_at, Session.scene_params)
        params=(*spec.params, TIME) if spec.time_dependent else spec.params,
        up=spec.up,
        camera=spec.camera,
        units=tuple(c.unit for c in spec.coordinates),
        look=look,
    )
