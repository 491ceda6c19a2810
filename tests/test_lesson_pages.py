"""The lesson pages ``/lessons/{slug}``, the course on ``/`` and the exercise widget.

Routes without a browser: every lesson of the course has its page, an unknown slug an
HTML 404 page, MathLive is served from ``node_modules``. In headless Debian Chromium
(Playwright, the ``base_url`` and ``browser`` fixtures of ``conftest.py``): the index lists
every lesson of ``GET /api/lessons`` grouped by chapter (and a broken one greyed with its
error); each lesson page renders its math with KaTeX, mounts its exercises and the live
column, with no console errors; in the exercise widget, an answer typed in plain text is
read back ("we read your answer as …") and checked — a wrong answer gets the server's
specific feedback, the right one "correct" and the solution —, hints and the solution
open on request, and the progress survives a reload and shows on the index. Plain text is
the default input; MathLive is fetched only when a student turns the math editor on, and
only from this server.

The answers typed come from the lessons' own test answers (``tests:`` in each exercise),
so these tests follow the course as it is written. Screenshots go to
``$LAGRANGELAB_ARTIFACTS`` (default ``<tmp>/lagrangelab-artifacts``).
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator

import httpx
import pytest
from fastapi.testclient import TestClient

from browsing import NO_WEBGL, artifact, needs_browser, needs_npm
from course import COURSE  # the app's own course, shared by the test modules
from lagrangelab.app import Settings, create_app
from lagrangelab.exercises.grading import grade
from lagrangelab.systems import list_systems, load_system

LESSONS = [s for s in COURSE.summaries() if s["broken"] is None]
SLUGS = [s["slug"] for s in LESSONS]
WEBGL_LESSONS = {"planar-elbow"}


def _exercise_with_answers():
    """The first exercise with a correct and a wrong (diagnosed) test answer, its lesson."""
    for summary in LESSONS:
        lesson = COURSE.lesson(summary["slug"])
        for exercise in lesson.exercises:
            if exercise.variants:  # its test answers are templates ({{R}})
                continue
            right = [t for t in exercise.tests if t.outcome == "correct"]
            wrong = [t for t in exercise.tests if t.outcome == "incorrect"]
            if right and wrong:
                return lesson, exercise, right[0].answer, wrong[0].answer
    pytest.skip("no lesson has an exercise with both a correct and an incorrect test answer")


# --- routes, no browser -------------------------------------------------------------------


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    yield TestClient(create_app(Settings(warm=False, viewer=False)))


@pytest.mark.parametrize("slug", SLUGS)
def test_lesson_page_is_served(client: TestClient, slug: str) -> None:
    r = client.get(f"/lessons/{slug}")
    assert r.status_code == 200, r.text
    assert r.headers["content-type"].startswith("text/html")
    assert '<script type="module" src="/static/js/lesson.js">' in r.text
    # MathLive is in the import map, not preloaded: it loads when a student types
    assert '"mathlive": "/vendor/mathlive/mathlive.min.mjs"' in r.text
    assert 'modulepreload" href="/vendor/mathlive' not in r.text


def test_unknown_lesson_page_is_a_404_page(client: TestClient) -> None:
    r = client.get("/lessons/no-such-lesson")
    assert r.status_code == 404
    assert r.headers["content-type"].startswith("text/html")
    assert "no-such-lesson" in r.text
    for slug in SLUGS:
        assert f'href="/lessons/{slug}"' in r.text


def test_lesson_text_shows_no_code_names_of_systems_or_regressor_forms() -> None:
    # a student reads "the lecture's six parameters", never the engine's id `lecture6`
    # (ids are for lesson files and the API; the pages show titles)
    ids = {s.id for s in list_systems()}
    names = ids | {f.name for i in ids for f in load_system(i).regressor_forms}
    shown = [
        f"{slug}: <code>{code}</code>"
        for slug in SLUGS
        for code in re.findall(r"<code>([^<]*)</code>", COURSE.lesson(slug).body)
        if code in names
    ]
    assert not shown, shown


@needs_npm
def test_mathlive_is_served_with_its_fonts_and_sounds(client: TestClient) -> None:
    r = client.get("/vendor/mathlive/mathlive.min.mjs")
    assert r.status_code == 200, r.text
    assert "MathfieldElement" in r.text
    assert client.get("/vendor/mathlive/fonts/KaTeX_Main-Regular.woff2").status_code == 200
    assert client.get("/vendor/mathlive/sounds/plonk.wav").status_code == 200


# --- in the browser -----------------------------------------------------------------------


class _Lesson:
    """A lesson page with its console errors collected from the start; ends its session."""

    def __init__(self, browser, url: str, *, webgl: bool = False, page=None, routes=()):
        self.errors: list[str] = []
        self.requests: list[str] = []
        self.page = page or browser.new_page(viewport={"width": 1400, "height": 1000})
        if not webgl:
            self.page.add_init_script(NO_WEBGL)
        for pattern, handler in routes:
            self.page.route(pattern, handler)
        self.page.on(
            "console",
            lambda m: self.errors.append(f"console: {m.text}") if m.type == "error" else None,
        )
        self.page.on("pageerror", lambda e: self.errors.append(f"pageerror: {e}"))
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.base = url.split("/lessons/")[0]
        self.open(url)

    def open(self, url: str) -> None:
        self.page.goto(url, wait_until="domcontentloaded")
        self.page.wait_for_selector("body[data-equations][data-exercises]")

    def wait_live(self) -> None:
        # a session compiles its system's model first: seconds for a spatial arm on a
        # cold cache and a busy machine
        self.page.wait_for_selector("body[data-ready]")

    def exercise(self, exercise_id: str):
        return self.page.locator(f".exercise[data-exercise='{exercise_id}']")

    def close(self) -> None:
        sessions = self.page.evaluate(
            "[...document.querySelectorAll('[data-session]')].map(e => e.dataset.session)"
        )
        self.page.close()
        # page.close() fires no pagehide: end the session here, or it slows later pages
        for session in sessions:
            httpx.delete(f"{self.base}/api/sessions/{session}", timeout=10)


@needs_npm
@needs_browser
def test_index_lists_every_lesson_by_chapter(base_url: str, browser) -> None:
    lessons = httpx.get(f"{base_url}/api/lessons", timeout=30).json()
    systems = httpx.get(f"{base_url}/api/systems", timeout=30).json()
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    try:
        page.goto(base_url, wait_until="domcontentloaded")
        page.wait_for_selector("body[data-ready]")
        chapters = sorted({les["chapter"] for les in lessons})
        shown = page.locator("section.chapter")
        assert [int(c) for c in shown.evaluate_all("ss => ss.map(s => s.dataset.chapter)")] == (
            chapters
        )
        for chapter in chapters:
            mine = [les for les in lessons if les["chapter"] == chapter]
            section = page.locator(f"section.chapter[data-chapter='{chapter}']")
            assert mine[0]["chapter_title"] in section.locator("h3").inner_text()
            slugs = section.locator(".lesson-item").evaluate_all(
                "items => items.map(i => i.dataset.slug)"
            )
            assert slugs == [les["slug"] for les in mine]  # in the server's order
            for les in mine:
                item = section.locator(f".lesson-item[data-slug='{les['slug']}']")
                assert les["summary"] in item.inner_text()
                if les["broken"] is None:
                    href = item.locator("h4 a").get_attribute("href")
                    assert href == f"/lessons/{les['slug']}"
                    assert item.locator(".progress-mark").count() == 1
                    # a fresh browser: nothing solved of the lesson's exercises
                    n = len(les["exercises"])
                    assert f"0/{n} solved" in item.locator(".progress-mark").inner_text()
        # the system explorer is still there, below the course
        assert page.locator("#systems .card").count() == len(systems)
        assert "Coming later" not in page.locator("main").inner_text()
        page.screenshot(path=str(artifact("index.png")), full_page=True)
        assert errors == [], errors
    finally:
        page.close()


@needs_npm
@needs_browser
def test_index_shows_a_broken_lesson_greyed_with_its_error(base_url: str, browser) -> None:
    lessons = httpx.get(f"{base_url}/api/lessons", timeout=30).json()
    broken = {
        "slug": "broken-one",
        "title": "A lesson with a typo",
        "chapter": 99,
        "chapter_title": "Drafts",
        "order": 1,
        "system": "cartpole",
        "summary": "",
        "broken": "lessons/99-drafts/01-typo.md:7: unknown name 'thetaa' at column 3",
    }
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    page.route(
        "**/api/lessons",
        lambda route: route.fulfill(json=[*lessons, broken]),
    )
    try:
        page.goto(base_url, wait_until="domcontentloaded")
        page.wait_for_selector("body[data-ready]")
        item = page.locator(".lesson-item[data-slug='broken-one']")
        assert "broken" in (item.get_attribute("class") or "")
        assert item.locator("a").count() == 0  # nothing to open
        assert broken["broken"] in item.locator(".lesson-error").inner_text()
        assert "Drafts" in page.locator("section.chapter[data-chapter='99'] h3").inner_text()
    finally:
        page.close()


@needs_npm
@needs_browser
@pytest.mark.parametrize("slug", SLUGS)
def test_lesson_page_renders(base_url: str, browser, slug: str) -> None:
    data = httpx.get(f"{base_url}/api/lessons/{slug}", timeout=120).json()
    if data["system"] == "puma560":
        # the PUMA's first use builds its derivation export (~20 s here), C kernels (~10 s)
        # and abbreviated constants (~15 s); built first, so that the page is tested as a
        # student meets it after the server's warm-up, not as a cold start
        base = f"{base_url}/api/systems/puma560"
        assert httpx.get(f"{base}/derivation", timeout=300).status_code == 200
        assert httpx.get(f"{base}/puma-constants", timeout=300).status_code == 200
        warm = httpx.post(f"{base_url}/api/sessions", json={"system": "puma560"}, timeout=300)
        httpx.delete(f"{base_url}/api/sessions/{warm.json()['id']}", timeout=30)
    # software WebGL costs a core per page: the 3D view is drawn in one lesson, the
    # others take the page's no-WebGL path (the same live column, plots and sliders)
    webgl = slug in WEBGL_LESSONS
    p = _Lesson(browser, f"{base_url}/lessons/{slug}", webgl=webgl)
    try:
        page = p.page
        p.wait_live()
        page.wait_for_selector("body[data-derivation]")
        assert page.locator("#lesson-title").inner_text() == data["title"]
        # every math node of the body, objectives and prompts rendered, none failed
        n_math = page.locator(".math.inline, .math.block").count()
        assert n_math > 0
        assert page.locator(".math[data-rendered] .katex").count() == n_math
        assert page.locator(".katex-error").count() == 0
        assert page.locator("#objectives li").count() == len(data["objectives"])
        # every exercise mounted in its place, with a labelled answer box
        assert page.locator(".exercise-box").count() == len(data["exercises"])
        for exercise in data["exercises"]:
            box = p.exercise(exercise["id"])
            answer_id = box.locator(".ex-text").get_attribute("id")
            assert box.locator(f"label[for='{answer_id}']").count() == 1
            assert box.locator("[aria-live]").count() >= 1
            assert "null" not in box.inner_text() and "undefined" not in box.inner_text()
        if data["steps"]:
            assert page.locator("#derivation details.step").count() == len(data["steps"])
        # the live column: the viewer, sliders for the lesson's parameters, its values
        if webgl:
            assert page.locator("#live iframe.viewer-frame").count() == 1
        else:
            assert page.locator("#live .no-webgl").is_visible()
        # the sliders start at the lesson's values, with this browser's variants of its
        # exercises (the page asks for its anonymous student's lesson)
        student = page.evaluate("() => localStorage.getItem('lagrangelab.anonymous-id')")
        mine = httpx.get(
            f"{base_url}/api/lessons/{slug}", params={"student": student}, timeout=120
        ).json()
        for name, value in (mine["params"] or {}).items():
            assert float(page.locator(f"#param-{name}").get_attribute("data-value")) == value
        share = page.locator("#share-link").get_attribute("href")
        assert share.startswith(f"{base_url}/lessons/{slug}"), share
        # no MathLive until someone types
        assert not [u for u in p.requests if "/vendor/mathlive/" in u]
        if data["prev"]:
            assert page.locator("a[rel=prev]").get_attribute("href") == (
                f"/lessons/{data['prev']['slug']}"
            )
        if data["next"]:
            assert page.locator("a[rel=next]").get_attribute("href") == (
                f"/lessons/{data['next']['slug']}"
            )
        # the stream reaches the page (a cold PUMA page is still busy typesetting its 6×6
        # matrices on a loaded 2-core machine: give it time)
        page.wait_for_function("() => Number(document.getElementById('live').dataset.t) > 0")
        page.screenshot(path=str(artifact(f"lesson-{slug}.png")))
        page.screenshot(path=str(artifact(f"lesson-{slug}-full.png")), full_page=True)
        assert p.errors == [], p.errors
    finally:
        p.close()


@needs_npm
@needs_browser
def test_exercise_in_plain_text_feedback_hints_solution_and_progress(
    base_url: str, browser
) -> None:
    lesson, exercise, right, wrong = _exercise_with_answers()
    expected_feedback = grade(exercise.job(wrong))["feedback"]
    context = browser.new_context(viewport={"width": 1400, "height": 1000})
    p = _Lesson(browser, f"{base_url}/lessons/{lesson.slug}", page=context.new_page())
    try:
        page = p.page
        box = p.exercise(exercise.id)
        assert box.locator(".ex-status").inner_text() == "Not tried yet"
        assert not box.locator(".ex-math-toggle").is_checked()  # plain text is the default
        answer = box.locator("input.ex-text")

        # a wrong answer: read back, then the server's specific feedback
        answer.fill(wrong)
        preview = box.locator(".ex-preview")
        page.wait_for_function("el => el.dataset.state === 'ok'", arg=preview.element_handle())
        assert "We read your answer as" in preview.inner_text()
        assert preview.locator(".katex").count() == 1
        answer.press("Enter")
        feedback = box.locator(".ex-feedback")
        page.wait_for_function(
            "el => el.dataset.status === 'incorrect'",
            arg=feedback.element_handle(),
        )
        # the sentence as the page shows it: its $…$ math rendered by KaTeX, Markdown as HTML
        words = max(re.split(r"\$[^$]+\$", expected_feedback), key=len).replace("*", "")
        assert words.strip() and words.strip() in feedback.inner_text()
        if "$" in expected_feedback:
            assert feedback.locator(".katex").count() >= 1
            assert "$" not in feedback.inner_text()
        assert box.locator(".ex-status").get_attribute("data-status") == "incorrect"

        # a malformed answer: the parse error, at the place in what was typed
        answer.fill(right + " +")
        page.wait_for_function("el => el.dataset.state === 'error'", arg=preview.element_handle())
        assert "column" not in preview.inner_text()
        assert "at the end, after ‘" in preview.inner_text()

        # hints one at a time, then the solution on request
        hints = box.locator(".ex-hints li")
        for n in range(1, len(exercise.hints) + 1):
            box.locator(".ex-hint").click()
            assert hints.count() == n
        if exercise.hints:
            assert box.locator(".ex-hint").is_disabled()
        solution = box.locator(".ex-solution")
        assert solution.is_hidden()
        box.locator(".ex-show-solution").click()
        assert solution.is_visible()
        box.locator(".ex-show-solution").click()
        assert solution.is_hidden()

        # the right answer, with the Check button this time
        answer.fill(right)
        box.locator(".ex-check").click()
        page.wait_for_function(
            "el => el.dataset.status === 'correct'",
            arg=feedback.element_handle(),
        )
        assert "Correct" in feedback.inner_text()
        assert box.locator(".ex-status").inner_text() == "Solved"
        assert solution.is_visible()  # shown after a correct answer
        box.screenshot(path=str(artifact("exercise-correct.png")))

        # a reload keeps it: status, the last answer, its feedback, the hints seen
        p.open(page.url)
        box = p.exercise(exercise.id)
        assert box.locator(".ex-status").get_attribute("data-status") == "correct"
        assert box.locator("input.ex-text").input_value() == right
        assert box.locator(".ex-feedback").get_attribute("data-status") == "correct"
        assert box.locator(".ex-hints li").count() == len(exercise.hints)
        assert not box.locator(".ex-math-toggle").is_checked()  # the input mode too
        n = len(lesson.exercises)
        assert page.locator("#lesson-progress").inner_text().startswith(f"1 of {n}")

        # and the index shows it
        page.goto(base_url, wait_until="domcontentloaded")
        page.wait_for_selector("body[data-ready]")
        mark = page.locator(f".lesson-item[data-slug='{lesson.slug}'] .progress-mark")
        assert f"1/{n}" in mark.inner_text()
        assert p.errors == [], p.errors
    finally:
        p.close()
        context.close()


@needs_npm
@needs_browser
def test_student_name_is_sent_with_the_check(base_url: str, browser) -> None:
    lesson, exercise, right, _ = _exercise_with_answers()
    context = browser.new_context()
    sent: list[dict] = []

    def spy(route):
        sent.append(json.loads(route.request.post_data or "{}"))
        route.continue_()

    p = _Lesson(
        browser,
        f"{base_url}/lessons/{lesson.slug}",
        page=context.new_page(),
        routes=[("**/api/exercises/*/check", spy)],
    )
    try:
        page = p.page
        box = p.exercise(exercise.id)
        box.locator("input.ex-text").fill(right)
        with page.expect_response("**/check"):
            box.locator(".ex-check").click()
        anonymous = sent[-1]["student"]
        assert anonymous.startswith("anon-") and len(anonymous) > 10
        page.fill("#student-name", "Ada Lovelace")
        page.locator("#student-name").dispatch_event("change")
        page.wait_for_function("() => !document.querySelector('.ex-check[disabled]')")
        with page.expect_response("**/check"):
            box.locator(".ex-check").click()
        assert sent[-1]["student"] == "Ada Lovelace"
        assert sent[-1]["format"] == "text" and sent[-1]["answer"] == right
        p.open(page.url)
        assert page.locator("#student-name").input_value() == "Ada Lovelace"
        assert p.errors == [], p.errors
    finally:
        p.close()
        context.close()


@needs_npm
@needs_browser
def test_math_field_loads_on_focus_from_this_server_and_checks_latex(
    base_url: str, browser
) -> None:
    lesson, exercise, right, _ = _exercise_with_answers()
    context = browser.new_context(viewport={"width": 1400, "height": 1000})
    p = _Lesson(browser, f"{base_url}/lessons/{lesson.slug}", page=context.new_page())
    try:
        page = p.page
        box = p.exercise(exercise.id)
        assert not [u for u in p.requests if "/vendor/mathlive/" in u]
        box.locator("input.ex-text").focus()  # plain text by default: no MathLive on focus
        assert not [u for u in p.requests if "/vendor/mathlive/" in u]
        box.locator(".ex-math-toggle").check()  # the student opts in to the math editor
        field = box.locator("math-field")
        field.wait_for()
        # the focus moves on into the math field: the student just goes on typing
        page.wait_for_function("() => document.activeElement.tagName === 'MATH-FIELD'")
        assert [u for u in p.requests if u.endswith("/vendor/mathlive/mathlive.min.mjs")]
        # offline: nothing from anywhere but this server
        assert all(u.startswith((base_url, "data:", "blob:")) for u in p.requests), [
            u for u in p.requests if not u.startswith(base_url)
        ]
        # the server's own LaTeX of the right answer, typed into the math field
        latex = httpx.post(
            f"{base_url}/api/exercises/{exercise.id}/interpret",
            json={"answer": right, "format": "text"},
            timeout=20,
        ).json()["latex"]
        field.evaluate("(mf, latex) => mf.executeCommand(['insert', latex])", latex)
        preview = box.locator(".ex-preview")
        page.wait_for_function("el => el.dataset.state === 'ok'", arg=preview.element_handle())
        field.press("Enter")
        feedback = box.locator(".ex-feedback")
        page.wait_for_function(
            "el => el.dataset.status === 'correct'",
            arg=feedback.element_handle(),
        )
        box.screenshot(path=str(artifact("exercise-math-field.png")))
        # switching to plain text keeps the answer, as text the parser reads
        box.locator(".ex-math-toggle").uncheck()
        text = box.locator("input.ex-text").input_value()
        assert text
        page.wait_for_function("el => el.dataset.state === 'ok'", arg=preview.element_handle())
        assert p.errors == [], p.errors
    finally:
        p.close()
        context.close()


@needs_npm
@needs_browser
def test_a_failed_math_field_leaves_plain_text(base_url: str, browser) -> None:
    lesson, exercise, _, _ = _exercise_with_answers()
    p = _Lesson(
        browser,
        f"{base_url}/lessons/{lesson.slug}",
        routes=[("**/vendor/mathlive/**", lambda route: route.abort())],
    )
    try:
        box = p.exercise(exercise.id)
        # a click, not check(): the page unticks the box again when the editor cannot load
        box.locator(".ex-math-toggle").click()
        note = box.locator(".ex-mode-note")
        note.wait_for()
        assert "could not load" in note.inner_text()
        assert not box.locator(".ex-math-toggle").is_checked()
        assert box.locator("math-field").count() == 0
    finally:
        p.close()


@needs_npm
@needs_browser
def test_broken_lesson_and_rate_limit_are_said_in_the_page(base_url: str, browser) -> None:
    lesson, exercise, right, _ = _exercise_with_answers()
    detail = "lessons/5-manipulators/10-planar-elbow.md:12: unknown step 'kinetic'"
    page = browser.new_page()
    page.route(  # with or without the ?student= of the page's variants
        re.compile(rf"/api/lessons/{re.escape(lesson.slug)}(\?.*)?$"),
        lambda route: route.fulfill(status=422, json={"detail": detail}),
    )
    try:
        page.goto(f"{base_url}/lessons/{lesson.slug}", wait_until="domcontentloaded")
        page.wait_for_selector("body[data-failed]")
        status = page.locator("#page-status")
        assert detail in status.inner_text()
        assert status.get_attribute("role") == "alert"
        assert page.locator("#live").is_hidden()
    finally:
        page.close()

    p = _Lesson(
        browser,
        f"{base_url}/lessons/{lesson.slug}",
        routes=[
            (
                "**/api/exercises/*/check",
                lambda route: route.fulfill(
                    status=429, json={"detail": "at most 10 checks a minute"}
                ),
            )
        ],
    )
    try:
        box = p.exercise(exercise.id)
        box.locator("input.ex-text").fill(right)
        box.locator(".ex-check").click()
        feedback = box.locator(".ex-feedback[data-status=error]")
        feedback.wait_for()
        assert "Too many checks" in feedback.inner_text()
        assert "at most 10 checks a minute" in feedback.inner_text()
    finally:
        p.close()


@needs_npm
@needs_browser
def test_without_webgl_the_lesson_says_so_and_still_plots(base_url: str, browser) -> None:
    slug = SLUGS[0]
    p = _Lesson(browser, f"{base_url}/lessons/{slug}")
    try:
        p.wait_live()
        live = p.page.locator("#live")
        assert live.locator(".no-webgl").is_visible()
        assert live.locator("iframe").count() == 0
        p.page.wait_for_function("() => Number(document.getElementById('live').dataset.t) > 0.2")
        assert p.errors == [], p.errors
    finally:
        p.close()


@needs_npm
@needs_browser
def test_the_lessons_controller_runs_from_the_start_and_comes_back(base_url: str, browser):
    """The cart-pole lesson balances with LQR from its first step; a force slider takes
    over; the button gives the inputs back to the controller."""
    p = _Lesson(browser, f"{base_url}/lessons/cart-pole")
    try:
        p.wait_live()
        session = p.page.evaluate("document.getElementById('live').dataset.session")

        def state():
            return httpx.get(f"{base_url}/api/sessions/{session}", timeout=10).json()

        assert state()["input"]["type"] == "lqr"
        p.page.locator("#inputs input[type=range]").first.focus()
        p.page.keyboard.press("ArrowRight")
        p.page.wait_for_function(
            "() => document.querySelector('.controller-note').textContent.includes('off')"
        )
        p.page.wait_for_timeout(300)  # the PATCH is throttled
        assert state()["input"]["type"] == "constant"
        p.page.get_by_role("button", name="Use the lesson's controller").click()
        p.page.wait_for_timeout(300)
        assert state()["input"]["type"] == "lqr"
        assert p.errors == [], p.errors
    finally:
        p.close()


@needs_npm
@needs_browser
def test_share_link_reopens_the_lesson_view(base_url: str, browser) -> None:
    slug = SLUGS[0]
    data = httpx.get(f"{base_url}/api/lessons/{slug}", timeout=120).json()
    p = _Lesson(browser, f"{base_url}/lessons/{slug}")
    try:
        p.wait_live()
        page = p.page
        slider = page.locator("#live input[type=range]").first
        name = slider.get_attribute("id").removeprefix("param-")
        before = float(slider.get_attribute("data-value"))
        slider.focus()
        for _ in range(5):
            page.keyboard.press("ArrowRight")
        value = float(slider.get_attribute("data-value"))
        assert value != before
        link = page.locator("#share-link").get_attribute("href")
        assert f"{name}=" in link
        # the lesson's own values stay out of the link: they are the lesson's defaults
        for other in data["params"] or {}:
            if other != name:
                assert f"{other}=" not in link
    finally:
        p.close()
    q = _Lesson(browser, link)
    try:
        q.wait_live()
        assert float(q.page.locator(f"#param-{name}").get_attribute("data-value")) == value
        for other, v in (data["params"] or {}).items():
            if other != name:
                assert float(q.page.locator(f"#param-{other}").get_attribute("data-value")) == v
        assert q.page.locator("#share-link").get_attribute("href") == link
        assert q.errors == [], q.errors
    finally:
        q.close()


@needs_npm
@needs_browser
def test_lesson_page_weight_and_first_render(base_url: str, browser) -> None:
    """Bytes over the wire on a first visit (bounded) and again with the browser's cache
    warm (less: the static files come from the cache). The time until the lesson's
    equations are on screen is written down for the notes; speed is bench/'s to measure."""
    slug = SLUGS[0]
    httpx.get(f"{base_url}/api/lessons/{slug}", timeout=120)  # built and derived once
    context = browser.new_context()
    page = context.new_page()
    page.add_init_script(NO_WEBGL)  # the viewer is an iframe of its own; not the first render
    stats = {}
    try:
        for visit in ("first", "warm"):
            page.goto(f"{base_url}/lessons/{slug}", wait_until="domcontentloaded")
            page.wait_for_selector("body[data-equations][data-ready]")
            stats[visit] = page.evaluate(
                """() => {
                  const nav = performance.getEntriesByType('navigation')[0];
                  const res = performance.getEntriesByType('resource');
                  const sum = (xs, k) => xs.reduce((s, r) => s + (r[k] || 0), 0);
                  const mine = res.filter(r => !r.name.includes('/viewer/'));
                  return {
                    transferred: nav.transferSize + sum(mine, 'transferSize'),
                    decoded: nav.decodedBodySize + sum(mine, 'decodedBodySize'),
                    requests: mine.length + 1,
                    equations_ms: Number(document.body.dataset.equations),
                  };
                }"""
            )
            for session in page.evaluate(
                "[...document.querySelectorAll('[data-session]')].map(e => e.dataset.session)"
            ):
                httpx.delete(f"{base_url}/api/sessions/{session}", timeout=10)
        artifact(f"lesson-{slug}-weight.json").write_text(json.dumps(stats, indent=1))
        print(f"lesson {slug}: {stats}")
        first, warm = stats["first"], stats["warm"]
        assert first["equations_ms"] > 0 and warm["equations_ms"] > 0, stats
        assert first["decoded"] < 4_000_000 and first["requests"] < 60, stats
        assert warm["transferred"] < first["transferred"], stats
    finally:
        context.close()
