"""Every exercise of the course whose answer is a piece of a model, in motion: its correct
test answers move exactly as the true model (max |Δq| < 1e-6 over the run), and each of its
wrong ones (the typical mistakes the author lists under ``tests:``) gives a diagnosis or
says in one sentence why it makes no model.

Short runs (1 s at 100 steps per second) keep it quick; the diagnoses are the same as at
the default step (tests/test_motion.py checks them one by one).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from course import COURSE  # the app's own course, shared by the test modules
from lagrangelab.simulation import answer_motion as motion
from lagrangelab.simulation.answer_motion import MotionJob, piece_of
from lagrangelab.simulation.answer_motion.models import system_of
from lagrangelab.simulation.answer_motion.reading import find_piece

# a minute of CPU (the PUMA 560's motions most of it): make test-fast leaves it out
pytestmark = pytest.mark.slow

EXERCISES = [e for row in COURSE.summaries() for e in row["exercises"]]


def _move(exercise, lesson, spec, answer: str) -> dict:
    job = MotionJob.for_exercise(exercise, spec, answer, lesson_meta=lesson.meta, duration=1.0)
    return motion.run(dataclasses.replace(job, steps_per_second=100))


@pytest.mark.parametrize("exercise_id", EXERCISES)
def test_the_motion_of_every_model_piece_exercise(exercise_id):
    exercise = COURSE.exercise(exercise_id)
    lesson = COURSE.lesson(exercise.lesson)
    spec = COURSE.spec_of(lesson.meta["system"])
    correct = [t for t in exercise.tests if t.outcome == "correct"]
    assert correct, f"{exercise_id} has no correct test answer"
    first = _move(exercise, lesson, spec, correct[0].answer)
    if not first["ok"] and first["field"] == "exercise_id":
        # not a model piece: then no answer to it has motion
        assert (
            piece_of(exercise.expected_text) is None
            or spec.id == "free_body"
            or system_of(spec).model.timed  # a system driven in time: not shown either
        ), first
        return
    for t in correct:
        reply = first if t is correct[0] else _move(exercise, lesson, spec, t.answer)
        assert reply["ok"], (t.answer, reply)
        assert [d["kind"] for d in reply["diagnoses"]] == ["same"], (t.answer, reply["diagnoses"])
        dq = np.abs(np.array(reply["answer"]["q"], float) - np.array(reply["expected"]["q"]))
        assert float(np.max(dq)) < 1e-6, t.answer
    for t in exercise.tests:
        if t.outcome == "correct":
            continue
        reply = _move(exercise, lesson, spec, t.answer)
        if not reply["ok"]:
            assert reply["field"] == "answer" and reply["reason"], (t.answer, reply)
            continue
        found = [d["kind"] for d in reply["diagnoses"]]
        assert found and "same" not in found, (t.answer, reply["diagnoses"])
        assert all(d["message"].strip() for d in reply["diagnoses"])


def test_the_course_has_motion_for_every_kind_of_piece():
    """The exercises above cover every kind of piece the course asks for (a reference
    such as ``derivation.gravity[1]``, or a typed q̈ recognised by its value)."""
    kinds = set()
    for exercise_id in EXERCISES:
        exercise = COURSE.exercise(exercise_id)
        lesson = COURSE.lesson(exercise.lesson)
        spec = COURSE.spec_of(lesson.meta["system"])
        if spec.id == "free_body":
            continue
        job = MotionJob.for_exercise(exercise, spec, "0", lesson_meta=lesson.meta)
        system = system_of(spec)
        try:
            piece = find_piece(job, system, system.model.params_array(job.params))
        except motion.NoModel:
            continue
        kinds.add(piece.kind)
    want = {"equation", "lhs", "qdd", "D", "g", "tau", "dL_dq", "T", "V"}
    assert want | {"christoffel", "christoffel_mls", "C"} <= kinds, kinds
