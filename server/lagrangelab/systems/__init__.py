"""The built-in textbook systems (DESIGN.md, "The built-in systems"), one module each.

Every module defines ``spec() -> SystemSpec``. ``load_system(id)`` builds one (cached in
memory: specs are immutable). A YAML system of the lessons folder is read again when its
file changes (its modification time or size), and a new file is found on the next call:
an instructor edits a system while the server runs, and the derivation, whose disk cache
keys on the spec's fingerprint, follows.

>>> [s.id for s in list_systems()][:3]
['falling_mass', 'inverted_pendulum', 'cartpole']
"""

from __future__ import annotations

import importlib
import os
import threading
from functools import cache
from pathlib import Path

from ..mechanics.spec import SystemSpec
from .yaml_loader import find_system_files, lessons_root, load_system_yaml, yaml_id

__all__ = ["SYSTEM_IDS", "UnknownSystem", "list_systems", "load_system"]

SYSTEM_IDS: tuple[str, ...] = (
    "falling_mass",
    "inverted_pendulum",
    "cartpole",
    "cartesian2",
    "planar_elbow",
    "planar_elbow_remote",
    "mls_3link",
    "puma560",
    "free_body",
)


class UnknownSystem(KeyError):
    """No built-in system has this id; the message lists the known ids."""

    def __init__(self, system_id: str):
        super().__init__(system_id)
        self.system_id = system_id

    def __str__(self) -> str:
        known = ", ".join([*SYSTEM_IDS, *sorted(content_systems())])
        return f"unknown system {self.system_id!r}; known systems: {known}"


_lock = threading.Lock()
# the folder's YAML files with (mtime, size) → {id: path}, and path → (stamp, spec)
_listing: tuple[tuple, dict[str, str]] | None = None
_loaded: dict[str, tuple[tuple[int, int], SystemSpec]] = {}


def _stamp(path: Path | str) -> tuple[int, int]:
    """What says a file changed: its modification time (ns) and size."""
    st = os.stat(path)
    return st.st_mtime_ns, st.st_size


def content_systems() -> dict[str, str]:
    """Systems defined in YAML anywhere under the lessons folder: ``{id: path}``.

    Found again when a YAML file appears, disappears or changes (the listing is kept only
    while every file's mtime and size are the same). A file whose id cannot be read is
    skipped here (``lagrangelab lessons check`` reports it); the built-in ids always win.
    """
    global _listing
    root = lessons_root()
    files = sorted(root.rglob("*.yaml")) if root.is_dir() else []
    key = (str(root), *((str(f), *_stamp(f)) for f in files))
    with _lock:
        if _listing is not None and _listing[0] == key:
            return dict(_listing[1])
    out: dict[str, str] = {}
    for f in find_system_files(root) if root.is_dir() else ():
        sid = yaml_id(f)
        if sid and sid not in SYSTEM_IDS:
            out.setdefault(sid, str(f))
    with _lock:
        _listing = (key, out)
    return dict(out)


@cache
def _builtin(system_id: str) -> SystemSpec:
    module = importlib.import_module(f"{__name__}.{system_id}")
    return module.spec()


def load_system(system_id: str) -> SystemSpec:
    """The spec of a built-in or YAML-defined system by its id (``UnknownSystem`` if none).

    The same object is returned while the file is unchanged (routes compare specs by
    identity). A YAML system with a mistake — including one the engine cannot derive,
    such as a kinetic energy that is not a quadratic form in the rates — raises
    :class:`~lagrangelab.systems.yaml_loader.ContentError` naming its file and line.
    """
    if system_id in SYSTEM_IDS:
        return _builtin(system_id)
    path = content_systems().get(system_id)
    if path is None:
        raise UnknownSystem(system_id)
    stamp = _stamp(path)
    with _lock:
        hit = _loaded.get(path)
    if hit is not None and hit[0] == stamp:
        return hit[1]
    spec = load_system_yaml(path, derivable=True)
    with _lock:
        _loaded[path] = (stamp, spec)
    return spec


def list_systems() -> list[SystemSpec]:
    """All built-in systems, in the order of the course."""
    return [load_system(s) for s in SYSTEM_IDS]
