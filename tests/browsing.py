"""What the browser tests share: the skip marks, the no-WebGL script, the artifacts folder.

(The live server and Chromium themselves are the ``base_url`` and ``browser`` fixtures of
``conftest.py``.)
"""

from __future__ import annotations

import importlib.util
import os
import tempfile
from pathlib import Path

import pytest

from lagrangelab.app import DEFAULT_NODE_MODULES

# Debian's Chromium (LAGRANGELAB_CHROMIUM names another binary, or a missing one to see
# the suite without a browser).
CHROMIUM = Path(os.environ.get("LAGRANGELAB_CHROMIUM", "/usr/bin/chromium"))
HAVE_NPM = all(
    (DEFAULT_NODE_MODULES / f).is_file()
    for f in ("katex/dist/katex.mjs", "uplot/dist/uPlot.esm.js", "mathlive/mathlive.min.mjs")
)
needs_npm = pytest.mark.skipif(not HAVE_NPM, reason="node_modules is missing: run `npm ci`")
needs_browser = pytest.mark.skipif(
    not CHROMIUM.exists(), reason=f"Debian's Chromium is not installed at {CHROMIUM}"
)


# How long any one wait of a browser test (a selector, a response, a function, a click)
# may take before it fails: a hang guard, not a speed limit. The pages' software WebGL and
# typesetting beside another worker's browser have taken 10-100x their quiet time in CI,
# so a test never bounds a wait by how fast it ought to be; it waits for the condition.
HANG_MS = 180_000


def browser_missing() -> str | None:
    """Why the browser tests cannot run here, or None when they can."""
    if not CHROMIUM.exists():
        return f"Debian's Chromium is not installed at {CHROMIUM}"
    if importlib.util.find_spec("playwright") is None:
        return "the playwright package is not installed"
    if not HAVE_NPM:
        return "node_modules is missing: run `npm ci`"
    return None


# As a browser without WebGL: the viewer's software rendering costs seconds of CPU per page,
# and most page tests do not need it (the fallback itself is tested on its own).
NO_WEBGL = """(() => {
  const getContext = HTMLCanvasElement.prototype.getContext;
  HTMLCanvasElement.prototype.getContext = function (kind, ...rest) {
    return /webgl/.test(kind) ? null : getContext.call(this, kind, ...rest);
  };
})()"""


def artifact(name: str) -> Path:
    """Where a screenshot goes: ``$LAGRANGELAB_ARTIFACTS`` or a folder in the temp dir."""
    folder = Path(
        os.environ.get("LAGRANGELAB_ARTIFACTS")
        or Path(tempfile.gettempdir()) / "lagrangelab-artifacts"
    )
    folder.mkdir(parents=True, exist_ok=True)
    return folder / name


def watch(page) -> list[str]:
    """The console errors and uncaught exceptions of ``page``, as they come."""
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    return errors
