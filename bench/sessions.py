"""Live sessions: PATCH-to-scene latency, CPU per session, sessions that keep 60 Hz.

Runs the app under uvicorn in a child process (so its CPU time can be read from
``/proc``) and, in this process, fake 3D viewers: websocket clients of ``/viewer/{id}``
through the app's proxy, which introduce themselves to viser with one camera message, as
a browser does, and then read every websocket frame, counting those that move the scene
(they do not render). Their own CPU time is printed too: they share the two cores.

1. **Latency**: a running planar_elbow session with one viewer; ``PATCH`` ``l1`` back and
   forth; the time from sending the PATCH to the first websocket frame that carries the
   resized link (a ``dimensions`` update) — HTTP, the wait for the next tick, drawing,
   viser and the proxy included. Goal: p95 ≤ 50 ms.
2. **CPU per live session** at 60 Hz (physics at 1 ms + energies + drawing for one
   viewer + the proxy), for the pendulum, planar_elbow and the PUMA 560: the server's CPU
   time over a window, minus its idle CPU, per session.
3. **Capacity**: how many sessions with a viewer each keep 60 Hz: < 1 % late frames
   (``GET /api/sessions``: frames and late frames of the shared ticker) *and* at least
   99 % of the ticks arriving at every viewer as scene updates (a ticker on time is not
   enough: when viser's event loop falls behind, it merges frames, and viewers see fewer).

4. **Workers** (``--workers 1,2``): the same through ``lagrangelab serve --workers N`` and
   its nginx, one browser id per session (nginx spreads the clients over the workers):
   per N, the sessions with a viewer each held at 60 Hz (< 1 % late frames on *every*
   worker, ≥ 99 % of the ticks reaching the viewers), the PATCH → frame p95 through nginx,
   and the CPU of each process (workers, nginx, the fake viewers).

    .venv/bin/python bench/sessions.py [--quick]
    .venv/bin/python bench/sessions.py --workers 1,2 [--quick]
"""

from __future__ import annotations

import argparse
import asyncio
import math
import os
import random
import secrets
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
import websockets
from websockets.asyncio.client import connect

from lagrangelab.scenes.viser_backend import camera_message
from lagrangelab.scenes.wire import payload

ROOT = Path(__file__).resolve().parents[1]
TICKS = os.sysconf("SC_CLK_TCK")
Q0 = {  # away from equilibria, so that every frame moves
    "inverted_pendulum": [0.3],
    "planar_elbow": [0.5, 0.3],
    "puma560": [0.1, -0.4, 0.3, 0.2, 0.5, 0.1],
}


BENCH_ENV = {
    "LAGRANGELAB_EXPIRY": "600",
    "PYTHONUNBUFFERED": "1",
    # one machine plays a whole class: the per-client and per-address quotas (4 live
    # sessions a browser, 100 an address, 10 new ones a minute) would answer 429
    "LAGRANGELAB_SESSIONS_PER_CLIENT": "10000",
    "LAGRANGELAB_SESSIONS_PER_ADDRESS": "100000",
    "LAGRANGELAB_SESSION_RATE": "100000/60",
}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _cpu_seconds(pid: int) -> float:
    """utime + stime of a process and its threads (s), from /proc/<pid>/stat."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


class Server:
    """The app in a child process on a free port."""

    def __init__(self):
        self.port = _free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        env = dict(os.environ, **BENCH_ENV)
        self.proc = subprocess.Popen(
            [
                sys.executable, "-m", "uvicorn", "--factory", "lagrangelab.app:create_app",
                "--host", "127.0.0.1", "--port", str(self.port), "--log-level", "warning",
            ],
            cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        self.http = httpx.Client(base_url=self.base, timeout=120)
        deadline = time.monotonic() + 60
        while True:
            try:
                if self.http.get("/api/sessions").status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            if time.monotonic() > deadline or self.proc.poll() is not None:
                raise RuntimeError("the server did not start")
            time.sleep(0.2)

    def create(self, system: str, **body) -> str:
        r = self.http.post("/api/sessions", json={"system": system, **body})
        r.raise_for_status()
        return r.json()["id"]

    def delete_all(self, ids) -> None:
        for sid in ids:
            self.http.delete(f"/api/sessions/{sid}")

    def stats(self) -> dict:
        return self.http.get("/api/sessions").json()

    def cpu(self) -> float:
        return _cpu_seconds(self.proc.pid)

    def close(self) -> None:
        self.http.close()
        self.proc.terminate()
        try:
            self.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()


class Viewer:
    """A fake browser: reads every scene update of one session through the proxy."""

    def __init__(self, base: str, sid: str):
        import viser

        self.url = base.replace("http", "ws", 1) + f"/viewer/{sid}"
        self.protocol = f"viser-v{viser.__version__}"
        self.poses = 0
        self.watch: bytes | None = None
        self.seen: asyncio.Future | None = None
        self.ws = None
        self.task: asyncio.Task | None = None

    async def start(self) -> None:
        self.ws = await connect(
            self.url,
            subprotocols=[self.protocol],
            max_size=None,
            compression=None,  # type: ignore[list-item]
        )
        await self.ws.send(camera_message())
        self.task = asyncio.create_task(self._read())

    async def _read(self) -> None:
        try:
            async for data in self.ws:
                body = payload(data) if isinstance(data, bytes) else b""
                if b"SetOrientationMessage" in body or b"SetPositionMessage" in body:
                    self.poses += 1
                if self.seen is not None and not self.seen.done():
                    if self.watch is None or self.watch in body:
                        self.seen.set_result(time.perf_counter())
        except websockets.exceptions.ConnectionClosed:
            pass

    def expect(self, needle: bytes | None) -> asyncio.Future:
        self.watch = needle
        self.seen = asyncio.get_running_loop().create_future()
        return self.seen

    async def close(self) -> None:
        if self.ws is not None:
            await self.ws.close()
        if self.task is not None:
            await asyncio.gather(self.task, return_exceptions=True)


async def _attach(server: Server, ids: list[str]) -> list[Viewer]:
    viewers = [Viewer(server.base, sid) for sid in ids]
    for i in range(0, len(viewers), 20):  # a few at a time, as a class would arrive
        await asyncio.gather(*(v.start() for v in viewers[i : i + 20]))
    deadline = time.monotonic() + 30
    while any(server.http.get(f"/api/sessions/{sid}").json()["viewers"] < 1 for sid in ids):
        if time.monotonic() > deadline:
            raise RuntimeError("viewers did not attach")
        await asyncio.sleep(0.2)
    return viewers


def _percentile(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    k = min(len(xs) - 1, max(0, round(q / 100 * (len(xs) - 1))))
    return xs[k]


async def latency(server: Server, n: int) -> dict[str, float]:
    sid = server.create("planar_elbow", q0=Q0["planar_elbow"])
    (viewer,) = await _attach(server, [sid])
    await asyncio.sleep(1.0)
    out = []
    async with httpx.AsyncClient(base_url=server.base, timeout=30) as http:
        for k in range(n):
            seen = viewer.expect(b"dimensions")  # the resized link: a geometry update
            t0 = time.perf_counter()
            r = await http.patch(
                f"/api/sessions/{sid}", json={"params": {"l1": 1.0 + 0.2 * (k % 2 == 0)}}
            )
            r.raise_for_status()
            t1 = await asyncio.wait_for(seen, timeout=5)
            out.append(1e3 * (t1 - t0))
            await asyncio.sleep(0.05 + 0.05 * (k % 3))  # not in phase with the ticker
    await viewer.close()
    server.delete_all([sid])
    return {"p50": statistics.median(out), "p95": _percentile(out, 95), "max": max(out)}


async def cpu_per_session(server: Server, system: str, n: int, window: float, *, viewers: bool):
    ids = [server.create(system, q0=Q0[system]) for _ in range(n)]
    try:
        vs = await _attach(server, ids) if viewers else []
    except RuntimeError:
        server.delete_all(ids)
        raise
    await asyncio.sleep(1.5)
    s0, c0, w0 = server.stats(), server.cpu(), time.perf_counter()
    m0, b0 = sum(v.poses for v in vs), sum(os.times()[:2])
    await asyncio.sleep(window)
    s1, c1, w1 = server.stats(), server.cpu(), time.perf_counter()
    m1, b1 = sum(v.poses for v in vs), sum(os.times()[:2])
    for v in vs:
        await v.close()
    server.delete_all(ids)
    frames = s1["frames"] - s0["frames"]
    late = s1["late"] - s0["late"]
    per_frame = 1e3 / frames if frames else math.nan
    return {
        "cpu": (c1 - c0) / (w1 - w0),
        "late": late / frames if frames else 1.0,
        # this window's ticks: wall time, and the ticker thread's own CPU time
        "tick_ms": (s1["busy_seconds"] - s0["busy_seconds"]) * per_frame,
        "tick_cpu_ms": (s1["cpu_seconds"] - s0["cpu_seconds"]) * per_frame,
        # the fake viewers' own CPU (this process): they share the machine
        "viewers_cpu": (b1 - b0) / (w1 - w0),
        "fps": frames / (w1 - w0),
        # what a viewer receives: frames that move the scene per second, each viewer
        "rx": (m1 - m0) / len(vs) / (w1 - w0) if vs else 0.0,
    }


async def idle_cpu(server: Server, window: float) -> float:
    c0, w0 = server.cpu(), time.perf_counter()
    await asyncio.sleep(window)
    return (server.cpu() - c0) / (time.perf_counter() - w0)


async def main(quick: bool) -> None:
    server = Server()
    try:
        for system in ("inverted_pendulum", "planar_elbow", "puma560"):  # compile once
            server.delete_all([server.create(system)])
        window = 3.0 if quick else 5.0
        base = await idle_cpu(server, window)
        print(f"idle server CPU: {100 * base:.1f} % of one core\n")

        lat = await latency(server, 40 if quick else 100)
        print("PATCH of l1 → first scene update with the resized link (ms, end to end)")
        print(
            f"  p50 {lat['p50']:.1f}   p95 {lat['p95']:.1f}   max {lat['max']:.1f}"
            "   (goal p95 ≤ 50)\n"
        )

        print("CPU per live session at 60 Hz (% of one core; physics 1 ms RK4)")
        print(f"  {'system':<18}{'sessions':>9}{'viewer':>8}{'CPU/session':>13}{'late':>8}")
        for system, n in (("inverted_pendulum", 10), ("planar_elbow", 10), ("puma560", 4)):
            for with_viewer in (False, True):
                r = await cpu_per_session(server, system, n, window, viewers=with_viewer)
                per = 100 * (r["cpu"] - base) / n
                print(
                    f"  {system:<18}{n:>9}{'yes' if with_viewer else 'no':>8}"
                    f"{per:>12.2f}%{100 * r['late']:>7.2f}%"
                )
        print()

        print(
            "Sessions that keep 60 Hz: < 1 % late frames of the shared ticker and, with a "
            "viewer, ≥ 99 % of the ticks reaching each viewer as scene updates"
        )
        print(
            f"  {'system':<18}{'viewer':>7}{'sessions':>9}{'late':>8}{'tick ms':>9}"
            f"{'its CPU':>8}{'fps':>6}{'rx/s':>7}{'server':>8}{'viewers':>8}"
        )
        best: dict[tuple[str, bool], int] = {}
        plans = (
            (True, (20, 40, 50, 60) if quick else (10, 20, 30, 40, 50, 60, 70, 80)),
            (False, (100, 200) if quick else (100, 200, 300, 400)),
        )
        for with_viewer, counts in plans:
            for system in ("inverted_pendulum", "planar_elbow"):
                for n in counts:
                    try:
                        r = await cpu_per_session(server, system, n, window, viewers=with_viewer)
                    except RuntimeError as exc:  # e.g. viewers that did not attach in time
                        print(f"  {system:<18}{'yes' if with_viewer else 'no':>7}{n:>9}  {exc}")
                        break
                    rx = f"{r['rx']:>7.1f}" if with_viewer else f"{'–':>7}"
                    cpus = f"{100 * r['cpu']:>7.0f}%{100 * r['viewers_cpu']:>7.0f}%"
                    print(
                        f"  {system:<18}{'yes' if with_viewer else 'no':>7}{n:>9}"
                        f"{100 * r['late']:>7.2f}%{r['tick_ms']:>9.2f}{r['tick_cpu_ms']:>8.2f}"
                        f"{r['fps']:>6.1f}{rx}{cpus}"
                    )
                    # every tick reaches every viewer (the ticker's own rate is measured
                    # between two HTTP reads of its counters: 59.7 is 60)
                    if r["late"] >= 0.01 or (with_viewer and r["rx"] < 0.99 * r["fps"]):
                        break
                    best[system, with_viewer] = n
        print()
        for (system, with_viewer), n in best.items():
            what = "with a viewer each" if with_viewer else "without a viewer (physics + energies)"
            print(f"  {system}: {n} sessions {what} keep 60 Hz")
    finally:
        server.close()


# --- `serve --workers N`: the same viewers, through nginx ------------------------------------


class Front:
    """``lagrangelab serve --workers N`` (supervisor, nginx, N workers) on free ports.

    Sessions are created by as many browsers (a browser-id cookie each), as a class would
    create them: nginx spreads the clients over the workers by a hash of the cookie. The
    ticker counters are read from each worker directly (its own port), the CPU time of
    every process from ``/proc``."""

    def __init__(self, workers: int):
        self.workers = workers
        self.port = _free_ports(workers + 1)
        self.worker_ports = [self.port + 1 + k for k in range(workers)]
        self.base = f"http://127.0.0.1:{self.port}"
        self.runtime = Path(tempfile.mkdtemp(prefix="lagrangelab-bench-"))
        env = dict(
            os.environ,
            **BENCH_ENV,
            LAGRANGELAB_DATABASE_URL=f"sqlite:///{self.runtime / 'attempts.sqlite'}",
        )
        self.log = (self.runtime / "supervisor.log").open("w")
        self.proc = subprocess.Popen(
            [
                sys.executable, "-m", "lagrangelab.cli", "serve", "--workers", str(workers),
                "--port", str(self.port), "--no-warm", "--runtime-dir", str(self.runtime),
            ],
            cwd=ROOT, env=env, stdout=self.log, stderr=subprocess.STDOUT,
        )  # fmt: skip
        self.http = httpx.Client(base_url=self.base, timeout=120)
        deadline = time.monotonic() + 120
        while not all(self._answers(p) for p in self.worker_ports) or not self._answers(self.port):
            if time.monotonic() > deadline or self.proc.poll() is not None:
                raise RuntimeError(f"serve --workers did not start; see {self.log.name}")
            time.sleep(0.2)

    @staticmethod
    def _answers(port: int) -> bool:
        try:
            return httpx.get(f"http://127.0.0.1:{port}/api/sessions", timeout=5).is_success
        except httpx.HTTPError:
            return False

    def create(self, system: str, **body) -> str:
        bid = secrets.token_urlsafe(16)  # a browser of its own
        r = self.http.post(
            "/api/sessions",
            json={"system": system, **body},
            headers={"Cookie": f"lagrangelab_bid={bid}"},
        )
        r.raise_for_status()
        return r.json()["id"]

    def delete_all(self, ids) -> None:
        for sid in ids:
            self.http.delete(f"/api/sessions/{sid}")

    def worker_stats(self) -> list[dict]:
        return [
            httpx.get(f"http://127.0.0.1:{p}/api/sessions", timeout=30).json()
            for p in self.worker_ports
        ]

    def processes(self) -> dict[str, list[int]]:
        """``w1``… → its pid; ``nginx`` → its master and worker processes."""
        out = {
            f"w{k}": [int((self.runtime / f"w{k}.pid").read_text())]
            for k in range(1, self.workers + 1)
        }
        master = int((self.runtime / "nginx.pid").read_text())
        children = Path(f"/proc/{master}/task/{master}/children").read_text().split()
        out["nginx"] = [master, *map(int, children)]
        return out

    def cpu(self) -> dict[str, float]:
        return {k: sum(_cpu_seconds(p) for p in ps) for k, ps in self.processes().items()}

    def close(self) -> None:
        self.http.close()
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.log.close()
        shutil.rmtree(self.runtime, ignore_errors=True)


def _free_ports(n: int) -> int:
    """The first of ``n`` consecutive free loopback ports."""
    for _ in range(200):
        base = random.randrange(20000, 60000)
        try:
            socks = []
            for k in range(n):
                sock = socket.socket()
                socks.append(sock)
                sock.bind(("127.0.0.1", base + k))
            return base
        except OSError:
            continue
        finally:
            for sock in socks:
                sock.close()
    raise RuntimeError(f"no {n} consecutive free ports")


async def held(front: Front, system: str, n: int, window: float) -> dict:
    """``n`` sessions with a viewer each, through nginx: the worst worker's late frames,
    the frames each viewer receives, CPU per process (fraction of one core)."""
    ids = [front.create(system, q0=Q0[system]) for _ in range(n)]
    try:
        vs = await _attach(front, ids)  # type: ignore[arg-type]
    except RuntimeError:
        front.delete_all(ids)
        raise
    await asyncio.sleep(1.5)
    s0, c0, w0 = front.worker_stats(), front.cpu(), time.perf_counter()
    m0, b0 = sum(v.poses for v in vs), sum(os.times()[:2])
    await asyncio.sleep(window)
    s1, c1, w1 = front.worker_stats(), front.cpu(), time.perf_counter()
    m1, b1 = sum(v.poses for v in vs), sum(os.times()[:2])
    for v in vs:
        await v.close()
    front.delete_all(ids)
    dt = w1 - w0
    late, fps = [], []
    for a, b in zip(s0, s1, strict=True):
        frames = b["frames"] - a["frames"]
        late.append((b["late"] - a["late"]) / frames if frames else 1.0)
        fps.append(frames / dt)
    cpu = {k: (c1[k] - c0[k]) / dt for k in c1 if k in c0}
    cpu["viewers"] = (b1 - b0) / dt
    return {
        "late": max(late),
        "fps": min(fps),
        "rx": (m1 - m0) / len(vs) / dt,
        "cpu": cpu,
        "per_worker": [b["sessions"] for b in s1],
    }


async def main_workers(counts: list[int], quick: bool) -> None:
    """The table of ``--workers``: for each N, sessions held at 60 Hz through nginx, the
    PATCH → frame latency, CPU per process."""
    system = "planar_elbow"
    window = 3.0 if quick else 5.0
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"{os.cpu_count()} cores; {system}, a fake viewer per session (this process)\n")
    rows = []
    for workers in counts:
        front = Front(workers)
        try:
            for sid in [front.create(system) for _ in range(2 * workers)]:  # compile on each
                front.delete_all([sid])
            lat = await latency(front, 40 if quick else 100)  # type: ignore[arg-type]
            print(
                f"{workers} worker{'s' if workers > 1 else ''}: PATCH → resized link in the "
                f"viewer, through nginx: p50 {lat['p50']:.1f} ms, p95 {lat['p95']:.1f} ms"
            )
            names = [f"w{k}" for k in range(1, workers + 1)]
            print(
                f"  {'sessions':>8}{'on each':>12}{'late':>8}{'fps':>6}{'rx/s':>7}"
                + "".join(f"{n:>7}" for n in names)
                + f"{'nginx':>7}{'viewers':>8}"
            )
            best, best_cpu = 0, {}
            step = 10 if quick else 5
            n = 10 * workers
            while n <= 300:
                try:
                    r = await held(front, system, n, window)
                except RuntimeError as exc:
                    print(f"  {n:>8}  {exc}")
                    break
                cpu = r["cpu"]
                print(
                    f"  {n:>8}{'/'.join(map(str, r['per_worker'])):>12}"
                    f"{100 * r['late']:>7.2f}%{r['fps']:>6.1f}{r['rx']:>7.1f}"
                    + "".join(f"{100 * cpu[k]:>6.0f}%" for k in names)
                    + f"{100 * cpu['nginx']:>6.0f}%{100 * cpu['viewers']:>7.0f}%"
                )
                if r["late"] >= 0.01 or r["rx"] < 0.99 * r["fps"]:
                    break
                best, best_cpu = n, cpu
                n += step * workers
            rows.append((workers, best, lat["p95"], best_cpu))
        finally:
            front.close()
        print()
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}\n")
    print(
        "| workers | sessions held at 60 Hz (< 1 % late) | PATCH → frame p95 | CPU at that load |"
    )
    print("| --- | --- | --- | --- |")
    for workers, best, p95, cpu in rows:
        text = ", ".join(f"{k} {100 * v:.0f} %" for k, v in cpu.items())
        print(f"| {workers} | {best} | {p95:.1f} ms | {text} |")
    one = next((best for workers, best, _, _ in rows if workers == 1), 0)
    for workers, best, _, _ in rows:
        if workers > 1 and one:
            print(f"\n{workers} workers hold {best / one:.2f}× the sessions of 1")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter windows, fewer points")
    ap.add_argument(
        "--workers",
        default=None,
        metavar="N[,N…]",
        help="through `serve --workers N` and nginx, for each N (e.g. 1,2); "
        "without it, one uvicorn process, no nginx",
    )
    args = ap.parse_args()
    if args.workers:
        asyncio.run(main_workers([int(n) for n in args.workers.split(",")], args.quick))
    else:
        asyncio.run(main(args.quick))
