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
        return f"unknown system {self.system_id!r}; known systems: {', '.join(SYSTEM_IDS)}"


@cache
def load_system(system_id: str) -> SystemSpec:
    """The spec of a built-in system by its id (``UnknownSystem`` if there is none)."""
    if system_id not in SYSTEM_IDS:
        raise UnknownSystem(system_id)
    module = importlib.import_module(f"{__name__}.{system_id}")
    return module.spec()


def list_systems() -> list[SystemSpec]:
    """All built-in systems, in the order of the course."""
    return [load_system(s) for s in SYSTEM_IDS]
