"""The derivation is the page's primary content: it never waits for the 3D view.

The live column starts its session and the 3D view's iframe first (they take longest),
but the steps are typeset as soon as the derivation arrives, beside the view's start-up.
Here the viewer's page is held back for good (a routed request never answered), so the
view never reports its scene: the steps must be typeset all the same, before the live
column gives up waiting for the view (``#live[data-started]``, after live.js's
``STARTUP_MS``) — a page that deferred the derivation to the first 3D frame typesets
only after that.
"""

from __future__ import annotations

import httpx

from browsing import HANG_MS, needs_browser, needs_npm, watch

READY_MS = HANG_MS

# every step of the lesson that opens at once has its math typeset
TYPESET = """() => {
  const steps = [...document.querySelectorAll('#derivation details.step[open] .step-math')];
  return steps.length > 0 && steps.every((m) => m.querySelector('.katex'));
}"""


@needs_npm
@needs_browser
def test_the_derivation_is_typeset_while_the_3d_view_is_still_starting(base_url, browser) -> None:
    page = browser.new_page(viewport={"width": 1440, "height": 900})
    errors = watch(page)
    held = []
    # the iframe's page is never answered: the view cannot start (a request left pending)
    page.route("**/viewer/*/", lambda route: held.append(route))
    session = None
    try:
        page.goto(f"{base_url}/lessons/planar-elbow", wait_until="domcontentloaded")
        page.wait_for_selector("#viewer iframe", state="attached", timeout=READY_MS)
        page.wait_for_function(TYPESET, timeout=READY_MS)
        session = page.locator("#live").get_attribute("data-session")
        assert held, "the viewer's page was never requested"
        started = page.locator("#live").get_attribute("data-started")
        assert started is None, f"the steps waited for the view to give up ({started} ms)"
        shown = page.locator("body").get_attribute("data-derivation")
        assert shown is not None and page.locator("#derivation .katex").count() > 5
        unexpected = [e for e in errors if "viewer" not in e]
        assert unexpected == [], unexpected
    finally:
        page.close()
        if session:
            httpx.delete(f"{base_url}/api/sessions/{session}", timeout=10)
