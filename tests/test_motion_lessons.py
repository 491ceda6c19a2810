"""``motion:`` of an exercise in the lesson format — ``false``, or ``{q0, qd0, duration}`` —
read and validated by ``lessons check``, and honoured by the page's API and the motion."""

from __future__ import annotations

import textwrap

import pytest
from fastapi.testclient import TestClient

from lagrangelab.app import Settings, create_app
from lagrangelab.content.course import Course
from lagrangelab.simulation import answer_motion as motion

LESSON = """\
---
title: A pendulum
chapter: 1
chapter_title: Basics
order: 1
summary: One line.
objectives: [Derive $\\ddot\\theta$.]
system: inverted_pendulum
q0: [0.3]
---
Text.

```{{exercise}}
id: pend-eom
prompt: The equation of motion?
answer: derivation.euler_lagrange[0]
{motion}
tests:
  - {{answer: "m l^2 theta_ddot - m g l sin(theta) = -f l cos(theta)", outcome: correct}}
  - {{answer: "m l^2 theta_ddot + m g l sin(theta) = -f l cos(theta)", outcome: incorrect}}
```

```{{exercise}}
id: pend-hold
prompt: Which push holds it?
answer: m g tan(theta)
{hold_motion}
tests:
  - {{answer: "m g tan(theta)", outcome: correct}}
```
"""


def course_with(tmp_path, motion_line: str = "", hold_motion: str = "") -> Course:
    text = LESSON.format(motion=motion_line, hold_motion=hold_motion)
    (tmp_path / "01-pendulum.md").write_text(textwrap.dedent(text), encoding="utf-8")
    return Course(tmp_path)


def test_motion_settings_are_read_and_start_the_answers_motion(tmp_path):
    course = course_with(tmp_path, "motion: {q0: [0.1], qd0: [0.5], duration: 1.5}")
    assert course.check(math=False)[1] == []
    exercise = course.exercise("pend-eom")
    assert exercise.motion == {"q0": [0.1], "qd0": [0.5], "duration": 1.5}
    lesson = course.lesson("pendulum")
    spec = course.spec_of("inverted_pendulum")
    job = motion.MotionJob.for_exercise(exercise, spec, "x", lesson_meta=lesson.meta)
    assert (job.q0, job.qd0, job.duration) == ((0.1,), (0.5,), 1.5)
    # without settings: the lesson's start and 2 s
    plain = course_with(tmp_path).exercise("pend-eom")
    job = motion.MotionJob.for_exercise(plain, spec, "x", lesson_meta=lesson.meta)
    assert (job.q0, job.qd0, job.duration) == ((0.3,), (0.0,), 2.0)


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("motion: {duration: 20}", "motion.duration is seconds in (0, 10], got 20"),
        ("motion: {duration: 0}", "motion.duration is seconds in (0, 10]"),
        ("motion: {q0: [0.1, 0.2]}", "motion.q0 is a list of 1 numbers in [-100, 100]"),
        ("motion: {qd0: [1000]}", "motion.qd0 is a list of 1 numbers in [-100, 100]"),
        ("motion: {start: [0.1]}", "unknown key motion.start; known: duration, q0, qd0"),
        ("motion: slow", "'motion' is false or a mapping {q0, qd0, duration}"),
    ],
)
def test_bad_motion_settings_are_errors_at_their_line(tmp_path, line, message):
    course = course_with(tmp_path, line)
    _, errors = course.check(math=False)
    assert len(errors) == 1 and message in errors[0], errors
    assert errors[0].startswith("01-pendulum.md:")
    line_no = int(errors[0].split(":")[1])
    source = (tmp_path / "01-pendulum.md").read_text().splitlines()
    assert "motion" in source[line_no - 1]


def test_motion_settings_on_an_answer_that_is_no_model_piece_are_an_error(tmp_path):
    course = course_with(tmp_path, hold_motion="motion: {duration: 1}")
    _, errors = course.check(math=False)
    assert len(errors) == 1, errors
    assert "exercise 'pend-hold': 'motion' is set, but its answer is not a piece" in errors[0]


def test_motion_false_turns_the_motion_off(tmp_path):
    course = course_with(tmp_path, "motion: false")
    assert course.check(math=False)[1] == []
    assert course.exercise("pend-eom").motion is False
    app = create_app(Settings(warm=False, viewer=False, attempts_url="sqlite://"))
    app.state.course = course
    with TestClient(app) as c:
        shown = c.get("/api/lessons/pendulum").json()["exercises"]
        assert [e["motion"] for e in shown] == [False, False]
        r = c.post("/api/exercises/pend-eom/motion", json={"answer": "m l^2 theta_ddot = 0"})
    app.state.sandbox.close()
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["path", "exercise_id"]
    assert "motion: false" in r.json()["detail"][0]["msg"]


def test_the_lesson_api_offers_motion_on_model_pieces_only(tmp_path):
    course = course_with(tmp_path)
    app = create_app(Settings(warm=False, viewer=False, attempts_url="sqlite://"))
    app.state.course = course
    with TestClient(app) as c:
        shown = c.get("/api/lessons/pendulum").json()["exercises"]
    assert {e["id"]: e["motion"] for e in shown} == {"pend-eom": True, "pend-hold": False}


def test_lessons_check_refuses_a_correct_answer_that_moves_otherwise(tmp_path, monkeypatch):
    # a correct test answer must build the true model: a motion that disagrees is an error
    real = motion.run

    def tampered(job):
        reply = real(job)
        if reply["ok"]:
            reply["diagnoses"] = [{"kind": "energy", "message": "it drifts"}]
        return reply

    monkeypatch.setattr(motion, "run", tampered)
    _, errors = course_with(tmp_path).check(math=False)
    assert len(errors) == 1 and "does not move as the true model: it drifts" in errors[0]


FLIPPED = "m l^2 theta_ddot + m g l sin(theta) = -f l cos(theta)"


def test_lessons_check_runs_each_typical_mistake_through_the_motion(tmp_path, monkeypatch):
    # the declared mistake (a flipped sign) must move otherwise than the true model, and
    # its motion must not fail: a mistake that shows nothing, or breaks it, is an error
    real, seen = motion.run, []

    def same(job):
        seen.append(job.answer)
        reply = real(job)
        if job.answer == FLIPPED:
            reply["diagnoses"] = [{"kind": "same", "message": "moves as the true one"}]
        return reply

    monkeypatch.setattr(motion, "run", same)
    _, errors = course_with(tmp_path).check(math=False)
    assert FLIPPED in seen
    assert len(errors) == 1 and "typical mistake" in errors[0], errors
    assert "moves exactly as the true model" in errors[0]

    def broken(job):
        if job.answer == FLIPPED:
            raise FloatingPointError("overflow in the answer's model")
        return real(job)

    monkeypatch.setattr(motion, "run", broken)
    _, errors = course_with(tmp_path).check(math=False)
    assert len(errors) == 1, errors
    assert "the motion failed (FloatingPointError: overflow in the answer's model)" in errors[0]
    monkeypatch.setattr(motion, "run", real)
    assert course_with(tmp_path).check(math=False)[1] == []  # the real motion shows it


def test_a_wrong_equation_of_motion_opens_the_motion_by_itself(tmp_path):
    # the page opens the motion after a wrong check of an equation of motion or a q̈ only
    app = create_app(Settings(warm=False, viewer=False, attempts_url="sqlite://"))
    app.state.course = course_with(tmp_path)
    with TestClient(app) as c:
        shown = c.get("/api/lessons/pendulum").json()["exercises"]
    assert {e["id"]: e["motion_opens"] for e in shown} == {"pend-eom": True, "pend-hold": False}
