"""The built-in textbook systems (DESIGN.md, "The built-in systems"), one module each.

Every module defines ``spec() -> SystemSpec``. ``load_system(id)`` builds one (cached in
memory: specs are immutable).

>>> [s.id for s in list_systems()][:3]
['falling_mass', 'inverted_pendulum', 'cartpole']
"""

from __future__ import annotations

import importlib
from functools import cache

from ..mechanics.spec import SystemSpec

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


@cache
def content_systems() -> dict[str, str]:
    """Systems defined in YAML anywhere under the lessons folder: ``{id: path}``.

    A file whose id cannot be read is skipped here (``lagrangelab lessons check`` reports
    it); the built-in ids always win.
    """
    from ..content.lessons import _yaml_id, yaml_systems
    from ..content.system_yaml import lessons_root

    root = lessons_root()
    out: dict[str, str] = {}
    for f in yaml_systems(root) if root.is_dir() else ():
        sid = _yaml_id(f)
        if sid and sid not in SYSTEM_IDS:
            out.setdefault(sid, str(f))
    return out


@cache
def load_system(system_id: str) -> SystemSpec:
    """The spec of a built-in or YAML-defined system by its id (``UnknownSystem`` if none).

    A YAML system with a mistake raises :class:`~lagrangelab.content.system_yaml.
    ContentError` naming its file and line.
    """
    if system_id in SYSTEM_IDS:
        module = importlib.import_module(f"{__name__}.{system_id}")
        return module.spec()
    path = content_systems().get(system_id)
    if path is None:
        raise UnknownSystem(system_id)
    from ..content.system_yaml import load_system_yaml

    return load_system_yaml(path)


def list_systems() -> list[SystemSpec]:
    """All built-in systems, in the order of the course."""
    return [load_system(s) for s in SYSTEM_IDS]
