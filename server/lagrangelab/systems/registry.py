"""Where the Python systems are: every module of this package, and of the folders named
by ``$LAGRANGELAB_SYSTEMS``, that defines ``spec()``.

A system is one module ``<id>.py`` with

* ``spec() -> SystemSpec`` — its coordinates, parameters, inputs, bodies (required; the
  spec's id is the module's name);
* ``look(der) -> Look | ChainLook`` — its 3D look (:mod:`.look`; optional: without one
  it is drawn the generic way);
* ``ORDER`` — its place in the list of systems (optional: the course's built-in systems
  are numbered 10, 20, …; a module without one comes after them, by id).

Modules whose name starts with ``_`` and modules without ``spec`` (``look``,
``yaml_loader``, this one) are helpers, not systems. A module of a folder of
``$LAGRANGELAB_SYSTEMS`` (folders separated by ``os.pathsep``, as in ``PATH``) imports
what it needs by absolute name (``from lagrangelab.systems.look import Look``); it is
read again when its file changes (its modification time or size), and a new file is
found on the next call. A built-in id always wins over an extra module of the same name.

>>> module_ids()[:3]
('falling_mass', 'inverted_pendulum', 'cartpole')
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import pkgutil
import sys
import threading
from collections.abc import Callable
from functools import cache
from pathlib import Path
from types import ModuleType
from typing import Any

__all__ = ["SYSTEMS_ENV", "extra_folders", "look_function", "module_ids", "system_module"]

SYSTEMS_ENV = "LAGRANGELAB_SYSTEMS"
"""The variable naming extra folders of system modules (``os.pathsep``-separated)."""

_PACKAGE = __name__.rpartition(".")[0]
_LAST = 10**9  # the ORDER of a module that declares none

_lock = threading.Lock()
# path → ((mtime, size), module) of the modules of the extra folders
_extra: dict[str, tuple[tuple[int, int], ModuleType]] = {}


def _is_system(module: ModuleType) -> bool:
    return callable(getattr(module, "spec", None))


def _order(item: tuple[str, ModuleType]) -> tuple[Any, str]:
    return getattr(item[1], "ORDER", _LAST), item[0]


@cache
def _builtin() -> dict[str, ModuleType]:
    """The system modules of this package (they do not change while the process runs)."""
    here = [str(Path(__file__).parent)]
    found = {}
    for info in pkgutil.iter_modules(here):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{_PACKAGE}.{info.name}")
        if _is_system(module):
            found[info.name] = module
    return dict(sorted(found.items(), key=_order))


def extra_folders() -> list[Path]:
    """The folders named by ``$LAGRANGELAB_SYSTEMS``, in order (missing ones skipped)."""
    text = os.environ.get(SYSTEMS_ENV, "")
    return [Path(p) for p in text.split(os.pathsep) if p and Path(p).is_dir()]


def _load_file(path: Path) -> ModuleType:
    """Import one extra module from its file (again when the file changed)."""
    st = path.stat()
    stamp = (st.st_mtime_ns, st.st_size)
    key = str(path.resolve())
    with _lock:
        hit = _extra.get(key)
    if hit is not None and hit[0] == stamp:
        return hit[1]
    # a top-level name of its own (no parent package to import), one per file
    name = f"_lagrangelab_system_{path.stem}_{hashlib.sha1(key.encode()).hexdigest()[:10]}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot import the system module {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses and pickling look a class's module up here
    try:
        spec.loader.exec_module(module)
    except BaseException:
        sys.modules.pop(name, None)
        raise
    with _lock:
        _extra[key] = (stamp, module)
    return module


def _extra_modules() -> dict[str, ModuleType]:
    """The system modules of the extra folders; the first folder wins on a clash."""
    found: dict[str, ModuleType] = {}
    builtin = _builtin()
    for folder in extra_folders():
        for path in sorted(folder.glob("*.py")):
            sid = path.stem
            if sid.startswith("_") or sid in builtin or sid in found:
                continue
            module = _load_file(path)
            if _is_system(module):
                found[sid] = module
    return found


def _modules() -> dict[str, ModuleType]:
    extra = _extra_modules()
    if not extra:
        return _builtin()
    return dict(sorted({**_builtin(), **extra}.items(), key=_order))


def module_ids() -> tuple[str, ...]:
    """The ids of the Python systems: built-in, then extra, by ``ORDER`` then id."""
    return tuple(_modules())


def system_module(system_id: str) -> ModuleType | None:
    """The module of the Python system ``system_id`` (None if no module has that id)."""
    builtin = _builtin().get(system_id)
    return builtin if builtin is not None else _extra_modules().get(system_id)


def look_function(system_id: str) -> Callable[..., Any] | None:
    """The ``look`` its module declares (None: no module, or a module without one)."""
    module = system_module(system_id)
    return getattr(module, "look", None) if module is not None else None
