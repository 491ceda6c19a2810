"""The instructor's page shows the most common feedback as the students saw it: the
checker's ``$q_{1}$``-style math typeset by KaTeX, never as LaTeX source."""

from __future__ import annotations

import json

from browsing import needs_browser, needs_npm, watch

SUMMARY = {
    "exercises": [
        {
            "exercise_id": "elbow-d11",
            "attempts": 3,
            "students": 2,
            "correct": 1,
            "success_rate": 1 / 3,
            "mean_score": 0.5,
            "solved_by": 1,
            "last_attempt": None,
            "common_feedback": [
                {"feedback": "You wrote $q_{1}$ where $q_{2}$ belongs.", "count": 2},
            ],
        }
    ],
    "total_attempts": 3,
}


@needs_npm
@needs_browser
def test_common_feedback_renders_its_math(base_url: str, browser) -> None:
    page = browser.new_page()
    errors = watch(page)
    page.route(
        "**/api/instructor/summary*",
        lambda route: route.fulfill(
            status=200, content_type="application/json", body=json.dumps(SUMMARY)
        ),
    )
    try:
        page.goto(f"{base_url}/instructor")
        page.fill("#token", "secret")
        page.click("#token-form button[type=submit]")
        item = page.locator("#rows li").first
        item.wait_for()
        assert item.locator(".katex").count() == 2  # both names typeset
        text = item.inner_text()
        assert "$" not in text and "q_{1}" not in text, text
        assert "where" in text and "(2×)" in text, text
        assert not errors, errors
    finally:
        page.close()


@needs_npm
@needs_browser
def test_a_refused_token_is_said_and_forgotten(base_url: str, browser) -> None:
    page = browser.new_page()
    page.route(
        "**/api/instructor/summary*",
        lambda route: route.fulfill(
            status=401,
            content_type="application/json",
            body=json.dumps({"detail": "wrong instructor token"}),
        ),
    )
    try:
        page.goto(f"{base_url}/instructor")
        page.fill("#token", "not-the-token")
        page.click("#token-form button[type=submit]")
        status = page.locator("#status.error")
        status.wait_for(timeout=30_000)
        assert status.inner_text() == "Not accepted: wrong instructor token"
        assert page.evaluate("sessionStorage.getItem('lagrangelab.instructor-token')") is None
        assert page.locator("#results").is_hidden()
    finally:
        page.close()
