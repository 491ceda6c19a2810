"""One compiled model per system, shared by the routes that evaluate or simulate it.

Derivations come from the disk cache; compiling one takes a while, so concurrent requests
for the same system wait for one compilation (a lock per system). A changed YAML file gives
a new spec object, and the next request compiles it again.
"""

from __future__ import annotations

import threading

from ...mechanics import SystemSpec, derive
from ...numeric.model import CompiledModel, compile_model

__all__ = ["MODELS", "ModelStore"]


class ModelStore:
    """One compiled model per system (derivations come from the disk cache)."""

    def __init__(self):
        self._lock = threading.Lock()
        self._locks: dict[str, threading.Lock] = {}
        self._models: dict[str, CompiledModel] = {}

    def get(self, spec: SystemSpec) -> CompiledModel:
        model = self._models.get(spec.id)
        if model is not None and model.der.spec is spec:
            return model
        with self._lock:
            lock = self._locks.setdefault(spec.id, threading.Lock())
        with lock:
            model = self._models.get(spec.id)
            if model is None or model.der.spec is not spec:
                model = compile_model(derive(spec))
                self._models[spec.id] = model
            return model


MODELS = ModelStore()
