"""The sandboxed checker pool: it grades, it stops what runs too long or too big, it replaces
the worker, and it leaves no process behind.

The misbehaving jobs are plain functions in ``tests/sandbox_hooks.py``, sent with
``pool.call`` (the API only ever sends ``grading.grade`` / ``grade_authoring`` /
``interpret``); each test runs its own event loop with ``asyncio.run`` — the pool is not
bound to one loop.
"""

from __future__ import annotations

import asyncio
import os

import pytest
import sympy as sp

import sandbox_hooks as hooks
from lagrangelab.exercises.grading import AuthoringJob, GradeJob
from lagrangelab.exercises.sandbox import FAILURES, SandboxPool

TIMEOUT = 0.75

m1, m2, l1, lc1, lc2, I1, I2, q2 = sp.symbols("m1 m2 l1 lc1 lc2 I1 I2 q2")
ELBOW = {
    "m1": (0.5, 3.0),
    "m2": (0.5, 3.0),
    "l1": (0.3, 2.0),
    "lc1": (0.1, 1.0),
    "lc2": (0.1, 1.0),
    "I1": (0.01, 0.5),
    "I2": (0.01, 0.5),
    "q2": (-3.0, 3.0),
}
D11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * sp.cos(q2)) + I1 + I2
"""Spong (6.4.2)'s d11 of the planar elbow."""


def alive(pid: int) -> bool:
    """Whether ``pid`` still exists as a process that is not a zombie."""
    try:
        with open(f"/proc/{pid}/status") as f:
            state = next(line for line in f if line.startswith("State:"))
    except (FileNotFoundError, ProcessLookupError):
        return False
    return " Z " not in state and "zombie" not in state


@pytest.fixture(scope="module")
def pool():
    """Two workers with a wall limit no real check reaches, even on a loaded machine."""
    p = SandboxPool(2, timeout=30.0)
    p.start()
    yield p
    p.close()


@pytest.fixture(scope="module")
def short():
    """Two workers with a short wall limit, for the jobs that never end."""
    p = SandboxPool(2, timeout=TIMEOUT)
    p.start()
    yield p
    p.close()


def run(coro):
    return asyncio.run(coro)


def test_the_pool_grades_answers(pool):
    job = GradeJob("m1 lc1^2 + m2 (l1^2 + lc2^2 + 2 l1 lc2 cos(q2)) + I1 + I2", D11, ELBOW)
    reply = run(pool.run(job))
    assert reply["status"] == "correct" and reply["score"] == 1.0, reply
    reply = run(pool.run(GradeJob("m1 lc1^2 + m2 (l1^2 + lc2^2) + I1 + I2", D11, ELBOW)))
    assert reply["status"] == "incorrect" and reply["diagnosis"] == "missing-term", reply
    reply = run(pool.run(GradeJob("m1 lc1^2 +", D11, ELBOW)))
    assert reply["status"] == "invalid" and reply["diagnosis"] == "parse", reply
    reply = run(pool.run(AuthoringJob("m g h", "h m g", {"m": (1, 2), "g": (9, 10), "h": (0, 1)})))
    assert reply["status"] == "correct", reply


def test_the_pool_interprets_answers(pool):
    ok = run(pool.interpret(GradeJob("m2 l1 lc2 cos(q2)", D11, ELBOW)))
    assert ok == {"ok": True, "latex": "l_{1} lc_{2} m_{2} \\cos{\\left(q_{2} \\right)}"}
    bad = run(pool.interpret(GradeJob("m2 l1 $", D11, ELBOW)))
    assert bad["ok"] is False and bad["column"] == 7 and "'$'" in bad["error"]


def test_many_checks_at_once_all_answer(pool):
    async def many():
        jobs = [GradeJob(f"{k} m1 lc1^2", D11, ELBOW) for k in range(12)]
        return await asyncio.gather(*(pool.run(j) for j in jobs))

    replies = run(many())
    assert [r["status"] for r in replies] == ["incorrect"] * 12


@pytest.mark.parametrize("hook", [hooks.spin, hooks.sleep_forever], ids=["cpu", "sleep"])
def test_a_job_that_never_ends_is_killed_and_its_worker_replaced(short, hook):
    pool = short
    before = set(pool.pids())
    outcome = run(pool.call(hook, None))
    # killed by the wall limit, as the pool reports it (a hang instead: pytest-timeout)
    assert outcome.kind == "timeout" and outcome.limit == "wall"
    after = set(pool.pids())
    assert len(after) == 2 and after != before
    assert not any(alive(p) for p in before - after)
    assert run(pool.call(hooks.echo, 42)).value == 42  # the next job works


def test_a_timeout_reply_says_so_and_is_never_an_exception(short, monkeypatch):
    monkeypatch.setattr("lagrangelab.exercises.grading.grade", hooks.spin)
    reply = run(short.run(GradeJob("m1", D11, ELBOW)))
    assert reply == {
        "status": "invalid",
        "score": 0.0,
        "feedback": FAILURES["timeout"],
        "interpreted_latex": None,
        "diagnosis": "timeout",
    }
    assert reply["feedback"].startswith("Checking your answer took too long")


def test_while_one_worker_is_stuck_the_other_keeps_answering():
    pool = SandboxPool(2, timeout=30.0)

    async def both():
        stuck = asyncio.create_task(pool.call(hooks.sleep_forever))
        await asyncio.sleep(0.05)
        for _ in range(3):
            reply = await pool.run(GradeJob("m1 lc1^2", D11, ELBOW))
            assert reply["status"] == "incorrect"
        answered_while_stuck = not stuck.done()
        await pool.aclose()  # no need to wait for the wall limit: closing ends it
        return answered_while_stuck, await stuck

    answered_while_stuck, stuck = run(both())
    assert answered_while_stuck and stuck.kind == "closed"


def test_the_cpu_limit_stops_a_job_the_wall_limit_would_let_run():
    pool = SandboxPool(1, timeout=60.0, cpu_seconds=1.0)
    try:
        outcome = run(pool.call(hooks.spin, None))
        # SIGXCPU after 1 s of CPU, however long that takes on a loaded machine
        assert outcome.kind == "timeout" and outcome.limit == "cpu"
        assert run(pool.call(hooks.echo, "next")).value == "next"
    finally:
        pool.close()


def test_the_memory_limit_gives_memory_and_a_fresh_worker(pool):
    before = set(pool.pids())
    outcome = run(pool.call(hooks.allocate, 2048))  # 2 GB > 512 MB
    assert outcome.kind == "memory"
    assert set(pool.pids()) != before
    assert run(pool.call(hooks.allocate, 16)).value == 16 * 2**20


def test_a_crash_is_replaced_and_a_checker_bug_is_reported(pool):
    assert run(pool.call(hooks.die, None)).kind == "crash"
    pids = set(pool.pids())
    reply = run(pool.call(hooks.boom, None))
    assert reply.kind == "error" and set(pool.pids()) == pids  # a bug does not cost a worker
    assert run(pool.call(hooks.echo, 1)).value == 1


def test_hostile_answers_are_read_as_text_only(pool, tmp_path):
    marker = tmp_path / "MARKER"
    hostile = [
        f"__import__('os').system('touch {marker}')",
        "().__class__.__bases__",
        "lambda: 0",
        "9^9^9^9",
        "x" * 100_000,
        "(" * 500 + "m1" + ")" * 500,
        "[" * 200 + "]" * 200,
        "eval(1)",
        "m1!",
    ]
    for text in hostile:
        reply = run(pool.run(GradeJob(text, D11, ELBOW)))
        assert reply["status"] == "invalid" and reply["feedback"], (text[:40], reply)
        reply = run(pool.run(AuthoringJob(text, "m1", {"m1": (1.0, 2.0)})))
        assert reply["status"] == "invalid" and reply["diagnosis"] == "expected", text[:40]
    assert not marker.exists()


def test_workers_are_recycled_after_max_jobs():
    pool = SandboxPool(1, timeout=30.0, max_jobs=2)
    try:
        first = {run(pool.call(hooks.pid)).value for _ in range(2)}
        second = {run(pool.call(hooks.pid)).value for _ in range(2)}
        assert len(first) == 1 and len(second) == 1 and first != second
        assert not any(alive(p) for p in first)
    finally:
        pool.close()


def test_close_leaves_no_worker_behind_even_with_a_job_in_flight():
    pool = SandboxPool(2, timeout=30.0)
    pool.start()
    pids = pool.pids()
    assert len(pids) == 2 and all(alive(p) for p in pids)

    async def close_while_busy():
        stuck = asyncio.create_task(pool.call(hooks.spin, None))
        await asyncio.sleep(0.2)
        await pool.aclose()  # the job spins forever: waiting for it would hang here
        return await stuck

    outcome = run(close_while_busy())
    assert outcome.kind == "closed"
    assert pool.pids() == []
    assert not any(alive(p) for p in pids)
    children = [
        p
        for p in os.listdir("/proc")
        if p.isdigit() and int(p) in pids  # nothing reused the ids either
    ]
    assert children == []
    # a closed pool starts again on demand
    assert run(pool.call(hooks.echo, "again")).value == "again"
    pool.close()
    assert pool.pids() == []


def test_the_pool_refuses_what_is_not_a_grading_job(pool):
    with pytest.raises(TypeError):
        run(pool.run("m1"))  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        SandboxPool(0)
