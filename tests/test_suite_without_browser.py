"""On a machine without Chromium the browser tests skip, cleanly and loudly: ``make test``
must pass on a fresh clone before ``apt-get install chromium`` (CI installs it)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_browser_tests_skip_with_one_loud_line_without_chromium(tmp_path) -> None:
    # A real browser test of the suite, run as if Chromium were not installed.
    env = {**os.environ, "LAGRANGELAB_CHROMIUM": str(tmp_path / "no-chromium")}
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-p",
            "no:cacheprovider",
            "-q",
            "tests/test_system_yaml.py::test_a_yaml_system_has_its_page_with_a_live_view",
        ],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    out = run.stdout + run.stderr
    assert run.returncode == 0, out
    assert "1 skipped" in out and "error" not in out.lower(), out
    loud = [line for line in out.splitlines() if line.startswith("SKIPPED 1 BROWSER TESTS")]
    assert len(loud) == 1, out
    assert "apt-get install chromium" in loud[0] and "no-chromium" in loud[0]
