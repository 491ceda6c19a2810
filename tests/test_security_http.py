"""The small doors and the size limits of the HTTP side (docs/security.md): bodies over
their limit are refused before they are read, every page has its security headers, the
instructor token is header-only and throttled, attempts are bounded and private, heavy
computations are bounded, and ``X-Forwarded-For`` counts only from a trusted proxy."""

from __future__ import annotations

import asyncio
import json
import os
import stat
import threading

import pytest
from fastapi.testclient import TestClient

from lagrangelab.app import Settings, create_app
from lagrangelab.exercises.attempts import AttemptStore
from test_exercise_api import TOKEN, FakeCourse

AUTH = {"Authorization": f"Bearer {TOKEN}"}


def make_app(**overrides):
    settings = {
        "warm": False,
        "viewer": False,
        "attempts_url": "sqlite://",
        "instructor_token": TOKEN,
        "check_timeout": 30.0,
        "check_limit": 1000,
        **overrides,
    }
    app = create_app(Settings(**settings))
    app.state.course = FakeCourse()
    return app


@pytest.fixture(scope="module")
def client():
    with TestClient(make_app()) as c:
        yield c


# --- request size ------------------------------------------------------------------------------
def _asgi_post(app, path: str, chunks: list[bytes], headers: list[tuple[bytes, bytes]]):
    """POST ``chunks`` straight through the ASGI app; returns (status, chunks it read)."""
    pulled = 0
    sent: list[dict] = []

    async def receive():
        nonlocal pulled
        if pulled < len(chunks):
            pulled += 1
            return {
                "type": "http.request",
                "body": chunks[pulled - 1],
                "more_body": pulled < len(chunks),
            }
        return {"type": "http.disconnect"}

    async def send(message):
        sent.append(message)

    scope = {
        "type": "http",
        "asgi": {"version": "3.0"},
        "http_version": "1.1",
        "method": "POST",
        "scheme": "http",
        "path": path,
        "raw_path": path.encode(),
        "query_string": b"",
        "root_path": "",
        "client": ("127.0.0.1", 5000),
        "server": ("test", 80),
        "headers": [(b"host", b"test"), (b"content-type", b"application/json"), *headers],
    }
    asyncio.run(app(scope, receive, send))
    start = next(m for m in sent if m["type"] == "http.response.start")
    return start["status"], pulled


def test_a_declared_huge_body_is_413_before_a_byte_is_read():
    app = make_app()
    status, pulled = _asgi_post(
        app,
        "/api/exercises/pend-v/check",
        [b"{" * 1024],
        [(b"content-length", str(200 * 2**20).encode())],
    )
    assert (status, pulled) == (413, 0)


def test_a_chunked_body_is_counted_as_it_streams():
    app = make_app()
    chunks = [b" " * 16384] * 1000  # 16 MB, no Content-Length
    status, pulled = _asgi_post(app, "/api/exercises/pend-v/check", chunks, [])
    assert status == 413
    assert pulled <= 65536 // 16384 + 1  # stopped right after the limit, not at 16 MB


def test_a_body_over_64_kb_is_413_and_under_it_is_read(client):
    big = json.dumps({"answer": "m", "student": "x" * 70_000})
    r = client.post(
        "/api/exercises/pend-v/check", content=big, headers={"content-type": "application/json"}
    )
    assert r.status_code == 413 and "65536 bytes" in r.json()["detail"], r.text
    r = client.post("/api/exercises/pend-v/check", json={"answer": "m g l cos(theta)"})
    assert r.status_code == 200, r.text


# --- security headers --------------------------------------------------------------------------
@pytest.mark.parametrize(
    "path", ["/", "/instructor", "/static/js/api.js", "/api/systems", "/systems/cartpole", "/nope"]
)
def test_every_page_has_the_security_headers(client, path):
    r = client.get(path)
    csp = r.headers["content-security-policy"]
    directives = dict(d.strip().split(" ", 1) for d in csp.split(";"))
    assert directives["frame-ancestors"] == "'self'", csp
    script = directives["script-src"].split()
    assert script[0] == "'self'" and all(s.startswith("'sha256-") for s in script[1:]), csp
    assert r.headers["x-content-type-options"] == "nosniff"
    assert r.headers["referrer-policy"] == "same-origin"


def test_the_viewer_has_its_own_policy_still_framed_only_by_the_app(client):
    r = client.get("/viewer/abc/")
    csp = r.headers["content-security-policy"]
    assert "frame-ancestors 'self'" in csp and "'wasm-unsafe-eval'" in csp, csp


# --- the instructor token ----------------------------------------------------------------------
def test_the_token_in_the_query_string_is_refused(client):
    r = client.get(f"/api/instructor/attempts.csv?token={TOKEN}")
    assert r.status_code == 400 and "Authorization" in r.json()["detail"], r.text
    assert client.get("/api/instructor/attempts.csv", headers=AUTH).status_code == 200


def test_wrong_tokens_are_throttled_per_address():
    with TestClient(make_app(token_failures=10, token_window=600.0)) as c:
        codes = [
            c.get(
                "/api/instructor/summary", headers={"Authorization": f"Bearer guess{i}"}
            ).status_code
            for i in range(30)
        ]
        assert codes[:10] == [401] * 10 and set(codes[10:]) == {429}, codes
        r = c.get("/api/instructor/summary", headers=AUTH)  # not even compared now
        assert r.status_code == 429 and int(r.headers["Retry-After"]) >= 1


# --- attempts ----------------------------------------------------------------------------------
def test_one_client_stores_a_bounded_number_of_attempts_per_exercise():
    app = make_app(attempts_per_day=3)
    with TestClient(app) as c:
        c.get("/api/systems")
        codes = [
            c.post(
                "/api/exercises/pend-v/check", json={"answer": "m", "student": "alice"}
            ).status_code
            for _ in range(5)
        ]
        assert codes == [200, 200, 200, 429, 429], codes
        r = c.post("/api/exercises/pend-eq/check", json={"answer": "m = m"})
        assert r.status_code == 200  # another exercise
        c.cookies.clear()
        c.get("/api/systems")  # another browser
        r = c.post("/api/exercises/pend-v/check", json={"answer": "m", "student": "alice"})
        assert r.status_code == 200
        assert app.state.attempts.count() == 5


def test_the_attempts_database_is_private(tmp_path):
    folder = tmp_path / "data"
    store = AttemptStore(f"sqlite:///{folder}/attempts.sqlite")
    store.record("pend-v", "ada", "m", {"status": "correct", "score": 1.0})
    files = sorted(folder.iterdir())
    assert {f.name for f in files} >= {
        "attempts.sqlite",
        "attempts.sqlite-wal",
        "attempts.sqlite-shm",
    }
    assert stat.S_IMODE(folder.stat().st_mode) == 0o700
    for f in files:
        assert stat.S_IMODE(f.stat().st_mode) == 0o600, f.name
    store.close()


def test_an_old_world_readable_database_is_narrowed(tmp_path):
    folder = tmp_path / "data"
    folder.mkdir(mode=0o755)
    db = folder / "attempts.sqlite"
    old = AttemptStore(f"sqlite:///{db}")
    old.count()
    old.close()
    os.chmod(folder, 0o755)
    os.chmod(db, 0o644)
    store = AttemptStore(f"sqlite:///{db}")
    assert store.count() == 0
    assert stat.S_IMODE(db.stat().st_mode) == 0o600
    assert stat.S_IMODE(folder.stat().st_mode) == 0o700
    store.close()


# --- heavy computations ------------------------------------------------------------------------
SIM = {"q0": [0.0, 0.1], "qd0": [0.0, 0.0], "duration": 10.0, "dt": 1e-3}


def test_simulate_is_bounded_by_steps_times_degrees_of_freedom():
    with TestClient(make_app(max_work=10_000)) as c:
        r = c.post("/api/systems/cartpole/simulate", json=SIM)  # 10 000 steps × 2
        assert r.status_code == 422, r.text
        (err,) = r.json()["detail"]
        assert err["loc"] == ["body", "duration"]
        assert "10000" in err["msg"] and "at most 5 s" in err["msg"], err
        r = c.post("/api/systems/cartpole/simulate", json={**SIM, "duration": 4.0})
        assert r.status_code == 200, r.text


def test_heavy_routes_wait_in_a_bounded_gate_then_503():
    app = make_app(heavy_workers=1, heavy_queue=0)
    with TestClient(app) as c:
        held, release = threading.Event(), threading.Event()

        def hold():
            with app.state.heavy_gate.slot():
                held.set()
                release.wait(30)

        t = threading.Thread(target=hold)
        t.start()
        try:
            assert held.wait(10)
            r = c.post("/api/systems/cartpole/simulate", json={**SIM, "duration": 0.1})
            assert r.status_code == 503 and "busy" in r.json()["detail"], r.text
            assert r.headers["Retry-After"]
        finally:
            release.set()
            t.join()
        r = c.post("/api/systems/cartpole/simulate", json={**SIM, "duration": 0.1})
        assert r.status_code == 200, r.text


def test_heavy_routes_are_rate_limited_per_client():
    with TestClient(make_app(heavy_limit=2, heavy_window=600.0)) as c:
        c.get("/api/systems")
        body = {**SIM, "duration": 0.1}
        codes = [c.post("/api/systems/cartpole/simulate", json=body).status_code for _ in range(3)]
        assert codes == [200, 200, 429], codes


# --- who the client is -------------------------------------------------------------------------
def _two_forwarded_checks(app) -> list[int]:
    with TestClient(app) as c:
        codes = []
        for address in ("203.0.113.1", "203.0.113.2"):
            c.cookies.clear()
            r = c.post(
                "/api/exercises/pend-v/check",
                json={"answer": "m"},
                headers={"X-Forwarded-For": address},
            )
            codes.append(r.status_code)
        return codes


def test_x_forwarded_for_names_the_client_only_from_a_trusted_proxy():
    # TestClient's peer is "testclient": trusted, two addresses are two clients
    assert _two_forwarded_checks(make_app(check_limit=1, forwarded_allow_ips="testclient")) == [
        200,
        200,
    ]
    # not trusted (the default trusts 127.0.0.1 only): the header is ignored
    assert _two_forwarded_checks(make_app(check_limit=1)) == [200, 429]
