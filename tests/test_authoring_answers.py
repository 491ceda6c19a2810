"""What an instructor must be able to accept: rounded numbers (``tolerance:``, ``atol:``,
``sigfigs:``), further right answers (``accept:``) and feedback rules with score 1.

Each lesson here is written to a temporary course folder and read by :class:`Course`, as
``lagrangelab lessons check`` and the server read it.
"""

from __future__ import annotations

import math

import pytest
import sympy as sp

from lagrangelab.content.course import Course
from lagrangelab.exercises.checker import Checker, significant_figures
from lagrangelab.exercises.grading import grade
from lagrangelab.systems.yaml_loader import ContentError

OMEGA = math.sqrt(9.81 * (2 - math.sqrt(2)))  # 2.39737…

LESSON = """\
---
title: Small oscillations
chapter: 1
order: 1
summary: One line.
objectives: [Find the frequency.]
system: falling_mass
---
Text.

```{{exercise}}
id: omega
prompt: What is $\\omega$ for $g = 9.81$?
answer: sqrt(9.81 (2 - sqrt(2)))
symbols: []
{extra}
tests:
  - {{answer: "sqrt(9.81 (2 - sqrt(2)))", outcome: correct}}
```
"""


def course(tmp_path, extra: str = "", body: str | None = None) -> Course:
    (tmp_path / "01-omega.md").write_text(
        body if body is not None else LESSON.format(extra=extra), encoding="utf-8"
    )
    return Course(tmp_path)


def reply(c: Course, answer: str, exercise: str = "omega") -> dict:
    return grade(c.exercise(exercise).job(answer))


def test_without_a_tolerance_a_close_decimal_is_told_it_is_rounded(tmp_path):
    r = reply(course(tmp_path), "2.397")
    assert r["status"] == "incorrect"
    assert r["diagnosis"] == "rounded"
    assert "rounded" in r["feedback"]


def test_sigfigs_accepts_the_rounded_value_and_names_too_few_figures(tmp_path):
    c = course(tmp_path, "sigfigs: 4")
    assert reply(c, "2.397")["status"] == "correct"
    assert reply(c, "2.3974")["status"] == "correct"  # more figures than asked are fine
    assert reply(c, "2.398")["status"] == "incorrect"  # not 2.39737… to 4 figures
    few = reply(c, "2.4")
    assert few["status"] == "incorrect" and few["diagnosis"] == "sigfigs"
    assert "4 significant figures" in few["feedback"] and "has 2" in few["feedback"]


def test_a_relative_and_an_absolute_tolerance(tmp_path):
    c = course(tmp_path, "tolerance: 0.0005")
    assert reply(c, "2.397")["status"] == "correct"  # 0.015 % off
    wide = reply(c, "2.396")  # 0.057 % off: close, but outside the declared tolerance
    assert wide["status"] == "incorrect" and wide["diagnosis"] == "rounded"
    assert "0.0005" in wide["feedback"]
    c = course(tmp_path, "atol: 0.01")
    assert reply(c, "2.39")["status"] == "correct"
    assert reply(c, "2.38")["status"] == "incorrect"


def test_symbolic_answers_keep_the_tight_comparison():
    l, g = sp.symbols("l g")
    checker = Checker({"l": (0.5, 2.0), "g": (9.0, 10.0)}, tolerance=0.01)
    # 3.1416 for pi inside a formula is not accepted by a numeric tolerance
    assert not checker.check("3.1416 sqrt(l/g)", sp.pi * sp.sqrt(l / g)).correct
    assert checker.check("3.1416", sp.pi).correct


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ("tolerance: -0.1", "'tolerance' is a number > 0"),
        ("tolerance: 2", "'tolerance' is relative"),
        ("tolerance: 'a lot'", "'tolerance' is a number > 0"),
        ("atol: 0", "'atol' is a number > 0"),
        ("sigfigs: 2.5", "'sigfigs' is a whole number 1…15"),
        ("sigfigs: 0", "'sigfigs' is a whole number 1…15"),
    ],
)
def test_rounding_keys_are_validated_with_their_line(tmp_path, extra, message):
    c = course(tmp_path, extra)
    with pytest.raises(ContentError) as err:
        c.lesson("omega")
    assert message in str(err.value)
    assert err.value.line == 16  # the line of the key in the file


def test_a_tolerance_on_a_symbolic_answer_is_refused(tmp_path):
    body = (
        LESSON.format(extra="tolerance: 0.01")
        .replace("answer: sqrt(9.81 (2 - sqrt(2)))\nsymbols: []", "answer: m g")
        .replace('"sqrt(9.81 (2 - sqrt(2)))"', '"m g"')
    )
    c = course(tmp_path, body=body)
    with pytest.raises(ContentError, match="only for an answer that is a number"):
        c.lesson("omega")


def test_significant_figures_as_typed():
    counted = [significant_figures(t) for t in ("2.397", "2.40", "0.0024", "240", "1e3", "x")]
    assert counted == [4, 3, 2, 2, 1, None]


ACCEPT = """\
---
title: Forces
chapter: 1
order: 1
summary: One line.
objectives: [Find F.]
system: falling_mass
---
```{exercise}
id: force
prompt: What is the generalized force on $h$ (up positive)?
answer: m (h_ddot + g)
accept:
  - -m (h_ddot + g)
  - {answer: "derivation.mass_matrix[0][0] (h_ddot + g)", feedback: "Right, from $D$."}
feedback:
  - {answer: "m h_ddot", message: "Also right in free fall.", score: 1}
  - {answer: "m g", message: "Only the weight.", score: 0.5}
tests:
  - {answer: "m (h_ddot + g)", outcome: correct}
  - {answer: "-m h_ddot - m g", outcome: correct, diagnosis: accepted}
  - {answer: "m h_ddot", outcome: correct, score: 1}
  - {answer: "m g", outcome: incorrect, score: 0.5}
```
"""


def test_accept_entries_and_score_one_rules_count_as_correct(tmp_path):
    c = course(tmp_path, body=ACCEPT)
    assert c.check()[1] == []  # the declared tests pass
    other = reply(c, "-m h_ddot - m g", "force")
    assert (other["status"], other["score"]) == ("correct", 1.0)
    own = reply(c, "m (h_ddot + g)", "force")  # the reference form of D[0][0] = m
    assert own["status"] == "correct"
    via_d = reply(c, "m h_ddot + m g", "force")
    assert via_d["status"] == "correct" and via_d["diagnosis"] == ""  # the answer itself
    rule = reply(c, "m h_ddot", "force")
    assert (rule["status"], rule["score"], rule["feedback"]) == (
        "correct",
        1.0,
        "Also right in free fall.",
    )
    part = reply(c, "m g", "force")
    assert (part["status"], part["score"]) == ("incorrect", 0.5)


def test_accept_feedback_is_shown_for_its_entry(tmp_path):
    body = ACCEPT.replace("  - -m (h_ddot + g)\n", "").replace(
        "answer: m (h_ddot + g)\naccept", "answer: -m (h_ddot + g)\naccept"
    )
    body = body.replace(
        '  - {answer: "m (h_ddot + g)", outcome: correct}\n'
        '  - {answer: "-m h_ddot - m g", outcome: correct, diagnosis: accepted}\n',
        '  - {answer: "m (h_ddot + g)", outcome: correct, diagnosis: accepted}\n',
    )
    c = course(tmp_path, body=body)
    assert c.check()[1] == []
    r = reply(c, "m h_ddot + m g", "force")
    assert (r["status"], r["feedback"], r["diagnosis"]) == (
        "correct",
        "Right, from $D$.",
        "accepted",
    )


@pytest.mark.parametrize(
    ("accept", "message"),
    [
        ("accept: [m (h_ddot + ]", "ends too early"),
        ("accept: [{feedback: hi}]", "an accept: entry is an answer"),
        ("accept: ['m = g']", "is equation, the answer is expression"),
        ("accept: ['derivation.mass_matrix[5][0]']", "out of range"),
    ],
)
def test_bad_accept_entries_name_their_line(tmp_path, accept, message):
    body = ACCEPT.replace(
        "accept:\n  - -m (h_ddot + g)\n"
        '  - {answer: "derivation.mass_matrix[0][0] (h_ddot + g)", feedback: "Right, from $D$."}\n',
        accept + "\n",
    )
    c = course(tmp_path, body=body)
    with pytest.raises(ContentError) as err:
        c.lesson("omega")
    assert message in str(err.value)
    assert err.value.line == 13
