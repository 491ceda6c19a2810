"""Scene descriptions: geometry from the derivation's kinematics, sizes from the parameters."""

from __future__ import annotations

import math

import numpy as np
import pytest

import lagrangelab as ll
from lagrangelab.scenes.compiled import compile_scene
from lagrangelab.scenes.description import describe
from lagrangelab.scenes.rotations import equivalent_box
from lagrangelab.systems import module_ids


def _scene(system_id: str):
    spec = ll.load_system(system_id)
    der = ll.derive(spec, cache=spec.kind != "free_body")
    return spec, compile_scene(describe(der))


def _defaults(spec) -> np.ndarray:
    return np.array([p.default for p in spec.parameters])


def _rest(spec, scene, q):
    d = scene.desc
    return scene.pose([q], np.zeros((1, len(d.v))), np.zeros((1, len(d.u))), _defaults(spec))


@pytest.mark.parametrize("system_id", module_ids())
def test_every_builtin_system_has_a_finite_scene(system_id):
    spec, scene = _scene(system_id)
    q = np.full(spec.n, 0.3)
    if spec.kind == "free_body":
        q[3:7] = (1, 0, 0, 0)
    pose = _rest(spec, scene, q).row(0)
    assert pose.frames, "something must move"
    for p, w in pose.frames.values():
        assert np.all(np.isfinite(p)) and math.isclose(np.linalg.norm(w), 1.0, rel_tol=1e-9)
    geometry = scene.geometry(_defaults(spec))
    assert {sh.key for sh in scene.desc.look.shapes} == set(geometry.shapes)
    for size, pos, _ in geometry.shapes.values():
        assert all(s > 0 for s in size) and np.all(np.isfinite(pos))


def test_pendulum_bob_is_the_spec_body_and_the_rod_is_l_long():
    spec, scene = _scene("inverted_pendulum")
    th = 0.7
    pose = _rest(spec, scene, [th]).row(0)
    l = spec.parameter("l").default
    assert np.allclose(pose.frames["bob"][0], [-l * math.sin(th), l * math.cos(th), 0])
    assert math.isclose(pose.segments["rod"][2], l)


def test_length_slider_lengthens_the_link_and_mass_grows_the_sphere():
    spec, scene = _scene("planar_elbow")
    p = _defaults(spec)
    i_l1 = [x.name for x in spec.parameters].index("l1")
    p2 = p.copy()
    p2[i_l1] = 1.5
    assert math.isclose(scene.geometry(p).shapes["link1/bar"][0][0], 1.0)
    assert math.isclose(scene.geometry(p2).shapes["link1/bar"][0][0], 1.5)

    spec, scene = _scene("inverted_pendulum")
    p = _defaults(spec)
    r1 = scene.geometry(p).shapes["bob/ball"][0][0]
    p[0] = 8.0  # m: eight times the mass, twice the radius (m^(1/3))
    assert math.isclose(scene.geometry(p).shapes["bob/ball"][0][0], 2 * r1)


def test_puma_frames_come_from_the_dh_chain():
    spec, scene = _scene("puma560")
    d = {p.name: p.default for p in spec.parameters}
    pose = _rest(spec, scene, np.zeros(6)).row(0)
    # Corke's qz: upper arm along +x, forearm up, shoulder offset d3 across the arm
    wrist = [d["a2"] + d["a3"], -d["d3"], d["d1"] + d["d4"]]
    assert np.allclose(pose.frames["link6"][0], wrist, atol=1e-12)
    assert np.allclose(pose.frames["link1"][0], [0, 0, d["d1"]], atol=1e-12)
    parts = {sh.key for sh in scene.desc.look.shapes}
    assert {"base/d1", "link2/a2", "link2/d3", "link3/a3", "link3/d4"} <= parts


def test_free_body_box_has_the_same_inertia_and_shows_omega():
    sides, axes = equivalent_box(2.0, np.diag([0.1, 0.2, 0.25]))
    a, b, c = sides[np.argsort(np.diag(axes.T @ np.diag([0.1, 0.2, 0.25]) @ axes))]
    assert math.isclose(2.0 * (b * b + c * c) / 12, 0.1, rel_tol=1e-9)
    spec, scene = _scene("free_body")
    d = scene.desc
    q = [[0, 0, 0, math.cos(0.4), 0, 0, math.sin(0.4)]]  # turned 0.8 rad about z
    xi = [[0, 0, 0, 1.0, 0, 0]]  # ω_b along body x
    pose = scene.pose(q, xi, np.zeros((1, len(d.u))), _defaults(spec)).row(0)
    start, end = pose.arrows["omega"]
    direction = (end - start) / np.linalg.norm(end - start)
    assert np.allclose(direction, [math.cos(0.8), math.sin(0.8), 0])  # ω_s = R ω_b


def test_drag_solves_for_the_pose_of_the_grabbed_point():
    spec, scene = _scene("inverted_pendulum")
    q = scene.solve_drag("bob/ball", [1.0, 0.0, 0.0], [0.1], _defaults(spec))
    assert math.isclose(q[0], -math.pi / 2, abs_tol=1e-5)  # (−l sin θ, l cos θ) = (1, 0)

    spec, scene = _scene("planar_elbow")
    p = _defaults(spec)
    target = np.array([1.0, 0.9, 0.0])
    q = scene.solve_drag("link2/tip", target, [0.3, 0.5], p)
    assert np.allclose(scene.drag_point("link2/tip", q, p), target, atol=1e-5)

    spec, scene = _scene("cartpole")  # the cart moves x only, the bob θ only
    q = scene.solve_drag("cart/body", [0.7, 0.3, 0.0], [0.0, 0.2], _defaults(spec))
    assert math.isclose(q[0], 0.7, abs_tol=1e-6) and q[1] == 0.2


def test_the_viser_view_builds_and_moves_every_system():
    viser = pytest.importorskip("viser")
    from lagrangelab.scenes.viser_scene import SystemView

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        for system_id in module_ids():
            spec, scene = _scene(system_id)
            p = _defaults(spec)
            view = SystemView(server.scene, scene, p)
            q = np.full(spec.n, 0.2)
            if spec.kind == "free_body":
                q[3:7] = (1, 0, 0, 0)
            d = scene.desc
            pose = scene.pose([q], np.ones((1, len(d.v))), np.ones((1, len(d.u))), p).row(0)
            view.set_pose(pose)
            moved = {**pose.frames, **{n: (pos, w) for n, (pos, w, _) in pose.segments.items()}}
            for name, (position, wxyz) in moved.items():
                handle = view.frame_handles[name]  # every moving frame went where it should
                assert np.allclose(handle.position, position, atol=1e-3), (system_id, name)
                assert np.allclose(handle.wxyz, wxyz, atol=1e-3), (system_id, name)
            view.set_geometry(scene.geometry(p * 1.1))
            segments = np.random.default_rng(0).normal(size=(9, 2, 3)).astype(np.float32)
            view.set_trace(segments)
            if view.trace is not None:
                assert view.trace.visible and np.allclose(view.trace.points, segments)
            view.remove()
    finally:
        server.stop()
