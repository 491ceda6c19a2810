"""Pages of an instructor's course: the plots of a system without inputs, and the
development-mode reload (``lagrangelab serve --reload-content``)."""

from __future__ import annotations

import pytest
from browsing import NO_WEBGL, needs_browser, needs_npm


@needs_npm
@needs_browser
def test_plots_of_a_system_without_inputs_show_no_null(base_url: str, browser) -> None:
    context = browser.new_context()
    context.add_init_script(NO_WEBGL)
    page = context.new_page()
    try:
        page.goto(f"{base_url}/systems/falling_mass")
        text = page.evaluate(
            """async () => {
                const { createPlots } = await import("/static/js/plots.js");
                const box = document.createElement("div");
                document.body.append(box);
                createPlots(box, [{ name: "x", latex: "x", unit: "m" }], { inputs: false });
                return box.textContent;
            }"""
        )
        assert "T + V" in text  # the drift row is there
        assert "null" not in text
    finally:
        context.close()


pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")
