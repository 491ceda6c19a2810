"""Where the camera stands: a view that holds the system's whole reachable workspace.

The workspace is sampled, not guessed: the body points of :class:`CompiledScene` (the
moving frames' origins, both ends of every segment, the trace point, the base at the
origin) are evaluated over a grid of states that covers the coordinates' ranges — a
revolute joint all the way round, a prismatic one over the page's initial-state range
(±2 m) — at the *current* parameters, so a 3 m pendulum or a PUMA with a 3 m upper arm
is framed as well as the defaults are.

Given a viewing direction (planar systems from the front and a little above, spatial ones
from the front right and above), :func:`frame` centres the points in the picture and
moves the camera back just far enough that every point, with a margin, projects inside
the view frustum of a perspective camera with vertical field of view ``fov`` and the
canvas's ``aspect``:

    |x_i| + pad ≤ k · (d + z_i) · tan(fov_h / 2),   |y_i| + pad ≤ k · (d + z_i) · tan(fov / 2)

for each point i in camera axes (x right, y up, z away from the camera, relative to the
look-at point), with tan(fov_h / 2) = aspect · tan(fov / 2); the smallest such distance d
is the camera's (a closed form per point, then the maximum).

>>> import lagrangelab as ll
>>> from lagrangelab.scenes import compile_scene, describe
>>> scene = compile_scene(describe(ll.derive(ll.load_system("inverted_pendulum"))))
>>> f = frame(scene, [1.0, 1.0, 9.81], aspect=1.5)
>>> bool(f.visible(f.to_world(workspace_points(scene, [1.0, 1.0, 9.81]))).all())
True
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .compiled import CompiledScene

__all__ = [
    "DEFAULT_FOV",
    "Framing",
    "coordinate_ranges",
    "frame",
    "rotation_matrix",
    "workspace_points",
]

DEFAULT_FOV = math.radians(50.0)
"""Vertical field of view (rad): narrower than three.js's 75°, so less distortion."""
FILL = 0.88
"""The points fill at most this fraction of the half-width and half-height of the view."""
LINEAR_RANGE = 2.0
"""A prismatic coordinate's sampled range (m): the page's initial-state sliders' ±2 m."""
MAX_STATES = 4096
"""States sampled at most (one batched evaluation of the kinematics)."""
PLANAR_FROM = (0.0, -1.05, 0.12)
"""Where the camera stands, seen from the look-at point, for a planar system (world
axes, z up): in front of the plane, a little above."""
SPATIAL_FROM = (0.6, -0.75, 0.45)
"""… for a spatial system: front right, above."""


def rotation_matrix(wxyz: Sequence[float]) -> np.ndarray:
    """The rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = wxyz
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def coordinate_ranges(units: Sequence[str]) -> list[tuple[float, float]]:
    """The range each coordinate is sampled over, from its unit: an angle all the way
    round, a length ±2 m, a dimensionless one (a quaternion's component) ±1."""
    out = []
    for unit in units:
        if unit == "rad":
            out.append((-math.pi, math.pi))
        elif unit == "m":
            out.append((-LINEAR_RANGE, LINEAR_RANGE))
        else:
            out.append((-1.0, 1.0))
    return out


def _states(ranges: list[tuple[float, float]], limit: int = MAX_STATES) -> np.ndarray:
    """A grid over the ranges, as fine as ``limit`` states allow (at least the two ends
    and the middle of each coordinate; an angle at multiples of 2π/k, which include the
    quarter turns where a chain is stretched along an axis)."""
    n = len(ranges)
    if n == 0:
        return np.zeros((1, 0))
    k = max(3, int(limit ** (1.0 / n)))
    axes = []
    for lo, hi in ranges:
        if math.isclose(hi - lo, 2 * math.pi):  # a full turn: −π … π without repeating π
            k4 = max(4, k - k % 4)
            axes.append(np.linspace(lo, hi, k4, endpoint=False))
        else:
            axes.append(np.linspace(lo, hi, k))
    return np.array(list(itertools.product(*axes)), float)


def workspace_points(
    scene: CompiledScene, params: Sequence[float], units: Sequence[str] | None = None
) -> np.ndarray:
    """The body points of ``scene`` over its sampled workspace at ``params``, in system
    coordinates, shape (K, 3): the origin (the base), every moving frame's origin, both
    ends of every segment and the trace point, at every sampled state.

    ``units`` are the coordinates' units (default: the system's own, from its spec)."""
    d = scene.desc
    if units is None:
        units = _units(scene)
    q = _states(coordinate_ranges(units))
    N = len(q)
    pose = scene.pose(q, np.zeros((N, len(d.v))), np.zeros((N, len(d.u))), params)
    parts = [np.zeros((1, 3))]
    parts += [pose.frame_position.reshape(-1, 3), pose.segment_position.reshape(-1, 3)]
    if len(d.look.segments):  # the segments' far ends: start + length · its z axis
        z = rotation_matrix(np.moveaxis(pose.segment_wxyz, -1, 0))[:, 2]
        ends = pose.segment_position + np.moveaxis(z, 0, -1) * pose.segment_length[..., None]
        parts.append(ends.reshape(-1, 3))
    if pose.trace is not None:
        parts.append(pose.trace)
    pts = np.concatenate(parts)
    return pts[np.all(np.isfinite(pts), axis=1)]


def _units(scene: CompiledScene) -> list[str]:
    d = scene.desc
    return list(d.units) if len(d.units) == len(d.q) else ["rad"] * len(d.q)


@dataclass(frozen=True)
class Framing:
    """A camera in viser's world (z up): ``position``, ``look_at``, vertical ``fov`` (rad)
    for a canvas of ``aspect`` = width / height."""

    position: np.ndarray
    look_at: np.ndarray
    fov: float
    aspect: float
    root: np.ndarray
    """R_world_system: system coordinates → viser's world."""

    def to_world(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(points, float) @ self.root.T

    def project(self, world: np.ndarray) -> np.ndarray:
        """Normalized device coordinates (x, y in [−1, 1] inside the view) and the depth
        in front of the camera, shape (K, 3): what three.js's perspective camera does."""
        f = self.look_at - self.position
        f = f / np.linalg.norm(f)
        right = np.cross(f, (0.0, 0.0, 1.0))
        right /= np.linalg.norm(right)
        up = np.cross(right, f)
        rel = np.asarray(world, float) - self.position
        depth = rel @ f
        t = math.tan(self.fov / 2)
        with np.errstate(divide="ignore", invalid="ignore"):
            x = (rel @ right) / (depth * t * self.aspect)
            y = (rel @ up) / (depth * t)
        return np.stack([x, y, depth], axis=1)

    def visible(self, world: np.ndarray) -> np.ndarray:
        """Which points lie inside the view frustum (in front of the camera, inside the
        picture)."""
        ndc = self.project(world)
        return (ndc[:, 2] > 0) & (np.abs(ndc[:, 0]) <= 1) & (np.abs(ndc[:, 1]) <= 1)

    def close_to(self, other: Framing | None, tol: float = 0.03) -> bool:
        """Nearly the same view (a re-frame would only jolt the picture)."""
        if other is None:
            return False
        scale = max(np.linalg.norm(self.position - self.look_at), 1e-6)
        return bool(
            np.linalg.norm(self.position - other.position) <= tol * scale
            and np.linalg.norm(self.look_at - other.look_at) <= tol * scale
        )


def frame(
    scene: CompiledScene,
    params: Sequence[float],
    *,
    aspect: float = 4 / 3,
    fov: float = DEFAULT_FOV,
    units: Sequence[str] | None = None,
) -> Framing:
    """The camera that shows all of ``scene``'s workspace at ``params`` (module doc)."""
    d = scene.desc
    root = rotation_matrix(d.root_wxyz)
    world = workspace_points(scene, params, units) @ root.T
    back = np.asarray(PLANAR_FROM if d.look.planar else SPATIAL_FROM, float)
    f = -back / np.linalg.norm(back)  # the viewing direction
    right = np.cross(f, (0.0, 0.0, 1.0))
    right /= np.linalg.norm(right)
    up = np.cross(right, f)
    axes = np.stack([right, up, f])
    local = world @ axes.T  # (x right, y up, z away) of each point
    lo, hi = local.min(axis=0), local.max(axis=0)
    centre = (lo + hi) / 2
    rel = local - centre
    extent = float(np.max(hi - lo))
    pad = 0.04 * extent + 0.08  # the bodies' own size around their points
    aspect = float(aspect) if aspect and math.isfinite(aspect) and aspect > 0 else 4 / 3
    tv = FILL * math.tan(fov / 2)
    th = tv * aspect
    need = np.maximum((np.abs(rel[:, 0]) + pad) / th, (np.abs(rel[:, 1]) + pad) / tv) - rel[:, 2]
    near = float(np.max(pad + 0.05 - rel[:, 2]))  # everything in front of the camera
    distance = max(float(need.max()), near, 0.3)
    look_at = centre @ axes
    return Framing(look_at - distance * f, look_at, fov, aspect, root)
