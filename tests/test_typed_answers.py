"""Every test answer of the course, typed key by key into the page, grades as the API does.

A student's first act on a lesson page is to type an answer into the exercise's answer box
as the prompt suggests (``r_dot``, ``theta_dot``, ``m2 g lc2 cos(q1 + q2)``) and press
Enter. Whatever the default input is, what they typed must be what is graded: this test
types every ``tests:`` answer of every exercise of the course (found by the app's own
lesson loader, no hand list) keystroke by keystroke into the default answer box, presses
Enter, and checks two things: the page sent exactly the typed text, as text, to
``POST /api/exercises/{id}/check``; and the verdict it renders (correct / incorrect /
invalid and the score) is the API's answer to that request. One page per lesson, reused
for all its exercises.

The other tests here: a parse error is pointed at in what the student typed (quoted, the
span selected in the field), never at a column of LaTeX they never see; the math editor is
an opt-in that the page remembers; a correct answer followed by a wrong try says both
honestly. Screenshots go to ``$LAGRANGELAB_ARTIFACTS`` (``browsing.artifact``).
"""

from __future__ import annotations

import json
import re
import time

import httpx
import pytest

from browsing import NO_WEBGL, artifact, needs_browser, needs_npm
from course import COURSE  # the app's own course, shared by the test modules


def _typed(exercise) -> tuple:
    """The test answers a student could type as they are: an exercise with variants has
    templates (``{{R}}``), filled in per variant by ``lessons check`` (test_variants.py)."""
    return () if exercise.variants else exercise.tests


LESSONS = [
    s["slug"]
    for s in COURSE.summaries()
    if s["broken"] is None and any(_typed(e) for e in COURSE.lesson(s["slug"]).exercises)
]
ANSWERS = sum(len(_typed(e)) for slug in LESSONS for e in COURSE.lesson(slug).exercises)
VERDICTS = ("correct", "incorrect", "invalid")
DONE = (*VERDICTS, "error")  # what the feedback box shows once a check is answered


def _first_test(outcome: str, pattern: str = r".") -> tuple[str, str, str]:
    """(lesson slug, exercise id, answer) of the first test answer with ``outcome``."""
    for slug in LESSONS:
        for exercise in COURSE.lesson(slug).exercises:
            for t in _typed(exercise):
                if t.outcome == outcome and re.search(pattern, t.answer):
                    return slug, exercise.id, t.answer
    pytest.skip(f"no test answer is {outcome} and matches {pattern!r}")


def _open(browser, url: str, *, viewport=None):
    """A fresh browser (its own localStorage: the page's defaults) on a lesson page.

    The live column's session is refused: these tests are about the exercises, and the
    simulation of every lesson would cost the machine's cores for nothing here.
    """
    context = browser.new_context(viewport=viewport or {"width": 1200, "height": 900})
    page = context.new_page()
    page.add_init_script(NO_WEBGL)
    page.route(
        "**/api/sessions",
        lambda route: route.fulfill(status=503, json={"detail": "no sessions in this test"}),
    )
    errors: list[str] = []
    page.on(
        "console",
        lambda m: (
            errors.append(f"{m.text} ({m.location.get('url', '')})")  # which request
            if m.type == "error" and not m.location.get("url", "").endswith("/api/sessions")
            else None
        ),
    )
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url, wait_until="domcontentloaded")
    page.wait_for_selector("body[data-equations][data-exercises]")
    return context, page, errors


def _type_into_default(page, box, text: str, *, look: bool = False) -> None:
    """Empty the exercise's answer box and type ``text`` into it one key at a time, as a
    student does: whatever element the page offers by default (input or math field).

    ``look``: pause after the click as a student reading the box would, so that whatever
    the page does on focus is done before the first key.
    """
    field = box.locator(".ex-field > :is(input, math-field)").first
    field.click()
    if look:
        page.wait_for_timeout(1500)
    page.keyboard.press("Control+A")
    page.keyboard.press("Backspace")
    # the answer box the page shows now (focusing may replace it) has the focus
    page.keyboard.type(text)


# The verdict as the page shows it, once the check is answered: status, the score in its
# text, the text (one call into the page, not one per attribute).
VERDICT = """el => {
  const status = el.dataset.status;
  if (['checking', undefined, ''].includes(status)) return false;
  const m = /Score ([0-9]+(?:\\.[0-9]+)?)/.exec(el.querySelector('.ex-score')?.innerText ?? '');
  return {status, score: m ? Number(m[1]) : null, text: el.innerText};
}"""


def _page_check(page, box, answer: str) -> tuple[dict, dict, tuple[str, float | None, str]]:
    """Type ``answer``, press Enter: what the page sent, what the API answered to that very
    request, and the verdict the page rendered from it."""
    feedback = box.locator(".ex-feedback").element_handle()
    for _ in range(30):
        _type_into_default(page, box, answer)
        with page.expect_response("**/api/exercises/*/check") as answered:
            page.keyboard.press("Enter")
        response = answered.value
        body = json.loads(response.request.post_data or "{}")
        shown = page.wait_for_function(VERDICT, arg=feedback).json_value()
        verdict = (shown["status"], shown["score"], shown["text"])
        if response.status != 429:
            assert response.status == 200, response.text()
            return body, response.json(), verdict
        time.sleep(1.0)  # the rate limit of this machine's address: wait, try again
    raise AssertionError(f"the page kept being refused (429) for {answer!r}")


@needs_npm
@needs_browser
@pytest.mark.parametrize("slug", LESSONS)
def test_every_test_answer_typed_into_the_default_input_grades_as_the_api(
    base_url: str, browser, slug: str
) -> None:
    lesson = COURSE.lesson(slug)
    context, page, errors = _open(browser, f"{base_url}/lessons/{slug}")
    rows = []
    try:
        for exercise in lesson.exercises:
            if not _typed(exercise):
                continue
            # a name per exercise, typed in the page's name field: each exercise's checks
            # are a client of their own for the rate limit (10 at once), as for a class
            name = f"typed {exercise.id}"[:100]
            page.fill("#student-name", name)
            page.locator("#student-name").dispatch_event("change")
            box = page.locator(f".exercise[data-exercise='{exercise.id}']")
            box.scroll_into_view_if_needed()
            for t in _typed(exercise):
                rows.append((exercise.id, t.answer, _page_check(page, box, t.answer)))
        mismatches: list[str] = []
        for exercise_id, answer, (body, reply, (status, score, text)) in rows:
            problems = []
            # what the API graded is the text as typed, read as text: then its reply to the
            # page's own request is the API's verdict on what the student typed
            if (body.get("answer"), body.get("format")) != (answer, "text"):
                problems.append(f"the page sent {body.get('answer')!r} ({body.get('format')})")
            if status != reply["status"]:
                problems.append(f"the page says {status} ({text!r}), the API {reply['status']}")
            elif status != "invalid" and score != round(reply["score"], 2):
                problems.append(f"the page scores {score}, the API {reply['score']}")
            if problems:
                mismatches.append(f"{exercise_id}: {answer!r}: " + "; ".join(problems))
        typed = len(rows)
        assert typed == sum(len(_typed(e)) for e in lesson.exercises)
        assert not mismatches, (
            f"{len(mismatches)} of {typed} typed answers grade otherwise than the API:\n"
            + "\n".join(mismatches)
        )
        assert errors == [], errors
    finally:
        context.close()


def test_the_course_has_test_answers_to_type() -> None:
    # the browser test above runs over these; a course without them would test nothing
    assert len(LESSONS) >= 10 and ANSWERS >= 200, (len(LESSONS), ANSWERS)


@needs_npm
@needs_browser
@pytest.mark.parametrize(
    ("viewport", "name"),
    [({"width": 1200, "height": 900}, "desktop"), ({"width": 390, "height": 844}, "phone")],
)
def test_a_typed_answer_is_previewed_as_typed_and_checked(
    base_url: str, browser, viewport, name
) -> None:
    # the first correct test answer written with the prompt's own `_dot` names
    slug, exercise_id, answer = _first_test("correct", r"\w_dot")
    context, page, errors = _open(browser, f"{base_url}/lessons/{slug}", viewport=viewport)
    try:
        box = page.locator(f".exercise[data-exercise='{exercise_id}']")
        box.scroll_into_view_if_needed()
        _type_into_default(page, box, answer, look=True)
        preview = box.locator(".ex-preview")
        page.wait_for_function(
            "el => ['ok', 'error'].includes(el.dataset.state)",
            arg=preview.element_handle(),
        )
        box.screenshot(path=str(artifact(f"exercise-typed-preview-{name}.png")))
        # read back as typed: rendered by KaTeX from the server's parse, dots as accents
        assert preview.get_attribute("data-state") == "ok", preview.inner_text()
        assert preview.locator(".katex").count() == 1
        assert "\\dot" in preview.locator("annotation").first.text_content()
        page.keyboard.press("Enter")
        feedback = box.locator(".ex-feedback")
        page.wait_for_function(
            "el => el.dataset.status === 'correct'", arg=feedback.element_handle()
        )
        box.screenshot(path=str(artifact(f"exercise-typed-answer-{name}.png")))
        assert errors == [], errors
    finally:
        context.close()


def _wait_state(page, locator, attribute: str, values: tuple[str, ...]) -> str:
    page.wait_for_function(
        f"([el, values]) => values.includes(el.dataset.{attribute})",
        arg=[locator.element_handle(), list(values)],
    )
    return locator.get_attribute(f"data-{attribute}") or ""


@needs_npm
@needs_browser
def test_a_parse_error_is_pointed_at_in_what_was_typed(base_url: str, browser) -> None:
    # a test answer the parser stops inside (not at its end): `^^`
    slug, exercise_id, answer = _first_test("invalid", r"\^\^.")
    reading = httpx.post(
        f"{base_url}/api/exercises/{exercise_id}/interpret",
        json={"answer": answer, "format": "text"},
        timeout=60,
    ).json()
    start = reading["column"] - 1
    assert 0 < start < len(answer) - 1, reading  # a place inside the answer
    context, page, errors = _open(browser, f"{base_url}/lessons/{slug}")
    try:
        box = page.locator(f".exercise[data-exercise='{exercise_id}']")
        box.scroll_into_view_if_needed()
        _type_into_default(page, box, answer)
        preview = box.locator(".ex-preview")
        assert _wait_state(page, preview, "state", ("ok", "error")) == "error"
        said = preview.locator(".ex-parse-error").inner_text()
        # the place said in the student's own text, never as a column of anything
        assert "column" not in preview.inner_text()
        quoted = re.search(r"at ‘(.*?)’", said)
        assert quoted, said
        assert quoted.group(1).strip("…") in answer
        assert answer[start] in quoted.group(1)
        # and marked: in the echo under the field and in the field itself
        mark = preview.locator(".ex-point mark").inner_text()
        assert answer[start:].startswith(mark) and mark
        underline = box.locator(".ex-field .ex-underlay mark")
        assert underline.inner_text() == mark and underline.is_visible()
        field_box = box.locator("input.ex-text").bounding_box()
        mark_box = underline.bounding_box()
        assert field_box["x"] < mark_box["x"] < field_box["x"] + field_box["width"]
        box.screenshot(path=str(artifact("exercise-parse-error.png")))

        # Check: the same place in the feedback, and selected in the field
        page.keyboard.press("Enter")
        feedback = box.locator(".ex-feedback")
        assert _wait_state(page, feedback, "status", DONE) == "invalid"
        assert "column" not in feedback.inner_text()
        assert f"at ‘{quoted.group(1)}’" in feedback.inner_text()
        selected = page.evaluate(
            "() => { const e = document.activeElement;"
            " return [e.selectionStart, e.selectionEnd, e.classList.contains('ex-text')]; }"
        )
        assert selected == [start, start + len(mark), True], selected
        # typing on replaces just the selected part
        page.keyboard.type("x")
        fixed = answer[:start] + "x" + answer[start + len(mark) :]
        assert box.locator("input.ex-text").input_value() == fixed
        assert errors == [], errors
    finally:
        context.close()


@needs_npm
@needs_browser
def test_the_math_editor_is_an_opt_in_remembered_and_never_says_a_latex_column(
    base_url: str, browser
) -> None:
    slug, exercise_id, answer = _first_test("correct", r"^[^\\]*\w_dot\^2")
    context, page, errors = _open(browser, f"{base_url}/lessons/{slug}")
    try:
        box = page.locator(f".exercise[data-exercise='{exercise_id}']")
        toggle = box.locator(".ex-math-toggle")
        assert not toggle.is_checked()
        toggle.check()
        field = box.locator("math-field")
        field.wait_for()
        page.wait_for_function("() => document.activeElement.tagName === 'MATH-FIELD'")
        # the prompt's `r_dot^2` typed into the math editor is not what the student meant
        # (MathLive puts `dot^2` in a subscript): whatever comes back names no column of
        # LaTeX the student never saw
        page.keyboard.type(answer)
        page.keyboard.press("Enter")
        feedback = box.locator(".ex-feedback")
        _wait_state(page, feedback, "status", DONE)
        assert "column" not in feedback.inner_text()
        assert "column" not in box.locator(".ex-preview").inner_text()
        # the choice is remembered: the next page opens with the math editor on
        page.reload(wait_until="domcontentloaded")
        page.wait_for_selector("body[data-equations][data-exercises]")
        assert box.locator(".ex-math-toggle").is_checked()
        # and off again: plain text, which reads the prompt's spelling as typed
        box.locator(".ex-math-toggle").uncheck()
        _type_into_default(page, box, answer)
        page.keyboard.press("Enter")
        assert _wait_state(page, feedback, "status", DONE) == "correct"
        assert errors == [], errors
    finally:
        context.close()


@needs_npm
@needs_browser
def test_a_wrong_try_after_a_solved_one_says_both_and_a_reload_keeps_them(
    base_url: str, browser
) -> None:
    slug, exercise_id, right = _first_test("correct")
    wrong = next(t.answer for t in COURSE.exercise(exercise_id).tests if t.outcome == "incorrect")
    context, page, errors = _open(browser, f"{base_url}/lessons/{slug}")
    try:
        box = page.locator(f".exercise[data-exercise='{exercise_id}']")
        badge = box.locator(".ex-status")
        feedback = box.locator(".ex-feedback")
        for answer, verdict in ((right, "correct"), (wrong, "incorrect")):
            _type_into_default(page, box, answer)
            page.keyboard.press("Enter")
            assert _wait_state(page, feedback, "status", DONE) == verdict
        # this try is wrong; the exercise stays solved, and the badge says which is which
        assert badge.get_attribute("data-status") == "solved-earlier"
        assert badge.inner_text() == "Solved earlier"
        head = feedback.locator(".ex-verdict").inner_text()
        assert head in ("Not quite.", "Partly right."), head
        page.reload(wait_until="domcontentloaded")
        page.wait_for_selector("body[data-equations][data-exercises]")
        # the last try's verdict with its own sentence, not "Correct." over a wrong answer
        assert badge.inner_text() == "Solved earlier"
        assert feedback.get_attribute("data-status") == "incorrect"
        assert feedback.locator(".ex-verdict").inner_text() == head
        assert box.locator("input.ex-text").input_value() == wrong
        assert page.locator("#lesson-progress").inner_text().startswith("1 of ")
        assert errors == [], errors
    finally:
        context.close()
