"""The "See your answer move" overlay in the lesson page (web/js/motion.js), in Chromium:
on the inverted pendulum lesson, a sign-flipped equation of motion — after its check —
opens by keyboard to q(t) and energy of both models overlaid and the "falls up" diagnosis,
on a desktop and on a phone-sized screen. Screenshots: ``docs/screenshots/``."""

from __future__ import annotations

from pathlib import Path

import pytest

from browsing import NO_WEBGL

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]

SHOTS = Path(__file__).resolve().parents[1] / "docs" / "screenshots"
FLIPPED = "m l^2 theta_ddot + m g l sin(theta) = -f l cos(theta)"


def _overlay(browser, base_url: str, viewport: dict, shot: str) -> None:
    page = browser.new_page(viewport=viewport)
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.add_init_script(NO_WEBGL)
    try:
        page.goto(f"{base_url}/lessons/inverted-pendulum", wait_until="domcontentloaded")
        page.wait_for_selector("body[data-equations][data-exercises]", timeout=30_000)
        box = page.locator(".exercise[data-exercise='pendulum-eom']")
        motion = box.locator(".ex-motion")
        assert motion.is_hidden()  # offered only after a check
        box.locator("input.ex-text").fill(FLIPPED)
        box.locator(".ex-check").click()
        page.wait_for_function(
            "el => el.dataset.status === 'incorrect'",
            arg=box.locator(".ex-feedback").element_handle(),
            timeout=30_000,
        )
        button = box.locator(".ex-motion-show")
        assert button.is_visible() and button.get_attribute("aria-expanded") == "false"
        button.focus()
        page.keyboard.press("Enter")  # a real <button>: the keyboard opens it
        page.wait_for_function(
            "el => el.dataset.state === 'shown' || el.dataset.state === 'error'",
            arg=motion.element_handle(),
            timeout=60_000,
        )
        assert motion.get_attribute("data-state") == "shown", motion.inner_text()
        assert button.get_attribute("aria-expanded") == "true"
        first = box.locator(".ex-motion-diagnoses li").first
        assert first.get_attribute("data-kind") == "restoring"
        assert "falls up" in first.inner_text()
        assert first.locator(".katex").count() >= 1 and "$" not in first.inner_text()
        # q(t) and the energy, each with the true model and the answer overlaid
        assert box.locator(".ex-motion-panel .uplot").count() == 2
        labels = box.locator(".ex-motion-q .u-legend").inner_text()
        assert "theta (true)" in labels and "theta (yours)" in labels
        # the charts fit the column (a phone's too): no wider than the panel
        panel = box.locator(".ex-motion-panel").bounding_box()
        for chart in box.locator(".ex-motion-panel .uplot").all():
            assert chart.bounding_box()["width"] <= panel["width"] + 1
        box.locator(".ex-motion").scroll_into_view_if_needed()
        SHOTS.mkdir(parents=True, exist_ok=True)
        box.screenshot(path=str(SHOTS / shot))
        assert not errors, errors
    finally:
        page.close()


def test_a_sign_flipped_pendulum_falls_up_beside_the_true_one(base_url: str, browser) -> None:
    _overlay(browser, base_url, {"width": 1400, "height": 1000}, "motion-inverted-pendulum.png")


def test_the_overlay_reads_on_a_phone(base_url: str, browser) -> None:
    _overlay(browser, base_url, {"width": 390, "height": 844}, "motion-inverted-pendulum-phone.png")
