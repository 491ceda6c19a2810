"""The camera frames the whole system: every body point over its workspace is in view.

For every system of the registry (the built-in ones and the lessons' YAML systems), at
the default parameters and with every length stretched to the top of its range, the
framing's camera must see every body point (the frames' origins, the segments' ends,
the trace point, the base) at states drawn at random over the coordinates' ranges — not
the grid the framing itself sampled — on canvases from a phone's to a wide screen's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import lagrangelab as ll
from lagrangelab.scenes import compile_scene, describe
from lagrangelab.scenes.framing import coordinate_ranges, frame, workspace_points
from lagrangelab.systems import system_ids

REGISTRY = system_ids()
ASPECTS = (16 / 9, 4 / 3, 1.0, 0.6)  # wide screen, the page's 4:3 box, square, a tall phone


def _scene(system_id: str):
    spec = ll.load_system(system_id)
    der = ll.derive(spec, cache=spec.kind != "free_body")
    return spec, compile_scene(describe(der))


def _stretched(spec) -> np.ndarray:
    """Every length parameter (unit m) at the top of its range, the rest at defaults."""
    return np.array([p.max if p.unit == "m" else p.default for p in spec.parameters], float)


def _random_body_points(spec, scene, params, n: int = 400, seed: int = 7) -> np.ndarray:
    d = scene.desc
    rng = np.random.default_rng(seed)
    lo, hi = np.array(coordinate_ranges([c.unit for c in spec.coordinates])).T
    q = rng.uniform(lo, hi, size=(n, len(lo)))
    pose = scene.pose(q, np.zeros((n, len(d.v))), np.zeros((n, len(d.u))), params)
    pts = [pose.frame_position.reshape(-1, 3), pose.segment_position.reshape(-1, 3)]
    if pose.trace is not None:
        pts.append(pose.trace)
    for k in range(len(d.look.segments)):  # the far end of each segment, from its own formula
        w, x, y, z = np.moveaxis(pose.segment_wxyz[k], -1, 0)
        axis = np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], -1)
        pts.append(pose.segment_position[k] + axis * pose.segment_length[k][:, None])
    return np.concatenate(pts)


@pytest.mark.parametrize("system_id", REGISTRY)
@pytest.mark.parametrize("stretch", [False, True], ids=["defaults", "stretched"])
def test_every_body_point_of_the_workspace_is_in_view(system_id, stretch):
    spec, scene = _scene(system_id)
    params = _stretched(spec) if stretch else np.array([p.default for p in spec.parameters])
    if spec.time_dependent:  # a driven system's shapes take the time t last (here t = 0)
        params = np.append(params, 0.0)
    points = _random_body_points(spec, scene, params)
    assert len(points) > 100 and np.all(np.isfinite(points))
    for aspect in ASPECTS:
        f = frame(scene, params, aspect=aspect)
        inside = f.visible(f.to_world(points))
        worst = np.abs(f.project(f.to_world(points))[:, :2]).max()
        assert inside.all(), (
            f"{system_id} (aspect {aspect:.2f}): {np.count_nonzero(~inside)} of {len(points)} "
            f"body points out of view (|ndc| up to {worst:.2f})"
        )


@pytest.mark.parametrize("system_id", ["inverted_pendulum", "cartpole", "puma560"])
def test_the_system_fills_the_view_rather_than_a_corner_of_it(system_id):
    spec, scene = _scene(system_id)
    params = np.array([p.default for p in spec.parameters])
    f = frame(scene, params, aspect=4 / 3)
    ndc = f.project(f.to_world(workspace_points(scene, params)))
    # some point comes near an edge of the picture: the camera is not needlessly far
    assert np.abs(ndc[:, :2]).max() > 0.7


def test_a_longer_pendulum_moves_the_camera_back_and_keeps_the_pivot_in_view():
    spec, scene = _scene("inverted_pendulum")
    p = np.array([p.default for p in spec.parameters])
    i = [x.name for x in spec.parameters].index("l")
    near = frame(scene, p)
    p3 = p.copy()
    p3[i] = 3.0
    far = frame(scene, p3)
    d_near = np.linalg.norm(near.position - near.look_at)
    d_far = np.linalg.norm(far.position - far.look_at)
    assert d_far > 2 * d_near
    pivot = far.to_world(np.zeros((1, 3)))
    assert far.visible(pivot).all() and near.visible(near.to_world(np.zeros((1, 3)))).all()
    # the pivot is the centre of the pendulum's circle: near the middle of the picture
    assert np.abs(near.project(near.to_world(np.zeros((1, 3))))[0, :2]).max() < 0.2
    assert math.isclose(far.fov, near.fov)


class _Camera:
    """What the hub sets on a viser client's camera (and the aspect it reads)."""

    aspect = 4 / 3

    def __init__(self):
        self.sets: list[tuple[str, object]] = []
        self.hooks: list = []

    def __setattr__(self, name, value):
        if name not in ("sets", "hooks"):
            self.sets.append((name, value))
        object.__setattr__(self, name, value)

    def on_update(self, callback):
        self.hooks.append(callback)
        return callback


def test_the_hub_reframes_when_a_length_changes_and_not_for_a_mass():
    from types import SimpleNamespace

    from lagrangelab.scenes.hub import ViewerHub

    spec, scene = _scene("cartpole")
    names = [x.name for x in spec.parameters]
    p = np.array([x.default for x in spec.parameters])
    camera = _Camera()
    cv = SimpleNamespace(
        client=SimpleNamespace(camera=camera),
        view=SimpleNamespace(compiled=scene),
        framing=None,
        extra={},
    )
    hub = ViewerHub.__new__(ViewerHub)  # only the camera logic: no viser server
    hub._frame(cv, p)
    first, look = camera.position, camera.look_at
    assert [k for k, _ in camera.sets] == ["fov", "position", "look_at"]
    heavier = p.copy()
    heavier[names.index("M")] *= 3
    hub._frame(cv, heavier, force=False)
    assert camera.position is first  # a heavier cart: the same view, not re-sent
    longer = p.copy()
    longer[names.index("l")] = spec.parameter("l").max
    hub._frame(cv, longer, force=False)
    # a longer pole: the camera moves back (the pole sweeps a larger circle)
    assert np.linalg.norm(camera.position - camera.look_at) > 1.2 * np.linalg.norm(first - look)


def test_a_declared_camera_wins_at_connect_and_frame_still_frames_the_workspace():
    """A system's YAML ``camera:`` is where its view starts (the hub does not re-frame it on
    a length change); the Frame button (``_frame``) still shows the whole workspace."""
    from dataclasses import replace
    from types import SimpleNamespace

    from lagrangelab.mechanics.spec import Camera
    from lagrangelab.scenes.framing import rotation_matrix
    from lagrangelab.scenes.hub import ViewerHub

    spec, scene = _scene("inverted_pendulum")
    declared = Camera(position=(0.0, -3.0, 1.0), look_at=(0.0, 0.0, 0.5), fov=40.0)
    scene = SimpleNamespace(desc=replace(scene.desc, camera=declared), pose=scene.pose)
    camera = _Camera()
    cv = SimpleNamespace(
        client=SimpleNamespace(camera=camera),
        view=SimpleNamespace(compiled=scene),
        framing=None,
        extra={},
    )
    ViewerHub._declared_camera(cv)
    R = rotation_matrix(scene.desc.root_wxyz)
    assert np.allclose(camera.position, R @ np.array(declared.position))
    assert np.allclose(camera.look_at, R @ np.array(declared.look_at))
    assert math.isclose(camera.fov, math.radians(40.0))
    assert cv.framing is None  # so _draw leaves the declared view alone
    hub = ViewerHub.__new__(ViewerHub)
    hub._frame(cv, np.array([p.default for p in spec.parameters]))
    assert cv.framing is not None and not np.allclose(camera.position, R @ declared.position)


def test_the_hub_reframes_when_the_canvas_changes_shape_and_not_on_an_orbit():
    """The first camera report can come before the iframe has its final size (a phone lays
    the live column out late): a later report of another aspect re-frames for it, while
    a report of the same shape (an orbit, a zoom) leaves the student's view alone."""
    import contextlib
    import threading
    from types import SimpleNamespace

    from lagrangelab.scenes.hub import ViewerHub

    spec, scene = _scene("cartpole")
    p = np.array([x.default for x in spec.parameters])
    camera = _Camera()
    cv = SimpleNamespace(
        client=SimpleNamespace(camera=camera, atomic=contextlib.nullcontext, flush=lambda: None),
        view=SimpleNamespace(compiled=scene),
        session=SimpleNamespace(lock=threading.Lock(), p=p, scene_params=p.copy),
        framing=None,
        extra={},
    )
    hub = ViewerHub.__new__(ViewerHub)
    hub._frame(cv, p)
    assert len(camera.hooks) == 1 and cv.framing.aspect == pytest.approx(4 / 3)
    first = cv.framing
    camera.hooks[0](SimpleNamespace(aspect=4 / 3 * 1.05))  # an orbit: nearly the same shape
    assert cv.framing is first
    camera.hooks[0](SimpleNamespace(aspect=0.6))  # the canvas is a tall phone's
    assert cv.framing is not first and cv.framing.aspect == pytest.approx(0.6)
    assert len(camera.hooks) == 1  # hooked once, not once per framing
    # the cart's rail is wide: a narrower canvas needs the camera further back
    assert np.linalg.norm(cv.framing.position - cv.framing.look_at) > np.linalg.norm(
        first.position - first.look_at
    )
