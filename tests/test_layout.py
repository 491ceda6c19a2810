"""The folders are the pipeline: imports only point forward (DESIGN.md)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "server" / "lagrangelab"

FORBIDDEN = {
    "mechanics": {
        "fastapi",
        "viser",
        "uvicorn",
        "starlette",
        "lagrangelab.numeric",
        "lagrangelab.api",
        "lagrangelab.simulation",
        "lagrangelab.scenes",
    },
    "systems": {"fastapi", "viser", "uvicorn", "starlette", "lagrangelab.api"},
    "numeric": {"fastapi", "viser", "uvicorn", "starlette", "lagrangelab.api"},
    "exercises": {"fastapi", "viser", "uvicorn", "starlette", "lagrangelab.api"},
    "content": {"fastapi", "viser", "uvicorn", "starlette", "lagrangelab.api"},
}


def imported_modules(path: Path, package: str) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against the file's package
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts)
                out.add(f"{base}.{node.module}" if node.module else base)
            elif node.module:
                out.add(node.module)
    return out


def test_stages_import_only_forward():
    for stage, banned in FORBIDDEN.items():
        folder = PKG / stage
        if not folder.exists():
            continue
        for f in folder.rglob("*.py"):
            mods = imported_modules(f, f"lagrangelab.{stage}")
            bad = {m for m in mods for b in banned if m == b or m.startswith(b + ".")}
            assert not bad, f"{f.relative_to(PKG)} imports {sorted(bad)}"


def test_mechanics_at_runtime_loads_neither_fastapi_nor_viser():
    code = (
        "import sys, lagrangelab.mechanics, lagrangelab.systems as s\n"
        "[s.load_system(i) for i in s.module_ids()]\n"
        "bad = [m for m in ('fastapi', 'viser', 'uvicorn') if m in sys.modules]\n"
        "print(bad); raise SystemExit(1 if bad else 0)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
