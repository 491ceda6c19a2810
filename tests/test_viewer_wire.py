"""The poses' own way to the browser: viser's wire format written by the hub, the trace's
ring buffer, and the order of the frames the proxy sends (the scene before its poses)."""

from __future__ import annotations

import time

import numpy as np
import pytest
import zstandard

from lagrangelab.scenes.viser_backend import camera_message, scene_owner
from lagrangelab.scenes.wire import PoseEncoder, decode, zstd_raw
from lagrangelab.simulation.session import Trace

viser = pytest.importorskip("viser")


@pytest.mark.parametrize("n", [0, 1, 255, 256, 70_000, 1 << 17, (1 << 17) + 1, 300_001])
def test_raw_zstd_frames_decode_with_the_reference_decoder(n):
    data = np.random.default_rng(n).bytes(n)
    frame = zstd_raw(data)
    assert zstandard.ZstdDecompressor().decompress(frame) == data
    assert zstandard.get_frame_parameters(frame).content_size == n


def _queued(scene):
    """The messages a viser scene queues, captured instead of sent."""
    out = []

    def queue(message) -> None:
        message.owner = scene._owner_id  # as SceneApi._queue_scene_message stamps it
        out.append(message)

    scene._queue_scene_message = queue
    return out


def test_pose_frames_carry_the_messages_viser_itself_would_send():
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        scene = server.scene
        a = scene.add_frame("/lagrangelab/a", show_axes=False)
        b = scene.add_frame("/lagrangelab/b", show_axes=False)
        trace = scene.add_line_segments(
            "/lagrangelab/trace", points=np.zeros((1, 2, 3)), colors=(0, 0, 0)
        )
        sent = _queued(scene)
        pa, wa = (0.1, -0.2, 0.3), (0.6, 0.0, 0.8, 0.0)
        pb, wb = (1.5, 2.5, -3.5), (0.0, 1.0, 0.0, 0.0)
        segs = np.random.default_rng(1).random((7, 2, 3)).astype(np.float32)
        a.position, b.position, a.wxyz, b.wxyz = pa, pb, wa, wb
        trace.points = segs
        owner = scene_owner(scene)
        assert owner is not None
        enc = PoseEncoder([a.name, b.name], owner, trace.name)

        before = time.perf_counter()
        frame = enc.encode([list(pa), list(pb)], [list(wa), list(wb)], segs)
        after = time.perf_counter()
        doc = decode(frame)
        buffers: list = []
        expected = [m.as_serializable_dict(buffers) for m in sent]
        key = lambda m: (m["type"], m["name"])  # noqa: E731
        assert sorted(doc["messages"], key=key) == sorted(
            [{k: (list(v) if isinstance(v, tuple) else v) for k, v in m.items()} for m in expected],
            key=key,
        )
        # the trace's points follow the msgpack, 8-byte aligned, as viser lays them out
        (n,) = doc["binaryBufferLengths"]
        assert n == segs.nbytes
        start = 16 + int.from_bytes(frame[8:16], "little")
        start += -start % 8
        assert np.array_equal(np.frombuffer(frame[start : start + n], np.float32), segs.ravel())
        assert before <= doc["timestampSec"] <= after  # viser's clock, read at encode time
        # without a trace: the poses only
        doc = decode(enc.encode([list(pa), list(pb)], [list(wa), list(wb)]))
        assert len(doc["messages"]) == 4 and doc["binaryBufferLengths"] == []
    finally:
        server.stop()


def test_trace_ring_keeps_the_last_points_in_order():
    tr = Trace(4)
    assert len(tr) == 0 and tr.points().shape == (0, 3)
    for k in range(3):
        tr.append([k, 0, 0])
    assert tr.points()[:, 0].tolist() == [0, 1, 2]
    for k in range(3, 10):
        tr.append([k, 0, 0])
    assert len(tr) == 4 and tr.points()[:, 0].tolist() == [6, 7, 8, 9]
    segs = tr.segments()
    assert segs.shape == (3, 2, 3) and segs.dtype == np.float32
    assert segs[:, 0, 0].tolist() == [6, 7, 8] and segs[:, 1, 0].tolist() == [7, 8, 9]
    tr.clear()
    assert len(tr) == 0


def test_the_proxy_sends_poses_only_after_the_scene_and_keeps_sending_them():
    """Through the app's proxy: viser's frames build the scene, ending with the link's
    marker node; every pose frame comes after it, moves nodes the scene has, and they
    keep coming at about the ticker's rate."""
    from fastapi.testclient import TestClient

    from lagrangelab.app import Settings, create_app

    app = create_app(Settings(warm=False, session_expiry=5.0))
    with TestClient(app) as client:
        r = client.post("/api/sessions", json={"system": "planar_elbow", "q0": [0.6, 0.4]})
        assert r.status_code == 201, r.text
        sid = r.json()["id"]
        protocol = f"viser-v{viser.__version__}"
        created: set[str] = set()
        marker_seen, poses = False, 0
        with client.websocket_connect(f"/viewer/{sid}", subprotocols=[protocol]) as ws:
            ws.send_bytes(camera_message())  # a browser's first message: viser waits for it
            deadline = time.monotonic() + 60
            while poses < 30 and time.monotonic() < deadline:
                doc = decode(ws.receive_bytes())
                types = {m["type"] for m in doc["messages"]}
                for m in doc["messages"]:
                    if (
                        m["type"].endswith("Message")
                        and "name" in m
                        and m["type"]
                        not in (
                            "SetPositionMessage",
                            "SetOrientationMessage",
                            "SetSceneNodeVisibilityMessage",
                            "SceneNodeUpdateMessage",
                            "RemoveSceneNodeMessage",
                        )
                    ):
                        created.add(m["name"])
                        marker_seen |= "/lagrangelab/ready/" in m["name"]
                if types == {"SetPositionMessage", "SetOrientationMessage"}:  # a pose frame
                    assert marker_seen, "a pose frame came before the end of the scene"
                    names = {m["name"] for m in doc["messages"]}
                    assert names <= created, names - created
                    assert "/lagrangelab/link2" in names
                    poses += 1
        # (that they come at 60 Hz is bench/sessions.py's to measure, not a test's)
        assert poses == 30, f"only {poses} pose frames in 60 s"
        client.delete(f"/api/sessions/{sid}")


def test_departed_viewers_garbage_is_collected_when_idle_or_after_many(monkeypatch):
    """The hub freezes each new viewer's objects out of the collector's sight; what a
    departed one leaves in reference cycles is collected once no viewer is left (nobody
    sees the stall), or after RECLAIM_AFTER departures."""
    import gc

    from lagrangelab.scenes import hub as hub_mod
    from lagrangelab.simulation.manager import SessionManager

    calls = []
    monkeypatch.setattr(gc, "collect", lambda *a: calls.append("collect") or 0)
    monkeypatch.setattr(gc, "unfreeze", lambda: calls.append("unfreeze"))
    monkeypatch.setattr(gc, "freeze", lambda: calls.append("freeze"))
    hub = hub_mod.ViewerHub(SessionManager())
    hub._reclaim(1)  # the last viewer left
    assert calls == ["unfreeze", "collect", "freeze"]
    calls.clear()
    hub._views["s"] = [object()]  # someone is still watching
    hub._reclaim(hub_mod.RECLAIM_AFTER - 1)
    assert calls == []
    hub._reclaim(1)
    assert calls == ["unfreeze", "collect", "freeze"]
