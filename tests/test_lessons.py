"""Lessons as files: the format, its errors (file:line), the course, the API and the CLI.

The last test is the course itself: every lesson under ``lessons/`` loads, derives its
system, simulates it briefly and gives the declared outcome for every test answer.
"""

from __future__ import annotations

import textwrap

import numpy as np
import pytest
from fastapi.testclient import TestClient

import lagrangelab as ll
from course import COURSE  # the app's own course, shared by the test modules
from lagrangelab.app import Settings, create_app
from lagrangelab.cli import main
from lagrangelab.content.course import Course, UnknownExercise, UnknownLesson
from lagrangelab.exercises.checker import Checker
from lagrangelab.exercises.grading import grade
from lagrangelab.numeric.simulate import simulate
from lagrangelab.systems.yaml_loader import ContentError

GOOD = """\
---
title: A pendulum
chapter: 1
chapter_title: Basics
order: 1
summary: One line.
objectives: [Derive $\\ddot\\theta$.]
system: inverted_pendulum
params: {m: 1.0}
---
Some text with $x^2$ math.

```{exercise}
id: pend-t
prompt: What is $T$?
answer: derivation.kinetic_energy
tests:
  - {answer: "m l^2 theta_dot^2 / 2", outcome: correct}
  - {answer: "m l^2 theta_dot^2", outcome: incorrect, diagnosis: factor}
```

```{compare}
source: a book
printed: m l^2 theta_dot^2
engine: derivation.kinetic_energy
expect: differs
```

```{try}
Move the slider.
```
"""


def write(tmp_path, name, text):
    f = tmp_path / name
    f.write_text(text, encoding="utf-8")
    return f


def test_a_lesson_reads_renders_and_checks(tmp_path):
    write(tmp_path, "01-pendulum.md", GOOD)
    course = Course(tmp_path)
    [row] = course.summaries()
    assert row["slug"] == "pendulum" and row["broken"] is None and row["chapter_title"] == "Basics"
    lesson = course.lesson("pendulum")
    assert '<span class="math inline">x^2</span>' in lesson.body
    assert '<div class="exercise" data-exercise="pend-t"></div>' in lesson.body
    assert 'data-verdict="differs"' in lesson.body
    assert '<span class="math inline">2</span> times the derived one' in lesson.body
    assert '<aside class="callout try">' in lesson.body
    ex = course.exercise("pend-t")
    assert ex.run_tests() == []
    assert grade(ex.job("1/2 m l^2 theta_dot^2"))["status"] == "correct"
    assert grade(ex.job("1/2 m l^2 \\dot{\\theta}^2", "latex"))["status"] == "correct"
    public = lesson.public()
    assert public["exercises"][0]["answer_type"] == "expression"
    assert "expected" not in public["exercises"][0]


@pytest.mark.parametrize(
    "old, new, line, message",
    [
        ("chapter: 1\n", "chapter: one\n", 3, "'chapter' is required (a whole number)"),
        ("system: inverted_pendulum", "system: nope", 8, "unknown system 'nope'"),
        ("params: {m: 1.0}", "params: {m: 1000}", 9, "outside"),
        ("params: {m: 1.0}", "params: {mass: 1}", 9, "has no parameter 'mass'"),
        ("order: 1\n", "order: 1\ncolour: red\n", 6, "unknown key 'colour'"),
        ("summary: One line.", "summary: [unclosed", 7, "not valid YAML"),
        (
            "answer: derivation.kinetic_energy",
            "answer: derivation.kinetic_energy[3]",
            16,
            "no index [3]",
        ),
        ("answer: derivation.kinetic_energy", "answer: derivation.nothing", 16, "unknown result"),
        ("answer: derivation.kinetic_energy", "answer: m l^2 w", 16, "unknown name 'w'"),
        ("outcome: incorrect, diagnosis: factor", "outcome: correct", 19, "gives incorrect"),
        ("expect: differs", "expect: agrees", 26, "the comparison differs"),
        ("```{try}", "```{tryit}", 29, "unknown directive {tryit}"),
        ("params: {m: 1.0}", "params: {m: 1.0}\nqd0: [1, 2]", 10, "'qd0' has 2 entries"),
        ("params: {m: 1.0}", "params: {m: 1.0}\ninput: {type: wind}", 10, "input.type"),
        ("```{try}\nMove the slider.", "```{widget}\nname: nope", 29, "names a widget"),
    ],
)
def test_mistakes_name_the_file_and_line(tmp_path, old, new, line, message):
    assert old in GOOD
    write(tmp_path, "01-pendulum.md", GOOD.replace(old, new, 1))
    course = Course(tmp_path)
    n, errors = course.check()
    assert n == 1 and errors, errors
    assert errors[0].startswith(f"01-pendulum.md:{line}:"), errors
    assert message in errors[0], errors


def test_a_broken_lesson_does_not_stop_the_others(tmp_path):
    write(tmp_path, "01-pendulum.md", GOOD)
    write(
        tmp_path, "02-broken.md", GOOD.replace("pend-t", "pend-u").replace("order: 1", "order: x")
    )
    write(tmp_path, "03-dup.md", GOOD.replace("order: 1", "order: 3"))  # the same exercise id
    course = Course(tmp_path)
    rows = {r["slug"]: r for r in course.summaries()}
    assert rows["pendulum"]["broken"] is None
    assert rows["broken"]["broken"].startswith("02-broken.md:")
    assert "exercise id 'pend-t' is also used in 01-pendulum.md:13" in rows["dup"]["broken"]
    assert course.lesson("pendulum").exercises
    with pytest.raises(ContentError, match=r"02-broken\.md:5"):
        course.lesson("broken")
    with pytest.raises(UnknownLesson):
        course.lesson("nope")
    with pytest.raises(UnknownExercise):
        course.exercise("nope")


def test_a_lesson_file_is_reread_when_it_changes(tmp_path):
    f = write(tmp_path, "01-pendulum.md", GOOD)
    course = Course(tmp_path)
    assert course.lesson("pendulum").meta["title"] == "A pendulum"
    import os

    f.write_text(GOOD.replace("title: A pendulum", "title: The pendulum"), encoding="utf-8")
    st = f.stat()
    os.utime(f, (st.st_atime, st.st_mtime + 5))
    assert course.lesson("pendulum").meta["title"] == "The pendulum"


def test_references_reach_every_result(tmp_path):
    body = GOOD.split("```{exercise}")[0] + textwrap.dedent(
        """\
        ```{exercise}
        id: eq
        prompt: The equation of motion.
        answer: derivation.euler_lagrange[0]
        tests:
          - {answer: "m l^2 theta_ddot - m g l sin(theta) = -f l cos(theta)", outcome: correct}
          - {answer: "l theta_ddot - g sin(theta) = -f cos(theta) / m", outcome: correct}
          - {answer: "theta_ddot = 0", outcome: incorrect}
        ```

        ```{exercise}
        id: d-plus
        prompt: D plus one.
        answer: derivation.mass_matrix[0][0] + 1
        tests:
          - {answer: "m l^2 + 1", outcome: correct}
        ```

        ```{derived}
        g(q) := derivation.gravity
        ```

        ```{widget}
        name: action
        samples: 21
        ```
        """
    )
    write(tmp_path, "01-p.md", body)
    course = Course(tmp_path)
    n, errors = course.check()
    assert errors == []
    assert course.exercise("eq").answer_type == "equation"
    body = course.lesson("p").body
    assert '<div class="derived"><div class="math block">g(q) = ' in body
    assert 'data-widget="action" data-options="{&quot;samples&quot;: 21}"' in body


def test_api_lists_and_serves_lessons(tmp_path):
    write(tmp_path, "01-pendulum.md", GOOD)
    write(tmp_path, "02-broken.md", "no front matter\n")
    app = create_app(Settings(warm=False, viewer=False))
    app.state.course = Course(tmp_path)
    with TestClient(app) as c:
        r = c.get("/api/lessons")
        assert r.status_code == 200, r.text
        rows = r.json()
        assert [x["slug"] for x in rows] == ["pendulum", "broken"]
        assert rows[1]["broken"].startswith("02-broken.md:1:")
        r = c.get("/api/lessons/pendulum")
        assert r.status_code == 200, r.text
        lesson = r.json()
        assert lesson["params"] == {"m": 1.0} and lesson["exercises"][0]["id"] == "pend-t"
        assert lesson["objectives"] == ['Derive <span class="math inline">\\ddot\\theta</span>.']
        assert lesson["prev"] is None and lesson["next"] is None  # the broken one is skipped
        r = c.get("/api/lessons/broken")
        assert r.status_code == 422 and "02-broken.md:1" in r.json()["detail"]
        r = c.get("/api/lessons/nope")
        assert r.status_code == 404 and "pendulum" in r.json()["detail"]


def test_cli_lessons_check(tmp_path, capsys):
    write(tmp_path, "01-pendulum.md", GOOD)
    assert main(["lessons", "check", str(tmp_path)]) == 0
    assert "1 files, 1 exercises checked: ok" in capsys.readouterr().out
    write(
        tmp_path, "02-bad.md", GOOD.replace("pend-t", "x").replace("derivation.kinetic_energy", "q")
    )
    assert main(["lessons", "check", str(tmp_path)]) == 1
    out = capsys.readouterr().out
    assert "02-bad.md:16:" in out


# --- the course -------------------------------------------------------------------------


@pytest.mark.parametrize("row", COURSE.summaries(), ids=lambda r: r["slug"])
def test_every_lesson_loads_simulates_and_passes_its_tests(row):
    assert row["broken"] is None, row["broken"]
    lesson = COURSE.lesson(row["slug"])
    failures = [f for ex in lesson.exercises for f in ex.run_tests()]
    assert failures == []
    spec = COURSE.spec_of(lesson.meta["system"])
    if spec.kind == "free_body":
        return  # the free body's own numeric tests cover it (quaternion state)
    model = ll.compile(ll.derive(spec))
    params = {**spec.defaults(), **(lesson.meta.get("params") or {})}
    q0 = lesson.meta.get("q0") or [0.1] * spec.n
    tr = simulate(
        model, q0, lesson.meta.get("qd0") or [0.0] * spec.n, params=params, duration=0.2, dt=1e-3
    )
    assert tr.warning is None and np.all(np.isfinite(tr.q))


def test_the_other_christoffel_convention_is_named(tmp_path):
    """c_221 (Spong) asked, Γ_221 (MLS: here 0) answered: the automatic rule says why."""
    text = GOOD.replace("system: inverted_pendulum", "system: planar_elbow")
    text = text.replace("params: {m: 1.0}", "params: {m1: 1.0}")
    text = text.split("```{exercise}")[0] + textwrap.dedent(
        """\
        ```{exercise}
        id: c221
        prompt: Compute $c_{221}$.
        answer: derivation.christoffel[1][1][0]
        tests:
          - {answer: "-m2 l1 lc2 sin(q2)", outcome: correct}
          - {answer: "0", outcome: incorrect, diagnosis: rule}
        ```
        """
    )
    write(tmp_path, "01-c.md", text)
    course = Course(tmp_path)
    assert course.check()[1] == []
    reply = grade(course.exercise("c221").job("0"))
    assert "other convention" in reply["feedback"]


def test_a_compare_verdict_is_computed_once_then_read_from_the_cache(tmp_path, monkeypatch):
    # The comparison of a printed formula with the engine's (sampling, then the search for
    # why they differ) is most of a lesson's build; a second build of the same lesson, in
    # another Course, reads its verdict, and a different printed formula is compared anew.
    monkeypatch.setenv("LAGRANGELAB_CACHE", str(tmp_path / "cache"))
    calls: list[str] = []
    real = Checker.compare

    def counting(self, answer, expected, **kw):
        calls.append(str(answer))
        return real(self, answer, expected, **kw)

    monkeypatch.setattr(Checker, "compare", counting)
    (tmp_path / "a").mkdir()
    write(tmp_path / "a", "01-pendulum.md", GOOD)
    first = Course(tmp_path / "a").lesson("pendulum").comparisons
    assert len(calls) == 1 and first[0]["verdict"] == "differs" and first[0]["detail"]
    again = Course(tmp_path / "a").lesson("pendulum").comparisons
    assert len(calls) == 1 and again == first  # read back, the same verdict and detail
    (tmp_path / "b").mkdir()
    write(tmp_path / "b", "01-pendulum.md", GOOD.replace("printed: m l^2", "printed: 2 m l^2"))
    Course(tmp_path / "b").lesson("pendulum")
    assert len(calls) == 2
