"""A session plays back two computed motions ("See your answer move"): its 3D view shows
the true system along the expected motion and a translucent ghost along the answer's, at
the overlay's time; ``DELETE`` resumes the live motion. Numbers only, bounded."""

from __future__ import annotations

import time

import numpy as np
import pytest
from fastapi.testclient import TestClient

import lagrangelab as ll
from lagrangelab.app import Settings, create_app
from lagrangelab.simulation.playback import MAX_SAMPLES, Playback, PlaybackError
from lagrangelab.simulation.session import Session

T = [k * 0.01 for k in range(101)]
EXPECTED = [[0.3 * np.cos(3 * t)] for t in T]
FALLS_UP = [[0.3 + 2.0 * t * t] for t in T]  # the answer's pendulum falls up


def _model():
    return ll.compile(ll.derive(ll.load_system("inverted_pendulum")))


def test_playback_interpolates_and_stops_at_the_end():
    pb = Playback(T, EXPECTED, FALLS_UP, nq=1, time=0.505, playing=True)
    expected = (EXPECTED[50][0] + EXPECTED[51][0]) / 2
    assert pb.expected_q()[0] == pytest.approx(expected, rel=1e-12)
    assert pb.answer_q()[0] == pytest.approx((FALLS_UP[50][0] + FALLS_UP[51][0]) / 2)
    assert pb.advance(0.2) and pb.time == pytest.approx(0.705)
    assert pb.advance(5.0) and pb.time == 1.0 and not pb.playing
    assert not pb.advance(0.1)


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (([0.0], [[0.0]], [[0.0]]), "t"),
        (([0.0, 0.0], [[0.0], [0.0]], [[0.0], [0.0]]), "t"),
        (([0.0, 1.0], [[0.0, 1.0], [0.0, 1.0]], [[0.0], [0.0]]), "expected"),
        (([0.0, 1.0], [[0.0], [0.0]], [[0.0]]), "answer"),
        (([0.0, 1.0], [[0.0], [0.0]], [[0.0, 1.0], None]), "answer"),
        ((list(range(MAX_SAMPLES + 1)), [[0.0]] * (MAX_SAMPLES + 1), [None] * 513), "t"),
    ],
)
def test_trajectories_that_do_not_fit_are_refused_naming_the_field(args, field):
    with pytest.raises(PlaybackError) as err:
        Playback(*args, nq=1)
    assert err.value.field == field


def test_the_live_motion_waits_paused_and_resumes_after_the_playback():
    s = Session("x", _model(), q0=[0.1])
    for _ in range(6):
        s.advance(1 / 60)
    t, q = s.t, s.q.copy()
    s.start_playback(Playback(T, EXPECTED, FALLS_UP, nq=1, playing=True))
    for _ in range(6):
        assert s.plan_batch(1 / 60, s.h) == (0, s._no_input) or s.advance(1 / 60) is False
    assert s.t == t and np.array_equal(s.q, q)  # the live state did not move
    assert s.playback.time == pytest.approx(0.1)  # six frames of 1/60 s at speed 1
    assert s.snapshot()["playback"]["playing"]
    assert s.end_playback() and s.running and s.playback is None
    assert not s.end_playback()
    s.advance(1 / 60)
    assert s.t > t


@pytest.fixture(scope="module")
def client():
    app = create_app(Settings(warm=False, attempts_url="sqlite://", session_expiry=30.0))
    with TestClient(app) as c:
        yield c


def _session(client, system="inverted_pendulum"):
    r = client.post("/api/sessions", json={"system": system, "q0": [0.3]})
    assert r.status_code == 201, r.text
    return r.json()["id"]


def test_the_playback_routes_validate_and_answer(client):
    sid = _session(client)
    url = f"/api/sessions/{sid}/playback"
    assert client.get(url).status_code == 404
    bad = client.put(url, json={"t": T, "expected": [[0.0, 0.0]] * len(T), "answer": FALLS_UP})
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["body", "expected"]
    text = client.put(url, json={"t": T, "expected": EXPECTED, "answer": [["theta"]] * len(T)})
    assert text.status_code == 422  # numbers only: text never gets near sympy
    r = client.put(url, json={"t": T, "expected": EXPECTED, "answer": FALLS_UP, "playing": False})
    assert r.status_code == 200, r.text
    assert r.json() == {"time": 0.0, "playing": False, "duration": 1.0, "ghosts": 0}
    r = client.patch(url, json={"time": 0.4})
    assert r.json()["time"] == 0.4 and not r.json()["playing"]
    assert client.get(f"/api/sessions/{sid}").json()["running"] is False
    assert client.delete(url).status_code == 204
    assert client.get(f"/api/sessions/{sid}").json()["running"] is True
    assert client.delete(url).status_code == 404
    client.delete(f"/api/sessions/{sid}")


def _messages(ws, until, seconds=60.0, seen: list[dict] | None = None):
    """Read viser frames from the viewer socket into ``seen`` until ``until(seen)``."""
    from lagrangelab.scenes.wire import decode

    deadline = time.monotonic() + seconds
    seen = [] if seen is None else seen
    while time.monotonic() < deadline:
        if until(seen):
            return seen
        seen.extend(decode(ws.receive_bytes())["messages"])
    raise AssertionError(f"not seen in {seconds} s")


def test_the_view_shows_a_ghost_along_the_answer_and_removes_it_after(client):
    viser = pytest.importorskip("viser")
    from lagrangelab.scenes.viser_backend import camera_message

    sid = _session(client)
    url = f"/api/sessions/{sid}/playback"
    hub = client.app.state.viewer
    protocol = f"viser-v{viser.__version__}"
    with client.websocket_connect(f"/viewer/{sid}", subprotocols=[protocol]) as ws:
        ws.send_bytes(camera_message())
        _messages(ws, lambda ms: any("/lagrangelab/ready/" in m.get("name", "") for m in ms))
        body = {"t": T, "expected": EXPECTED, "answer": FALLS_UP, "time": 1.0, "playing": False}
        assert client.put(url, json=body).status_code == 200

        def ghost_posed(ms):
            return any(
                m["type"] == "SetOrientationMessage" and m["name"].startswith("/lagrangelab_ghost/")
                for m in ms
            )

        seen = _messages(ws, ghost_posed)
        made = [m for m in seen if m.get("name", "").startswith("/lagrangelab_ghost/")]
        shapes = [m for m in made if m["type"].endswith(("MeshMessage", "BoxMessage"))]
        assert shapes and all(m["props"]["opacity"] == pytest.approx(0.35) for m in shapes)
        assert client.get(url).json()["ghosts"] == hub.ghosts_of(sid) == 1
        # the ghost's pendulum is at the answer's angle, the true one at the expected
        [cv] = hub._views[sid]

        def angle(xyz) -> float:  # the bob at (−l sin θ, l cos θ), l = 1
            return float(np.arctan2(-xyz[0], xyz[1]))

        assert angle(cv.ghost.frame_handles["bob"].position) == pytest.approx(2.3, abs=1e-3)

        def true_at_expected(ms) -> bool:  # the true bob's newest pose (the link's frames)
            bobs = [m for m in ms if m["type"] == "SetPositionMessage"]
            bobs = [m["position"] for m in bobs if m["name"] == "/lagrangelab/bob"]
            return bool(bobs) and abs(angle(bobs[-1]) - EXPECTED[-1][0]) < 1e-3

        _messages(ws, true_at_expected, seen=seen)

        for _ in range(300):  # the live motion's path is hidden: it is not the one shown
            if cv.view.trace is not None and cv.view._last.get("trace.v") is False:
                break
            time.sleep(0.1)
        assert cv.view._last.get("trace.v") is False

        assert client.delete(url).status_code == 204
        _messages(
            ws,
            lambda ms: any(
                m["type"] == "RemoveSceneNodeMessage" and m["name"] == "/lagrangelab_ghost"
                for m in ms
            ),
        )
        assert hub.ghosts_of(sid) == 0
    client.delete(f"/api/sessions/{sid}")
