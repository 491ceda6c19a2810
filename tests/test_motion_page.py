"""The "See your answer move" overlay in the lesson page (web/js/motion.js), in Chromium:
on the inverted pendulum lesson, a sign-flipped equation of motion — checked by Enter in
the answer box — opens by itself (the focus stays in the box) to q(t) and energy of both
models overlaid and the "falls up" diagnosis, on a desktop and on a phone-sized screen,
and closes and opens again by keyboard; two more lessons' overlays open by keyboard (a D
that is not positive definite, a T missing its ½: not equations of motion). The ghost in
the 3D view is ``test_motion_ghost.py``'s. Screenshots go to ``$LAGRANGELAB_ARTIFACTS``
(``browsing.artifact``); the ones in ``docs/screenshots/`` were copied from there by hand."""

from __future__ import annotations

import pytest

from browsing import NO_WEBGL, artifact

pytestmark = pytest.mark.browser

FLIPPED = "m l^2 theta_ddot + m g l sin(theta) = -f l cos(theta)"


def _overlay(
    browser,
    base_url: str,
    viewport: dict,
    shot: str,
    *,
    slug: str = "inverted-pendulum",
    exercise_id: str = "pendulum-eom",
    answer: str = FLIPPED,
    kind: str = "restoring",
    words: str = "falls up",
    opens: bool = True,
) -> None:
    page = browser.new_page(viewport=viewport)
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.add_init_script(NO_WEBGL)
    try:
        page.goto(f"{base_url}/lessons/{slug}", wait_until="domcontentloaded")
        page.wait_for_selector("body[data-equations][data-exercises]")
        box = page.locator(f".exercise[data-exercise='{exercise_id}']")
        motion = box.locator(".ex-motion")
        assert motion.is_hidden()  # offered only after a check
        field = box.locator("input.ex-text")
        field.fill(answer)
        field.press("Enter")  # checks the answer
        page.wait_for_function(
            "el => el.dataset.status === 'incorrect'",
            arg=box.locator(".ex-feedback").element_handle(),
        )
        button = box.locator(".ex-motion-show")
        button.wait_for(state="visible")
        if opens:  # a wrong equation of motion: the overlay opened by itself
            page.wait_for_function("el => el.dataset.state", arg=motion.element_handle())
            assert button.get_attribute("aria-expanded") == "true"
            assert field.evaluate("el => el === document.activeElement")  # focus kept
            button.focus()
            page.keyboard.press("Enter")  # a real <button>: the keyboard closes it …
            assert button.get_attribute("aria-expanded") == "false"
        else:
            assert button.get_attribute("aria-expanded") == "false"
            button.focus()
        page.keyboard.press("Enter")  # … and opens it
        page.wait_for_function(
            "el => el.dataset.state === 'shown' || el.dataset.state === 'error'",
            arg=motion.element_handle(),
        )
        assert motion.get_attribute("data-state") == "shown", motion.inner_text()
        # no WebGL here: no 3D view, so no ghost is asked for (test_motion_ghost.py's)
        assert motion.get_attribute("data-ghost") == "off"
        assert box.locator(".ex-motion-ghost").is_hidden()
        assert button.get_attribute("aria-expanded") == "true"
        said = box.locator(f".ex-motion-diagnoses li[data-kind='{kind}']")
        assert said.count() == 1 and words in said.inner_text()
        assert "$" not in box.locator(".ex-motion-diagnoses").inner_text()  # math typeset
        # q(t) and the energy, each with the true model and the answer overlaid
        assert box.locator(".ex-motion-panel .uplot").count() == 2
        labels = box.locator(".ex-motion-q .u-legend").inner_text()
        assert "(true)" in labels and "(yours)" in labels
        # the charts fit the column (a phone's too): no wider than the panel
        panel = box.locator(".ex-motion-panel").bounding_box()
        for chart in box.locator(".ex-motion-panel .uplot").all():
            assert chart.bounding_box()["width"] <= panel["width"] + 1
        box.locator(".ex-motion").scroll_into_view_if_needed()
        box.screenshot(path=str(artifact(shot)))
        assert not errors, errors
    finally:
        page.close()


def test_a_sign_flipped_pendulum_falls_up_beside_the_true_one(base_url: str, browser) -> None:
    _overlay(browser, base_url, {"width": 1400, "height": 1000}, "motion-inverted-pendulum.png")


def test_a_wrong_entry_of_D_is_not_positive_definite(base_url: str, browser) -> None:
    # the elbow arm's d12 written with d11's 2 l1 lc2 cos q2: D(q) is indefinite
    _overlay(
        browser,
        base_url,
        {"width": 1400, "height": 1000},
        "motion-general-form-d12.png",
        slug="general-form",
        exercise_id="arm-d12",
        answer="m2 (lc2^2 + 2 l1 lc2 cos(q2)) + I2",
        kind="mass-matrix",
        words="not positive definite",
        opens=False,
    )


def test_a_kinetic_energy_missing_its_half_does_not_conserve_energy(base_url: str, browser):
    _overlay(
        browser,
        base_url,
        {"width": 1400, "height": 1000},
        "motion-spring-pendulum-T.png",
        slug="lagranges-equations",
        exercise_id="lagrange-spring-t",
        answer="m (r_dot^2 + r^2 theta_dot^2)",
        kind="energy",
        words="does not conserve energy",
        opens=False,
    )


def test_the_overlay_reads_on_a_phone(base_url: str, browser) -> None:
    _overlay(browser, base_url, {"width": 390, "height": 844}, "motion-inverted-pendulum-phone.png")


def test_an_answer_that_makes_no_model_says_why_in_the_page(base_url: str, browser) -> None:
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    page.add_init_script(NO_WEBGL)
    try:
        page.goto(f"{base_url}/lessons/inverted-pendulum", wait_until="domcontentloaded")
        page.wait_for_selector("body[data-equations][data-exercises]")
        box = page.locator(".exercise[data-exercise='pendulum-eom']")
        box.locator("input.ex-text").fill("m g l sin(theta) = -f l cos(theta)")
        box.locator(".ex-check").click()
        motion = box.locator(".ex-motion")
        motion.wait_for(state="visible")  # a wrong equation of motion: it opens by itself
        page.wait_for_function("el => el.dataset.state === 'error'", arg=motion.element_handle())
        status = box.locator(".ex-motion-status").inner_text()
        assert status.startswith("No motion to show: your equation has no acceleration"), status
        assert box.locator(".ex-motion-panel .uplot").count() == 0
    finally:
        page.close()
