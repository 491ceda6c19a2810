"""The systems: the built-in textbook systems (DESIGN.md, "The built-in systems"), one
module each, extra modules of ``$LAGRANGELAB_SYSTEMS``, and the YAML systems of the lessons.

A Python system is one module that defines ``spec() -> SystemSpec`` and, if it has a
drawing of its own, ``look(der)`` (:mod:`.look`); :mod:`.registry` finds the modules, so
adding a system is adding its file. ``load_system(id)`` builds one (cached in memory:
specs are immutable). A YAML system of the lessons folder, or an extra module, is read
again when its file changes (its modification time or size), and a new file is found on
the next call: an instructor edits a system while the server runs, and the derivation,
whose disk cache keys on the spec's fingerprint, follows.

>>> [s.id for s in list_systems()][:3]
['falling_mass', 'inverted_pendulum', 'cartpole']
>>> system_ids()[-1] in content_systems()   # the YAML systems come last
True
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..mechanics.spec import SpecError, SystemSpec
from .registry import look_function, module_ids, system_module
from .yaml_loader import find_system_files, lessons_root, load_system_yaml, yaml_id

__all__ = [
    "UnknownSystem",
    "content_systems",
    "list_systems",
    "load_system",
    "look_of",
    "module_ids",
    "system_ids",
]


class UnknownSystem(KeyError):
    """No system has this id; the message lists the known ids."""

    def __init__(self, system_id: str):
        super().__init__(system_id)
        self.system_id = system_id

    def __str__(self) -> str:
        known = ", ".join(system_ids())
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
    skipped here (``lagrangelab lessons check`` reports it); the Python systems' ids
    always win.
    """
    global _listing
    root = lessons_root()
    files = sorted(root.rglob("*.yaml")) if root.is_dir() else []
    modules = module_ids()  # a module named like a YAML system shadows it
    key = (str(root), modules, *((str(f), *_stamp(f)) for f in files))
    with _lock:
        if _listing is not None and _listing[0] == key:
            return dict(_listing[1])
    out: dict[str, str] = {}
    for f in find_system_files(root) if root.is_dir() else ():
        sid = yaml_id(f)
        if sid and sid not in modules:
            out.setdefault(sid, str(f))
    with _lock:
        _listing = (key, out)
    return dict(out)


def system_ids() -> tuple[str, ...]:
    """Every system's id: the Python systems in the order of the course, then the YAML
    systems of the lessons folder by id."""
    return (*module_ids(), *sorted(content_systems()))


def look_of(system_id: str) -> Callable[..., Any] | None:
    """The ``look(der)`` the module of ``system_id`` declares, or None (a YAML system, a
    module without one, an id no module has): the view then draws it the generic way."""
    return look_function(system_id)


# module → its spec: a module object is new when its file changed, so is its entry
_specs: dict[int, tuple[Any, SystemSpec]] = {}


def _module_spec(module: Any, system_id: str) -> SystemSpec:
    with _lock:
        hit = _specs.get(id(module))
    if hit is not None and hit[0] is module:
        return hit[1]
    spec = module.spec()
    if spec.id != system_id:
        raise SpecError(f"the module {system_id}.py makes a system with id {spec.id!r}")
    with _lock:
        _specs[id(module)] = (module, spec)
    return spec


def load_system(system_id: str) -> SystemSpec:
    """The spec of a Python or YAML-defined system by its id (``UnknownSystem`` if none).

    The same object is returned while the file is unchanged (routes compare specs by
    identity). A YAML system with a mistake — including one the engine cannot derive,
    such as a kinetic energy that is not a quadratic form in the rates — raises
    :class:`~lagrangelab.systems.yaml_loader.ContentError` naming its file and line.
    """
    module = system_module(system_id)
    if module is not None:
        return _module_spec(module, system_id)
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
    """All Python systems (built-in, then extra), in the order of the course."""
    return [load_system(s) for s in module_ids()]
