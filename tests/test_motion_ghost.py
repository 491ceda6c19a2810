"""The answer's ghost in the lesson page's live 3D view (web/js/motion.js → the session's
playback → the viewer hub), in Chromium with its software WebGL: on the inverted pendulum
lesson a sign-flipped equation — checked by Enter — opens the overlay by itself, the
session's view shows the ghost (the hub counts it), the "falls up" diagnosis is there, and
the overlay's pause and scrubber move the view's time; closing the overlay removes the
ghost and the live motion runs again. Two more lessons' overlays (an entry of D, a T) show
their ghosts too. Screenshots of the three go to ``$LAGRANGELAB_ARTIFACTS``
(``docs/screenshots/motion-ghost-*.png`` were copied from there)."""

from __future__ import annotations

import httpx
import pytest

from browsing import HANG_MS, artifact

pytestmark = pytest.mark.browser

FLIPPED = "m l^2 theta_ddot + m g l sin(theta) = -f l cos(theta)"

CASES = [
    # lesson, exercise, wrong answer, diagnosis kind and words, opens by itself, shown at t
    ("inverted-pendulum", "pendulum-eom", FLIPPED, "restoring", "falls up", True, 1.0),
    # the elbow arm's Christoffel symbol Γ_122 with its sign flipped
    ("general-form", "arm-gamma122", "m2 l1 lc2 sin(q2)", "energy", "conserve energy", False, 1.5),
    (
        "lagranges-equations",
        "lagrange-spring-t",
        "m (r_dot^2 + r^2 theta_dot^2)",
        "energy",
        "does not conserve energy",
        False,
        1.5,
    ),
]


def _until(fn, what: str, tries: int = 600):
    """Poll the server (every 0.2 s, a hang guard of 2 min) until ``fn()`` is truthy."""
    import time

    for _ in range(tries):
        out = fn()
        if out:
            return out
        time.sleep(0.2)
    raise AssertionError(f"never: {what}")


@pytest.mark.parametrize(("slug", "exercise_id", "answer", "kind", "words", "opens", "at"), CASES)
def test_a_wrong_answer_moves_as_a_ghost_beside_the_true_system(
    base_url: str, browser, slug, exercise_id, answer, kind, words, opens, at
) -> None:
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    page.set_default_timeout(HANG_MS)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(f"{base_url}/lessons/{slug}", wait_until="domcontentloaded")
        page.wait_for_selector("body[data-equations][data-exercises]")
        sid = page.wait_for_selector("#live[data-session]").get_attribute("data-session")
        api = f"{base_url}/api/sessions/{sid}"
        _until(lambda: httpx.get(api).json()["viewers"] >= 1, "the 3D view attached")

        was_running = httpx.get(api).json()["running"]
        box = page.locator(f".exercise[data-exercise='{exercise_id}']")
        motion = box.locator(".ex-motion")
        field = box.locator("input.ex-text")
        field.fill(answer)
        field.press("Enter")
        page.wait_for_function(
            "el => el.dataset.status === 'incorrect'",
            arg=box.locator(".ex-feedback").element_handle(),
        )
        if not opens:
            box.locator(".ex-motion-show").click()
        page.wait_for_function("el => el.dataset.ghost === 'on'", arg=motion.element_handle())
        if opens:
            assert field.evaluate("el => el === document.activeElement")  # focus kept
        said = box.locator(f".ex-motion-diagnoses li[data-kind='{kind}']")
        assert said.count() == 1 and words in said.inner_text()

        # the session's own view draws the ghost, and follows the overlay's controls
        state = _until(lambda: httpx.get(f"{api}/playback").json(), "a playback")
        _until(lambda: httpx.get(f"{api}/playback").json()["ghosts"] == 1, "the ghost drawn")
        assert httpx.get(api).json()["running"] is False  # the live motion waits
        box.locator(".ex-motion-play").click()  # pause
        _until(lambda: not httpx.get(f"{api}/playback").json()["playing"], "paused")
        scrub = box.locator(".ex-motion-time")
        scrub.focus()
        page.keyboard.press("End")  # the scrubber by keyboard: to the end
        end = state["duration"]
        _until(lambda: abs(httpx.get(f"{api}/playback").json()["time"] - end) < 1e-6, "at the end")
        # the picture: at a time where the two have parted
        scrub.evaluate(
            "(el, t) => { el.value = String(t); el.dispatchEvent(new Event('input'));"
            " el.dispatchEvent(new Event('change')); }",
            at,
        )
        _until(lambda: abs(httpx.get(f"{api}/playback").json()["time"] - at) < 0.011, "at t")
        page.wait_for_timeout(1500)  # the software renderer draws the new poses
        box.locator(".ex-motion-controls").scroll_into_view_if_needed()
        page.screenshot(path=str(artifact(f"motion-ghost-{slug}.png")))

        box.locator(".ex-motion-show").click()  # close: the ghost goes, the motion resumes
        _until(lambda: httpx.get(f"{api}/playback").status_code == 404, "the playback ended")
        assert httpx.get(api).json()["running"] is was_running  # as it was before
        assert not errors, errors
    finally:
        page.close()
