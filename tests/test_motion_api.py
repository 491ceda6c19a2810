"""``POST /api/exercises/{id}/motion``: the contract, its 422s, and its safety — hostile
answers execute nothing and are answered under the check's time limit, in the sandbox,
under the check's rate limit."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from lagrangelab.app import Settings, create_app

FLIPPED = "m l^2 theta_ddot + m g l sin(theta) = -f l cos(theta)"


def make_app(**overrides):
    settings = {
        "warm": False,
        "viewer": False,
        "attempts_url": "sqlite://",
        "check_timeout": 30.0,  # no real motion reaches it, even on a loaded machine
        "check_limit": 1000,
        **overrides,
    }
    return create_app(Settings(**settings))


@pytest.fixture(scope="module")
def client():
    app = make_app()
    with TestClient(app) as c:
        yield c
    app.state.sandbox.close()


def post(client, exercise_id: str, body: dict):
    return client.post(f"/api/exercises/{exercise_id}/motion", json=body)


def test_a_flipped_equation_moves_beside_the_true_one(client):
    r = post(client, "pendulum-eom", {"answer": FLIPPED, "duration": 1.5})
    assert r.status_code == 200, r.text
    out = r.json()
    n = len(out["t"])
    assert out["t"][0] == 0.0 and out["t"][-1] == pytest.approx(1.5)
    assert len(out["expected"]["q"]) == len(out["answer"]["q"]) == n
    assert len(out["expected"]["energy"]) == len(out["answer"]["energy"]) == n
    assert out["coordinates"] == ["theta"] and out["q0"] == [0.3]  # the lesson's start
    [first, *_] = out["diagnoses"]
    assert first["kind"] == "restoring" and "falls up" in first["message"]
    assert '<span class="math inline">' in first["message_html"]
    assert 0 < out["diverges_at"] < 1.5


def test_the_start_state_and_duration_are_the_requests(client):
    body = {"answer": FLIPPED, "duration": 0.5, "q0": [0.1], "qd0": [0.2]}
    out = post(client, "pendulum-eom", body).json()
    assert out["q0"] == [0.1] and out["qd0"] == [0.2]
    assert out["expected"]["q"][0] == [0.1] and out["t"][-1] == pytest.approx(0.5)


def test_a_correct_answer_moves_as_one(client):
    body = {"answer": "m l^2 theta_ddot - m g l sin(theta) = -f l cos(theta)", "duration": 1}
    out = post(client, "pendulum-eom", body).json()
    assert [d["kind"] for d in out["diagnoses"]] == ["same"] and out["diverges_at"] is None


@pytest.mark.parametrize(
    ("exercise_id", "body", "loc", "words"),
    [
        ("pendulum-eom", {"answer": "theta_ddot^2 = 1"}, ["body", "answer"], "not linear"),
        ("pendulum-eom", {"answer": "m g l ="}, ["body", "answer"], "could not read"),
        ("pendulum-hold", {"answer": "m g tan(theta)"}, ["path", "exercise_id"], "not a piece"),
        ("pendulum-eom", {"answer": FLIPPED, "duration": 0}, ["body", "duration"], "(0, 10]"),
        ("pendulum-eom", {"answer": FLIPPED, "duration": 11}, ["body", "duration"], "(0, 10]"),
        ("pendulum-eom", {"answer": FLIPPED, "q0": [0.1, 0.2]}, ["body", "q0"], "1 coordinate"),
        ("pendulum-eom", {"answer": FLIPPED, "qd0": [1e9]}, ["body", "qd0", "0"], "[-100, 100]"),
        ("pendulum-eom", {"answer": "x" * 5000}, ["body", "answer"], "at most 4000"),
    ],
)
def test_what_makes_no_motion_is_a_422_naming_the_field(client, exercise_id, body, loc, words):
    r = post(client, exercise_id, body)
    assert r.status_code == 422, r.text
    [d] = [d for d in r.json()["detail"] if d["loc"][: len(loc)] == loc]
    assert words in d["msg"], d


def test_an_unknown_exercise_is_404(client):
    assert post(client, "no-such-exercise", {"answer": "m"}).status_code == 404


def test_motions_are_charged_to_the_checks_rate_limit():
    # one token per request, whatever the machine: worker time beyond `check_cost` seconds
    # is charged as more tokens, and a loaded machine's first motion took more than 0.25 s
    app = make_app(check_limit=2, check_window=600.0, check_cost=60.0)
    with TestClient(app) as c:
        c.get("/api/systems")  # the browser-id cookie: from now on one client
        codes = [post(c, "pendulum-eom", {"answer": "m g l ="}).status_code for _ in range(3)]
        check = c.post("/api/exercises/pendulum-eom/check", json={"answer": "m"})
    app.state.sandbox.close()
    assert codes == [422, 422, 429]
    assert check.status_code == 429  # the same buckets as /check


# --- hostile answers -----------------------------------------------------------------------------
HOSTILE = [
    "__import__('os').system('touch {marker}')",
    "().__class__.__bases__[0].__subclasses__()",
    "lambda: 0",
    "exec('1') = 0",
    "theta.__dict__ = 0",
    "9^9^9^9 theta_ddot = 0",
    "(" * 300 + "theta_ddot" + ")" * 300 + " = 0",
    "theta_ddot" + "+theta" * 1999 + " = 0",
    # parse, but heavy: a huge power the model must differentiate and compile
    "(m + g + l + theta)^100 theta_ddot = (m + g + l + theta + theta_dot)^100",
    "exp(exp(exp(theta))) theta_ddot = sin(theta)",
]


def test_hostile_answers_execute_nothing_and_are_answered_in_time(tmp_path):
    marker = tmp_path / "MARKER"
    app = make_app(check_timeout=3.0)
    with TestClient(app) as c:
        for text in HOSTILE:
            body = {"answer": text.format(marker=marker), "duration": 10}
            r = post(c, "pendulum-eom", body)
            # a reason (422) or a motion (200) — never a 500, never a hang past the limit
            # (the sandbox answers "took too long" after 3 s: a 422 naming the answer)
            assert r.status_code in (200, 422), (text[:40], r.text)
            if r.status_code == 422:
                [d] = r.json()["detail"]
                assert d["loc"] == ["body", "answer"] and d["msg"], (text[:40], d)
        counts = dict(app.state.sandbox.counts)
    app.state.sandbox.close()
    assert not marker.exists()
    # every answer short enough to be read went to a worker; none crashed one
    sandboxed = sum(len(text) <= 4000 for text in HOSTILE)
    assert counts.get("ok", 0) + counts.get("timeout", 0) == sandboxed, counts
