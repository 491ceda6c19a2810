"""The check endpoints, the attempts they record and the instructor's view of them.

Most tests use a small fake course (the contract of ``Course.exercise(id).at(variant)
.job(answer, fmt)``); one uses a real :class:`~lagrangelab.content.course.Course` on a lesson file.
The hostile check that has to be killed is a real one: ``(m + g + l + q)^100 = 0`` against
an equation makes the checker expand a sum to the 100th power (minutes of sympy).
"""

from __future__ import annotations

import asyncio
import csv
import io

import httpx
import pytest
import sympy as sp
from fastapi.testclient import TestClient

from lagrangelab.app import Settings, create_app
from lagrangelab.content.course import Course, UnknownExercise
from lagrangelab.exercises.grading import GradeJob
from lagrangelab.systems.yaml_loader import ContentError

TOKEN = "s3cret-token"

m, g, l, theta = sp.symbols("m g l theta")
RANGES = {"m": (0.5, 3.0), "g": (9.0, 10.0), "l": (0.2, 2.0), "theta": (-3.0, 3.0)}
SYMBOLS = {name: list(r) for name, r in RANGES.items()}
V = m * g * l * sp.cos(theta)
"""The potential energy of the inverted pendulum (DESIGN.md)."""
HOSTILE = "(m + g + l + theta)^100 = 0"


class FakeExercise:
    variants: dict = {}  # noqa: RUF012 — no variants: every student's exercise is this one
    variant: dict = {}  # noqa: RUF012

    def __init__(self, exercise_id: str, expected):
        self.id, self.expected = exercise_id, expected

    def at(self, values) -> FakeExercise:
        return self

    def job(self, answer: str, fmt: str = "text") -> GradeJob:
        return GradeJob(answer, self.expected, RANGES, (), fmt, {"theta": r"\theta"})


class FakeCourse:
    """``exercise(id)``: ``pend-v`` (an expression), ``pend-eq`` (an equation), ``broken``
    (a lesson with a mistake) — anything else is unknown."""

    def __init__(self):
        self.exercises = {
            "pend-v": FakeExercise("pend-v", V),
            "pend-eq": FakeExercise("pend-eq", sp.Eq(m * l**2 * g, m * g * l * sp.sin(theta))),
        }

    def exercise(self, exercise_id: str):
        if exercise_id == "broken":
            raise ContentError("lessons/1-basics/02-broken.md", 17, "unknown result 'D'")
        try:
            return self.exercises[exercise_id]
        except KeyError:
            raise UnknownExercise(exercise_id) from None


def make_app(**overrides):
    settings = {
        "warm": False,
        "viewer": False,
        "attempts_url": "sqlite://",
        "instructor_token": TOKEN,
        "check_timeout": 30.0,  # no real check reaches it, even on a loaded machine
        "check_limit": 1000,
        **overrides,
    }
    app = create_app(Settings(**settings))
    app.state.course = FakeCourse()
    return app


@pytest.fixture
def app():
    return make_app()


@pytest.fixture
def client(app):
    with TestClient(app) as c:
        yield c


def check(client, exercise_id, answer, **body):
    return client.post(f"/api/exercises/{exercise_id}/check", json={"answer": answer, **body})


AUTH = {"Authorization": f"Bearer {TOKEN}"}


# --- checks ------------------------------------------------------------------------------------
def test_a_correct_answer(client, app):
    r = check(client, "pend-v", "m g l cos(theta)", student="ada")
    assert r.status_code == 200, r.text
    assert r.json() == {
        "status": "correct",
        "score": 1.0,
        "feedback": "Correct.",
        "feedback_html": "Correct.",
        "interpreted_latex": r"g l m \cos{\left(\theta \right)}",
        "diagnosis": "",
        "error_span": None,
    }


def test_a_wrong_answer_gets_specific_feedback(client):
    r = check(client, "pend-v", "-m g l cos(theta)")
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["status"] == "incorrect" and body["diagnosis"] == "sign"
    assert body["feedback"].startswith("Check the sign")
    r = check(client, "pend-v", r"\frac{m g l}{2} \cos\theta", format="latex")
    assert r.json()["diagnosis"] == "factor", r.text
    # the factor as math, for the page: ½ in KaTeX, not "1/2" in text
    assert r.json()["feedback"] == (
        "Off by a constant factor: your answer is $\\frac{1}{2}$ times the expected one."
    )
    assert '<span class="math inline">\\frac{1}{2}</span>' in r.json()["feedback_html"]


def test_feedback_html_renders_math_and_keeps_quoted_input_as_text(client):
    r = check(client, "pend-v", "g l cos(theta)")  # m is missing
    assert r.json()["diagnosis"] == "symbols", r.text
    assert r.json()["feedback"] == "The expected answer depends on $m$; yours does not."
    assert r.json()["feedback_html"] == (
        'The expected answer depends on <span class="math inline">m</span>; yours does not.'
    )
    r = check(client, "pend-v", "m <b>x</b>")
    assert r.json()["status"] == "invalid"
    assert "&#x27;&lt;&#x27;" in r.json()["feedback_html"], r.json()
    r = check(client, "pend-v", "m + k_a")  # the name quoted back as typed
    assert r.json()["status"] == "invalid"
    assert "unknown name &#x27;k_a&#x27;" in r.json()["feedback_html"], r.json()


def test_an_unreadable_answer_says_where(client):
    r = check(client, "pend-v", "m g l cos(theta")
    assert r.status_code == 200 and r.json()["status"] == "invalid"
    assert "column" in r.json()["feedback"]
    r = client.post("/api/exercises/pend-v/interpret", json={"answer": "m g l $"})
    assert r.status_code == 200, r.text
    assert r.json() == {
        "ok": False,
        "latex": None,
        "error": "unexpected character '$' at column 7",
        "column": 7,
        "error_span": {"start": 6, "end": 7},
    }
    r = client.post("/api/exercises/pend-v/interpret", json={"answer": "m g l cos(theta)"})
    assert r.json()["ok"] is True and r.json()["latex"] == r"g l m \cos{\left(\theta \right)}"


def test_unknown_exercise_is_404_and_a_broken_lesson_422_with_file_and_line(client):
    r = check(client, "nope", "m")
    assert r.status_code == 404 and r.json()["detail"] == "no exercise 'nope'"
    r = check(client, "broken", "m")
    assert r.status_code == 422
    assert "02-broken.md:17: unknown result 'D'" in r.json()["detail"]
    r = client.post("/api/exercises/nope/interpret", json={"answer": "m"})
    assert r.status_code == 404


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"answer": "m" * 4001}, "answer"),
        ({"answer": "x" * 50_000}, "answer"),  # a body over 64 KB is a 413 (test_security_*)
        ({"answer": "m", "format": "mathml"}, "format"),
        ({"answer": "m", "student": "x" * 101}, "student"),
        ({"answer": "m", "student": "a\nb"}, "student"),
        ({"answer": "m", "code": "1"}, "code"),
        ({}, "answer"),
    ],
)
def test_bad_requests_are_422_naming_the_field(client, body, field):
    r = client.post("/api/exercises/pend-v/check", json=body)
    assert r.status_code == 422, r.text
    assert any(field in d["loc"] for d in r.json()["detail"]), r.text


def test_a_real_course_exercise(tmp_path, monkeypatch):
    monkeypatch.setenv("LAGRANGELAB_CACHE", str(tmp_path / "cache"))
    (tmp_path / "01-pendulum.md").write_text(
        "---\ntitle: A pendulum\nchapter: 1\nchapter_title: Basics\norder: 1\n"
        "summary: One line.\nobjectives: [Read T.]\nsystem: inverted_pendulum\n---\nText.\n\n"
        "```{exercise}\nid: pend-t\nprompt: What is $T$?\n"
        "answer: derivation.kinetic_energy\n"
        'tests:\n  - {answer: "m l^2 theta_dot^2 / 2", outcome: correct}\n```\n',
        encoding="utf-8",
    )
    app = make_app()
    app.state.course = Course(tmp_path)
    with TestClient(app) as c:
        r = check(c, "pend-t", r"\frac{1}{2} m l^2 \dot{\theta}^2", format="latex")
        assert r.status_code == 200, r.text
        assert r.json()["status"] == "correct", r.text
        r = check(c, "pend-t", "m l^2 theta_dot^2")
        assert r.json()["diagnosis"] == "factor", r.text
        assert check(c, "pend-x", "m").status_code == 404


def test_parse_errors_carry_the_span_of_the_answer_as_typed(client):
    """``error_span`` marks ``answer[start:end]`` for the page, in the text as sent."""
    for answer, bad in [
        ("m g l cos(thet)", "thet"),
        ("m g l cos(theta", ""),  # something is missing at the end
        ("m g 1e999999999", "1e999999999"),
        ("m g l ∂", "∂"),
    ]:
        body = check(client, "pend-v", answer).json()
        assert body["status"] == "invalid" and body["diagnosis"] == "parse", body
        span = body["error_span"]
        assert answer[span["start"] : span["end"]] == bad, (answer, span)
        r = client.post("/api/exercises/pend-v/interpret", json={"answer": answer})
        assert r.json()["error_span"] == span, r.text
    assert check(client, "pend-v", "m g l sin(theta)").json()["error_span"] is None
    # the OpenAPI documents the field
    schema = client.get("/openapi.json").json()["components"]["schemas"]
    assert "error_span" in schema["CheckOut"]["properties"]
    assert set(schema["ErrorSpan"]["properties"]) == {"start", "end"}


def test_the_course_exercises_through_the_api():
    """Real exercises of lessons/: an answer naming the asked quantity, and feedback that
    names the wrong term with its math marked for KaTeX."""
    app = make_app()
    app.state.course = Course()
    with TestClient(app) as c:
        r = check(c, "falling-id", "F = m(h_ddot + g)")
        assert r.status_code == 200 and r.json()["status"] == "correct", r.text
        r = check(c, "falling-id", r"F = m \left(\ddot{h} + g\right)", format="latex")
        assert r.json()["status"] == "correct", r.text
        r = check(c, "elbow-d11", "m1 lc1^2 + m2 (l1^2 + lc2^2 + l1 lc2 cos(q2)) + I1 + I2")
        body = r.json()
        assert body["diagnosis"] == "term-factor", body
        assert body["feedback_html"].startswith(
            'Almost: the term <span class="math inline">2 \\ell_1'
        ), body
        assert "$" not in body["feedback_html"], body
        r = check(c, "falling-id", "F + m g")
        assert r.json()["status"] == "invalid" and r.json()["error_span"] == {
            "start": 0,
            "end": 1,
        }, r.text


# --- authoring ---------------------------------------------------------------------------------
def test_authoring_check(client, app):
    body = {"expected": "m g l cos(theta)", "answer": "l g m cos(-theta)", "symbols": SYMBOLS}
    r = client.post("/api/answers/check", json=body)
    assert r.status_code == 200, r.text
    assert r.json()["status"] == "correct"
    r = client.post("/api/answers/check", json={**body, "answer": "m g l sin(theta)"})
    assert r.json()["status"] == "incorrect"
    r = client.post("/api/answers/check", json={**body, "expected": "m g l cos(theta"})
    assert r.json()["status"] == "invalid" and r.json()["diagnosis"] == "expected", r.text
    r = client.post("/api/answers/check", json={**body, "answer": "m g l cos(phi)"})
    assert r.json()["status"] == "invalid" and "unknown name 'phi'" in r.json()["feedback"]
    r = client.post("/api/answers/check", json={**body, "answer": "theta_dot"})
    assert r.json()["status"] == "invalid"
    assert app.state.attempts.count() == 0  # authoring is not a student's attempt


@pytest.mark.parametrize(
    ("symbols", "loc", "message"),
    [
        ({"m": [2, 1]}, ["body", "symbols", "m"], "low < high"),
        ({"m": [1, 1]}, ["body", "symbols", "m"], "low < high"),
        ({"m": [1]}, ["body", "symbols", "m", "1"], "required"),
        ({"m": [0, "x"]}, ["body", "symbols", "m", "1"], ""),
        ({"__class__": [0, 1]}, ["body", "symbols", "__class__", "[key]"], "pattern"),
        ({"a b": [0, 1]}, ["body", "symbols", "a b", "[key]"], "pattern"),
        ({f"x{i}": [0, 1] for i in range(31)}, ["body", "symbols"], "at most 30"),
        ({}, ["body", "symbols"], "at least 1"),
    ],
)
def test_authoring_symbols_are_validated(client, symbols, loc, message):
    """Every mistake is a 422 whose ``loc`` names the symbol."""
    body = {"expected": "m", "answer": "m", "symbols": symbols}
    r = client.post("/api/answers/check", json=body)
    assert r.status_code == 422, r.text
    [d] = [d for d in r.json()["detail"] if d["loc"][:2] == ["body", "symbols"]]
    assert d["loc"] == loc and message in d["msg"], d


def test_authoring_ranges_must_be_finite(client):
    # JSON has no infinity, but Python's parser reads `Infinity`: it must still be a 422.
    body = '{"expected": "m", "answer": "m", "symbols": {"m": [0, Infinity]}}'
    headers = {"content-type": "application/json"}
    r = client.post("/api/answers/check", content=body, headers=headers)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == ["body", "symbols", "m", "1"]
    assert "finite" in r.json()["detail"][0]["msg"]


# --- hostile input -----------------------------------------------------------------------------
def test_hostile_inputs_are_rejected_with_a_message(client, tmp_path):
    marker = tmp_path / "MARKER"
    hostile = [
        f"__import__('os').system('touch {marker}')",
        "().__class__.__bases__",
        "().__class__.__bases__[0].__subclasses__()",
        "lambda: 0",
        "9^9^9^9",
        "(" * 300 + "m" + ")" * 300,
        "m" + "+m" * 1999,
        "exec('1')",
        "m.__dict__",
        "`m`",
    ]
    for text in hostile:
        r = check(client, "pend-v", text)
        assert r.status_code == 200, r.text
        assert r.json()["status"] == "invalid" and r.json()["feedback"], (text[:40], r.text)
        r = client.post(
            "/api/answers/check", json={"expected": text, "answer": "m", "symbols": SYMBOLS}
        )
        assert r.status_code == 200 and r.json()["diagnosis"] == "expected", text[:40]
        r = client.post("/api/exercises/pend-v/interpret", json={"answer": text})
        assert r.json()["ok"] is False and r.json()["error"], text[:40]
    r = check(client, "pend-v", "x" * 50_000)
    assert r.status_code == 422
    assert not marker.exists()


def test_the_server_answers_while_a_hostile_check_is_killed():
    app = make_app(check_timeout=3.0)

    async def check_async(c, answer):
        return await c.post("/api/exercises/pend-v/check", json={"answer": answer})

    async def scenario():
        transport = httpx.ASGITransport(app=app)
        # the hostile author is another client (one client has one check in flight)
        async with (
            httpx.AsyncClient(transport=transport, base_url="http://test") as c,
            httpx.AsyncClient(transport=transport, base_url="http://test") as author,
        ):
            # start both workers first: the hostile check then meets a running pool
            await asyncio.gather(*(check_async(c, "m") for _ in range(2)))
            body = {"expected": "m l^2 g = 0", "answer": HOSTILE, "symbols": SYMBOLS}
            hostile = asyncio.create_task(author.post("/api/answers/check", json=body))
            await asyncio.sleep(0.1)
            answered = 0
            while not hostile.done():
                r = await c.get("/api/systems/cartpole")
                assert r.status_code == 200, r.text
                r = await check_async(c, "m g l cos(theta)")
                assert r.status_code == 200 and r.json()["status"] == "correct", r.text
                answered += not hostile.done()
                # a student's pace, not a flood: a fast machine answered the 200 answers a
                # student may send to one exercise in a day within the hostile 3 s
                await asyncio.sleep(0.05)
            r = await hostile
            after = await check_async(c, "m g l cos(theta)")
        await app.state.sandbox.aclose()
        return answered, r, after

    answered, r, after = asyncio.run(scenario())
    # others' requests were answered while the hostile check ran (how fast is bench/'s job)
    assert answered >= 1
    assert r.status_code == 200 and r.json()["diagnosis"] == "timeout", r.text
    assert r.json()["feedback"].startswith("Checking your answer took too long")
    assert after.json()["status"] == "correct"  # the replaced worker checks the next one


# --- rate limit --------------------------------------------------------------------------------
def test_too_many_checks_get_429():
    # one token per check, whatever the machine (`check_cost`: worker time beyond it is
    # charged as more tokens)
    with TestClient(make_app(check_limit=3, check_window=60.0, check_cost=60.0)) as c:
        c.get("/api/systems")  # the browser's cookie: from now on this client is bob's browser
        for _ in range(3):
            assert check(c, "pend-v", "m", student="bob").status_code == 200
        r = check(c, "pend-v", "m", student="bob")
        assert r.status_code == 429, r.text
        assert r.json()["detail"].startswith("Too many checks: at most 3 every 60 s")
        assert int(r.headers["Retry-After"]) >= 1
        c.cookies.clear()  # another browser (a client is its cookie, or else its name)
        assert check(c, "pend-v", "m", student="eve").status_code == 200
        # the preview has its own, larger budget
        assert c.post("/api/exercises/pend-v/interpret", json={"answer": "m"}).status_code == 200
        body = {"expected": "m", "answer": "m", "symbols": {"m": [1, 2]}}
        c.cookies.clear()
        c.get("/api/systems")  # a new browser (its cookie) has its own bucket
        for _ in range(3):
            assert c.post("/api/answers/check", json=body).status_code == 200
        assert c.post("/api/answers/check", json=body).status_code == 429


# --- attempts and the instructor view -----------------------------------------------------------
def test_attempts_are_recorded(client, app):
    check(client, "pend-v", "m g l cos(theta)", student="ada")
    check(client, "pend-v", "-m g l", student="bob", format="text")
    rows = list(csv.DictReader(io.StringIO("".join(app.state.attempts.csv_lines()))))
    assert [(r["exercise_id"], r["student"], r["status"]) for r in rows] == [
        ("pend-v", "ada (unverified)", "correct"),  # a typed name: anyone may type it
        ("pend-v", "bob (unverified)", "incorrect"),
    ]
    assert rows[1]["answer"] == "'-m g l"  # a spreadsheet must not run it as a formula


@pytest.mark.parametrize(
    "headers", [{}, {"Authorization": "Bearer nope"}, {"Authorization": TOKEN}], ids=str
)
def test_instructor_endpoints_need_the_token(client, headers):
    for path in ("/api/instructor/summary", "/api/instructor/attempts.csv"):
        r = client.get(path, headers=headers)
        assert r.status_code == 401, r.text
        assert r.headers["WWW-Authenticate"] == "Bearer"
    # the token in the URL is refused (it would land in the history and the logs)
    assert client.get("/api/instructor/attempts.csv?token=nope").status_code == 400
    assert client.get("/api/instructor/summary?token=" + TOKEN).status_code == 400


def test_without_a_configured_token_the_instructor_view_is_off():
    with TestClient(make_app(instructor_token=None)) as c:
        r = c.get("/api/instructor/summary", headers={"Authorization": "Bearer "})
        assert r.status_code == 401 and "LAGRANGELAB_INSTRUCTOR_TOKEN" in r.json()["detail"]
        assert c.get("/api/instructor/summary", headers=AUTH).status_code == 401


def test_instructor_summary_and_csv(client):
    answers = [
        ("pend-v", "ada", "-m g l cos(theta)"),  # sign
        ("pend-v", "ada", "m g l cos(theta)"),  # correct
        ("pend-v", "bob", "-m g l cos(theta)"),  # sign
        ("pend-v", "bob", "2 m g l cos(theta)"),  # factor
        ("pend-v", "cy", "m g l sin(theta)"),  # wrong
        ("pend-v", "", "m g l cos(theta)"),  # correct, anonymous
        ("pend-eq", "ada", "g l^2 m = m g l sin(theta)"),  # correct
    ]
    for exercise_id, student, answer in answers:
        r = check(client, exercise_id, answer, student=student or None)
        assert r.status_code == 200, r.text
    r = client.get("/api/instructor/summary", headers=AUTH)
    assert r.status_code == 200, r.text
    assert r.headers["Cache-Control"] == "no-store"
    body = r.json()
    assert body["total_attempts"] == 7
    eq, v = body["exercises"]  # by id
    assert (eq["exercise_id"], eq["attempts"], eq["success_rate"]) == ("pend-eq", 1, 1.0)
    assert v["exercise_id"] == "pend-v"
    assert (v["attempts"], v["students"], v["correct"], v["solved_by"]) == (6, 3, 2, 1)
    assert v["success_rate"] == pytest.approx(2 / 6, abs=1e-4)
    top = v["common_feedback"]
    assert top[0]["count"] == 2 and top[0]["feedback"].startswith("Check the sign")
    assert len(top) == 3 and {t["count"] for t in top[1:]} == {1}

    r = client.get("/api/instructor/attempts.csv?token=" + TOKEN)
    assert r.status_code == 400 and "Authorization" in r.json()["detail"], r.text
    for url, headers in (("/api/instructor/attempts.csv", AUTH),):
        r = client.get(url, headers=headers)
        assert r.status_code == 200, r.text
        assert r.headers["content-type"].startswith("text/csv")
        assert "attachment" in r.headers["content-disposition"]
        rows = list(csv.DictReader(io.StringIO(r.text)))
        assert len(rows) == 7
        assert list(rows[0]) == [
            "time",
            "exercise_id",
            "student",
            "status",
            "score",
            "diagnosis",
            "feedback",
            "answer",
            "format",
            "variant",
        ]
        assert rows[3]["diagnosis"] == "factor" and rows[3]["student"] == "bob (unverified)"
        assert rows[0]["time"].endswith("+00:00")


def test_the_instructor_page_is_served(client):
    r = client.get("/instructor")
    assert r.status_code == 200 and "instructor.js" in r.text
    r = client.get("/static/js/instructor.js")
    assert r.status_code == 200 and "sessionStorage" in r.text


def test_the_app_stops_its_checker_processes():
    app = make_app()
    with TestClient(app) as c:
        check(c, "pend-v", "m")
        check(c, "pend-v", "m")
        pids = app.state.sandbox.pids()
        assert pids
    assert app.state.sandbox.pids() == []
    for pid in pids:
        try:
            with open(f"/proc/{pid}/status") as f:
                assert "zombie" not in f.read()
            raise AssertionError(f"checker process {pid} is still there")
        except FileNotFoundError:
            pass


def test_settings_from_the_environment():
    s = Settings.from_env(
        {
            "LAGRANGELAB_CHECK_WORKERS": "3",
            "LAGRANGELAB_CHECK_TIMEOUT": "1.5",
            "LAGRANGELAB_CHECK_RATE": "20/30",
            "LAGRANGELAB_ATTEMPTS_URL": "sqlite:///tmp/a.sqlite",
            "LAGRANGELAB_INSTRUCTOR_TOKEN": TOKEN,
        }
    )
    assert (s.check_workers, s.check_timeout, s.check_limit, s.check_window) == (3, 1.5, 20, 30.0)
    assert s.attempts_url == "sqlite:///tmp/a.sqlite" and s.instructor_token == TOKEN
    assert TOKEN not in repr(s)
    for name, value in [
        ("LAGRANGELAB_CHECK_WORKERS", "0"),
        ("LAGRANGELAB_CHECK_TIMEOUT", "soon"),
        ("LAGRANGELAB_CHECK_TIMEOUT", "-1"),
        ("LAGRANGELAB_CHECK_RATE", "ten"),
        ("LAGRANGELAB_CHECK_RATE", "0/10"),
    ]:
        with pytest.raises(ValueError, match=name):
            Settings.from_env({name: value})
