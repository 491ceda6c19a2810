"""The pages as a student meets them: equations that fit, a phone, a keyboard, axe-core.

In headless Debian Chromium through Playwright (the ``base_url`` and ``browser`` fixtures of
``conftest.py``), one browser context for the whole module:

* **Equations fit.** At 1440 and 390 px wide, on the pages with the big matrices (the
  planar elbow, the PUMA 560), every ``.katex-display`` fits its box — or scrolls inside
  it, marked (``.scrolls``: a scrollbar and an edge shadow) and focusable. On the planar
  elbow's system page nothing needs to scroll at all: long sums are broken into lines and
  a matrix too wide for a phone is shown entry by entry.
* **A phone** (390 × 844): no page scrolls sideways; the "Simulation" button takes one tap
  to the live column and one back to the reading position; slider labels and values are
  never clipped.
* **The keyboard**: a skip link first, the first slider a few Tabs after it, never a stop
  inside the 3D view's iframe, a visible focus ring on every stop.
* **axe-core** (``node_modules/axe-core``) on the course index, every lesson and every
  system page: no serious or critical violation; every equation keeps its MathML.

Skipped when ``/usr/bin/chromium`` or ``node_modules`` (``npm ci``) is missing.
"""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest

from browsing import NO_WEBGL, artifact, needs_browser, needs_npm
from course import COURSE
from lagrangelab.app import DEFAULT_NODE_MODULES
from lagrangelab.systems import module_ids

pytestmark = [needs_npm, needs_browser]

AXE = DEFAULT_NODE_MODULES / "axe-core" / "axe.min.js"
# a cold cache derives the PUMA 560 on first visit (minutes on a busy machine)
READY_MS = 300_000
DESKTOP = {"width": 1440, "height": 900}
LESSONS = [s for s in COURSE.summaries() if s["broken"] is None]
PHONE = {"width": 390, "height": 844}

# Every display of math that is wider than its box, and whether it shows that it scrolls:
# marked by fit.js, scrolling itself (overflow-x auto) with the edge shadows, focusable.
OVERFLOWING = """() => [...document.querySelectorAll('.katex-display')]
  .filter((d) => d.clientWidth > 0 && d.scrollWidth > d.clientWidth + 1)
  .map((d) => {
    const style = getComputedStyle(d);
    return {
      where: d.closest('[id]')?.id ?? '?',
      scroll: d.scrollWidth, box: d.clientWidth,
      marked: d.classList.contains('scrolls')
        && ['auto', 'scroll'].includes(style.overflowX)
        && style.backgroundImage.includes('gradient')
        && d.tabIndex === 0,
    };
  })"""


@pytest.fixture(scope="module")
def context(browser) -> Iterator:
    ctx = browser.new_context(viewport=DESKTOP)
    yield ctx
    ctx.close()


def _open(context, url: str, *, viewport: dict, ready: str, webgl: bool = False):
    page = context.new_page()
    page.set_viewport_size(viewport)
    if not webgl:
        page.add_init_script(NO_WEBGL)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url, wait_until="domcontentloaded")
    page.wait_for_selector(ready, timeout=READY_MS)
    page.errors = errors  # type: ignore[attr-defined]
    return page


def _close(page, base_url: str) -> None:
    session = page.locator("body").get_attribute("data-session")
    page.close()
    if session:  # page.close() fires no pagehide: end the session here
        httpx.delete(f"{base_url}/api/sessions/{session}", timeout=10)


def _open_every_step(page) -> None:
    """Open the collapsed (long) steps and give their math and the column time to settle."""
    page.evaluate("() => document.querySelectorAll('details.step').forEach(d => d.open = true)")
    page.wait_for_function(
        "() => [...document.querySelectorAll('details.step')].every("
        "d => d.querySelector('.step-math .katex'))",
        timeout=120_000,
    )
    page.wait_for_timeout(300)  # ResizeObserver callbacks: the layouts chosen, marks set


PAGES_WITH_BIG_MATRICES = [
    ("/systems/planar_elbow", "body[data-equations]"),
    ("/lessons/planar-elbow", "body[data-derivation]"),
    ("/systems/puma560", "body[data-equations]"),
]


@pytest.mark.parametrize("viewport", [DESKTOP, PHONE], ids=["1440", "390"])
@pytest.mark.parametrize(("path", "ready"), PAGES_WITH_BIG_MATRICES)
def test_no_equation_is_clipped(base_url, context, path, ready, viewport) -> None:
    page = _open(context, base_url + path, viewport=viewport, ready=ready)
    try:
        _open_every_step(page)
        overflowing = page.evaluate(OVERFLOWING)
        clipped = [o for o in overflowing if not o["marked"]]
        assert not clipped, f"{path} at {viewport['width']} px: clipped math {clipped}"
        assert page.locator(".katex-display").count() > 5
        assert not page.errors, page.errors
    finally:
        _close(page, base_url)


@pytest.mark.parametrize("viewport", [DESKTOP, PHONE], ids=["1440", "390"])
def test_planar_elbow_derivation_fits_without_scrolling(base_url, context, viewport) -> None:
    """Spong's planar elbow, T, D(q) and C in full: every line fits, none has to scroll."""
    page = _open(
        context, f"{base_url}/systems/planar_elbow", viewport=viewport, ready="body[data-equations]"
    )
    try:
        _open_every_step(page)
        steps = page.evaluate(
            """() => [...document.querySelectorAll('.step-math .katex-display')]
              .filter((d) => d.scrollWidth > d.clientWidth + 1)
              .map((d) => d.closest('details').id)"""
        )
        assert not steps, f"at {viewport['width']} px these steps scroll: {steps}"
        layout = page.locator("#step-matrix_form .step-math").get_attribute("data-layout")
        # a phone gets D(q) entry by entry (d₁₁ = …), a desktop the whole matrix
        assert layout == ("narrow" if viewport is PHONE else "wide")
        if viewport is PHONE:
            tex = page.locator("#step-matrix_form annotation").first.text_content() or ""
            assert "d_{11} &=" in tex and "d_{12} = d_{21} &=" in tex, tex
        page.locator("#step-coriolis").scroll_into_view_if_needed()
        page.screenshot(path=str(artifact(f"layout-planar-elbow-{viewport['width']}.png")))
    finally:
        _close(page, base_url)


# A box whose width follows the layout shown in it (as when a taller layout brings the
# page's scrollbar): 15 px narrower than the wide layout needs while the wide one is
# shown, wide enough while the narrow one is. Swapping undoes its own reason each time;
# fit.js must settle instead of swapping on every frame. Then, the feedback off, a real
# widening of the box brings the wide layout back.
SELF_UNDOING_BOX = r"""async () => {
  const { fitTex } = await import('/static/js/fit.js');
  const frames = async (n) => {
    for (let i = 0; i < n; i++) await new Promise((r) => requestAnimationFrame(r));
  };
  const wide = String.raw`a_{1} + a_{2} + a_{3} + a_{4} + a_{5} + a_{6} + a_{7} + a_{8}`;
  const narrow = String.raw`\begin{aligned}&a_{1} + a_{2} + a_{3} + a_{4}\\&\quad {}+ a_{5}
    + a_{6} + a_{7} + a_{8}\end{aligned}`;
  const box = document.createElement('div');
  box.style.cssText = 'width: 2000px; padding: 0';
  const node = document.createElement('div');
  box.append(node);
  document.body.prepend(box);
  fitTex(node, wide, narrow);
  await frames(3);
  const display = node.querySelector('.katex-display');
  display.style.width = 'max-content';
  const need = display.getBoundingClientRect().width;
  display.style.width = '';
  let feedback = true;
  const follow = () => {
    if (feedback) box.style.width = (node.dataset.layout === 'wide' ? need - 15 : need + 5) + 'px';
  };
  let swaps = 0;
  new MutationObserver(() => { swaps += 1; follow(); })
    .observe(node, { attributes: true, attributeFilter: ['data-layout'] });
  follow();
  await frames(60);
  const settled = { swaps, layout: node.dataset.layout };
  feedback = false;
  box.style.width = (need + 200) + 'px';
  await frames(5);
  box.remove();
  return { ...settled, widened: node.dataset.layout, need };
}"""


def test_a_box_that_follows_its_layout_settles(base_url, context) -> None:
    """Measuring cannot re-trigger itself for ever: one swap to narrow, then it stays."""
    # a page with KaTeX in its import map (the index has none)
    page = _open(
        context, base_url + "/systems/falling_mass", viewport=DESKTOP, ready="body[data-ready]"
    )
    try:
        result = page.evaluate(SELF_UNDOING_BOX)
        assert result["need"] > 100, result  # the wide layout was measured
        assert result["layout"] == "narrow", result
        assert result["swaps"] <= 2, f"the layout swapped {result['swaps']} times in 60 frames"
        assert result["widened"] == "wide", result  # a real widening still brings it back
        assert not page.errors, page.errors
    finally:
        _close(page, base_url)


PHONE_PAGES = [
    ("/", "#chapters a"),
    ("/lessons/lagranges-equations", "body[data-ready]"),
    ("/lessons/planar-elbow", "body[data-ready]"),
    ("/systems/planar_elbow", "body[data-ready]"),
]


@pytest.mark.parametrize(("path", "ready"), PHONE_PAGES)
def test_phone_layout(base_url, context, path, ready) -> None:
    page = _open(context, base_url + path, viewport=PHONE, ready=ready)
    try:
        page.wait_for_timeout(300)
        sideways = page.evaluate("() => document.scrollingElement.scrollWidth - innerWidth")
        assert sideways <= 0, f"{path} scrolls sideways by {sideways} px at 390 px"
        if path == "/":
            return
        # labels and values of the sliders: never cut off
        clipped = page.evaluate(
            """() => [...document.querySelectorAll('#live .slider')].flatMap((row) => {
              const box = row.getBoundingClientRect();
              return [...row.querySelectorAll('.slider-name, .slider-value')].filter((e) => {
                const r = e.getBoundingClientRect();
                return e.scrollWidth > e.clientWidth + 1 || r.right > box.right + 1
                  || r.left < box.left - 1;
              }).map((e) => e.textContent);
            })"""
        )
        assert page.locator("#live .slider").count() > 0
        assert not clipped, f"clipped slider texts: {clipped}"
        # one tap from the middle of the text to the live column, one tap back
        page.evaluate("() => scrollTo(0, document.getElementById('live').offsetTop / 2)")
        page.wait_for_timeout(200)
        reading = page.evaluate("() => scrollY")
        jump = page.locator("#sim-jump")
        assert jump.is_visible()
        box = jump.bounding_box()
        assert box is not None and box["y"] + box["height"] <= PHONE["height"]
        jump.click()
        page.wait_for_function(
            "() => Math.abs(document.getElementById('live').getBoundingClientRect().top) < 40"
        )
        assert page.evaluate("() => document.activeElement.id") == "live"
        back = "() => document.getElementById('sim-jump').dataset.direction === 'back'"
        page.wait_for_function(back)
        jump.click()
        page.wait_for_function(f"() => Math.abs(scrollY - {reading}) < 2")
        assert not page.errors, page.errors
    finally:
        _close(page, base_url)


def _focus_ring(page) -> dict:
    return page.evaluate(
        """() => {
          const e = document.activeElement;
          const s = getComputedStyle(e);
          return {tag: e.tagName, id: e.id, type: e.getAttribute('type'),
                  text: (e.textContent || '').trim().slice(0, 40),
                  ring: e.matches(':focus-visible') && s.outlineStyle !== 'none'
                        && parseFloat(s.outlineWidth) >= 2};
        }"""
    )


def test_keyboard_reaches_the_first_slider(base_url, context) -> None:
    """Skip link → live column → play, reset, speed → the first slider; rings all the way."""
    page = _open(
        context,
        f"{base_url}/lessons/planar-elbow",
        viewport=DESKTOP,
        ready="body[data-ready]",
        webgl=True,  # the real 3D view, iframe and all
    )
    try:
        # the 3D view is out of the Tab order as a whole (not its 5 controls one by one)
        page.wait_for_selector("#viewer iframe[tabindex='-1']")
        page.keyboard.press("Tab")
        first = _focus_ring(page)
        assert first["text"] == "Skip to the simulation" and first["ring"], first
        page.keyboard.press("Enter")
        assert page.evaluate("() => document.activeElement.id") == "live"
        stops = []
        for _ in range(12):
            page.keyboard.press("Tab")
            stop = _focus_ring(page)
            stops.append(stop)
            assert stop["tag"] != "IFRAME" and stop["tag"] != "BODY", stops
            assert stop["ring"], f"no visible focus ring on {stop}"
            if stop["type"] == "range":
                break
        assert stops[-1]["type"] == "range", stops
        assert len(stops) <= 6, f"{len(stops)} Tabs to the first slider: {stops}"
        # the second skip link, one Tab after the first: to the lesson's first exercise
        page.evaluate("() => document.querySelector('.skip-links a').focus()")
        page.keyboard.press("Tab")
        second = _focus_ring(page)
        assert second["text"] == "Skip to the exercises" and second["ring"], second
        page.keyboard.press("Enter")
        assert page.evaluate("() => document.activeElement.classList.contains('exercise')")
    finally:
        _close(page, base_url)


# every page a student meets: the course index, every lesson, every system
AXE_PAGES = (
    [("/", "#chapters a")]
    + [(f"/lessons/{lesson['slug']}", "body[data-ready]") for lesson in LESSONS]
    + [(f"/systems/{sid}", "body[data-ready]") for sid in module_ids()]
)


@pytest.fixture(scope="module")
def axe_context(browser) -> Iterator:
    """axe is injected as an inline <script>, which the pages' Content-Security-Policy
    refuses (script-src 'self'): this context alone bypasses it, for the auditor only."""
    ctx = browser.new_context(viewport=DESKTOP, bypass_csp=True)
    yield ctx
    ctx.close()


@pytest.mark.skipif(not AXE.is_file(), reason="axe-core is missing from node_modules: `npm ci`")
@pytest.mark.parametrize(("path", "ready"), AXE_PAGES, ids=[p for p, _ in AXE_PAGES])
def test_axe_finds_no_serious_violation(base_url, axe_context, path, ready) -> None:
    """axe-core on the page: nothing serious or critical; every equation has its MathML."""
    page = _open(axe_context, base_url + path, viewport=DESKTOP, ready=ready)
    try:
        page.wait_for_timeout(300)
        page.add_script_tag(path=str(AXE))
        found = page.evaluate(
            """async () => {
              const r = await axe.run(document, {resultTypes: ['violations']});
              return r.violations
                .filter((v) => v.impact === 'serious' || v.impact === 'critical')
                .map((v) => ({id: v.id, impact: v.impact, help: v.help,
                              nodes: v.nodes.slice(0, 3).map((n) => n.target.join(' '))}));
            }"""
        )
        # KaTeX's MathML is what a screen reader reads: it must be there for every one
        speechless = page.evaluate(
            "() => [...document.querySelectorAll('.katex')]"
            ".filter((k) => !k.querySelector('.katex-mathml math')).length"
        )
        if speechless:
            found.append({"id": "katex-without-mathml", "count": speechless})
        assert not found, f"{path}: {found}"
    finally:
        _close(page, base_url)
