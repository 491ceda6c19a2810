"""Disk cache of derivations, keyed by a hash of the spec (``SystemSpec.fingerprint``).

Entries live in a per-user cache folder (``$LAGRANGELAB_CACHE`` or
``$XDG_CACHE_HOME/lagrangelab``, default ``~/.cache/lagrangelab``). An entry that does not
load, or loads as something else than the derivation of the same spec, is rebuilt and
overwritten — never trusted. The files are this user's own pickles; nothing from the
network or from a student is ever unpickled.
"""

from __future__ import annotations

import logging
import os
import pickle
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

from .spec import SystemSpec

log = logging.getLogger(__name__)

__all__ = ["cache_dir", "cache_path", "clear", "load_or_derive"]

# Bump when the Derivation layout changes: old entries are then ignored.
FORMAT = 3


def cache_dir() -> Path:
    root = os.environ.get("LAGRANGELAB_CACHE")
    if root:
        return Path(root)
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "lagrangelab"


def cache_path(spec: SystemSpec) -> Path:
    tag = f"py{sys.version_info[0]}{sys.version_info[1]}-f{FORMAT}"
    return cache_dir() / "derivations" / f"{spec.id}-{spec.fingerprint()}-{tag}.pickle"


def _load(path: Path, spec: SystemSpec):
    try:
        with path.open("rb") as fh:
            der = pickle.load(fh)
    except FileNotFoundError:
        return None
    except Exception as exc:  # a truncated or foreign file: rebuild
        log.warning("derivation cache %s does not load (%s); rebuilding", path, exc)
        return None
    if getattr(der, "spec", None) is None or der.spec.fingerprint() != spec.fingerprint():
        log.warning("derivation cache %s holds something else; rebuilding", path)
        return None
    return der


def load_or_derive(spec: SystemSpec, build: Callable[[], object]):
    """Return the cached derivation of ``spec`` or build it and store it atomically."""
    path = cache_path(spec)
    der = _load(path, spec)
    if der is not None:
        return der
    der = build()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            pickle.dump(der, fh, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
    except OSError as exc:  # a read-only home must not stop a derivation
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
