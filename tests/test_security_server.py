"""The server ``lagrangelab serve`` starts closes slow clients and caps its connections
(docs/security.md). A real uvicorn on a loopback port; the connections are bounded in
count, and every wait has a generous timeout only against a hang."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator

import pytest

from lagrangelab.app import Settings, create_app
from lagrangelab.cli import server_config


@pytest.fixture
def serve() -> Iterator:
    """``serve(**settings)`` → the port of a uvicorn configured by ``server_config``."""
    import uvicorn

    started = []

    def start(**overrides) -> int:
        settings = Settings(warm=False, viewer=False, **overrides)
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.bind(("127.0.0.1", 0))
        config = server_config(create_app(settings), settings, log_level="warning")
        server = uvicorn.Server(config)
        thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
        thread.start()
        started.append((server, thread, sock))
        deadline = time.monotonic() + 20
        while not server.started:
            assert time.monotonic() < deadline, "uvicorn did not start"
            time.sleep(0.05)
        return sock.getsockname()[1]

    yield start
    for server, thread, sock in started:
        server.should_exit = True
        thread.join(timeout=15)
        sock.close()


def _get(port: int) -> bytes:
    with socket.create_connection(("127.0.0.1", port), timeout=20) as s:
        s.sendall(b"GET /api/systems HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
        return s.recv(64)


def test_a_client_that_never_finishes_its_headers_is_closed(serve):
    port = serve(header_timeout=1.0)
    half_open = []
    for _ in range(50):
        s = socket.create_connection(("127.0.0.1", port), timeout=20)
        s.sendall(b"GET /api/systems HTTP/1.1\r\nHost: 127.")  # and nothing more
        half_open.append(s)
    try:
        closed = 0
        for s in half_open:
            try:
                closed += s.recv(1024) == b""  # the server closed it (timeout: 20 s)
            except TimeoutError:
                pass
        assert closed == 50
        assert _get(port).startswith(b"HTTP/1.1 200")
    finally:
        for s in half_open:
            s.close()


def test_past_the_connection_cap_new_requests_get_503(serve):
    port = serve(header_timeout=30.0, max_connections=5)
    idle = [socket.create_connection(("127.0.0.1", port), timeout=20) for _ in range(6)]
    try:
        time.sleep(0.2)  # let the server accept them (not a measurement)
        assert _get(port).startswith(b"HTTP/1.1 503")
    finally:
        for s in idle:
            s.close()
    deadline = time.monotonic() + 20
    while not (reply := _get(port)).startswith(b"HTTP/1.1 200"):
        assert time.monotonic() < deadline, reply
        time.sleep(0.1)


def test_serve_sets_the_limits_explicitly():
    settings = Settings(warm=False, viewer=False, ws_max_size=12345, keep_alive=7)
    config = server_config(object(), settings)
    assert config.ws_max_size == 12345 and config.timeout_keep_alive == 7
    assert config.limit_concurrency == settings.max_connections
    assert config.proxy_headers is False  # the app's middleware reads X-Forwarded-For
    assert config.forwarded_allow_ips == "127.0.0.1"


def test_a_websocket_outlives_the_header_timeout(serve):
    from websockets.sync.client import connect

    port = serve(header_timeout=0.5)
    import json
    import urllib.request

    req = urllib.request.Request(
        f"http://127.0.0.1:{port}/api/sessions",
        data=json.dumps({"system": "inverted_pendulum"}).encode(),
        headers={"Content-Type": "application/json"},
    )
    sid = json.load(urllib.request.urlopen(req, timeout=20))["id"]
    with connect(f"ws://127.0.0.1:{port}/api/sessions/{sid}/stream", open_timeout=20) as ws:
        first = json.loads(ws.recv(timeout=20))
        time.sleep(1.5)  # three header timeouts: the upgraded connection stays
        later = json.loads(ws.recv(timeout=20))
    assert later["frame"] > first["frame"]
