"""A variant per student (issue 15, §2): ``variants:`` of an exercise, each student's numbers
from (course, student, exercise, seeds), the check against them, the attempt that keeps
them, the instructor's re-seed, ``lessons check`` at the corners of the ranges, the
mistakes of a declaration at their line, and the lesson page showing a student's numbers.
"""

from __future__ import annotations

import csv
import io
import json
import math
import sqlite3
import textwrap

import httpx
import pytest
from fastapi.testclient import TestClient

from browsing import NO_WEBGL, needs_browser, needs_npm
from course import COURSE
from lagrangelab.app import Settings, create_app
from lagrangelab.content.course import Course
from lagrangelab.content.variants import corners, pick, values_of
from lagrangelab.exercises.attempts import AttemptStore
from lagrangelab.systems.yaml_loader import ContentError

TOKEN = "variant-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


def lesson(exercise: str, *, params: str = "{m: 2.0, g: 9.81}") -> str:
    """A falling-mass lesson with one exercise block (its YAML as given)."""
    return (
        textwrap.dedent(
            f"""\
            ---
            title: Weights
            chapter: 1
            order: 1
            summary: One line.
            objectives: [Weigh a mass.]
            system: falling_mass
            params: {params}
            ---
            Text.

            ```{{exercise}}
            """
        )
        + textwrap.dedent(exercise)
        + "```\n"
    )


WEIGHT = """\
id: weight
prompt: Your mass is $m = {{m}}\\,\\text{kg}$ and $g = {{g}}$. What is its weight in N?
answer: m g
symbols: [m, g]
variants:
  m: [1, 5, 0.5]
  g: [9.7, 9.8, 9.9]
tolerance: 0.001
accept:
  - {answer: -m g, feedback: "Right, with the weight counted negative: up is +h."}
feedback:
  - answer: m
    message: That is the mass ({{m}} kg); multiply by $g$.
tests:
  - {answer: "{{m}} {{g}}", outcome: correct}
  - {answer: "-{{m}} {{g}}", outcome: correct, diagnosis: accepted}
  - {answer: "{{m}}", outcome: incorrect, diagnosis: rule}
"""


def course_with(tmp_path, exercise: str, **kw) -> Course:
    (tmp_path / "01-weights.md").write_text(lesson(exercise, **kw), encoding="utf-8")
    return Course(tmp_path)


# --- the variant: deterministic, spread, seeded ----------------------------------------


def test_a_range_with_a_float_step_includes_both_ends_without_float_noise():
    assert values_of([0.5, 2.0, 0.1]) == tuple(round(0.5 + k / 10, 1) for k in range(16))
    assert values_of([0.8, 1.5, 0.05])[-1] == 1.5 and 0.15000000000000002 not in values_of(
        [0.05, 0.3, 0.05]
    )
    assert values_of([9.7, 9.8, 9.9]) == (9.7, 9.8, 9.9)  # step 9.9 > high − low: a list


def test_a_variant_is_deterministic_spread_and_changes_with_each_of_its_inputs():
    space = {"m": values_of([1, 5, 0.5]), "l": values_of([0.2, 2.0, 0.1])}
    mine = pick(space, course="c", student="ada", exercise="e1")
    assert mine == pick(space, course="c", student="ada", exercise="e1")
    assert all(v in space[n] for n, v in mine.items())
    # a class of 200 takes (nearly) every value of each name, about evenly
    drawn = [pick(space, course="c", student=f"s{k}", exercise="e1") for k in range(200)]
    for name, values in space.items():
        counts = [sum(d[name] == v for d in drawn) for v in values]
        assert min(counts) >= 1 and max(counts) <= 4 * 200 / len(values), (name, counts)
    # another exercise, course, course seed or student seed: another variant (for most)
    for change in (
        {"exercise": "e2"},
        {"course": "c2"},
        {"course_seed": "fresh"},
        {"student_seed": "fresh"},
    ):
        args = {"course": "c", "exercise": "e1", **change}
        moved = sum(pick(space, student=f"s{k}", **args) != drawn[k] for k in range(200))
        assert moved > 180, change


def test_corners_are_every_low_high_combination_and_capped():
    space = {n: (1.0, 2.0, 3.0) for n in "abc"}
    found = corners(space)
    assert len(found) == 8 and {tuple(c.values()) for c in found} == {
        (x, y, z) for x in (1.0, 3.0) for y in (1.0, 3.0) for z in (1.0, 3.0)
    }
    many = {f"p{k}": (0.0, 1.0) for k in range(9)}
    capped = corners(many, cap=64)
    assert len(capped) == 64 and len({tuple(c.values()) for c in capped}) == 64
    assert {0.0} == set(capped[0].values()) and {1.0} == set(capped[1].values())


# --- the exercise at a variant ----------------------------------------------------------


def test_the_exercise_of_a_variant_shows_and_expects_its_numbers(tmp_path):
    course = course_with(tmp_path, WEIGHT)
    ex = course.exercise("weight")
    assert ex.variants["m"] == (1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0)
    assert ex.defaults == {"m": 2.0, "g": 9.81}
    mine = ex.at({"m": 3.5, "g": 9.8})
    assert "m = 3.5\\,\\text{kg}" in mine.prompt and "g = 9.8" in mine.prompt
    assert "{{" not in mine.prompt and mine.rules[1].message.startswith("That is the mass (3.5 kg)")
    assert float(mine.expected) == pytest.approx(34.3) and not mine.expected.free_symbols
    assert set(mine.ranges) == set() and mine.variant == {"m": 3.5, "g": 9.8}
    from lagrangelab.exercises.grading import grade

    assert grade(mine.job("34.3"))["status"] == "correct"  # rounding rules keep working
    assert grade(mine.job("34.4"))["status"] == "incorrect"
    assert grade(mine.job("3.5"))["diagnosis"] == "rule"  # the feedback rule, at my numbers
    assert grade(mine.job("-34.3"))["diagnosis"] == "accepted"  # the accepted answer too
    # the varied names are numbers now: typed as names, the student is told theirs
    reply = grade(mine.job("m g"))
    assert reply["status"] == "invalid" and reply["error_span"] == {"start": 0, "end": 1}
    assert reply["feedback"].startswith("m is a number of your exercise, m = 3.5")


# --- the check route, the attempt, the re-seed -------------------------------------------


def make_app(tmp_path, course: Course):
    app = create_app(
        Settings(
            warm=False,
            viewer=False,
            attempts_url=f"sqlite:///{tmp_path / 'attempts.sqlite'}",
            instructor_token=TOKEN,
            check_timeout=30.0,
            check_limit=1000,
        )
    )
    app.state.course = course
    return app


def two_students(ex) -> tuple[tuple[str, dict], tuple[str, dict]]:
    """Two students whose weights differ by more than 5 %, with their variants."""
    seen: list[tuple[str, dict]] = []
    for k in range(100):
        name = f"student {k}"
        v = pick(ex.variants, course="local", student=name, exercise=ex.id)
        for other, w in seen:
            if abs(v["m"] * v["g"] - w["m"] * w["g"]) > 0.05 * v["m"] * v["g"]:
                return (other, w), (name, v)
        seen.append((name, v))
    raise AssertionError("no two students with different weights in 100")


def weight_text(v: dict) -> str:
    return f"{v['m'] * v['g']:.4g}"


def test_two_students_are_checked_against_their_own_numbers_and_the_attempt_keeps_them(
    tmp_path,
):
    course = course_with(tmp_path, WEIGHT)
    (a, va), (b, vb) = two_students(course.exercise("weight"))
    with TestClient(make_app(tmp_path, course)) as client:
        for name, v in ((a, va), (b, vb)):
            shown = client.get("/api/lessons/weights", params={"student": name}).json()
            [ex] = shown["exercises"]
            assert ex["variant"] == v
            assert f"m = {v['m']:g}" in ex["prompt"]
            assert shown["params"]["m"] == v["m"] and shown["params"]["g"] == v["g"]

        def check(name: str, answer: str) -> str:
            r = client.post("/api/exercises/weight/check", json={"answer": answer, "student": name})
            assert r.status_code == 200, r.text
            return r.json()["status"]

        assert check(a, weight_text(va)) == "correct"
        assert check(b, weight_text(vb)) == "correct"
        assert check(b, weight_text(va)) == "incorrect"  # a's right answer, b's numbers
        assert check(a, weight_text(vb)) == "incorrect"
        summary = client.get("/api/instructor/summary", headers=AUTH).json()
        rows = {(r["exercise_id"], r["student"]): r for r in summary["variants"]}
        assert rows[("weight", a)]["variant"] == va and rows[("weight", a)]["attempts"] == 2
        assert rows[("weight", b)]["variant"] == vb
        csv_text = client.get("/api/instructor/attempts.csv", headers=AUTH).text
    table = list(csv.DictReader(io.StringIO(csv_text)))
    assert [json.loads(r["variant"]) for r in table[:2]] == [va, vb]
    db = sqlite3.connect(tmp_path / "attempts.sqlite")
    stored = db.execute("SELECT student, variant FROM attempts ORDER BY id").fetchall()
    db.close()
    assert stored[0][0] == a and json.loads(stored[0][1]) == va


def test_the_instructor_re_seeds_one_student_or_the_whole_course(tmp_path):
    course = course_with(tmp_path, WEIGHT)
    with TestClient(make_app(tmp_path, course)) as client:

        def variant(name: str) -> dict:
            r = client.get("/api/lessons/weights", params={"student": name})
            return r.json()["exercises"][0]["variant"]

        r = client.post("/api/instructor/reseed", json={"student": "ada"})
        assert r.status_code == 401, r.text  # the instructor's token only
        class_before = {n: variant(n) for n in ("ada", "bob", "cy", "dee")}
        # one student: a new seed until the numbers differ (27 variants: 1 in 27 repeat)
        for _ in range(5):
            r = client.post("/api/instructor/reseed", json={"student": "ada"}, headers=AUTH)
            assert r.status_code == 200 and r.json() == {"scope": "student", "student": "ada"}
            if variant("ada") != class_before["ada"]:
                break
        else:
            raise AssertionError("five new seeds gave ada the same numbers")
        assert {n: variant(n) for n in ("bob", "cy", "dee")} == {
            n: class_before[n] for n in ("bob", "cy", "dee")
        }
        # the course: (nearly) everyone's numbers change
        r = client.post("/api/instructor/reseed", json={}, headers=AUTH)
        assert r.status_code == 200 and r.json()["scope"] == "course"
        after = {n: variant(n) for n in ("bob", "cy", "dee")}
        assert sum(after[n] != class_before[n] for n in after) >= 2


def test_an_existing_database_without_the_variant_column_still_works(tmp_path):
    path = tmp_path / "old.sqlite"
    db = sqlite3.connect(path)
    db.execute(
        "CREATE TABLE attempts (id INTEGER PRIMARY KEY AUTOINCREMENT, created_at DATETIME "
        "NOT NULL, exercise_id VARCHAR(200) NOT NULL, student VARCHAR(100) NOT NULL, answer "
        "TEXT NOT NULL, format VARCHAR(10) NOT NULL, status VARCHAR(16) NOT NULL, score FLOAT "
        "NOT NULL, diagnosis VARCHAR(40) NOT NULL, feedback TEXT NOT NULL)"
    )
    db.execute(
        "INSERT INTO attempts VALUES (1, '2026-12-01 10:00:00', 'old', 'ada', 'x', 'text', "
        "'correct', 1.0, '', 'Correct.')"
    )
    db.commit()
    db.close()
    store = AttemptStore(f"sqlite:///{path}")
    reply = {"status": "correct", "score": 1.0, "feedback": "Correct.", "diagnosis": ""}
    store.record("weight", "ada", "19.62", reply, variant={"m": 2.0, "g": 9.8})
    rows = list(csv.DictReader(io.StringIO("".join(store.csv_lines()))))
    assert [r["variant"] for r in rows] == ["", '{"g": 9.8, "m": 2.0}']
    assert store.variants()[0]["variant"] == {"g": 9.8, "m": 2.0}
    store.close()


# --- lessons check at the corners ---------------------------------------------------------


def test_lessons_check_runs_every_answer_at_the_corners_of_the_variants(tmp_path):
    course = course_with(tmp_path, WEIGHT)
    assert course.check(math=False)[1] == []
    # a test answer written for the lesson's own values (m = 2, g = 9.81) only
    only_default = WEIGHT.replace(
        '  - {answer: "{{m}}", outcome: incorrect, diagnosis: rule}',
        '  - {answer: "{{m}}", outcome: incorrect, diagnosis: rule}\n'
        '  - {answer: "19.62", outcome: correct}',
    )
    course = course_with(tmp_path, only_default)
    _, errors = course.check(math=False)
    assert len(errors) == 1, errors
    line = lesson(only_default).split("\n").index('  - {answer: "19.62", outcome: correct}') + 1
    assert errors[0].startswith(f"01-weights.md:{line}: exercise 'weight': test answer '19.62'")
    assert "gives incorrect" in errors[0] and "at the corner m = 1, g = 9.7" in errors[0]
    assert "and 3 more of the 5 checked" in errors[0]  # right at the lesson's values only


def test_lessons_check_finds_a_feedback_rule_that_equals_the_answer_at_a_corner(tmp_path):
    # the mistake "m1 for m2" is no mistake where both are equal: there it is told Correct
    course = course_with(
        tmp_path,
        """\
        id: twice
        prompt: What is $2 m g$ for $m = {{m}}$, $g = {{g}}$?
        answer: 2 m g
        symbols: [m, g]
        variants: {m: [1, 2, 3, 4], g: [4, 9.8]}
        feedback:
          - {answer: m g^2 / 2, message: Not squared.}
        tests:
          - {answer: "2 {{m}} {{g}}", outcome: correct}
        """,
    )
    _, errors = course.check(math=False)
    assert len(errors) == 1 and "the feedback rule g**2*m/2 equals the answer" in errors[0]
    assert "at the corner m = 1, g = 4 (and 1 more of the 5 checked)" in errors[0], errors


def test_lessons_check_finds_an_answer_undefined_at_a_corner(tmp_path):
    course = course_with(
        tmp_path,
        """\
        id: root
        prompt: What is $\\sqrt{m - 2}$ for $m = {{m}}$?
        answer: sqrt(m - 2)
        symbols: [m]
        variants: {m: [1, 5, 1]}
        tolerance: 0.01
        tests:
          - {answer: "sqrt({{m}} - 2)", outcome: correct}
        """,
        params="{m: 3.0}",
    )
    _, errors = course.check(math=False)
    assert any("the answer is not a real number" in e and "m = 1" in e for e in errors), errors


# --- mistakes of a declaration, at their line ---------------------------------------------

BAD = [
    ("variants: {mass: [1, 2, 0.5]}", "variants.mass: not a parameter of falling_mass", "g, m"),
    ("variants: {m: [1, 2, 0.3]}", "variants.m: the step 0.3 does not reach 2 from 1", ""),
    ("variants: {m: [10, 60, 10]}", "variants.m: 60 is outside the range of m", "[0.001, 50]"),
    ("variants: {m: [1, true]}", "variants.m: give a range [low, high, step] or a list", ""),
    ("variants: {m: [3]}", "variants.m: a list of values has two or more", ""),
    ("variants: [m, g]", "'variants' maps names to a range [low, high, step]", ""),
    ("variants: {m: [1, 2, 2, 3]}", "variants.m: a list of values names each value once", ""),
]


@pytest.mark.parametrize(("declaration", "message", "allowed"), BAD)
def test_a_bad_variants_declaration_is_an_error_at_its_line(
    tmp_path, declaration, message, allowed
):
    exercise = WEIGHT.replace("variants:\n  m: [1, 5, 0.5]\n  g: [9.7, 9.8, 9.9]", declaration)
    course = course_with(tmp_path, exercise)
    with pytest.raises(ContentError) as exc:
        course.lesson("weights")
    line = lesson(exercise).split("\n").index(declaration) + 1
    assert str(exc.value).startswith(f"01-weights.md:{line}: {message}"), str(exc.value)
    assert allowed in str(exc.value)


def test_a_placeholder_that_names_no_variant_is_an_error_at_its_line(tmp_path):
    exercise = WEIGHT.replace("and $g = {{g}}$", "and $g = {{gee}}$")
    course = course_with(tmp_path, exercise)
    with pytest.raises(ContentError) as exc:
        course.lesson("weights")
    line = next(k for k, t in enumerate(lesson(exercise).split("\n"), 1) if "{{gee}}" in t)
    assert str(exc.value).startswith(
        f"01-weights.md:{line}: {{{{gee}}}} in prompt: gee is not a variant of this exercise"
    )
    plain = (
        "id: plain\nprompt: What is {{m}}?\nanswer: m\ntests:\n  - {answer: m, outcome: correct}\n"
    )
    course = course_with(tmp_path, plain)
    with pytest.raises(ContentError, match=r"01-weights.md:14: .*variants: none: add 'variants:'"):
        course.lesson("weights")


# --- the course's own variant exercise, and the page ------------------------------------

HOOP = "moving-frames-and-dampers"


def test_the_hoop_lesson_has_a_rounded_numeric_variant_exercise():
    ex = COURSE.exercise("hoop-rest-angle")
    assert ex.variants and ex.sigfigs == 3 and ex.run_tests(COURSE.root) == []
    for values in corners(ex.variants):
        mine = ex.at(values)
        exact = math.acos(9.81 / (values["R"] * values["w"] ** 2))
        assert float(mine.expected) == pytest.approx(exact, rel=1e-12)


def _a_student_off(ex, numbers: dict) -> tuple[str, dict]:
    """A student whose every number differs from ``numbers``, and their variant."""
    for k in range(100):
        name = f"Variant {k}"
        v = pick(ex.variants, course="local", student=name, exercise=ex.id)
        if all(v[n] != numbers[n] for n in v):
            return name, v
    raise AssertionError(f"every student has one of the numbers {numbers}")


@needs_npm
@needs_browser
def test_the_page_shows_the_students_numbers_and_starts_the_sliders_there(base_url, browser):
    ex = COURSE.exercise("hoop-rest-angle")
    name, v = _a_student_off(ex, ex.defaults)
    other, v2 = _a_student_off(ex, v)
    context = browser.new_context(viewport={"width": 1300, "height": 900})
    page = context.new_page()
    page.add_init_script(NO_WEBGL)
    page.add_init_script(f"localStorage.setItem('lagrangelab.student-name', {name!r})")
    errors: list[str] = []
    sessions: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(f"{base_url}/lessons/{HOOP}", wait_until="domcontentloaded")
        page.wait_for_selector("body[data-ready]")
        box = page.locator(".exercise[data-exercise='hoop-rest-angle']")
        prompt = box.locator(".ex-prompt").inner_text()
        assert f"R={v['R']:g}" in prompt.replace(" ", "").replace("\n", ""), prompt
        assert f"ω={v['w']:g}" in prompt.replace(" ", "").replace("\n", ""), prompt
        for param in ("R", "w"):
            value = page.locator(f"#param-{param}").get_attribute("data-value")
            assert float(value) == v[param], (param, value, v)
        # the student's own rounded answer is right
        box.locator("input.ex-text").fill(f"{math.acos(9.81 / (v['R'] * v['w'] ** 2)):.3g}")
        with page.expect_response("**/check"):
            box.locator(".ex-check").click()
        page.wait_for_function(
            "() => document.querySelector(\"[data-exercise='hoop-rest-angle']\")"
            ".dataset.status === 'correct'"
        )
        # another name, another student: the exercise follows with their numbers
        page.fill("#student-name", other)
        page.locator("#student-name").dispatch_event("change")
        page.wait_for_function(
            "r => document.querySelector(\"[data-exercise='hoop-rest-angle'] .ex-prompt\")"
            ".textContent.replace(/\\s/g, '').includes(r)",
            arg=f"R={v2['R']:g}\\,",  # R = 0.45\,\text{m} in the math's source
        )
        sessions = page.evaluate(
            "[...document.querySelectorAll('[data-session]')].map(e => e.dataset.session)"
        )
        assert errors == [], errors
    finally:
        context.close()
    for session in sessions:
        httpx.delete(f"{base_url}/api/sessions/{session}", timeout=10)
