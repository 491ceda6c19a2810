"""The one door to viser (:mod:`lagrangelab.scenes.viser_backend`): the fast path finds
every private name it reads in the installed viser, and, when one is missing, the view
still builds and moves on viser's public API alone."""

from __future__ import annotations

import logging
import time

import numpy as np
import pytest

import lagrangelab as ll
from lagrangelab.scenes import viser_backend
from lagrangelab.scenes.compiled import compile_scene
from lagrangelab.scenes.description import describe
from lagrangelab.scenes.wire import decode

viser = pytest.importorskip("viser")

FORCED = "viser.SceneApi._owner_id (forced by the test)"


@pytest.fixture
def server():
    s = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        yield s
    finally:
        s.stop()


@pytest.fixture
def public_only(monkeypatch):
    """The backend as it is with a viser that lacks one of the fast path's names."""
    monkeypatch.setattr(
        viser_backend,
        "probe",
        lambda server=None: viser_backend.Probe(viser.__version__, (FORCED,)),
    )
    viser_backend.reset()
    yield
    viser_backend.reset()


@pytest.fixture(autouse=True)
def _fresh_choice():
    viser_backend.reset()
    yield
    viser_backend.reset()


def _connect(server):
    """A browser-less client of ``server`` (a websocket that sends a camera, as a browser's
    first message) and its handle once viser has registered it."""
    from websockets.sync.client import connect

    ws = connect(
        f"ws://127.0.0.1:{server.get_port()}",
        subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
    )
    ws.send(viser_backend.camera_message())
    deadline = time.monotonic() + 30
    while not server.get_clients() and time.monotonic() < deadline:
        time.sleep(0.01)
    (client,) = server.get_clients().values()
    return ws, client


def test_the_installed_viser_has_every_private_name_the_fast_path_reads(server):
    """Fails on a viser release that moved one: the message names it and the version
    (then the app falls back to the public API; see docs/viser-upstream.md)."""
    found = viser_backend.probe(server)
    assert found.version == viser.__version__
    assert found.ok, f"viser {found.version} lacks what the fast path reads: {found.missing}"
    assert viser_backend.fast()


def test_the_probe_names_what_a_release_took_away(monkeypatch, server):
    from viser._scene_api import SceneApi
    from viser._viser import ClientHandle
    from viser.infra._async_message_buffer import AsyncMessageBuffer

    monkeypatch.setattr(ClientHandle, "__init__", lambda self, conn, server: None)
    monkeypatch.delattr(SceneApi, "_queue_scene_message")
    monkeypatch.delattr(AsyncMessageBuffer, "atomic_start")
    monkeypatch.delattr(server.scene, "_owner_id")
    missing = viser_backend.probe(server).missing
    assert "viser.SceneApi._queue_scene_message" in missing
    assert "viser.infra.AsyncMessageBuffer.atomic_start" in missing
    assert "ViserServer().scene._owner_id" in missing
    assert "viser.ClientHandle._websock_connection" in missing  # set by __init__ no more
    assert len(missing) == 4, missing


def test_the_fast_path_reaches_a_real_clients_insides(server):
    seen: list[tuple[int, str]] = []
    assert viser_backend.on_request_path(server, lambda cid, path: seen.append((cid, path)))
    ws, client = _connect(server)
    try:
        assert seen == [(client.client_id, "/")]
        assert viser_backend.client_buffer(client) is not None
        assert viser_backend.scene_owner(client.scene) == str(client.client_id)
        frame = client.scene.add_frame("/lagrangelab/a", show_axes=False)
        send = viser_backend.pose_sender(frame, "position")
        send((1.0, 2.0, 3.0))
        assert send.__name__ == "direct" and np.allclose(frame.position, (1, 2, 3))
        assert viser_backend.readable(viser_backend.camera_message())
        assert "<html" in viser_backend.client_html().lower()
    finally:
        ws.close()


def test_without_the_private_names_the_backend_takes_the_public_api(public_only, server, caplog):
    with caplog.at_level(logging.WARNING, logger=viser_backend.__name__):
        assert not viser_backend.fast()
        assert not viser_backend.fast()  # decided once
    (line,) = [r.getMessage() for r in caplog.records]
    assert FORCED in line and viser.__version__ in line  # one line names what is missing
    assert not viser_backend.on_request_path(server, lambda cid, path: None)
    ws, client = _connect(server)
    try:
        assert viser_backend.client_buffer(client) is None
        assert viser_backend.scene_owner(client.scene) is None
        frame = client.scene.add_frame("/lagrangelab/a", show_axes=False)
        send = viser_backend.pose_sender(frame, "wxyz")
        send((0.0, 1.0, 0.0, 0.0))
        assert send.__name__ == "public" and np.allclose(frame.wxyz, (0, 1, 0, 0))
        # a browser's frame is checked by its shape only: a msgpack map with a type
        assert viser_backend.readable(viser_backend.camera_message())
        assert not viser_backend.readable(b"junk")
        assert not viser_backend.readable(b"\x93\x01\x02\x03")  # msgpack, not a message
    finally:
        ws.close()


def test_on_the_public_api_the_scene_builds_and_every_pose_reaches_viser(public_only, server):
    """The fallback's SystemView sends its poses with the handles' public setters; what
    viser queues for them is what the public API sends (observed in place of sending)."""
    from lagrangelab.scenes.viser_scene import SystemView

    spec = ll.load_system("planar_elbow")
    compiled = compile_scene(describe(ll.derive(spec)))
    p = np.array([x.default for x in spec.parameters])
    scene = server.scene
    view = SystemView(scene, compiled, p)
    sent: list = []
    scene._queue_scene_message = sent.append  # type: ignore[method-assign]
    d = compiled.desc
    pose = compiled.pose([[0.4, -0.9]], np.zeros((1, 2)), np.zeros((1, len(d.u))), p).row(0)
    view.set_pose(pose)
    moved = {**pose.frames, **{n: (pos, w) for n, (pos, w, _) in pose.segments.items()}}
    positions = {m.name: m.position for m in sent if type(m).__name__ == "SetPositionMessage"}
    for name, (position, wxyz) in moved.items():
        handle = view.frame_handles[name]
        assert np.allclose(handle.position, position, atol=1e-4), name
        assert np.allclose(handle.wxyz, wxyz, atol=1e-4), name
        if np.any(np.abs(position) > 1e-4):  # a frame still at its start sends nothing
            assert np.allclose(positions[handle.name], position, atol=1e-4), name
    view.remove()


def test_through_the_proxy_a_public_only_viser_still_shows_the_session_moving(public_only):
    """End to end on the public path: the hub asks the new client who it is (a hidden
    hello node the proxy sees), builds that session's scene, and viser itself sends the
    poses as the session moves."""
    from fastapi.testclient import TestClient

    from lagrangelab.app import Settings, create_app

    app = create_app(Settings(warm=False, session_expiry=5.0))
    with TestClient(app) as client:
        r = client.post("/api/sessions", json={"system": "planar_elbow", "q0": [0.6, 0.4]})
        assert r.status_code == 201, r.text
        sid = r.json()["id"]
        assert client.get(f"/viewer/{sid}/").status_code == 200
        created: set[str] = set()
        removed: set[str] = set()
        link2: list[tuple[float, ...]] = []
        protocol = f"viser-v{viser.__version__}"
        with client.websocket_connect(f"/viewer/{sid}", subprotocols=[protocol]) as ws:
            ws.send_bytes(viser_backend.camera_message())
            deadline = time.monotonic() + 60
            while len(set(link2)) < 10 and time.monotonic() < deadline:
                for m in decode(ws.receive_bytes())["messages"]:
                    name = m.get("name", "")
                    if m["type"] == "RemoveSceneNodeMessage":
                        removed.add(name)
                    elif m["type"] == "SetPositionMessage" and name == "/lagrangelab/link2":
                        assert name in created, "a pose before its node"
                        link2.append(tuple(m["position"]))
                    elif m["type"].endswith("Message") and "name" in m:
                        created.add(name)
            assert app.state.viewer.views_of(sid) == 1
        hellos = {n for n in created if n.startswith(viser_backend.HELLO)}
        assert len(hellos) == 1 and hellos <= removed  # asked once, then taken away
        assert "/lagrangelab/link2" in created
        assert not any("/lagrangelab/ready/" in n for n in created)  # no link of its own
        assert len(set(link2)) == 10, f"link 2 moved {len(set(link2))} times in 60 s"
        client.delete(f"/api/sessions/{sid}")


def test_without_the_build_in_the_wheel_the_client_comes_from_visers_own_port(
    monkeypatch, tmp_path, server
):
    monkeypatch.setattr(viser_backend, "_client_path", lambda: tmp_path / "index.html")
    viser_backend._client_file.cache_clear()
    try:
        assert "viser/client/build/index.html" in viser_backend.probe().missing
        with pytest.raises(OSError):
            viser_backend.client_html()
        html = viser_backend.client_html(server.get_port())
    finally:
        viser_backend._client_file.cache_clear()
    assert "<html" in html[:500].lower() and len(html) > 100_000  # viser's whole client
