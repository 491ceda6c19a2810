"""What one anonymous client can do to everyone else (docs/security.md), measured.

Three scenarios, each against the app of the ``lagrangelab`` on ``PYTHONPATH`` (run it
once with the code before a change and once after):

* ``checks``: another client's answer-check latency (p50, p95, and how many answered
  ``busy`` or 429) while one client floods the checker — (a) a slow answer every 1.4 s,
  (b) 50 slow answers at once. The slow answer is ``(m + g + l + theta)^100 = 0`` against
  an equation (the checker expands the power until the 3 s limit stops it). In process,
  through httpx's ASGI transport, with the real sandbox pool (2 workers, 3 s).
* ``body``: the server's resident memory before and after one 200 MB JSON body, and the
  status it answered (a real ``lagrangelab serve`` on a loopback port).
* ``sessions``: how many live sessions one client can create, and whether re-reading one
  keeps it alive past the expiry.

    PYTHONPATH=server .venv/bin/python bench/abuse.py checks|body|sessions

Every loop is bounded in count and time, and talks to 127.0.0.1 only.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import socket
import statistics
import subprocess
import sys
import time

import sympy as sp

SLOW = "(m + g + l + theta)^100 = 0"
m, g, l, theta = sp.symbols("m g l theta")
RANGES = {"m": (0.5, 3.0), "g": (9.0, 10.0), "l": (0.2, 2.0), "theta": (-3.0, 3.0)}


class _Exercise:
    def __init__(self, expected):
        self.expected = expected

    def job(self, answer, fmt="text"):
        from lagrangelab.exercises.grading import GradeJob

        return GradeJob(answer, self.expected, RANGES, (), fmt, {"theta": r"\theta"})


class _Course:
    """``pend-v`` (V of the inverted pendulum) and ``pend-eq`` (an equation)."""

    def __init__(self):
        self.exercises = {
            "pend-v": _Exercise(m * g * l * sp.cos(theta)),
            "pend-eq": _Exercise(sp.Eq(m * l**2 * g, m * g * l * sp.sin(theta))),
        }

    def exercise(self, exercise_id):
        return self.exercises[exercise_id]


def _p(values: list[float], q: float) -> float:
    values = sorted(values)
    return values[min(len(values) - 1, int(q * len(values)))]


async def _flood(pattern: str, normal_checks: int = 20) -> dict:
    import httpx

    from lagrangelab.app import Settings, create_app

    app = create_app(Settings(warm=False, viewer=False, attempts_url="sqlite://"))
    app.state.course = _Course()
    transport = httpx.ASGITransport(app=app)
    base = "http://127.0.0.1"
    timeout = httpx.Timeout(60.0)
    async with (
        httpx.AsyncClient(transport=transport, base_url=base, timeout=timeout) as flooder,
        httpx.AsyncClient(transport=transport, base_url=base, timeout=timeout) as ada,
    ):
        await flooder.get("/api/systems")  # each client its browser cookie (if any)
        await ada.get("/api/systems")
        for _ in range(2):  # start the workers, unmeasured
            await ada.post("/api/exercises/pend-v/check", json={"answer": "m", "student": "ada"})
        slow = {"answer": SLOW, "student": "flooder"}
        flood: list[asyncio.Task] = []
        stop = asyncio.Event()

        async def every(seconds: float) -> None:
            while not stop.is_set():
                flood.append(
                    asyncio.create_task(flooder.post("/api/exercises/pend-eq/check", json=slow))
                )
                await asyncio.sleep(seconds)

        if pattern == "steady":
            driver = asyncio.create_task(every(1.4))
        else:
            flood.extend(
                asyncio.create_task(flooder.post("/api/exercises/pend-eq/check", json=slow))
                for _ in range(50)
            )
            driver = None
        await asyncio.sleep(0.5)
        latencies, outcomes = [], []
        for _ in range(normal_checks):
            t = time.monotonic()
            r = await ada.post(
                "/api/exercises/pend-v/check", json={"answer": "m g l cos(theta)", "student": "ada"}
            )
            latencies.append(time.monotonic() - t)
            body = r.json()
            outcomes.append(body.get("status") if r.status_code == 200 else str(r.status_code))
            if body.get("diagnosis") == "busy":
                outcomes[-1] = "busy"
            await asyncio.sleep(0.5)
        stop.set()
        if driver is not None:
            await driver
        codes = [(await t).status_code for t in flood]
    await app.state.sandbox.aclose()
    return {
        "pattern": pattern,
        "p50_s": round(statistics.median(latencies), 2),
        "p95_s": round(_p(latencies, 0.95), 2),
        "max_s": round(max(latencies), 2),
        "other_client_outcomes": {k: outcomes.count(k) for k in set(outcomes)},
        "flooder_statuses": {k: codes.count(k) for k in set(codes)},
    }


def _serve(port: int, env: dict) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "lagrangelab.cli", "serve", "--port", str(port), "--no-warm"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            return proc
        except OSError:
            time.sleep(0.2)
    proc.kill()
    raise RuntimeError("the server did not start")


def _rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        kb = next(int(line.split()[1]) for line in f if line.startswith("VmRSS"))
    return kb / 1024


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def body() -> dict:
    port = _free_port()
    env = {**os.environ, "LAGRANGELAB_VIEWER": "0", "LAGRANGELAB_DATABASE_URL": "sqlite://"}
    proc = _serve(port, env)
    try:
        time.sleep(1.0)
        before = _rss_mb(proc.pid)
        size = 200 * 2**20
        payload = b'{"answer": "' + b"m" * (size - 14) + b'"}'
        head = (
            f"POST /api/exercises/x/check HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n"
            f"Content-Type: application/json\r\nContent-Length: {len(payload)}\r\n"
            "Connection: close\r\n\r\n"
        ).encode()
        t = time.monotonic()
        with socket.create_connection(("127.0.0.1", port), timeout=120) as s:
            s.sendall(head)
            peak = before
            try:
                for i in range(0, len(payload), 2**20):
                    s.sendall(payload[i : i + 2**20])
                    if i % (16 * 2**20) == 0:
                        peak = max(peak, _rss_mb(proc.pid))
            except (BrokenPipeError, ConnectionResetError):
                pass  # the server answered and closed before the end: the point
            reply = s.recv(200).split(b"\r\n")[0].decode()
        seconds = time.monotonic() - t
        peak = max(peak, _rss_mb(proc.pid))
        return {
            "rss_before_mb": round(before),
            "rss_peak_mb": round(peak),
            "rss_after_mb": round(_rss_mb(proc.pid)),
            "reply": reply,
            "seconds": round(seconds, 1),
        }
    finally:
        proc.terminate()
        proc.wait(20)


def sessions() -> dict:
    from fastapi.testclient import TestClient

    from lagrangelab.app import Settings, create_app

    body = {"system": "inverted_pendulum", "running": False}
    app = create_app(Settings(warm=False, viewer=False, session_expiry=600.0))
    with TestClient(app) as c:
        c.get("/api/systems")  # one browser (its cookie, where there is one)
        refusal = None
        for _ in range(600):
            r = c.post("/api/sessions", json=body)
            if r.status_code != 201:
                refusal = r.text[:100]
                break
        held = len(app.state.sessions)
        c.cookies.clear()
        other = c.post("/api/sessions", json=body).status_code  # another student, after
    app = create_app(Settings(warm=False, viewer=False, session_expiry=2.0))
    with TestClient(app) as c:
        sid = c.post("/api/sessions", json=body).json()["id"]
        for _ in range(40):  # 8 s of re-reading: 4 expiries
            c.get(f"/api/sessions/{sid}")
            time.sleep(0.2)
        alive = c.get(f"/api/sessions/{sid}").status_code == 200
    return {
        "sessions_one_client_held": held,
        "refusal": refusal,
        "another_client_then_got": other,
        "re_reading_kept_it_alive": alive,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("scenario", choices=["checks", "body", "sessions"])
    args = parser.parse_args()
    if args.scenario == "checks":
        for pattern in ("steady", "burst"):
            print(json.dumps(asyncio.run(_flood(pattern))))
    elif args.scenario == "body":
        print(json.dumps(body()))
    else:
        print(json.dumps(sessions()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
