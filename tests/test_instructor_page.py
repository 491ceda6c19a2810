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


@needs_npm
@needs_browser
def test_each_students_variant_is_listed_and_can_be_drawn_again(base_url: str, browser) -> None:
    summary = {
        **SUMMARY,
        "variants": [
            {
                "exercise_id": "hoop-rest-angle",
                "student": "ada",
                "shown": "ada (unverified)",
                "variant": {"R": 0.45, "w": 7.5},
                "attempts": 2,
            }
        ],
    }
    sent: list[tuple[dict, str]] = []

    def reseed(route):
        sent.append(
            (json.loads(route.request.post_data or "{}"), route.request.headers["authorization"])
        )
        route.fulfill(
            status=200,
            content_type="application/json",
            body='{"scope": "student", "student": "ada"}',
        )

    page = browser.new_page()
    errors = watch(page)
    page.route(
        "**/api/instructor/summary*",
        lambda route: route.fulfill(
            status=200, content_type="application/json", body=json.dumps(summary)
        ),
    )
    page.route("**/api/instructor/reseed", reseed)
    page.on("dialog", lambda dialog: dialog.accept())
    try:
        page.goto(f"{base_url}/instructor")
        page.fill("#token", "secret")
        page.click("#token-form button[type=submit]")
        row = page.locator("#variant-rows tr").first
        row.wait_for()
        assert "R = 0.45, w = 7.5" in row.inner_text() and "ada (unverified)" in row.inner_text()
        row.locator("button.reseed").click()
        page.wait_for_function(
            "() => /New variants drawn/.test(document.getElementById('status').textContent)"
        )
        page.click("#reseed-course")
        page.wait_for_function(
            "() => /whole course/.test(document.getElementById('status').textContent)"
        )
        assert sent == [({"student": "ada"}, "Bearer secret"), ({}, "Bearer secret")]
        assert not errors, errors
    finally:
        page.close()
