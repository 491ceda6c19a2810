"""Disk cache of derivations, keyed by a hash of the spec (``SystemSpec.fingerprint``).

Entries live in a per-user cache folder (``$LAGRANGELAB_CACHE`` or
``$XDG_CACHE_HOME/lagrangelab``, default ``~/.cache/lagrangelab``). An entry that does not
load, was written for another spec or version, or whose fields fail their checksums, is
rebuilt and overwritten — never trusted. Large fields load lazily (see ``LAZY_BYTES``).
The files are this user's own pickles; nothing from the
network or from a student is ever unpickled.
"""

from __future__ import annotations

import dataclasses
import hashlib
import logging
import os
import pickle
import sys
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path

from .spec import SystemSpec

log = logging.getLogger(__name__)

__all__ = ["cache_dir", "cache_path", "clear", "load_or_derive"]

# Bump when the Derivation layout changes: old entries are then ignored.
FORMAT = 4


def cache_dir() -> Path:
    root = os.environ.get("LAGRANGELAB_CACHE")
    if root:
        return Path(root)
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "lagrangelab"


def cache_path(spec: SystemSpec) -> Path:
    tag = f"py{sys.version_info[0]}{sys.version_info[1]}-f{FORMAT}"
    return cache_dir() / "derivations" / f"{spec.id}-{spec.fingerprint()}-{tag}.pickle"


# Fields larger than this are stored as separate pickles and unpickled on first use:
# rebuilding the PUMA 560's Christoffel symbols and C from a pickle takes ~0.5 s, and
# most users of a cached derivation (the API's JSON, a compiled model) need a few fields.
LAZY_BYTES = 4096


class _LazyFields:
    """Mixin: dataclass fields missing from ``__dict__`` are unpickled on first access."""

    def __getattr__(self, name: str):
        blobs = self.__dict__.get("_lazy_blobs")
        if blobs is None or name not in blobs:
            raise AttributeError(name)
        value = pickle.loads(blobs[name])
        object.__setattr__(self, name, value)
        return value

    def __reduce__(self):  # pickle as the plain class, every field materialized
        base = type(self).__mro__[2]
        values = {f.name: getattr(self, f.name) for f in dataclasses.fields(base)}
        return (_rebuild, (base, values))


def _rebuild(cls, values: dict):
    obj = object.__new__(cls)
    for k, v in values.items():
        object.__setattr__(obj, k, v)
    return obj


_LAZY_CLASSES: dict[type, type] = {}


def _lazy_class(cls: type) -> type:
    lazy = _LAZY_CLASSES.get(cls)
    if lazy is None:
        lazy = type(f"Lazy{cls.__name__}", (_LazyFields, cls), {"__module__": __name__})
        _LAZY_CLASSES[cls] = lazy
    return lazy


def _allowed_classes() -> dict[str, type]:
    from .free_body import FreeBodyDerivation
    from .lagrange import Derivation

    return {c.__qualname__: c for c in (Derivation, FreeBodyDerivation)}


def _dump(der) -> bytes:
    eager, lazy = {}, {}
    for f in dataclasses.fields(der):
        if f.name == "spec":
            continue
        blob = pickle.dumps(getattr(der, f.name), protocol=pickle.HIGHEST_PROTOCOL)
        if len(blob) > LAZY_BYTES:
            lazy[f.name] = (hashlib.sha256(blob).hexdigest(), blob)
        else:
            eager[f.name] = getattr(der, f.name)
    outer = {
        "format": FORMAT,
        "fingerprint": der.spec.fingerprint(),
        "class": type(der).__qualname__,
        "eager": eager,
        "lazy": lazy,
    }
    return pickle.dumps(outer, protocol=pickle.HIGHEST_PROTOCOL)


def _load(path: Path, spec: SystemSpec):
    """The cached derivation of ``spec`` (big fields still pickled) or None to rebuild."""
    try:
        with path.open("rb") as fh:
            outer = pickle.load(fh)
        if not isinstance(outer, dict) or outer.get("format") != FORMAT:
            raise ValueError("not a derivation cache entry of this version")
        if outer.get("fingerprint") != spec.fingerprint():
            raise ValueError("the entry belongs to another spec")
        cls = _allowed_classes()[outer["class"]]
        blobs = {}
        for name, (digest, blob) in outer["lazy"].items():
            if hashlib.sha256(blob).hexdigest() != digest:
                raise ValueError(f"field {name} is corrupt")
            blobs[name] = blob
        names = {f.name for f in dataclasses.fields(cls)}
        if set(outer["eager"]) | set(blobs) | {"spec"} != names:
            raise ValueError("the entry's fields do not match this version")
    except FileNotFoundError:
        return None
    except Exception as exc:  # truncated, foreign, stale or corrupt: rebuild
        log.warning("derivation cache %s not used (%s); rebuilding", path, exc)
        return None
    der = object.__new__(_lazy_class(cls))
    object.__setattr__(der, "spec", spec)
    for k, v in outer["eager"].items():
        object.__setattr__(der, k, v)
    object.__setattr__(der, "_lazy_blobs", blobs)
    return der


# One lock per cache entry: the page of a system asks for its derivation, its session's
# compiled model and its substituted equations at once; the first request derives, the
# others wait and load the entry it wrote instead of deriving the same system again.
_BUILDING: dict[Path, threading.Lock] = {}
_BUILDING_GUARD = threading.Lock()


def load_or_derive(spec: SystemSpec, build: Callable[[], object]):
    """Return the cached derivation of ``spec`` or build it and store it atomically.

    Concurrent calls for the same spec in one process build it once.
    """
    path = cache_path(spec)
    der = _load(path, spec)
    if der is not None:
        return der
    with _BUILDING_GUARD:
        lock = _BUILDING.setdefault(path, threading.Lock())
    with lock:
        der = _load(path, spec)  # built by the thread we waited for
        if der is not None:
            return der
        return _build_and_store(path, build)


def _build_and_store(path: Path, build: Callable[[], object]):
    der = build()
    try:
        data = _dump(der)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except (OSError, pickle.PicklingError, TypeError) as exc:  # never stops a derivation
        log.warning("cannot write derivation cache %s: %s", path, exc)
    return der


def clear() -> int:
    """Delete every cached derivation; returns how many files were removed."""
    folder = cache_dir() / "derivations"
    count = 0
    for f in folder.glob("*.pickle"):
        f.unlink(missing_ok=True)
        count += 1
    return count
