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
