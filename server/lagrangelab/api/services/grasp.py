"""One compiled grasp per system (:mod:`lagrangelab.numeric.grasp`), for the grasp
widget: compiled on first use; a system without fingertips is a 404."""

from __future__ import annotations

import threading

from ...mechanics.grasp import GraspError, grasp_model
from ...mechanics.spec import SystemSpec
from ...numeric.grasp import CompiledGrasp, compile_grasp
from ..errors import NotFound

__all__ = ["compiled_grasp"]


class _Store:
    """One compiled grasp per system (the spec object is the key: a changed YAML file
    gives a new spec and a new entry)."""

    def __init__(self):
        self._lock = threading.Lock()
        self._done: dict[str, tuple[SystemSpec, CompiledGrasp]] = {}

    def get(self, spec: SystemSpec) -> CompiledGrasp:
        hit = self._done.get(spec.id)
        if hit is not None and hit[0] is spec:
            return hit[1]
        with self._lock:
            try:
                compiled = compile_grasp(grasp_model(spec))
            except GraspError as exc:
                raise NotFound(str(exc)) from exc
            self._done[spec.id] = (spec, compiled)
            return compiled


_STORE = _Store()


def compiled_grasp(spec: SystemSpec) -> CompiledGrasp:
    """The system's compiled grasp model; 404 for a system without fingertips."""
    return _STORE.get(spec)
