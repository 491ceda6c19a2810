"""A scene description compiled: its expressions lambdified once (numpy, CSE), evaluated
for a batch of states at once (leading dimension N).

:meth:`CompiledScene.pose` gives the frames', segments' and arrows' poses of N states,
:meth:`CompiledScene.geometry` the shapes' sizes at one parameter vector, and
:meth:`CompiledScene.solve_drag` the coordinates that put a grabbed point where the
student drags it.

>>> import lagrangelab as ll
>>> from lagrangelab.scenes.description import describe
>>> der = ll.derive(ll.load_system("inverted_pendulum"))
>>> scene = compile_scene(describe(der))
>>> pose = scene.pose([[0.0]], [[0.0]], [[0.0]], [der.spec.defaults()[k] for k in "mlg"])
>>> pose.row(0).frames["bob"][0].round(6).tolist() == [0, 1, 0]   # (−l sin θ, l cos θ, 0)
True
>>> round(pose.row(0).segments["rod"][2], 6)                 # the rod is l long
1.0
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property, partial

import numpy as np
import sympy as sp

from .description import SceneDescription
from .rotations import equivalent_box, quat_from_matrix, quat_from_z

__all__ = ["BatchPose", "CompiledScene", "SceneGeometry", "ScenePose", "compile_scene"]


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
        for f in d.look.frames:
            pose_exprs += list(f.position)
            R = f.rotation if f.rotation is not None else sp.eye(3)
            pose_exprs += [R[i, j] for i in range(3) for j in range(3)]
        for s in d.look.segments:
            pose_exprs += [*s.start, *s.end]
        for a in d.look.arrows:
            pose_exprs += [*a.origin, *a.vector]
        if d.look.trace is not None:
            pose_exprs += list(d.look.trace)
        args = (*d.q, *d.v, *d.u, *d.params)
        self._pose_fn = sp.lambdify(args, pose_exprs, modules="numpy", cse=True, dummify=True)
        geom_exprs: list[sp.Expr] = []
        for sh in d.look.shapes:
            geom_exprs += [*sh.size, *sh.position, *sh.axis]
        self._geom_fn = sp.lambdify(d.params, geom_exprs, modules="numpy", cse=True, dummify=True)

    @property
    def n_pose_entries(self) -> int:
        d = self.desc
        return (
            12 * len(d.look.frames)
            + 6 * len(d.look.segments)
            + 6 * len(d.look.arrows)
            + 3 * (d.look.trace is not None)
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
        F = len(d.look.frames)
        fp = np.empty((F, N, 3))
        R = np.empty((F, N, 3, 3))
        for i in range(F):
            fp[i] = E[k : k + 3].T
            R[i] = E[k + 3 : k + 12].T.reshape(N, 3, 3)
            k += 12
        fw = quat_from_matrix(R) if F else np.empty((0, N, 4))  # all frames in one go
        S = len(d.look.segments)
        sp_, sw, sl = np.empty((S, N, 3)), np.empty((S, N, 4)), np.empty((S, N))
        for i in range(S):
            a, b = E[k : k + 3].T, E[k + 3 : k + 6].T
            diff = b - a
            length = np.linalg.norm(diff, axis=-1)
            direction = diff / np.where(length > 1e-12, length, 1.0)[:, None]
            direction[length <= 1e-12] = (0.0, 0.0, 1.0)
            sp_[i], sw[i], sl[i] = a, quat_from_z(direction), length
            k += 6
        A = len(d.look.arrows)
        ast, aen, avis = np.empty((A, N, 3)), np.empty((A, N, 3)), np.empty((A, N), bool)
        for i, arrow in enumerate(d.look.arrows):
            o, vec = E[k : k + 3].T, E[k + 3 : k + 6].T * arrow.scale
            ast[i], aen[i] = o, o + vec
            avis[i] = np.linalg.norm(vec, axis=-1) > 1e-3
            k += 6
        trace = E[k : k + 3].T.copy() if d.look.trace is not None else None
        return BatchPose(
            tuple(f.name for f in d.look.frames),
            fp,
            fw,
            tuple(s.name for s in d.look.segments),
            sp_,
            sw,
            sl,
            tuple(a.name for a in d.look.arrows),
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
        for sh in self.desc.look.shapes:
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
        for drag in d.look.drags:
            point = sp.Matrix(drag.point)
            J = point.jacobian([d.q[i] for i in drag.coordinates])
            f = sp.lambdify(args, list(point), modules="numpy", cse=True, dummify=True)
            fj = sp.lambdify(args, list(J), modules="numpy", cse=True, dummify=True)
            out[drag.shape] = (f, fj, drag.coordinates)
        return out

    def draggable(self, shape: str) -> bool:
        return any(dr.shape == shape for dr in self.desc.look.drags)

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
