"""One client cannot take every live session, an idle session expires whatever is read,
and the websockets accept only this app's pages and bounded frames (docs/security.md)."""

from __future__ import annotations

import logging
import time

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from lagrangelab.app import Settings, create_app

PENDULUM = {"system": "inverted_pendulum", "running": False}


def _create(c):
    return c.post("/api/sessions", json=PENDULUM)


def test_one_browser_holds_at_most_its_quota_of_sessions():
    app = create_app(Settings(warm=False, viewer=False, sessions_per_client=4, session_limit=100))
    with TestClient(app) as c:
        c.get("/api/systems")  # the browser's cookie
        codes = [_create(c).status_code for _ in range(10)]
        assert codes == [201] * 4 + [429] * 6, codes
        assert "this browser has 4 live sessions" in _create(c).json()["detail"]
        c.cookies.clear()
        c.get("/api/systems")
        assert _create(c).status_code == 201  # another browser still gets one
        assert len(app.state.sessions) == 5


def test_a_deleted_session_gives_its_place_back():
    app = create_app(Settings(warm=False, viewer=False, sessions_per_client=1, session_limit=100))
    with TestClient(app) as c:
        c.get("/api/systems")
        sid = _create(c).json()["id"]
        assert _create(c).status_code == 429
        assert c.delete(f"/api/sessions/{sid}").status_code == 204
        assert _create(c).status_code == 201


def test_session_creation_is_rate_limited():
    app = create_app(
        Settings(
            warm=False, viewer=False, sessions_per_client=100, session_limit=3, session_window=600.0
        )
    )
    with TestClient(app) as c:
        c.get("/api/systems")
        codes = [_create(c).status_code for _ in range(5)]
        assert codes == [201, 201, 201, 429, 429], codes
        assert int(_create(c).headers["Retry-After"]) >= 1


def test_reading_a_session_does_not_keep_it_alive():
    expiry = 1.0
    app = create_app(Settings(warm=False, viewer=False, session_expiry=expiry))
    with TestClient(app) as c:
        sid = _create(c).json()["id"]
        deadline = time.monotonic() + expiry * 6 + 10  # only against a hang
        while time.monotonic() < deadline:
            r = c.get(f"/api/sessions/{sid}")
            if r.status_code == 404:
                break
            time.sleep(0.1)
        assert r.status_code == 404, "re-reading a session renewed it"


def test_a_patch_keeps_a_session_alive():
    expiry = 1.0
    app = create_app(Settings(warm=False, viewer=False, session_expiry=expiry))
    with TestClient(app) as c:
        sid = _create(c).json()["id"]
        for _ in range(int(3 * expiry / 0.2)):  # 3 expiries of changes
            assert c.patch(f"/api/sessions/{sid}", json={"speed": 1.0}).status_code == 200
            time.sleep(0.2)
        assert c.get(f"/api/sessions/{sid}").status_code == 200


# --- websockets --------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(Settings(warm=False))) as c:
        yield c


def test_another_sites_page_cannot_open_the_stream(client):
    client.cookies.clear()  # a browser of its own: one of its sessions
    sid = _create(client).json()["id"]
    with pytest.raises(WebSocketDisconnect) as exc:
        with client.websocket_connect(
            f"/api/sessions/{sid}/stream", headers={"Origin": "http://evil.example"}
        ) as ws:
            ws.receive_text()
    assert exc.value.code == 4403
    # the app's own page, and a client without Origin (a script), may
    for headers in ({"Origin": "http://testserver"}, {}):
        with client.websocket_connect(f"/api/sessions/{sid}/stream", headers=headers) as ws:
            assert ws.receive_json()["id"] == sid


def test_another_sites_page_cannot_open_the_viewer(client):
    client.cookies.clear()
    sid = _create(client).json()["id"]
    with pytest.raises(WebSocketDisconnect) as exc:
        with client.websocket_connect(
            f"/viewer/{sid}", headers={"Origin": "http://evil.example"}, subprotocols=["viser-v1"]
        ) as ws:
            ws.receive_bytes()
    assert exc.value.code == 4403


def test_a_configured_public_origin_is_allowed():
    app = create_app(
        Settings(warm=False, viewer=False, public_origins=("https://lab.example.edu",))
    )
    with TestClient(app) as c:
        sid = _create(c).json()["id"]
        headers = {"Origin": "https://lab.example.edu"}
        with c.websocket_connect(f"/api/sessions/{sid}/stream", headers=headers) as ws:
            assert ws.receive_json()["id"] == sid


def test_a_stream_message_over_the_size_limit_closes_the_socket():
    app = create_app(Settings(warm=False, viewer=False, ws_max_size=4096))
    with TestClient(app) as c:
        sid = _create(c).json()["id"]
        with c.websocket_connect(f"/api/sessions/{sid}/stream") as ws:
            ws.receive_json()
            ws.send_text("x" * 10_000)
            with pytest.raises(WebSocketDisconnect) as exc:
                for _ in range(1000):  # the state messages already queued, then the close
                    ws.receive_json()
        assert exc.value.code == 1009


def _viewer_closes_on(client, frame, caplog) -> int:
    client.cookies.clear()
    sid = _create(client).json()["id"]
    import viser

    subprotocols = [f"viser-v{viser.__version__}"]
    with caplog.at_level(logging.WARNING):
        with client.websocket_connect(f"/viewer/{sid}", subprotocols=subprotocols) as ws:
            if isinstance(frame, bytes):
                ws.send_bytes(frame)
            else:
                ws.send_text(frame)
            with pytest.raises(WebSocketDisconnect) as exc:
                for _ in range(10_000):
                    ws.receive_bytes()
    return exc.value.code


def test_a_junk_viewer_frame_closes_the_socket_with_one_log_line(client, caplog):
    code = _viewer_closes_on(client, b"\xc1junk" * 10, caplog)
    assert code == 1003
    lines = [r for r in caplog.records if "viser cannot read" in r.getMessage()]
    assert len(lines) == 1 and lines[0].exc_info is None
    assert not [r for r in caplog.records if r.exc_info], "a traceback was logged"


def test_an_oversized_viewer_frame_closes_the_socket(client, caplog):
    assert _viewer_closes_on(client, b"\x00" * (300 * 1024), caplog) == 1009


def test_a_playback_takes_numbers_only_and_a_bounded_body():
    # PUT …/playback is the one session route with a body over 64 KB (256 KB: two motions
    # of at most 512 samples): beyond that a 413, more samples or text a 422
    app = create_app(Settings(warm=False, viewer=False, session_limit=100))
    with TestClient(app) as c:
        sid = _create(c).json()["id"]
        url = f"/api/sessions/{sid}/playback"
        t = [k / 100 for k in range(513)]
        rows = [[0.1]] * 513
        assert c.put(url, json={"t": t, "expected": rows, "answer": rows}).status_code == 422
        text = ["__import__('os').system('true')"] * 2
        hostile = c.put(url, json={"t": [0, 1], "expected": [[0], [0]], "answer": text})
        assert hostile.status_code == 422
        big = b'{"t": [' + b"0.0000000001," * 30_000 + b'0], "expected": [], "answer": []}'
        r = c.put(url, content=big, headers={"content-type": "application/json"})
        assert r.status_code == 413, r.text
        fits = {"t": t[:512], "expected": rows[:512], "answer": rows[:512]}
        assert c.put(url, json=fits).status_code == 200
