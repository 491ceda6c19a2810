"""A system's viser scene for one client: handles built from a :class:`CompiledScene`.

The scene tree mirrors the description: ``/lagrangelab`` turns the system's coordinates
so that its ``up`` is viser's +z; under it one frame per moving frame (a body, a DH link
frame, a rod between two points) whose pose is the only thing that changes while the
system moves, and the shapes as children with fixed local poses. So a frame of motion
costs two messages per moving frame (position, orientation) — not one per shape — and
values that did not change since the last frame are not sent at all.

Parameter changes (:meth:`SystemView.set_geometry`) resize the shapes in place: a longer
``l1`` lengthens link 1's box, a heavier bob grows its sphere.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from . import viser_backend
from .compiled import CompiledScene, SceneGeometry, ScenePose
from .description import Shape

log = logging.getLogger(__name__)

__all__ = ["GHOST", "GHOST_COLOR", "GHOST_OPACITY", "ROOT", "VISIBLE_DECIMALS", "SystemView"]

ROOT = "/lagrangelab"
GHOST = "/lagrangelab_ghost"
"""The root of a ghost: a second copy of the system, posed along a student's answer."""
GHOST_COLOR = (216, 87, 59)
"""The ghost's one colour: the answer's colour of the overlay's plots (#d8573b)."""
GHOST_OPACITY = 0.35
VISIBLE_DECIMALS = 5
"""10 µm / 1e-5 rad: finer changes are invisible, and not re-sent."""


def _key(a) -> tuple[float, ...]:
    """The values rounded to what is visible (plain Python floats: cheaper than numpy for
    3 or 4 numbers, and this runs for every moving frame of every session, 60 times a
    second)."""
    flat = a.ravel().tolist() if isinstance(a, np.ndarray) else list(a)
    return tuple(round(x, VISIBLE_DECIMALS) for x in flat)


def _exact(a: np.ndarray) -> tuple[float, ...]:
    """The values of an array rounded already (:meth:`BatchPose.rounded`)."""
    return tuple(a.ravel().tolist())


class SystemView:
    """The handles of one system in one viser ``SceneApi`` (a client's ``client.scene``).

    Not thread-safe by itself: one thread (the session ticker) calls :meth:`set_pose`,
    parameter changes are applied from the same thread.
    """

    def __init__(
        self, scene: Any, compiled: CompiledScene, params: np.ndarray, *, ghost: bool = False
    ):
        """``ghost``: a translucent copy of the system's bodies in one colour, under
        :data:`GHOST` — no grid, arrows, trace or axes (they would say what the true
        system does twice) — posed as the true one is (:meth:`set_pose`)."""
        self.scene = scene
        self.ghost = ghost
        root = GHOST if ghost else ROOT
        self.compiled = compiled
        desc = compiled.desc
        self._last: dict[str, tuple] = {}
        self._senders: dict[str, Any] = {}
        self._rod_length: dict[str, float] = {}
        self._extras: tuple | None = None
        self.shape_handles: dict[str, Any] = {}
        self.frame_handles: dict[str, Any] = {}
        self.arrow_handles: dict[str, Any] = {}
        self._shapes_on: dict[str, list[Shape]] = {}
        self.root = scene.add_frame(root, show_axes=False, wxyz=desc.root_wxyz)
        self._root = root
        for f in desc.look.frames:
            self.frame_handles[f.name] = scene.add_frame(f"{root}/{f.name}", show_axes=False)
        for s in desc.look.segments:
            self.frame_handles[s.name] = scene.add_frame(f"{root}/{s.name}", show_axes=False)
        geometry = compiled.geometry(params)
        self._geometry = geometry
        self.trace = None
        if ghost:
            for sh in desc.look.shapes:
                if sh.kind != "axes":
                    self.shape_handles[sh.key] = self._add_shape(sh, geometry)
                    self._shapes_on.setdefault(sh.frame, []).append(sh)
            return
        r = max(desc.look.reach, 0.5)
        scene.add_grid(
            f"{ROOT}/grid",
            width=2 * r,
            height=2 * r,
            plane="xy",
            cell_size=0.1 if r < 2.5 else 0.25,
            section_size=0.5 if r < 2.5 else 1.0,
            position=(
                desc.look.center[0],
                desc.look.center[1],
                -0.002 if not desc.look.planar else -0.15,
            ),
            shadow_opacity=0.0,
        )
        for sh in desc.look.shapes:
            self.shape_handles[sh.key] = self._add_shape(sh, geometry)
            self._shapes_on.setdefault(sh.frame, []).append(sh)
        for a in desc.look.arrows:
            self.arrow_handles[a.name] = scene.add_arrows(
                f"{ROOT}/arrows/{a.name}",
                points=np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 1e-3]]]),
                colors=a.color,
                shaft_radius=0.012,
                head_radius=0.03,
                head_length=0.06,
                visible=False,
            )
        self.trace = None
        if desc.look.trace is not None:
            self.trace = scene.add_line_segments(
                f"{ROOT}/trace",
                points=np.zeros((1, 2, 3)),
                colors=(230, 120, 40),
                thickness=3.0,
                thickness_units="screen",
                visible=False,
            )

    # --- building -------------------------------------------------------------------------
    def _path(self, sh: Shape) -> str:
        root = self._root
        return f"{root}/{sh.frame}/{sh.name}" if sh.frame else f"{root}/fixed/{sh.name}"

    def _add_shape(self, sh: Shape, geometry: SceneGeometry):
        size, pos, wxyz = geometry.shapes[sh.key]
        path, scene = self._path(sh), self.scene
        common = dict(position=pos, wxyz=wxyz)
        color, opacity = (GHOST_COLOR, GHOST_OPACITY) if self.ghost else (sh.color, sh.opacity)
        if sh.kind in ("box", "inertia_box"):
            return scene.add_box(path, color=color, dimensions=size, opacity=opacity, **common)
        if sh.kind == "cylinder":
            return scene.add_cylinder(
                path, radius=size[0], height=size[1], color=color, opacity=opacity, **common
            )
        if sh.kind == "sphere":
            return scene.add_icosphere(
                path, radius=size[0], color=color, subdivisions=3, opacity=opacity, **common
            )
        if sh.kind == "axes":
            return scene.add_frame(
                path, show_axes=True, axes_length=size[0], axes_radius=size[0] * 0.06, **common
            )
        if sh.kind == "rod":  # height and position follow the segment's length
            extra = dict(opacity=GHOST_OPACITY) if self.ghost else {}
            return scene.add_cylinder(
                path, radius=size[0], height=1.0, color=color, position=(0, 0, 0.5), **extra
            )
        raise ValueError(f"unknown shape kind {sh.kind!r}")

    # --- updates --------------------------------------------------------------------------
    def set_geometry(self, geometry: SceneGeometry) -> None:
        """Resize and re-place the shapes for new parameters (only those that changed)."""
        for sh in self.compiled.desc.look.shapes:
            size, pos, wxyz = geometry.shapes[sh.key]
            old = self._geometry.shapes.get(sh.key)
            if old is not None and old[0] == size and _key(old[1]) == _key(pos):
                if _key(old[2]) == _key(wxyz):
                    continue
            h = self.shape_handles.get(sh.key)
            if h is None:  # a ghost draws no axes
                continue
            if sh.kind in ("box", "inertia_box"):
                h.dimensions = size
            elif sh.kind == "cylinder":
                h.radius, h.height = size
            elif sh.kind == "sphere":
                h.radius = size[0]
            elif sh.kind == "axes":
                h.axes_length, h.axes_radius = size[0], size[0] * 0.06
            elif sh.kind == "rod":
                h.radius = size[0]
                continue
            h.position, h.wxyz = pos, wxyz
        self._geometry = geometry

    def _set(self, key: str, handle: Any, attr: str, k: tuple[float, ...]) -> None:
        if self._last.get(key) != k:
            self._last[key] = k
            send = self._senders.get(key)
            if send is None:
                send = self._senders[key] = viser_backend.pose_sender(handle, attr)
            send(k)

    @property
    def pose_paths(self) -> list[str]:
        """The scene paths of the moving frames and then the segments, in the order of
        :class:`~.compiled.BatchPose`'s rows (what :class:`~.wire.PoseEncoder` sets)."""
        d = self.compiled.desc
        return [
            self.frame_handles[n].name
            for n in (*(f.name for f in d.look.frames), *(s.name for s in d.look.segments))
        ]

    def set_pose(self, pose: ScenePose) -> None:
        """Move the frames, the rods and the arrows to one state (unchanged values are
        skipped). Call it inside ``client.atomic()`` so the frame is applied at once."""
        key = _exact if pose.rounded else _key
        for name, (p, w) in pose.frames.items():
            h = self.frame_handles[name]
            self._set(name + ".p", h, "position", key(p))
            self._set(name + ".q", h, "wxyz", key(w))
        lengths = []
        for name, (p, w, length) in pose.segments.items():
            h = self.frame_handles[name]
            self._set(name + ".p", h, "position", key(p))
            self._set(name + ".q", h, "wxyz", key(w))
            lengths.append(round(length, VISIBLE_DECIMALS))
        arrows = [
            None if seg is None else list(key(np.concatenate(seg))) for seg in pose.arrows.values()
        ]
        for update in self.extra_updates(lengths, arrows):
            update()
        # the trace is sent by set_trace, at a lower rate

    def extra_updates(self, lengths: list[float], arrows: list[list[float] | None]) -> list:
        """What else changes with the state besides the frames' poses, as calls that send
        it (none when nothing changed): the rods' ``lengths`` (in the order of the
        description's segments) and the ``arrows`` (start and end, six numbers, or None
        when not drawn), all rounded to what is visible. The frames' poses are
        :meth:`set_pose`'s, or the hub's :class:`~.wire.PoseEncoder`'s."""
        if (lengths, arrows) == self._extras:  # the usual case: nothing changed
            return []
        self._extras = (lengths, arrows)
        d = self.compiled.desc
        out = []
        for seg, length in zip(d.look.segments, lengths, strict=True):
            if self._rod_length.get(seg.name) != length:
                out.append(lambda name=seg.name, length=length: self._set_rod(name, length))
        for arrow, ends in zip(d.look.arrows, arrows, strict=True):
            if arrow.name not in self.arrow_handles:  # a ghost has none
                continue
            name, visible = arrow.name, ends is not None
            if self._last.get(name + ".v") != visible:
                out.append(lambda name=name, visible=visible: self._set_visible(name, visible))
            if ends is not None and self._last.get(name + ".a") != ends:
                out.append(lambda name=name, ends=ends: self._set_arrow(name, ends))
        return out

    def _set_rod(self, name: str, length: float) -> None:
        self._rod_length[name] = length
        for sh in self._shapes_on.get(name, ()):
            if sh.kind == "rod" and sh.key in self.shape_handles:
                rod = self.shape_handles[sh.key]
                rod.height = max(length, 1e-4)
                rod.position = (0.0, 0.0, length / 2)

    def _set_visible(self, name: str, visible: bool) -> None:
        self._last[name + ".v"] = visible
        self.arrow_handles[name].visible = visible

    def _set_arrow(self, name: str, ends: list[float]) -> None:
        self._last[name + ".a"] = ends
        self.arrow_handles[name].points = np.array(ends, float).reshape(1, 2, 3)

    def set_trace(self, segments: np.ndarray) -> None:
        """Draw the path of the trace point as line ``segments`` (K, 2, 3) — a session's
        ``trace.segments()``; hidden while there are none."""
        if self.trace is None:
            return
        if len(segments):
            self.trace.points = segments
        self.show_trace(len(segments) > 0)

    def show_trace(self, visible: bool) -> None:
        """Show or hide the trace (sent only when that changes)."""
        if self.trace is not None and self._last.get("trace.v") is not visible:
            self._last["trace.v"] = visible
            self.trace.visible = visible

    @property
    def visible(self) -> bool:
        return self._last.get("root.v") is not False

    def show(self, visible: bool) -> None:
        """Show or hide the whole system (a ghost where the answer's motion has no sample;
        sent only when that changes)."""
        if self._last.get("root.v") is not visible:
            self._last["root.v"] = visible
            self.root.visible = visible

    def remove(self) -> None:
        """Remove everything this view added (children go with the root)."""
        try:
            self.root.remove()
        except Exception:  # the client may be gone already; nothing left to clean
            log.debug("removing a scene of a disconnected client", exc_info=True)
