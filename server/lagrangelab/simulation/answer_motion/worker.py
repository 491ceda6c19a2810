"""The worker's entry point (:func:`run`, which the sandboxed worker runs by reference),
and which exercises offer motion at all (:func:`offers_motion`, asked by the lessons).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ...mechanics.spec import SystemSpec
from .diagnoses import diagnose
from .job import MAX_DURATION, MotionJob, NoModel
from .models import AnswerModel, system_of
from .reading import find_piece, parse_answer
from .runs import coincide, parameters_that_tell, same_model, simulate
from .surgery import surgery_of
from .words import fmt, pose_text, tex

__all__ = [
    "EQUATION_OF_MOTION",
    "MAX_SAMPLES",
    "MIN_STEPS_PER_SECOND",
    "OPERATION_BUDGET",
    "PROBE_INPUT",
    "motion_piece",
    "offers_motion",
    "run",
]

MIN_STEPS_PER_SECOND = 20
OPERATION_BUDGET = 2e6
"""Operations of the generated dynamics code one motion may cost (~0.2 s of Python): a
system whose D and C q̇ + g take thousands (the PUMA 560) is stepped more coarsely, down to
:data:`MIN_STEPS_PER_SECOND`, so a motion fits in the sandbox's time limit."""
MAX_SAMPLES = 401
"""Samples of each motion returned (the plots need no more)."""
PROBE_INPUT = 1.0
"""The constant input (N or N m) held when the piece depends on an input, so that a
mistake in its input terms moves too (with no input it would not show)."""


_OFFERS: dict[tuple, str | None] = {}

EQUATION_OF_MOTION = frozenset({"equation", "lhs", "qdd"})
"""Pieces that are an equation of motion or a q̈: a wrong one opens the motion by itself
on the page (a wrong entry of D or a wrong T is read better in its own feedback first)."""


def offers_motion(
    exercise: Any, spec: SystemSpec, params: Mapping[str, float] | None = None
) -> bool:
    """Whether the page should offer "See your answer move" for a lesson's exercise: its
    answer is a piece of a model (a reference, or a typed q̈ recognised by value) and its
    lesson does not turn the motion off (``motion: false``). Trusted content only;
    remembered per exercise, system and parameters."""
    return motion_piece(exercise, spec, params) is not None


def motion_piece(
    exercise: Any, spec: SystemSpec, params: Mapping[str, float] | None = None
) -> str | None:
    """The kind of model piece (:class:`~.job.Piece`) a lesson's exercise answers, or None
    where the page offers no motion (see :func:`offers_motion`)."""
    if getattr(exercise, "motion", None) is False:
        return None
    key = (spec.id, spec.fingerprint(), exercise.id, exercise.expected_text, repr(params))
    if key not in _OFFERS:
        job = MotionJob.for_exercise(exercise, spec, "", lesson_meta={"params": params or {}})
        try:
            system = system_of(spec)
            _refuse_unshown(system)
            piece = find_piece(job, system, system.model.params_array(dict(job.params)))
            _OFFERS[key] = piece.kind
        except NoModel:
            _OFFERS[key] = None
    return _OFFERS[key]


def run(job: MotionJob) -> dict[str, Any]:
    """Build the answer's model, simulate it beside the true one, read the difference.

    ``{ok: true, t, expected: {q, energy}, answer: {q, energy}, diagnoses: [{kind,
    message}], diverges_at}`` — ``answer.q`` rows after the answer's motion stopped are
    ``None`` — or ``{ok: false, reason, field}`` when the answer makes no model (one sentence).
    """
    try:
        return _run(job)
    except NoModel as exc:
        return {"ok": False, "reason": str(exc), "field": exc.field}


def _refuse_unshown(system: Any) -> None:
    """The systems whose answers get no motion, for the offer and the run alike: a free
    body (its pose map), and a system driven in time (its models would need the time)."""
    if system.model.has_pose_map:
        raise NoModel("the motion of a free body's answers is not shown", "exercise_id")
    if system.model.timed:
        raise NoModel("the motion of a system driven in time is not shown", "exercise_id")


def _run(job: MotionJob) -> dict[str, Any]:
    if not 0 < job.duration <= MAX_DURATION:
        raise NoModel(f"the duration must be in (0, {MAX_DURATION:g}] s", "duration")
    system = system_of(job.spec)
    _refuse_unshown(system)
    n = system.n
    if len(job.q0) != n or len(job.qd0) != n:
        raise NoModel(f"the start state needs {n} values for q0 and for qd0", "q0")
    p = system.model.params_array(dict(job.params))
    piece = find_piece(job, system, p)
    value = parse_answer(job, system)
    surgery = surgery_of(system, piece, value, job.latex_names)
    answer = AnswerModel(system, surgery)
    q0, v0 = np.array(job.q0, float), np.array(job.qd0, float)
    u = np.zeros(system.m)
    start = pose_text(system, q0, job.latex_names)
    try:
        with np.errstate(all="raise"):
            M0 = answer.mass(q0, v0, u, p)
            a0 = answer.accel(q0, v0, u, p)
        finite = bool(np.all(np.isfinite(M0)) and np.all(np.isfinite(a0)))
    except np.linalg.LinAlgError:
        raise NoModel(
            f"your answer gives no acceleration at the start state ({start}): its equations "
            "are singular there (for an inertia matrix: D(q) cannot be inverted)"
        ) from None
    except (FloatingPointError, ArithmeticError, ValueError):
        finite = False
    if not finite:
        raise NoModel(
            f"your answer is not a finite real number at the start state ({start}): a root "
            "or logarithm of a negative number, or a division by zero"
        )
    ops = 8 * (system.model.kernel("dynamics").ops + 50)  # RK4: 4 stages, 2 models
    steps = max(
        math.ceil(job.duration * MIN_STEPS_PER_SECOND),
        min(math.ceil(job.duration * job.steps_per_second), math.ceil(OPERATION_BUDGET / ops)),
        20,
    )
    every = max(1, math.ceil(steps / (MAX_SAMPLES - 1)))

    def both(u, v0):
        true = simulate(system.accel, system, q0, v0, u, p, job.duration, steps, every)
        mine = simulate(answer.accel, system, q0, v0, u, p, job.duration, steps, every)
        return true, mine

    def held_input(why: str):
        """Both models pushed by a held input (for a difference no free motion shows);
        the note says ``why``, then the input held."""
        held_u = np.full(system.m, PROBE_INPUT)
        held = ", ".join(
            f"{tex(s.name, job.latex_names)} = {fmt(x)}"
            for s, x in zip(system.u, held_u, strict=True)
        )
        notes.append({"kind": "input", "message": f"{why} {held} held."})
        return (held_u, *both(held_u, v0))

    same = same_model(system, answer, u, p, q0)
    told_by = [] if not same else parameters_that_tell(system, answer, surgery, u, p, q0)
    notes: list[dict[str, str]] = []
    true, mine = both(u, v0)
    if not same and coincide(system, true, mine):
        if system.m and same_model(system, answer, u, p, q0, free=True):
            # only the input terms differ: no free motion shows it, so hold an input
            u, true, mine = held_input(
                "Your answer differs from the true one in how the input acts, which no "
                "free motion shows: both move with"
            )
        else:
            # the terms changed act on velocities this start does not have yet (a
            # centrifugal term from rest, a joint at rest): start every coordinate moving
            moving = v0 + 1.0
            true_m, mine_m = both(u, moving)
            if not coincide(system, true_m, mine_m):
                true, mine, v0 = true_m, mine_m, moving
                start = ", ".join(
                    f"{tex(s.name, job.latex_names)} = {fmt(x)}"
                    for s, x in zip(system.v, v0, strict=True)
                )
                notes.append(
                    {
                        "kind": "velocity",
                        "message": "From the lesson's start your model moves as the true one: "
                        "the terms you changed act on velocities it does not have yet, so "
                        f"both start with {start}.",
                    }
                )
            elif system.m:
                # still alike (an inertia no force accelerates): push with a held input
                u, true, mine = held_input(
                    "Left alone your model moves as the true one: the terms you changed act "
                    "only when something accelerates it, so both move with"
                )
    diagnoses, diverges_at = diagnose(job, system, answer, surgery, true, mine, u, p, same)
    if same and told_by:
        names = ", ".join(tex(system.p[i].name, job.latex_names) for i in told_by)
        diagnoses = [
            {
                "kind": "parameters",
                "message": "With this lesson's parameter values your answer moves exactly as "
                "the true one, but it is a different model: for other values of "
                f"{names} the two part.",
            }
        ]
    diagnoses = notes + [d for d in diagnoses if d["kind"] != "hidden" or not notes]
    rows = [[float(x) for x in row] for row in mine.q]
    rows += [None] * (len(true.t) - len(rows))
    energy = [float(e) for e in mine.energy] + [None] * (len(true.t) - len(mine.t))
    return {
        "ok": True,
        "t": [float(t) for t in true.t],
        "coordinates": [c.name for c in system.q],
        "q0": [float(x) for x in q0],
        "qd0": [float(x) for x in v0],
        "input": [float(x) for x in u],
        "expected": {
            "q": [[float(x) for x in row] for row in true.q],
            "energy": [float(e) for e in true.energy],
        },
        "answer": {"q": rows, "energy": energy, "stopped_at": mine.stopped_at},
        "diagnoses": diagnoses,
        "diverges_at": diverges_at,
    }
