"""The pages' API types (``web/js/api-types.d.ts``) are the app's OpenAPI schema of today.

``make api-types`` writes them: ``lagrangelab openapi`` gives the schema, openapi-typescript
turns it into TypeScript, and ``make jscheck`` (tsc) checks web/js against them. Here the
same recipe runs into a temporary folder and its output must equal the committed file, so
a change of a pydantic model that is not carried to the pages fails the suite.
"""

from __future__ import annotations

import difflib
import json
import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from lagrangelab.app import Settings, create_app
from lagrangelab.cli import main

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "web" / "js" / "api-types.d.ts"
OPENAPI_TS = ROOT / "tools" / "api-types" / "node_modules" / ".bin" / "openapi-typescript"


def test_the_openapi_command_writes_the_served_schema(capsys):
    assert main(["openapi"]) == 0
    written = json.loads(capsys.readouterr().out)
    with TestClient(create_app(Settings(attempts_url="sqlite://"))) as client:
        served = client.get("/openapi.json").json()
    assert written == served
    assert "SystemOut" in written["components"]["schemas"]


def test_the_committed_api_types_are_current(tmp_path):
    missing = [
        what
        for what, ok in (("make", shutil.which("make")), ("node", shutil.which("node")))
        if not ok
    ]
    if not OPENAPI_TS.exists():
        missing.append(f"{OPENAPI_TS.relative_to(ROOT)} (run `npm ci`)")
    if missing:
        why = "web/js/api-types.d.ts was NOT compared with the schema: no " + ", ".join(missing)
        warnings.warn(why, stacklevel=1)
        pytest.skip(why)
    out = tmp_path / "api-types.d.ts"
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT / "server"), os.environ.get("PYTHONPATH", "")]),
    }
    run = subprocess.run(
        [
            "make",
            "-s",
            "api-types",
            "STAMP=",  # the recipe alone: no venv or npm install from here
            "NPM_STAMP=",
            f"BIN={Path(sys.executable).parent}",
            f"API_TYPES={out}",
            f"OPENAPI_JSON={tmp_path / 'openapi.json'}",
        ],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    fresh, committed = out.read_text(), COMMITTED.read_text()
    if fresh != committed:
        diff = "".join(
            difflib.unified_diff(
                committed.splitlines(True), fresh.splitlines(True), "committed", "schema", n=1
            )
        )
        pytest.fail(
            "web/js/api-types.d.ts is stale: run `make api-types` and commit it.\n" + diff[:4000]
        )
