"""A class opening its lessons together, in the first minute after the server starts.

Starts ``lagrangelab serve`` (warm-up on, as a course server runs it; the user's disk cache
of derivations is used, so "cold" here means a new process, not a new cache) and, from the
moment its port answers, lets ``--students`` simulated students each open a lesson
(``GET /api/lessons/{slug}``) and then check a right answer of one of its exercises about
once a second, for ``--seconds`` seconds. The lessons are taken round-robin over the
course (the PUMA 560 among them), so the students ask for what the warm-up has not done
yet, as a class does.

The table gives, per time window after the port first answered, the count, p50, p95 and
max of the check latency (request sent → verdict received) and of the lesson load. Goal
(issue 14): checks p95 ≤ 300 ms, also in the first minute.

    .venv/bin/python bench/warmup.py [--students 8] [--seconds 60] [--no-warm] [--cold]

``--cold`` gives the server an empty disk cache (as after an upgrade of the engine): it
derives every system while the students work.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "server"))

from lagrangelab.content.course import Course  # noqa: E402

WINDOWS = ((0, 10), (10, 30), (30, 60), (60, 10**9))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def exercises() -> list[tuple[str, str, str]]:
    """``(lesson slug, exercise id, a right test answer)``, one per lesson, in course order."""
    course = Course(ROOT / "lessons")
    out = []
    for row in course.summaries():
        if row["broken"] is not None:
            continue
        lesson = course.lesson(row["slug"])
        for ex in lesson.exercises:
            right = [t.answer for t in ex.tests if t.outcome == "correct"]
            if right:
                out.append((row["slug"], ex.id, right[0]))
                break
    return out


def pct(xs: list[float], p: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, round(p / 100 * (len(xs) - 1)))]


async def student(
    k: int, base: str, todo: list[tuple[str, str, str]], t0: float, until: float, out: dict
) -> None:
    async with httpx.AsyncClient(base_url=base, timeout=60) as client:
        slug, ex_id, answer = todo[k % len(todo)]
        s = time.monotonic()
        r = await client.get(f"/api/lessons/{slug}")
        code = 0 if r.status_code == 200 else r.status_code
        out["lesson"].append((s - t0, time.monotonic() - s, slug, code))
        while time.monotonic() < until:
            s = time.monotonic()
            r = await client.post(
                f"/api/exercises/{ex_id}/check",
                json={"answer": answer, "student": f"bench-{k}"},
            )
            took = time.monotonic() - s
            ok = r.status_code == 200 and r.json().get("status") == "correct"
            out["check"].append((s - t0, took, ex_id, r.status_code if not ok else 0))
            await asyncio.sleep(max(0.0, 1.0 - took))
            k += len(todo) // 3 or 1  # the next check is on another lesson's exercise
            slug, ex_id, answer = todo[k % len(todo)]


def table(name: str, rows: list[tuple[float, float, str, int]]) -> None:
    print(f"\n{name}: latency by time after the port answered (ms)")
    print(f"{'window':>10} {'n':>5} {'p50':>7} {'p95':>7} {'max':>7}  slowest")
    for lo, hi in WINDOWS:
        sel = [r for r in rows if lo <= r[0] < hi]
        if not sel:
            continue
        ms = [r[1] * 1000 for r in sel]
        worst = max(sel, key=lambda r: r[1])
        label = f"{lo}-{hi if hi < 10**9 else ''} s"
        print(
            f"{label:>10} {len(sel):5d} {statistics.median(ms):7.0f} {pct(ms, 95):7.0f} "
            f"{max(ms):7.0f}  {worst[2]}"
        )
    bad = [r for r in rows if r[3]]
    if bad:
        print(f"  {len(bad)} not answered 'correct' (status codes {sorted({r[3] for r in bad})})")


async def run(args: argparse.Namespace) -> None:
    todo = exercises()
    port = _free_port()
    base = f"http://127.0.0.1:{port}"
    db = Path(tempfile.mkdtemp()) / "attempts.sqlite"
    env = dict(
        os.environ,
        PYTHONUNBUFFERED="1",
        LAGRANGELAB_DATABASE_URL=f"sqlite:///{db}",
        LAGRANGELAB_CHECK_LIMIT="100000",
        LAGRANGELAB_ATTEMPTS_PER_DAY="1000000",
    )
    cmd = [sys.executable, "-m", "lagrangelab.cli", "serve", "--port", str(port)]
    if args.no_warm:
        cmd.append("--no-warm")
    if args.cold:  # an empty disk cache: the server derives everything (a new engine version)
        env["LAGRANGELAB_CACHE"] = tempfile.mkdtemp(prefix="lagrangelab-cold-")
    quiet = subprocess.DEVNULL
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=quiet, stderr=quiet)
    try:
        started = time.monotonic()
        while True:
            try:
                httpx.get(f"{base}/api/lessons", timeout=2)
                break
            except httpx.HTTPError:
                if proc.poll() is not None or time.monotonic() - started > 60:
                    raise SystemExit("the server did not start") from None
                await asyncio.sleep(0.05)
        t0 = time.monotonic()
        print(
            f"port answered {t0 - started:.1f} s after start; {args.students} students, "
            f"{len(todo)} lessons, {args.seconds} s, {'cold' if args.cold else 'warm'} disk "
            f"cache, load average {os.getloadavg()[0]:.1f}"
        )
        out: dict[str, list] = {"lesson": [], "check": []}
        until = t0 + args.seconds
        students = (student(k, base, todo, t0, until, out) for k in range(args.students))
        await asyncio.gather(*students)
        table("lesson load (GET /api/lessons/{slug})", out["lesson"])
        table("check (POST /api/exercises/{id}/check)", out["check"])
    finally:
        proc.terminate()
        proc.wait(timeout=20)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--students", type=int, default=8)
    ap.add_argument("--seconds", type=float, default=60)
    ap.add_argument("--no-warm", action="store_true", help="serve --no-warm")
    ap.add_argument("--cold", action="store_true", help="the server starts with an empty cache")
    asyncio.run(run(ap.parse_args()))


if __name__ == "__main__":
    main()
