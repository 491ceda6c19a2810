"""What to draw for a system, as data: frames, shapes, arrows and a trace from its kinematics.

A :class:`SceneDescription` is built from a derivation by :func:`describe` and contains no
viser object, so it can be tested on its own. It lists

* **frames** that move with the system. Their poses are the *same sympy expressions the
  derivation uses*: a body's centre-of-mass position and ``R_world_body`` from
  ``spec.bodies``, the DH link frames ``T_world_link_i`` of ``spec.chain``, the free body's
  ``R(𝐪)`` from its derivation. Nothing here is a second forward kinematics;
* **segments**: frames spanned between two points (a massless rod from the pivot to the
  bob); their z axis points from the start to the end and their length is measured;
* **shapes** (boxes, cylinders, spheres, axes) fixed in a frame, with sizes and offsets as
  expressions of the parameters — a slider for ``l1`` lengthens the drawn link, a mass
  slider grows a sphere as ``m^(1/3)`` (constant density);
* **arrows**: vectors in q, the velocities, the inputs u and the parameters (the applied
  force or torque, gravity, the free body's ω and angular momentum);
* a **trace** point (the bob, the end effector) and **drags**: which shape a student may
  grab to set which coordinates (solved by damped least squares on the same expressions).

Everything is in the system's own coordinates; ``root_wxyz`` turns them so that the
system's ``up`` is viser's +z. :func:`compile_scene` lambdifies it all once;
:meth:`CompiledScene.pose` evaluates a batch of states at once (leading dimension N).

>>> import numpy as np, lagrangelab as ll
>>> der = ll.derive(ll.load_system("inverted_pendulum"))
>>> scene = compile_scene(describe(der))
>>> pose = scene.pose([[0.0]], [[0.0]], [[0.0]], [der.spec.defaults()[k] for k in "mlg"])
>>> pose.row(0).frames["bob"][0].round(6).tolist() == [0, 1, 0]   # (−l sin θ, l cos θ, 0)
True
>>> round(pose.row(0).segments["rod"][2], 6)                 # the rod is l long
1.0
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property, partial
from typing import Literal

import numpy as np
import sympy as sp

from ..mechanics.spec import Camera, SystemSpec

log = logging.getLogger(__name__)

__all__ = [
    "Arrow",
    "CompiledScene",
    "Drag",
    "FrameSpec",
    "SceneDescription",
    "SceneGeometry",
    "ScenePose",
    "SegmentSpec",
    "Shape",
    "compile_scene",
    "describe",
    "quat_from_matrix",
    "quat_from_z",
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


def _v(*xs) -> Expr3:
    return tuple(sp.sympify(x) for x in xs)  # type: ignore[return-value]


ZERO3 = _v(0, 0, 0)
Z_AXIS = _v(0, 0, 1)
X_AXIS = _v(1, 0, 0)
Y_AXIS = _v(0, 1, 0)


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
class SceneDescription:
    """Everything :mod:`lagrangelab.scenes.viser_scene` draws for one system (see module doc)."""

    system_id: str
    q: tuple[sp.Symbol, ...]
    v: tuple[sp.Symbol, ...]
    u: tuple[sp.Symbol, ...]
    params: tuple[sp.Symbol, ...]
    up: tuple[float, float, float]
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
    camera: Camera | None = None
    """The camera the system declares (YAML ``camera:``); the view uses it if present."""
    units: tuple[str, ...] = ()
    """The coordinates' units ("rad", "m", "-"): the ranges :mod:`.framing` samples."""

    @property
    def root_wxyz(self) -> np.ndarray:
        """The rotation of system coordinates into viser's world, which is z-up."""
        return quat_from_z(np.asarray(self.up, float))[0] * np.array([1, -1, -1, -1])

    def frame_names(self) -> set[str]:
        return {f.name for f in self.frames} | {s.name for s in self.segments}


# --- numeric helpers ------------------------------------------------------------------------
def quat_from_z(d: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of the shortest rotation taking +z to the unit
    vectors ``d`` (shape (..., 3)); shape (..., 4). For d = −z, a half turn about x.

    >>> quat_from_z(np.array([1.0, 0.0, 0.0])).round(4) + 0.0   # a quarter turn about y
    array([[0.7071, 0.    , 0.7071, 0.    ]])
    """
    d = np.atleast_2d(np.asarray(d, float))
    # q = (1 + z·d, z × d) normalised; z × d = (−d_y, d_x, 0)
    w = 1.0 + d[..., 2]
    q = np.stack([w, -d[..., 1], d[..., 0], np.zeros_like(w)], axis=-1)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    flip = norm[..., 0] < 1e-9
    q = np.where(norm > 1e-9, q / np.where(norm > 1e-9, norm, 1.0), 0.0)
    q[flip] = (0.0, 1.0, 0.0, 0.0)
    return q


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of rotation matrices ``R`` (shape (..., 3, 3)),
    by Shepperd's method (the largest of w, x, y, z is computed from the diagonal, so no
    division by a small number).

    >>> quat_from_matrix(np.eye(3)).tolist()
    [1.0, 0.0, 0.0, 0.0]
    """
    R = np.asarray(R, float)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    tr = m00 + m11 + m22
    cand = np.stack([tr, m00, m11, m22], axis=-1)
    k = np.argmax(cand, axis=-1)
    q = np.empty((*R.shape[:-2], 4))
    # w largest
    s = np.sqrt(np.maximum(1.0 + tr, 1e-12)) * 2
    qw = np.stack(
        [
            s / 4,
            (R[..., 2, 1] - R[..., 1, 2]) / s,
            (R[..., 0, 2] - R[..., 2, 0]) / s,
            (R[..., 1, 0] - R[..., 0, 1]) / s,
        ],
        axis=-1,
    )
    s = np.sqrt(np.maximum(1.0 + m00 - m11 - m22, 1e-12)) * 2
    qx = np.stack(
        [
            (R[..., 2, 1] - R[..., 1, 2]) / s,
            s / 4,
            (R[..., 0, 1] + R[..., 1, 0]) / s,
            (R[..., 0, 2] + R[..., 2, 0]) / s,
        ],
        axis=-1,
    )
    s = np.sqrt(np.maximum(1.0 + m11 - m00 - m22, 1e-12)) * 2
    qy = np.stack(
        [
            (R[..., 0, 2] - R[..., 2, 0]) / s,
            (R[..., 0, 1] + R[..., 1, 0]) / s,
            s / 4,
            (R[..., 1, 2] + R[..., 2, 1]) / s,
        ],
        axis=-1,
    )
    s = np.sqrt(np.maximum(1.0 + m22 - m00 - m11, 1e-12)) * 2
    qz = np.stack(
        [
            (R[..., 1, 0] - R[..., 0, 1]) / s,
            (R[..., 0, 2] + R[..., 2, 0]) / s,
            (R[..., 1, 2] + R[..., 2, 1]) / s,
            s / 4,
        ],
        axis=-1,
    )
    q = np.choose(k[..., None], [qw, qx, qy, qz]) if q.ndim > 1 else [qw, qx, qy, qz][int(k)]
    q = q * np.where(q[..., :1] < 0, -1.0, 1.0)  # w ≥ 0: one quaternion per rotation
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def equivalent_box(mass: float, inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The solid box with the same mass and inertia about its centre: side lengths along
    the principal axes and ``R_body_principal`` (columns: principal axes).

    A box of sides a, b, c has I₁ = m (b² + c²)/12, … so a² = 6 (I₂ + I₃ − I₁)/m, …
    Inertias that violate the triangle inequality (no real body) are drawn as 2 cm plates.

    >>> sides, _ = equivalent_box(12.0, np.diag([2.0, 5.0, 5.0]))   # 1 × 2 × 2 box
    >>> sides.round(6).tolist()
    [2.0, 1.0, 1.0]
    """
    inertia = 0.5 * (inertia + inertia.T)
    moments, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1  # a rotation, not a reflection
    total = moments.sum()
    sq = 6.0 * (total - 2.0 * moments) / max(mass, 1e-9)
    sides = np.sqrt(np.clip(sq, 0.02**2, None))
    # eigh sorts the moments ascending; keep them in body order where possible
    return sides, axes


# --- compiled form --------------------------------------------------------------------------
@dataclass
class ScenePose:
    """The pose of one state (system coordinates): frame → (position, wxyz); segment →
    (position, wxyz, length); arrow → (start, end) or ``None`` when too short to draw."""

    frames: dict[str, tuple[np.ndarray, np.ndarray]]
    segments: dict[str, tuple[np.ndarray, np.ndarray, float]]
    arrows: dict[str, tuple[np.ndarray, np.ndarray] | None]
    trace: np.ndarray | None
    rounded: bool = False
    """True when the values are already rounded to what a viewer shows (they are then
    compared and sent as they are)."""


@dataclass
class BatchPose:
    """Poses of N states at once; :meth:`row` picks one as a :class:`ScenePose`."""

    frame_names: tuple[str, ...]
    frame_position: np.ndarray  # (F, N, 3)
    frame_wxyz: np.ndarray  # (F, N, 4)
    segment_names: tuple[str, ...]
    segment_position: np.ndarray  # (S, N, 3)
    segment_wxyz: np.ndarray  # (S, N, 4)
    segment_length: np.ndarray  # (S, N)
    arrow_names: tuple[str, ...]
    arrow_start: np.ndarray  # (A, N, 3)
    arrow_end: np.ndarray  # (A, N, 3)
    arrow_visible: np.ndarray  # (A, N)
    trace: np.ndarray | None  # (N, 3)
    is_rounded: bool = False

    def rounded(self, decimals: int) -> BatchPose:
        """The same poses rounded to ``decimals`` — one numpy call per array for the whole
        batch, instead of rounding each value of each row in Python."""
        r = partial(np.round, decimals=decimals)
        return BatchPose(
            self.frame_names,
            r(self.frame_position),
            r(self.frame_wxyz),
            self.segment_names,
            r(self.segment_position),
            r(self.segment_wxyz),
            r(self.segment_length),
            self.arrow_names,
            r(self.arrow_start),
            r(self.arrow_end),
            self.arrow_visible,
            self.trace,
            True,
        )

    def row(self, i: int) -> ScenePose:
        return ScenePose(
            frames={
                n: (self.frame_position[k, i], self.frame_wxyz[k, i])
                for k, n in enumerate(self.frame_names)
            },
            segments={
                n: (
                    self.segment_position[k, i],
                    self.segment_wxyz[k, i],
                    float(self.segment_length[k, i]),
                )
                for k, n in enumerate(self.segment_names)
            },
            arrows={
                n: (self.arrow_start[k, i], self.arrow_end[k, i])
                if self.arrow_visible[k, i]
                else None
                for k, n in enumerate(self.arrow_names)
            },
            trace=None if self.trace is None else self.trace[i],
            rounded=self.is_rounded,
        )


@dataclass
class SceneGeometry:
    """Sizes and local poses of every shape at one parameter vector: :attr:`Shape.key` →
    (size tuple, local position, local wxyz)."""

    shapes: dict[str, tuple[tuple[float, ...], np.ndarray, np.ndarray]]


def _stack(values: Sequence, n: int) -> np.ndarray:
    """The lambdified entries (numbers or arrays of shape (n,)) as one (E, n) array."""
    out = np.empty((len(values), n))
    for k, x in enumerate(values):
        out[k] = x
    return out


@dataclass
class CompiledScene:
    """A :class:`SceneDescription` with its expressions lambdified (numpy, CSE)."""

    desc: SceneDescription
    _pose_fn: object = field(init=False, repr=False)
    _geom_fn: object = field(init=False, repr=False)

    def __post_init__(self) -> None:
        d = self.desc
        pose_exprs: list[sp.Expr] = []
        for f in d.frames:
            pose_exprs += list(f.position)
            R = f.rotation if f.rotation is not None else sp.eye(3)
            pose_exprs += [R[i, j] for i in range(3) for j in range(3)]
        for s in d.segments:
            pose_exprs += [*s.start, *s.end]
        for a in d.arrows:
            pose_exprs += [*a.origin, *a.vector]
        if d.trace is not None:
            pose_exprs += list(d.trace)
        args = (*d.q, *d.v, *d.u, *d.params)
        self._pose_fn = sp.lambdify(args, pose_exprs, modules="numpy", cse=True, dummify=True)
        geom_exprs: list[sp.Expr] = []
        for sh in d.shapes:
            geom_exprs += [*sh.size, *sh.position, *sh.axis]
        self._geom_fn = sp.lambdify(d.params, geom_exprs, modules="numpy", cse=True, dummify=True)

    @property
    def n_pose_entries(self) -> int:
        d = self.desc
        return (
            12 * len(d.frames) + 6 * len(d.segments) + 6 * len(d.arrows) + 3 * (d.trace is not None)
        )

    def pose(self, q, v, u, params) -> BatchPose:
        """Poses of N states: q (N, nq), v (N, n), u (N, m), params (N, P) or (P,)."""
        d = self.desc
        q = np.atleast_2d(np.asarray(q, float))
        N = q.shape[0]
        v = np.broadcast_to(
            np.asarray(v, float).reshape(-1, len(d.v)) if d.v else np.zeros((N, 0)), (N, len(d.v))
        )
        u = np.asarray(u, float).reshape(-1, len(d.u)) if d.u else np.zeros((N, 0))
        u = np.broadcast_to(u, (N, len(d.u)))
        p = np.broadcast_to(np.asarray(params, float), (N, len(d.params)))
        with np.errstate(all="ignore"):
            vals = self._pose_fn(*q.T, *v.T, *u.T, *p.T)  # type: ignore[operator]
        E = _stack(vals, N)
        k = 0
        F = len(d.frames)
        fp = np.empty((F, N, 3))
        R = np.empty((F, N, 3, 3))
        for i in range(F):
            fp[i] = E[k : k + 3].T
            R[i] = E[k + 3 : k + 12].T.reshape(N, 3, 3)
            k += 12
        fw = quat_from_matrix(R) if F else np.empty((0, N, 4))  # all frames in one go
        S = len(d.segments)
        sp_, sw, sl = np.empty((S, N, 3)), np.empty((S, N, 4)), np.empty((S, N))
        for i in range(S):
            a, b = E[k : k + 3].T, E[k + 3 : k + 6].T
            diff = b - a
            length = np.linalg.norm(diff, axis=-1)
            direction = diff / np.where(length > 1e-12, length, 1.0)[:, None]
            direction[length <= 1e-12] = (0.0, 0.0, 1.0)
            sp_[i], sw[i], sl[i] = a, quat_from_z(direction), length
            k += 6
        A = len(d.arrows)
        ast, aen, avis = np.empty((A, N, 3)), np.empty((A, N, 3)), np.empty((A, N), bool)
        for i, arrow in enumerate(d.arrows):
            o, vec = E[k : k + 3].T, E[k + 3 : k + 6].T * arrow.scale
            ast[i], aen[i] = o, o + vec
            avis[i] = np.linalg.norm(vec, axis=-1) > 1e-3
            k += 6
        trace = E[k : k + 3].T.copy() if d.trace is not None else None
        return BatchPose(
            tuple(f.name for f in d.frames),
            fp,
            fw,
            tuple(s.name for s in d.segments),
            sp_,
            sw,
            sl,
            tuple(a.name for a in d.arrows),
            ast,
            aen,
            avis,
            trace,
        )

    def geometry(self, params) -> SceneGeometry:
        """Sizes and local poses of the shapes at one parameter vector."""
        p = np.asarray(params, float)
        vals = [float(x) for x in self._geom_fn(*p)]  # type: ignore[operator]
        out = {}
        k = 0
        for sh in self.desc.shapes:
            n = len(sh.size)
            size = tuple(vals[k : k + n])
            pos = np.array(vals[k + n : k + n + 3])
            axis = np.array(vals[k + n + 3 : k + n + 6])
            k += n + 6
            if sh.kind == "inertia_box":
                m = size[0]
                Ixx, Iyy, Izz, Ixy, Iyz, Ixz = size[1:]
                inertia = np.array([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])
                sides, axes = equivalent_box(m, inertia)
                out[sh.key] = (tuple(float(s) for s in sides), pos, quat_from_matrix(axes))
                continue
            size = tuple(float(np.clip(s, 0.003, 50.0)) for s in size)
            norm = np.linalg.norm(axis)
            wxyz = quat_from_z(axis / norm)[0] if norm > 1e-12 else np.array([1.0, 0, 0, 0])
            out[sh.key] = (size, pos, wxyz)
        return SceneGeometry(out)

    # --- dragging -------------------------------------------------------------------------
    @cached_property
    def _drag_fns(self) -> dict[str, tuple[object, object, tuple[int, ...]]]:
        d = self.desc
        out = {}
        args = (*d.q, *d.params)
        for drag in d.drags:
            point = sp.Matrix(drag.point)
            J = point.jacobian([d.q[i] for i in drag.coordinates])
            f = sp.lambdify(args, list(point), modules="numpy", cse=True, dummify=True)
            fj = sp.lambdify(args, list(J), modules="numpy", cse=True, dummify=True)
            out[drag.shape] = (f, fj, drag.coordinates)
        return out

    def draggable(self, shape: str) -> bool:
        return any(dr.shape == shape for dr in self.desc.drags)

    def drag_point(self, shape: str, q, params) -> np.ndarray:
        f, _, _ = self._drag_fns[shape]
        return np.array(f(*np.asarray(q, float), *np.asarray(params, float)), float)  # type: ignore[operator]

    def solve_drag(self, shape: str, target, q, params, *, iterations: int = 30) -> np.ndarray:
        """The coordinates that put the grabbed point nearest to ``target`` (system
        coordinates), changing only the drag's coordinates: damped least squares
        ``Δq = Jᵀ (J Jᵀ + λ² 1)⁻¹ e`` on the point's Jacobian, from the current q (so
        an arm keeps its elbow up or down). Unreachable targets give the nearest pose."""
        f, fj, idx = self._drag_fns[shape]
        q = np.array(q, float)
        p = np.asarray(params, float)
        target = np.asarray(target, float)
        lam2 = 1e-4
        for _ in range(iterations):
            point = np.array(f(*q, *p), float)  # type: ignore[operator]
            e = target - point
            if np.linalg.norm(e) < 1e-6:
                break
            J = np.array(fj(*q, *p), float).reshape(3, len(idx))  # type: ignore[operator]
            dq = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(3), e)
            step = np.linalg.norm(dq)
            if step > 0.5:  # keep each step inside the region where J is a good model
                dq *= 0.5 / step
            q[list(idx)] += dq
            if step < 1e-9:
                break
        return q


def compile_scene(desc: SceneDescription) -> CompiledScene:
    """Lambdify a description once (cheap: the expressions are the kinematics only)."""
    return CompiledScene(desc)


# --- descriptions of the built-in systems ----------------------------------------------------
def _sym(spec: SystemSpec, name: str) -> sp.Symbol:
    return spec.parameter(name).symbol


def _default(spec: SystemSpec, name: str) -> float:
    return spec.parameter(name).default


def _body(spec: SystemSpec, name: str):
    for b in spec.bodies:
        if b.name == name:
            return b
    raise KeyError(f"{spec.id} has no body {name!r}")


def _body_frame(spec: SystemSpec, name: str) -> FrameSpec:
    b = _body(spec, name)
    return FrameSpec(name, _v(*b.position), b.rotation)


def _point_radius(m: sp.Expr) -> sp.Expr:
    """Sphere radius ∝ m^(1/3): the size of a ball of constant density."""
    return MASS_RADIUS * sp.cbrt(m)


def _aside(center: Sequence[float], reach: float, planar: bool) -> tuple[float, float, float]:
    """A point beside the system, to the right of the viewer and a little up: where the
    gravity arrow stands clear of the motion (the camera looks along −z of a planar
    system, from (+x, −y) onto a 3D one)."""
    cx, cy, cz = center
    if planar:
        return (cx + 0.45 * reach, cy + 0.25 * reach, 0.0)
    return (cx + 0.36 * reach, cy + 0.29 * reach, cz + 0.3 * reach)


def _gravity_arrow(spec: SystemSpec, at: Sequence[float], scale: float = GRAVITY_SCALE) -> Arrow:
    g = spec.gravity if spec.gravity is not None else sp.Integer(0)
    down = [-c for c in spec.up]
    return Arrow("gravity", _v(*at), _v(*(g * c for c in down)), GRAVITY, scale, "gravity")


def _inputs_as_forces(spec: SystemSpec, origin: Expr3, direction: Expr3, k: int = 0) -> Arrow:
    u = spec.u[k]
    return Arrow(
        f"input_{u.name}", origin, _v(*(u * c for c in direction)), FORCE, FORCE_SCALE, "force"
    )


def _base(spec, q, v, **kw) -> dict:
    return dict(
        system_id=spec.id,
        q=spec.q,
        v=v,
        u=spec.u,
        params=spec.params,
        up=spec.up,
        camera=spec.camera,
        units=tuple(c.unit for c in spec.coordinates),
        **kw,
    )


def _falling_mass(spec: SystemSpec, v) -> SceneDescription:
    m = _sym(spec, "m")
    b = _body(spec, "mass")
    return SceneDescription(
        **_base(spec, spec.q, v),
        frames=(_body_frame(spec, "mass"),),
        shapes=(
            Shape("rail", "", "cylinder", (0.01, 4.0), RAIL, _v(0, 0, 1.0), role="rail"),
            Shape("ball", "mass", "sphere", (_point_radius(m),), MASS, role="mass"),
        ),
        arrows=(
            _inputs_as_forces(spec, b.position, Z_AXIS),
            _gravity_arrow(spec, _aside((0.0, 0.0, 1.0), 2.5, False)),
        ),
        trace=None,
        drags=(Drag("mass/ball", _v(*b.position), (0,)),),
        reach=2.5,
        center=(0.0, 0.0, 1.0),
    )


def _inverted_pendulum(spec: SystemSpec, v) -> SceneDescription:
    m = _sym(spec, "m")
    bob = _body(spec, "bob")
    l0 = _default(spec, "l")
    return SceneDescription(
        **_base(spec, spec.q, v),
        frames=(_body_frame(spec, "bob"),),
        segments=(SegmentSpec("rod", ZERO3, _v(*bob.position)),),
        shapes=(
            Shape("pivot", "", "cylinder", (0.03, 0.08), JOINT, role="joint"),
            Shape("base", "", "box", (0.3, 0.04, 0.1), RAIL, _v(0, -0.05, 0), role="base"),
            Shape("rod", "rod", "rod", (0.012,), LINK, role="link"),
            Shape("ball", "bob", "sphere", (_point_radius(m),), MASS, role="mass"),
        ),
        arrows=(
            _inputs_as_forces(spec, bob.position, X_AXIS),
            _gravity_arrow(spec, _aside((0.0, 0.3 * l0, 0.0), 2.2 * l0, True)),
        ),
        trace=_v(*bob.position),
        drags=(Drag("bob/ball", _v(*bob.position), (0,)),),
        reach=2.2 * l0,
        center=(0.0, 0.3 * l0, 0.0),
        planar=True,
    )


def _cartpole(spec: SystemSpec, v) -> SceneDescription:
    M, m = _sym(spec, "M"), _sym(spec, "m")
    cart, bob = _body(spec, "cart"), _body(spec, "bob")
    s = sp.cbrt(M)  # the cart grows with its mass, as a box of constant density
    return SceneDescription(
        **_base(spec, spec.q, v),
        frames=(_body_frame(spec, "cart"), _body_frame(spec, "bob")),
        segments=(SegmentSpec("pole", _v(*cart.position), _v(*bob.position)),),
        shapes=(
            Shape("rail", "", "cylinder", (0.01, 6.0), RAIL, _v(0, -0.09 * 1, 0), X_AXIS, "rail"),
            Shape("body", "cart", "box", (0.3 * s, 0.15 * s, 0.15 * s), CART, role="cart"),
            Shape("hinge", "cart", "cylinder", (0.02, 0.18 * s), JOINT, role="joint"),
            Shape("pole", "pole", "rod", (0.01,), LINK, role="link"),
            Shape("ball", "bob", "sphere", (_point_radius(m),), MASS, role="mass"),
        ),
        arrows=(
            _inputs_as_forces(spec, cart.position, X_AXIS),
            _gravity_arrow(spec, _aside((0.0, 0.2, 0.0), 2.5, True)),
        ),
        trace=_v(*bob.position),
        drags=(
            Drag("cart/body", _v(*cart.position), (0,)),
            Drag("bob/ball", _v(*bob.position), (1,)),
        ),
        reach=2.5,
        center=(0.0, 0.2, 0.0),
        planar=True,
    )


def _cartesian2(spec: SystemSpec, v) -> SceneDescription:
    m1, m2 = _sym(spec, "m1"), _sym(spec, "m2")
    b1, b2 = _body(spec, "link1"), _body(spec, "link2")
    arm = 1.2  # drawn length of the horizontal link (it does not enter the dynamics)
    s1, s2 = sp.cbrt(m1), sp.cbrt(m2)
    return SceneDescription(
        **_base(spec, spec.q, v),
        frames=(_body_frame(spec, "link1"), _body_frame(spec, "link2")),
        shapes=(
            Shape("column", "", "box", (0.06, 0.06, 3.0), RAIL, _v(0, 0, 1.0), role="rail"),
            Shape("carriage", "link1", "box", (0.16 * s1, 0.16 * s1, 0.2 * s1), CART, role="link"),
            Shape(
                "beam",
                "link2",
                "box",
                (arm, 0.05 * s2, 0.05 * s2),
                LINK,
                _v(-arm / 2, 0, 0),
                role="link",
            ),
            Shape("tool", "link2", "sphere", (0.05,), MASS, role="tool"),
        ),
        arrows=(
            _inputs_as_forces(spec, b1.position, Z_AXIS, 0),
            _inputs_as_forces(spec, b2.position, X_AXIS, 1),
            _gravity_arrow(spec, _aside((0.3, 0.0, 1.0), 2.5, False)),
        ),
        trace=_v(*b2.position),
        drags=(
            Drag("link2/tool", _v(*b2.position), (0, 1)),
            Drag("link1/carriage", _v(*b1.position), (0,)),
        ),
        reach=2.5,
        center=(0.3, 0.0, 1.0),
    )


def _planar_arm(spec: SystemSpec, v) -> SceneDescription:
    """planar_elbow and planar_elbow_remote: links drawn in their body frames.

    Body i's frame is at its COM with x along the link (``R = Rz(angle)``), so joint i is
    at (−lc_i, 0, 0) and the far end at (l_i − lc_i, 0, 0) in it. The cross-section
    grows with m/l (constant density).
    """
    m1, m2, l1, l2 = (_sym(spec, n) for n in ("m1", "m2", "l1", "l2"))
    lc1, lc2 = _sym(spec, "lc1"), _sym(spec, "lc2")
    w1, w2 = 0.06 * sp.sqrt(m1 / l1), 0.06 * sp.sqrt(m2 / l2)
    b1, b2 = _body(spec, "link1"), _body(spec, "link2")
    R1, R2 = sp.Matrix(b1.rotation), sp.Matrix(b2.rotation)
    p1, p2 = sp.Matrix(b1.position), sp.Matrix(b2.position)
    elbow = p1 + R1 * sp.Matrix([l1 - lc1, 0, 0])  # far end of link 1, from its own pose
    tip = p2 + R2 * sp.Matrix([l2 - lc2, 0, 0])
    tau1, tau2 = spec.u
    reach = 1.3 * (_default(spec, "l1") + _default(spec, "l2"))
    return SceneDescription(
        **_base(spec, spec.q, v),
        frames=(_body_frame(spec, "link1"), _body_frame(spec, "link2")),
        shapes=(
            Shape("base", "", "box", (0.2, 0.08, 0.1), RAIL, _v(0, -0.06, 0), role="base"),
            Shape(
                "joint1", "link1", "cylinder", (0.045, 0.12), JOINT, _v(-lc1, 0, 0), role="joint"
            ),
            Shape("bar", "link1", "box", (l1, w1, w1), LINK, _v(l1 / 2 - lc1, 0, 0)),
            Shape("com", "link1", "sphere", (0.7 * w1,), COM, role="com"),
            Shape("joint2", "link2", "cylinder", (0.04, 0.11), JOINT, _v(-lc2, 0, 0), role="joint"),
            Shape("bar", "link2", "box", (l2, w2, w2), LINK_2, _v(l2 / 2 - lc2, 0, 0)),
            Shape("com", "link2", "sphere", (0.7 * w2,), COM, role="com"),
            Shape("tip", "link2", "sphere", (0.035,), MASS, _v(l2 - lc2, 0, 0), role="tool"),
        ),
        arrows=(
            Arrow("input_" + tau1.name, ZERO3, _v(0, 0, tau1), TORQUE, FORCE_SCALE, "torque"),
            Arrow("input_" + tau2.name, _v(*elbow), _v(0, 0, tau2), TORQUE, FORCE_SCALE, "torque"),
            _gravity_arrow(spec, _aside((0.3, 0.0, 0.0), reach, True)),
        ),
        trace=_v(*tip),
        drags=(
            Drag("link2/tip", _v(*tip), (0, 1)),
            Drag("link2/joint2", _v(*elbow), (0,)),
        ),
        reach=reach,
        center=(0.3, 0.0, 0.0),
        planar=True,
    )


def _dh_chain(spec: SystemSpec, v, *, tool: float = 0.08) -> SceneDescription:
    """A standard-DH chain (the PUMA 560) drawn from its DH rows and frames.

    ``T_world_link_i`` come from :func:`lagrangelab.mechanics.kinematics.link_frames`.
    Link i is the DH row ``A_i = Rz(θ) Tz(d_i) Tx(a_i) Rx(α_i)``: a piece of length d_i
    along z_{i-1} from o_{i-1} (drawn in frame i−1), then one of length a_i along x_i
    ending at o_i (drawn in frame i, from (−a_i, 0, 0)). Joint i turns about z_{i-1}
    through o_{i-1}: a cylinder in frame i−1. For the PUMA: pedestal d1, upper arm a2,
    shoulder offset d3 (across the arm), elbow offset a3, forearm d4, spherical wrist.
    """
    from ..mechanics.kinematics import link_frames

    chain = spec.chain
    frames_T = link_frames(chain)
    names = ["base"] + [f"link{i + 1}" for i in range(chain.n)]
    base = sp.Matrix(chain.base)
    frames = [FrameSpec("base", _v(*base[:3, 3]), base[:3, :3])]
    for i, T in enumerate(frames_T):
        frames.append(FrameSpec(names[i + 1], _v(*T[:3, 3]), sp.Matrix(T[:3, :3])))
    shapes: list[Shape] = [
        Shape("floor_plate", "", "cylinder", (0.2, 0.02), RAIL, _v(0, 0, 0.01), role="base")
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
                Shape(f"d{i + 1}", prev, "cylinder", (w * 0.9, sp.Abs(d)), color, _v(0, 0, d / 2))
            )
        if a != 0:
            shapes.append(
                Shape(
                    f"a{i + 1}", cur, "box", (sp.Abs(a), w * 1.6, w * 1.2), color, _v(-a / 2, 0, 0)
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
            Arrow(f"input_{getattr(ui, 'name', i)}", _v(*o), _v(*(ui * z)), TORQUE, 0.02, "torque")
        )
    last = names[-1]
    shapes.append(
        Shape("flange", last, "cylinder", (0.03, tool), JOINT, _v(0, 0, tool / 2), role="tool")
    )
    shapes.append(Shape("tool", last, "sphere", (0.025,), MASS, _v(0, 0, tool), role="tool"))
    T6 = sp.Matrix(frames_T[-1])
    tip = T6[:3, 3] + T6[:3, 2] * tool
    arrows.append(_gravity_arrow(spec, _aside((0.2, 0.0, 0.6), 1.8, False)))
    return SceneDescription(
        **_base(spec, spec.q, v),
        frames=tuple(frames),
        shapes=tuple(shapes),
        arrows=tuple(arrows),
        trace=_v(*tip),
        drags=(Drag(f"{last}/tool", _v(*tip), tuple(range(min(3, chain.n)))),)
        if chain.n >= 3
        else (),
        reach=1.8,
        center=(0.2, 0.0, 0.6),
    )


def _poe_chain(spec: SystemSpec, v, tip_home: Sequence[sp.Expr] | None = None) -> SceneDescription:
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
        frames.append(FrameSpec(names[i], _v(*b.position), b.rotation))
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
                _v(*a),
                _v(*axis_local),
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
                    _v(*mid),
                    _v(*(e - a)),
                )
            )
        shapes.append(Shape("com", names[i], "sphere", (w * 0.8,), COM, role="com"))
        ui = spec.u[i]
        from ..mechanics.kinematics import joint_axes

        z, o = joint_axes(chain)[i]
        arrows.append(Arrow(f"input_{ui.name}", _v(*o), _v(*(ui * z)), TORQUE, 0.05, "torque"))
    tip = None
    drags: tuple[Drag, ...] = ()
    if tip_home is not None:
        last = spec.bodies[-1]
        H = sp.Matrix(chain.links[-1].joint.home)
        e = (H.inv() * sp.Matrix([*tip_home, 1]))[:3, 0]
        tip = sp.Matrix(last.position) + sp.Matrix(last.rotation) * e
        shapes.append(Shape("tool", names[-1], "sphere", (0.04,), MASS, _v(*e), role="tool"))
        drags = (Drag(f"{names[-1]}/tool", _v(*tip), tuple(range(n))),)
    shapes.append(
        Shape("floor_plate", "", "cylinder", (0.15, 0.02), RAIL, _v(0, 0, 0.01), role="base")
    )
    arrows.append(_gravity_arrow(spec, _aside((0.0, 0.4, 0.4), 1.6, False)))
    return SceneDescription(
        **_base(spec, spec.q, v),
        frames=tuple(frames),
        shapes=tuple(shapes),
        arrows=tuple(arrows),
        trace=_v(*tip) if tip is not None else None,
        drags=drags,
        reach=1.6,
        center=(0.0, 0.4, 0.4),
    )


def _mls_3link(spec: SystemSpec, v) -> SceneDescription:
    l0, l1, l2 = (_sym(spec, n) for n in ("l0", "l1", "l2"))
    # the arm's far end at θ = 0 (l2 is drawn only; it does not enter the dynamics)
    return _poe_chain(spec, v, tip_home=(0, l1 + l2, l0))


def _free_body(spec: SystemSpec, der) -> SceneDescription:
    """The free body: its pose is q itself (COM position and the quaternion of R); the
    box is the solid box of the same mass and inertia; ω_s = R ω_b and the angular
    momentum L_s = R I_b ω_b are drawn at the COM (both from the derivation's symbols)."""
    q = spec.q
    v = tuple(der.q_dot)
    R = sp.Matrix(der.body_form["rotation"])
    Ib = sp.Matrix(der.body_form["body_inertia"])
    m = _sym(spec, "m")
    p = _v(*q[:3])
    w_b = sp.Matrix(v[3:6])
    f_b = sp.Matrix(spec.u[:3])
    t_b = sp.Matrix(spec.u[3:6])
    inertia = tuple(_sym(spec, n) for n in ("Ixx", "Iyy", "Izz", "Ixy", "Iyz", "Ixz"))
    return SceneDescription(
        system_id=spec.id,
        q=q,
        v=v,
        u=spec.u,
        params=spec.params,
        up=spec.up,
        units=tuple(c.unit for c in spec.coordinates),
        frames=(FrameSpec("body", p, R),),
        shapes=(
            Shape("box", "body", "inertia_box", (m, *inertia), LINK_2, role="link", opacity=0.85),
            Shape("axes", "body", "axes", (0.3,), JOINT, role="frame"),
        ),
        arrows=(
            Arrow("omega", p, _v(*(R * w_b)), OMEGA, 0.25, "omega"),
            Arrow("momentum", p, _v(*(R * Ib * w_b)), MOMENTUM, 1.0, "momentum"),
            Arrow("input_force", p, _v(*(R * f_b)), FORCE, 0.1, "force"),
            Arrow("input_torque", p, _v(*(R * t_b)), TORQUE, 0.3, "torque"),
            _gravity_arrow(spec, _aside((0.0, 0.0, 0.0), 2.2, False)),
        ),
        trace=p,
        reach=2.2,
        center=(0.0, 0.0, 0.0),
    )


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


def _declared(spec: SystemSpec, v) -> SceneDescription:
    """A system whose file declares its shapes (``visual:`` in YAML): spheres and boxes
    at points, rods between points; the trace follows the last body."""
    frames, shapes, segments = [], [], []
    for k, vis in enumerate(spec.visual):
        color = vis.color or (MASS if vis.kind == "sphere" else LINK)
        if vis.kind == "rod":
            seg = f"seg{k}_{vis.name}"
            segments.append(SegmentSpec(seg, _v(*vis.start), _v(*vis.end)))
            shapes.append(Shape(vis.name, seg, "rod", vis.size, color))
            continue
        frame = f"at{k}_{vis.name}"
        rotation = None
        if vis.angle is not None:
            c, s_ = sp.cos(vis.angle), sp.sin(vis.angle)
            rotation = sp.Matrix([[c, -s_, 0], [s_, c, 0], [0, 0, 1]])
        frames.append(FrameSpec(frame, _v(*vis.at), rotation))
        role = "mass" if vis.kind == "sphere" else "link"
        shapes.append(Shape(vis.name, frame, vis.kind, vis.size, color, role=role))
    planar = spec.up == (0.0, 1.0, 0.0)
    last = spec.bodies[-1].position if spec.bodies else None
    points = [p for vis in spec.visual for p in (vis.at, vis.start, vis.end) if p is not None]
    center, reach = _extent(spec, [*points, *(b.position for b in spec.bodies)])
    return SceneDescription(
        **_base(spec, spec.q, v),
        frames=tuple(frames),
        segments=tuple(segments),
        shapes=tuple(shapes),
        # the arrow of g in proportion to the drawing (GRAVITY_SCALE suits a 3 m view)
        arrows=(_gravity_arrow(spec, _aside(center, reach, planar), GRAVITY_SCALE * reach / 3),),
        trace=_v(*last) if last is not None else None,
        reach=reach,
        center=center,
        planar=planar,
    )


def _generic(spec: SystemSpec, v) -> SceneDescription:
    """Any other system with bodies: a sphere per point mass, axes for rigid bodies, and
    a rod from the origin through the bodies in order."""
    if spec.visual:
        return _declared(spec, v)
    frames, shapes, segments = [], [], []
    prev = ZERO3
    for b in spec.bodies:
        frames.append(FrameSpec(b.name, _v(*b.position), b.rotation))
        if b.inertia is None:
            shapes.append(
                Shape("ball", b.name, "sphere", (_point_radius(b.mass),), MASS, role="mass")
            )
        else:
            shapes.append(Shape("axes", b.name, "axes", (0.15,), JOINT, role="frame"))
            shapes.append(Shape("com", b.name, "sphere", (0.03,), COM, role="com"))
        segments.append(SegmentSpec(f"rod_{b.name}", prev, _v(*b.position)))
        shapes.append(Shape(f"rod_{b.name}", f"rod_{b.name}", "rod", (0.01,), LINK))
        prev = _v(*b.position)
    last = spec.bodies[-1].position if spec.bodies else None
    return SceneDescription(
        **_base(spec, spec.q, v),
        frames=tuple(frames),
        segments=tuple(segments),
        shapes=tuple(shapes),
        arrows=(_gravity_arrow(spec, _aside((0.0, 0.0, 0.0), 3.0, spec.up == (0.0, 1.0, 0.0))),),
        trace=_v(*last) if last is not None else None,
        reach=3.0,
        planar=spec.up == (0.0, 1.0, 0.0),
    )


_BUILDERS = {
    "falling_mass": _falling_mass,
    "inverted_pendulum": _inverted_pendulum,
    "cartpole": _cartpole,
    "cartesian2": _cartesian2,
    "planar_elbow": _planar_arm,
    "planar_elbow_remote": _planar_arm,
    "mls_3link": _mls_3link,
}


def describe(der) -> SceneDescription:
    """The visual description of a derived system (see the module doc).

    Built-in systems have a hand-chosen layout (which shapes, colours, which body a
    student may drag); their geometry always comes from the spec's kinematics. Other
    systems get :func:`_generic` (DH chains: the DH drawing).
    """
    spec: SystemSpec = der.spec
    if spec.kind == "free_body":
        return _free_body(spec, der)
    v = tuple(der.q_dot)
    build = _BUILDERS.get(spec.id)
    if build is not None:
        return build(spec, v)
    chain = spec.chain
    if chain is not None and getattr(chain, "convention", None) == "dh":
        return _dh_chain(spec, v)
    if chain is not None and getattr(chain, "convention", None) == "poe":
        return _poe_chain(spec, v)
    return _generic(spec, v)
