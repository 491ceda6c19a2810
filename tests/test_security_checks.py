"""One client cannot starve the answer checker: fair queueing, one job in flight per
client, and a rate limit that charges worker time (docs/security.md).

The jobs are ``sandbox_hooks.nap`` (sleep, then return a label) so that what is measured is
the *order* in which a free worker serves the waiting clients — an outcome, never a time.
"""

from __future__ import annotations

import asyncio

import httpx
import pytest

import sandbox_hooks as hooks
from lagrangelab.api.ratelimit import RateLimiter
from lagrangelab.app import Settings, create_app
from lagrangelab.exercises.sandbox import SandboxPool


def _served_order(pool: SandboxPool, jobs: list[tuple[str, float, float]]) -> list[str]:
    """Submit ``(client, delay, seconds)`` jobs (each ``delay`` s after the start) and
    return the clients in the order their jobs finished."""
    done: list[str] = []

    async def one(client: str, delay: float, seconds: float) -> None:
        await asyncio.sleep(delay)
        out = await pool.call(hooks.nap, (seconds, client), client=client)
        assert out.kind == "ok", out
        done.append(out.value)

    async def scenario() -> None:
        await asyncio.gather(*(one(*job) for job in jobs))

    asyncio.run(scenario())
    return done


def test_a_free_worker_goes_to_the_client_with_the_least_recent_worker_time():
    pool = SandboxPool(1, timeout=20.0, reserve=0)
    try:
        pool.start()
        # the flooder has used the worker for a while already
        assert asyncio.run(pool.call(hooks.nap, (0.6, "x"), client="flooder")).kind == "ok"
        assert pool.usage("flooder") > 0.5
        # a third client holds the only worker; the flooder queues first, the student after
        order = _served_order(
            pool, [("busy", 0.0, 0.6), ("flooder", 0.15, 0.05), ("student", 0.3, 0.05)]
        )
    finally:
        pool.close()
    assert order == ["busy", "student", "flooder"], order


def test_clients_over_their_share_leave_a_worker_for_the_others():
    # two workers, one reserved: two clients that used their share wait for one worker,
    # while a fresh client is served at once on the other
    pool = SandboxPool(2, timeout=20.0, reserve=1, share=0.3)
    try:
        pool.start()

        async def warm() -> None:
            await asyncio.gather(
                pool.call(hooks.nap, (0.5, "a"), client="heavy-a"),
                pool.call(hooks.nap, (0.5, "b"), client="heavy-b"),
            )

        asyncio.run(warm())
        order = _served_order(
            pool, [("heavy-a", 0.0, 1.0), ("heavy-b", 0.1, 0.05), ("student", 0.3, 0.05)]
        )
    finally:
        pool.close()
    # heavy-b waited for heavy-a's worker although the other one was free: it is the
    # student's, who came last and finished before heavy-b started
    assert order == ["student", "heavy-a", "heavy-b"], order


def test_one_client_has_one_job_in_flight():
    pool = SandboxPool(2, timeout=20.0)
    try:
        pool.start()

        async def scenario():
            first = asyncio.create_task(pool.call(hooks.nap, (0.5, "1"), client="ada"))
            await asyncio.sleep(0.1)
            second = await pool.call(hooks.nap, (0.0, "2"), client="ada")
            other = await pool.call(hooks.nap, (0.0, "3"), client="bob")
            return await first, second, other

        first, second, other = asyncio.run(scenario())
    finally:
        pool.close()
    assert (first.kind, first.value) == ("ok", "1")
    assert second.kind == "concurrent"
    assert (other.kind, other.value) == ("ok", "3")


class NapPool(SandboxPool):
    """The app's pool with every grade replaced by a nap of ``seconds`` (the route's
    admission, 429s and charging are what these tests look at)."""

    seconds = 0.5

    async def run_timed(self, job, *, client=""):
        out = await self.call(hooks.nap, (self.seconds, "done"), client=client)
        if out.kind != "ok":
            reply = {
                "status": "invalid",
                "score": 0.0,
                "feedback": out.kind,
                "interpreted_latex": None,
                "diagnosis": out.kind,
            }
            return reply, out.seconds
        reply = {
            "status": "correct",
            "score": 1.0,
            "feedback": "Correct.",
            "interpreted_latex": "m",
            "diagnosis": "",
        }
        return reply, out.seconds


def _app(**overrides):
    from test_exercise_api import FakeCourse

    settings = {"warm": False, "viewer": False, "attempts_url": "sqlite://", **overrides}
    app = create_app(Settings(**settings))
    app.state.course = FakeCourse()
    app.state.sandbox = NapPool(2, timeout=20.0)
    return app


def test_a_second_concurrent_check_of_one_browser_is_429():
    app = _app(check_limit=100)

    async def scenario():
        transport = httpx.ASGITransport(app=app)
        async with (
            httpx.AsyncClient(transport=transport, base_url="http://test") as ada,
            httpx.AsyncClient(transport=transport, base_url="http://test") as bob,
        ):
            await ada.get("/api/systems")  # each gets its browser cookie
            await bob.get("/api/systems")
            body = {"answer": "m"}
            first = asyncio.create_task(ada.post("/api/exercises/pend-v/check", json=body))
            await asyncio.sleep(0.2)
            again = await ada.post("/api/exercises/pend-v/check", json=body)
            other = await bob.post("/api/exercises/pend-v/check", json=body)
            first = await first
        await app.state.sandbox.aclose()
        return first, again, other

    first, again, other = asyncio.run(scenario())
    assert first.status_code == 200, first.text
    assert again.status_code == 429, again.text
    assert "still being checked" in again.json()["detail"]
    assert other.status_code == 200, other.text


def test_worker_time_is_charged_a_slow_check_costs_many_tokens():
    # 10 checks per 100 s; a token pays for 0.05 s of worker time: a 0.5 s check costs 10
    app = _app(check_limit=10, check_window=100.0, check_cost=0.05)
    from fastapi.testclient import TestClient

    with TestClient(app) as c:
        c.get("/api/systems")
        r = c.post("/api/exercises/pend-v/check", json={"answer": "m"})
        assert r.status_code == 200, r.text
        r = c.post("/api/exercises/pend-v/check", json={"answer": "m"})
        assert r.status_code == 429, r.text  # a request count alone would allow 9 more
        assert int(r.headers["Retry-After"]) >= 1


@pytest.mark.parametrize("cost", [3.0, 12.0])
def test_charge_takes_the_rest_of_the_cost_from_both_buckets(cost):
    clock = [0.0]
    limits = RateLimiter(10, 10.0, clock=lambda: clock[0])
    assert limits.hit("10.0.0.1", "ada") is None
    limits.charge("10.0.0.1", "ada", tokens=cost - 1)
    allowed = 0
    while limits.hit("10.0.0.1", "ada") is None:
        allowed += 1
    assert allowed == max(0, 10 - int(cost))
