"""``lagrangelab serve --workers 2`` end to end, with Debian's nginx in front (issue 18).

* the config: ``nginx -t`` accepts what ``nginx-config`` prints; each worker's session
  prefix maps to that worker alone; nginx missing → an error naming the package;
* sessions created through the front land on both workers, and every later call of one
  (GET, PATCH, its state stream, its 3D view's websocket) reaches the worker that holds it;
* ``kill -9`` of a worker: its sessions are gone (502 while it is down, 404 once it is back),
  its streams close; the other worker's sessions never notice; the supervisor starts it again
  on the same port with the same id;
* SIGTERM drains: open streams are closed with 1012 ("service restart"), a computation in
  flight answers, every child exits by itself (none is killed), the supervisor exits 0;
* in Chromium (one page): the page whose session's worker is killed makes a new session on
  a live worker and says so in one line; when the whole server drains, it says that.

The measured times (kill → the page's notice, SIGTERM → all exited) are printed (``-s``).
"""

from __future__ import annotations

import json
import os
import secrets
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator

import httpx
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from browsing import needs_browser, needs_npm, watch
from fronting import NGINX, ROOT, Front, alive, needs_nginx, until
from lagrangelab.nginx import WorkerLayout, nginx_config
from lagrangelab.scenes.viser_backend import camera_message
from lagrangelab.supervisor import NginxMissing, find_nginx

RESTARTED = "The simulation restarted (the server was away)."
SERVER_RESTARTING = "The server is restarting; reconnecting…"


def _client() -> httpx.Client:
    """A browser of its own: a fresh browser-id cookie (the client hash of nginx)."""
    return httpx.Client(cookies={"lagrangelab_bid": secrets.token_urlsafe(16)}, timeout=60)


def _create(front: Front, http: httpx.Client, **body) -> tuple[str, str]:
    r = http.post(f"{front.base}/api/sessions", json={"system": "inverted_pendulum", **body})
    assert r.status_code == 201, r.text
    return r.json()["id"], r.headers["x-lagrangelab-worker"]


def _on_each_worker(front: Front, **body) -> dict[str, tuple[str, httpx.Client]]:
    """One session on each worker (new clients until the hash has sent one to each)."""
    found: dict[str, tuple[str, httpx.Client]] = {}
    for _ in range(64):
        http = _client()
        sid, worker = _create(front, http, **body)
        if worker in found:
            http.delete(f"{front.base}/api/sessions/{sid}")
            http.close()
            continue
        found[worker] = (sid, http)
        if len(found) == len(front.worker_ports):
            return found
    raise AssertionError(f"64 clients all landed on {sorted(found)}")


def _stream(front: Front, sid: str):
    return connect(f"ws://127.0.0.1:{front.port}/api/sessions/{sid}/stream", open_timeout=30)


def _frame(ws) -> dict:
    return json.loads(ws.recv(timeout=30))


# --- the config, without workers ------------------------------------------------------------


def test_each_worker_prefix_maps_to_that_worker_alone() -> None:
    text = nginx_config(WorkerLayout(port=9000, worker_ports=(9001, 9002, 9003)), runtime_dir="/x")
    for k, port in ((1, 9001), (2, 9002), (3, 9003)):
        assert f"~^/(?:api/sessions|viewer)/w{k}-  lagrangelab_w{k};" in text
        assert f"upstream lagrangelab_w{k} {{ server 127.0.0.1:{port}; }}" in text
    # the owners come before the catch-all of the API (nginx takes the first regex match)
    assert text.index("lagrangelab_w3;") < text.index("~^/api/  lagrangelab_clients;")
    assert 'hash "$remote_addr $cookie_lagrangelab_bid" consistent;' in text
    assert "least_conn;" in text and "client_max_body_size 65536;" in text


def test_nginx_missing_is_an_error_naming_the_debian_package(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.setattr("lagrangelab.supervisor.NGINX_CANDIDATES", (str(tmp_path / "nginx"),))
    with pytest.raises(NginxMissing, match="Debian package `nginx`"):
        find_nginx()
    env = {**os.environ, "PATH": str(tmp_path), "PYTHONPATH": str(ROOT / "server")}
    run = subprocess.run(
        [sys.executable, "-m", "lagrangelab.cli", "serve", "--workers", "2",
         "--nginx", str(tmp_path / "nginx"), "--runtime-dir", str(tmp_path / "run")],
        capture_output=True, text=True, env=env, timeout=120,
    )  # fmt: skip
    assert run.returncode == 2 and "apt-get install nginx" in run.stderr, run.stderr


@needs_nginx
def test_nginx_accepts_the_printed_config(tmp_path) -> None:
    run = subprocess.run(
        [sys.executable, "-m", "lagrangelab.cli", "nginx-config", "--workers", "3",
         "--port", "8123", "--runtime-dir", str(tmp_path)],
        capture_output=True, text=True, timeout=120,
        env={**os.environ, "PYTHONPATH": str(ROOT / "server")},
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    (tmp_path / "nginx-temp").mkdir()
    conf = tmp_path / "nginx.conf"
    conf.write_text(run.stdout)
    test = subprocess.run(
        [str(NGINX), "-t", "-p", f"{tmp_path}/", "-c", str(conf), "-e", "stderr"],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert test.returncode == 0, test.stderr
    assert "127.0.0.1:8126" in run.stdout  # the third worker, after 8123 + 1, + 2


# --- two workers behind nginx ---------------------------------------------------------------


@pytest.fixture(scope="module")
def front(tmp_path_factory) -> Iterator[Front]:
    f = Front(tmp_path_factory.mktemp("front"))
    yield f
    f.stop()


@needs_nginx
def test_sessions_land_on_both_workers_and_every_call_reaches_the_owner(front: Front) -> None:
    import viser

    sessions = _on_each_worker(front, q0=[0.4])
    assert sorted(sessions) == ["w1", "w2"]
    for worker, (sid, http) in sessions.items():
        assert sid.startswith(f"{worker}-")
        url = f"{front.base}/api/sessions/{sid}"
        r = http.get(url)
        assert r.status_code == 200 and r.json()["id"] == sid, r.text
        assert r.headers["x-lagrangelab-worker"] == worker
        r = http.patch(url, json={"params": {"l": 1.3}})
        assert r.status_code == 200 and r.headers["x-lagrangelab-worker"] == worker, r.text
        with _stream(front, sid) as ws:
            frames = [_frame(ws) for _ in range(3)]
        assert {f["id"] for f in frames} == {sid}
        assert frames[-1]["params_version"] >= 1  # the PATCH reached the same session
        assert frames[-1]["t"] > frames[0]["t"]
        # the 3D view's websocket reaches the owner's viewer hub: it counts the viewer
        with connect(
            f"ws://127.0.0.1:{front.port}/viewer/{sid}",
            subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
            open_timeout=30,
        ) as view:
            view.send(camera_message())  # a browser's first message: its camera
            assert isinstance(view.recv(timeout=30), bytes)
            until(
                lambda http=http, url=url: http.get(url).json()["viewers"] == 1,
                "the viewer to attach",
            )
        r = http.post(f"{front.base}/viewer/{sid}/frame")
        assert r.status_code == 204 and r.headers["x-lagrangelab-worker"] == worker
        # the same id on the other worker is no session: the prefix alone routes
        other = "w2" if worker == "w1" else "w1"
        r = http.get(f"{front.base}/api/sessions/{other}{sid[2:]}")
        assert r.status_code == 404 and r.headers["x-lagrangelab-worker"] == other
    for sid, http in sessions.values():
        http.delete(f"{front.base}/api/sessions/{sid}")
        http.close()


@needs_nginx
def test_kill_9_of_a_worker_loses_its_sessions_only_and_it_is_restarted(front: Front) -> None:
    sessions = _on_each_worker(front, q0=[0.4])
    (dead_sid, dead_http), (live_sid, live_http) = sessions["w1"], sessions["w2"]
    dead_stream, live_stream = _stream(front, dead_sid), _stream(front, live_sid)
    _frame(dead_stream), _frame(live_stream)
    pid, other_pid = front.pid("w1"), front.pid("w2")

    os.kill(pid, signal.SIGKILL)
    with pytest.raises(ConnectionClosed):  # its stream closes ...
        while True:
            _frame(dead_stream)
    # ... and while it is down its sessions answer 502 (nginx: the owner is unreachable)
    gone = until(
        lambda: (
            (r := dead_http.get(f"{front.base}/api/sessions/{dead_sid}")).status_code in (502, 404)
            and r
        ),
        "an answer about the dead worker's session",
    )
    # a new session of that client goes to a live worker meanwhile (or to w1 once it is back)
    assert _create(front, dead_http)[0][:3] in ("w1-", "w2-")

    # the other worker's session never noticed: its stream goes on, frame after frame
    t = [_frame(live_stream)["t"] for _ in range(30)]
    assert t == sorted(t) and t[-1] > t[0]
    assert live_http.get(f"{front.base}/api/sessions/{live_sid}").status_code == 200
    assert front.pid("w2") == other_pid and alive(other_pid)

    # the supervisor starts w1 again: a new process on the same port, with the same id
    until(lambda: front.pid("w1") != pid and front.answers("w1"), "w1 to be restarted")
    assert alive(front.pid("w1")) and not alive(pid)
    assert f"worker w1 (pid {pid}) was killed by SIGKILL" in front.log()
    r = dead_http.get(f"{front.base}/api/sessions/{dead_sid}")
    assert r.status_code == 404 and r.headers["x-lagrangelab-worker"] == "w1", r.text
    assert gone.status_code in (502, 404)
    live_stream.close()
    dead_stream.close()
    for sid, http in sessions.values():
        http.delete(f"{front.base}/api/sessions/{sid}")
        http.close()


@needs_nginx
def test_sigterm_drains_every_process_gracefully(tmp_path) -> None:
    front = Front(tmp_path)
    try:
        sessions = _on_each_worker(front, q0=[0.4])
        streams = [_stream(front, sid) for sid, _ in sessions.values()]
        for ws in streams:
            _frame(ws)
        pids = [front.pid(w) for w in sessions]
        pids.append(int((front.runtime / "nginx.pid").read_text()))
        # a computation in flight when the signal comes (~1.5 s of a worker's CPU)
        http = next(iter(sessions.values()))[1]
        answer: list[httpx.Response] = []
        work = threading.Thread(
            target=lambda: answer.append(
                http.post(
                    f"{front.base}/api/systems/planar_elbow/simulate",
                    json={
                        "q0": [0.5, 0.3],
                        "qd0": [0, 0],
                        "duration": 15.0,
                        "integrator": "rk45",
                    },
                )
            )
        )
        work.start()
        time.sleep(0.3)  # the request is at a worker (not an assertion: it only orders)
        took = front.stop(signal.SIGTERM)
        work.join(timeout=120)
        print(f"\nSIGTERM → supervisor, nginx and 2 workers exited in {took:.2f} s")
        assert front.proc.returncode == 0, front.log()
        for ws in streams:  # every viewer is told: "service restart"
            with pytest.raises(ConnectionClosed) as closed:
                while True:
                    _frame(ws)
            assert closed.value.rcvd is not None and closed.value.rcvd.code == 1012
        assert answer and answer[0].status_code == 200, answer and answer[0].text
        assert answer[0].json()["t"][-1] == pytest.approx(15.0)
        log = front.log()
        assert "draining" in log and "did not stop in time" not in log, log
        assert not any(alive(p) for p in pids)
    finally:
        front.stop(signal.SIGKILL)


# --- in Chromium: the page outlives its worker ----------------------------------------------


@needs_nginx
@needs_npm
@needs_browser
def test_the_page_restarts_its_session_on_a_live_worker_after_kill_9(front, browser) -> None:
    page = browser.new_page(viewport={"width": 1200, "height": 900})
    errors = watch(page)
    try:
        page.goto(f"{front.base}/systems/inverted_pendulum?q0=0.8")
        page.wait_for_selector("#live[data-ready='true']")
        page.wait_for_function("() => Number(document.getElementById('live').dataset.t) > 0.3")
        live = page.locator("#live")
        old = live.get_attribute("data-session")
        owner = old.split("-", 1)[0]
        assert owner in ("w1", "w2")
        pid = front.pid(owner)
        t0 = time.monotonic()
        os.kill(pid, signal.SIGKILL)
        status = "() => document.getElementById('live-status')?.textContent"
        try:
            page.wait_for_function(f"() => ({status})() === {RESTARTED!r}")
        except Exception as exc:  # say where the page stood
            raise AssertionError(f"no restart line: {page.evaluate(status)!r}") from exc
        took = time.monotonic() - t0
        print(f"\nkill -9 of {owner} → the page's '{RESTARTED}' in {took:.2f} s")
        new = live.get_attribute("data-session")
        assert new and new != old and live.get_attribute("data-restarts") == "1"
        r = httpx.get(f"{front.base}/api/sessions/{new}", timeout=30)
        assert r.status_code == 200 and r.json()["t"] > 0.3, r.text  # carried on, not from 0
        t1 = r.json()["t"]
        page.wait_for_function(
            f"() => Number(document.getElementById('live').dataset.t) > {t1} + 0.5"
        )
        until(
            lambda: (
                httpx.get(f"{front.base}/api/sessions/{new}", timeout=30).json()["viewers"] >= 1
            ),
            "the new session's 3D view",
        )
        unexpected = [
            e for e in errors if not any(k in e for k in ("WebSocket", "Failed to load", "502"))
        ]
        assert unexpected == [], unexpected

        # the whole server drains (SIGTERM): the page is told why its view stopped
        until(lambda: front.answers(owner), f"{owner} to be back")
        front.stop(signal.SIGTERM)
        try:
            page.wait_for_function(f"() => ({status})() === {SERVER_RESTARTING!r}")
        except Exception as exc:
            raise AssertionError(f"no drain line: {page.evaluate(status)!r}") from exc
    finally:
        page.close()


def test_a_runtime_folder_others_may_write_is_refused(tmp_path) -> None:
    """nginx runs the config written there: a folder made by someone else (in /tmp) or
    writable by others is refused before anything starts."""
    shared = tmp_path / "run"
    shared.mkdir()
    shared.chmod(0o777)
    env = {**os.environ, "PYTHONPATH": str(ROOT / "server")}
    run = subprocess.run(
        [sys.executable, "-m", "lagrangelab.cli", "serve", "--workers", "1", "--no-nginx",
         "--runtime-dir", str(shared)],
        capture_output=True, text=True, env=env, timeout=120,
    )  # fmt: skip
    assert run.returncode == 1 and "writable by no one else" in run.stderr, run.stderr
    assert not (shared / "nginx.conf").exists()
