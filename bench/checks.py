"""Answer checks through the sandboxed pool: latency of one check and checks per second.

Typical answers, checked against the engine's own results (expected answers as a lesson's
``derivation.…`` reference gives them, sampling ranges from ``content.expressions.default_ranges``):

* ``d11``: the entry d11 of the planar elbow's inertia matrix (Spong 6.4.2), written as a
  student would (right, and with one term missing);
* ``equation``: the inverted pendulum's equation of motion with the input on the left;
* ``matrix``: the planar elbow's 2×2 inertia matrix D(q) (right, and with a wrong entry).

Each check gets its own seed (its own sample points), so a worker's sympy cache cannot
answer a repeated check for free. Measured per round:

1. **in-process**: ``grade(job)`` in this process, no sandbox (the cost of checking itself);
2. **latency**: ``await pool.run(job)``, one check at a time — p50 and p95;
3. **throughput**: 8 checks in flight on ``--workers`` workers (2: the 2 cores of the target
   machine), a mix of all the answers — checks per second; and the capacity the workers'
   own CPU time per check implies (``workers / CPU per check``), which does not depend on
   what else runs on the machine;
4. **replacement**: a worker killed after the wall limit → the next check answered.

The table shows the median over ``--rounds`` rounds.

    .venv/bin/python bench/checks.py [--quick] [--workers 2]
"""

from __future__ import annotations

import argparse
import asyncio
import os
import statistics
import sys
import time
from pathlib import Path

import sympy as sp

import lagrangelab as ll
from lagrangelab.content.expressions import default_ranges
from lagrangelab.exercises.grading import GradeJob, grade
from lagrangelab.exercises.sandbox import TIMEOUT, SandboxPool

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import sandbox_hooks  # test-only jobs: one that never ends, one that times itself


def answers() -> dict[str, GradeJob]:
    """Name → a GradeJob (seed 0) for each typical answer."""
    elbow = ll.derive(ll.load_system("planar_elbow"))
    pend = ll.derive(ll.load_system("inverted_pendulum"))
    r_elbow = default_ranges(elbow.spec, elbow)
    r_pend = default_ranges(pend.spec, pend)
    D = sp.ImmutableMatrix(elbow.mass_matrix)
    lhs = (pend.mass_matrix * sp.Matrix(pend.q_ddot) + pend.gravity)[0]
    eq = sp.Eq(lhs, pend.generalized_forces[0])
    d11 = "m1 lc1^2 + m2 (l1^2 + lc2^2 + 2 l1 lc2 cos(q2)) + I1 + I2"
    d12 = "m2 (lc2^2 + l1 lc2 cos(q2)) + I2"
    d22 = "m2 lc2^2 + I2"
    return {
        "d11 correct": GradeJob(d11, D[0, 0], r_elbow),
        "d11 missing term": GradeJob("m1 lc1^2 + m2 (l1^2 + lc2^2) + I1 + I2", D[0, 0], r_elbow),
        "equation correct": GradeJob(
            "m l^2 theta_ddot - m g l sin(theta) + f l cos(theta) = 0", eq, r_pend
        ),
        "matrix 2x2 correct": GradeJob(f"[[{d11}, {d12}], [{d12}, {d22}]]", D, r_elbow),
        "matrix 2x2 one wrong": GradeJob(f"[[{d11}, {d12}], [{d12}, m2 lc2^2]]", D, r_elbow),
    }


STOPPED = ("timeout", "memory", "crash", "error", "busy")


def with_seed(job: GradeJob, seed: int) -> GradeJob:
    return GradeJob(job.answer, job.expected, job.ranges, job.rules, job.format, {}, seed)


def pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, round(q * (len(xs) - 1)))]


async def one_round(pool: SandboxPool, jobs: dict[str, GradeJob], n: int, seed0: int) -> dict:
    out: dict[str, float] = {}
    for name, job in jobs.items():
        local = []
        for k in range(max(3, n // 3)):
            t = time.perf_counter()
            grade(with_seed(job, seed0 + k))
            local.append(time.perf_counter() - t)
        out[f"{name}|inproc"] = statistics.median(local)
        lat = []
        for k in range(n):
            t = time.perf_counter()
            reply = await pool.run(with_seed(job, seed0 + 1000 + k))
            lat.append(time.perf_counter() - t)
            out["failed"] = out.get("failed", 0) + (reply["diagnosis"] in STOPPED)
        out[f"{name}|p50"] = pct(lat, 0.5)
        out[f"{name}|p95"] = pct(lat, 0.95)
        cpu = []
        for k in range(max(3, n // 3)):
            outcome = await pool.call(sandbox_hooks.timed_grade, with_seed(job, seed0 + 2000 + k))
            cpu.append(outcome.value[1])
        out[f"{name}|cpu"] = statistics.mean(cpu)
    mix = [with_seed(j, seed0 + 5000 + k) for k in range(n) for j in jobs.values()]
    sem = asyncio.Semaphore(8)

    async def limited(job):
        async with sem:
            return await pool.run(job)

    t = time.perf_counter()
    replies = await asyncio.gather(*(limited(j) for j in mix))
    out["throughput"] = len(mix) / (time.perf_counter() - t)
    out["failed"] += sum(r["diagnosis"] in STOPPED for r in replies)

    t = time.perf_counter()
    stuck = asyncio.create_task(pool.call(sandbox_hooks.sleep_forever))
    await asyncio.sleep(0)
    outcome = await stuck
    killed = time.perf_counter()
    assert outcome.kind == "timeout"
    # both workers: the replaced one answers too (the pool gives one free slot per thread)
    await asyncio.gather(*(pool.run(with_seed(jobs["d11 correct"], k)) for k in range(2)))
    out["replacement"] = time.perf_counter() - killed
    return out


async def main(quick: bool, workers: int, rounds: int) -> None:
    jobs = answers()
    n = 10 if quick else 40
    timeout = TIMEOUT  # the server's default wall limit
    pool = SandboxPool(workers, timeout=timeout)
    t = time.perf_counter()
    pool.start()
    started = time.perf_counter() - t
    results = []
    try:
        for job in jobs.values():  # first use of each code path, here and in the workers
            grade(job)
            await pool.run(job)
        for r in range(rounds):
            results.append(await one_round(pool, jobs, n, seed0=10_000 * (r + 1)))
    finally:
        pool.close()

    def med(key: str) -> float:
        return statistics.median(x[key] for x in results)

    print(
        f"answer checks through the sandbox pool: {workers} workers, {os.cpu_count()} CPUs, "
        f"median of {rounds} rounds, {n} checks per answer and round\n"
    )
    print(f"  pool start (forkserver + {workers} workers): {1000 * started:.0f} ms\n")
    print(
        f"  {'answer':<22}{'in-process':>12}{'p50':>9}{'p95':>9}{'worker CPU':>12}"
        "   (ms; one check at a time)"
    )
    for name in jobs:
        print(
            f"  {name:<22}{1000 * med(f'{name}|inproc'):>12.1f}"
            f"{1000 * med(f'{name}|p50'):>9.1f}{1000 * med(f'{name}|p95'):>9.1f}"
            f"{1000 * med(f'{name}|cpu'):>12.1f}"
        )
    print()
    cpu = statistics.mean(med(f"{name}|cpu") for name in jobs)
    print(f"  throughput, the mix, 8 in flight: {med('throughput'):.0f} checks/s (measured)")
    print(
        f"  capacity of {workers} free cores from the workers' CPU time: "
        f"{workers / cpu:.0f} checks/s"
    )
    print(
        f"  a stuck check killed at the {timeout:g} s wall limit → both workers answering "
        f"again: {1000 * med('replacement'):.0f} ms"
    )
    failed = sum(x["failed"] for x in results)
    print(f"  checks stopped by a limit (should be 0): {failed}")
    load = os.getloadavg()[0]
    print(f"\n  load average during the run: {load:.1f} (other processes share the CPUs)")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer checks and one round")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    asyncio.run(main(args.quick, args.workers, 1 if args.quick else args.rounds))
