"""The one disk cache of everything the engine builds: derivations, generated kernel
source, compiled C, the PUMA 560's constants and exported derivations.

Entries live in a per-user folder (``$LAGRANGELAB_CACHE`` or ``$XDG_CACHE_HOME/lagrangelab``,
default ``~/.cache/lagrangelab``), one sub-folder per :class:`Kind`. Every producer goes
through :func:`get_or_build`::

    value = get_or_build(KERNELS, (spec.id, spec.fingerprint(), name), build,
                         serialize=to_bytes, deserialize=from_bytes, label=spec.id)

**The key is the engine, not a version number.** An entry's key hashes the caller's key
parts (the spec's fingerprint, …) *and* the source code that produces the kind
(:func:`code_hash`: every ``.py`` of the packages named in ``Kind.code``), the Python,
sympy and numpy versions — so after an edit of ``mechanics/`` or an upgrade of sympy the
old entry is simply never looked up again; nobody has to remember to bump a format.

**A writable cache folder must not be code execution.** Entries are pickles, Python source
that is ``exec``'d and shared libraries loaded with ctypes. So

* the folder and its sub-folders are created ``0700``; a folder owned by another user or
  writable by group or others is refused (logged once; everything then works uncached);
* each entry is ``MAGIC | tag | payload`` with ``tag = HMAC-SHA256(key, kind, file name,
  payload)`` (the file name holds the entry key) under a random key kept in ``hmac.key``
  (``0600``) beside the entries. The
  whole file is read into memory and authenticated *before* a byte of it is unpickled,
  compiled or loaded; a tampered, truncated, foreign or moved entry is a miss (logged once)
  and is rebuilt. Binding the entry key into the tag stops an entry of one spec being
  copied over another's;
* a shared library is loaded from a private copy of the bytes that were authenticated
  (:func:`private_copy`), never from the cache file itself, so nobody can swap the file
  between the check and ``dlopen``.

The derivation kind additionally keeps its large fields pickled until first use (see
``LAZY_BYTES``). Nothing from the network or from a student is ever unpickled.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import hmac
import logging
import os
import pickle
import secrets
import shutil
import stat
import sys
import tempfile
import threading
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, TypeVar

import numpy
import sympy

from .results import Derivation, FreeBodyDerivation
from .spec import SystemSpec

log = logging.getLogger(__name__)

__all__ = [
    "CDYNAMICS",
    "DERIVATIONS",
    "EXPORTS",
    "KERNELS",
    "KINDS",
    "PUMA_CONSTANTS",
    "Kind",
    "cache_dir",
    "cache_path",
    "clear",
    "code_hash",
    "entry_path",
    "get_or_build",
    "load_or_derive",
    "private_copy",
    "refusal",
]

T = TypeVar("T")

PACKAGE = Path(__file__).resolve().parents[1]
"""The ``lagrangelab`` package folder; ``Kind.code`` names paths inside it."""


@dataclasses.dataclass(frozen=True)
class Kind:
    """One sort of cache entry: its folder, the code that produces it, its file suffix."""

    name: str
    code: tuple[str, ...]
    """Packages or modules of ``lagrangelab`` whose source is part of every key."""
    suffix: str


DERIVATIONS = Kind("derivations", ("mechanics",), ".pickle")
PUMA_CONSTANTS = Kind("puma_constants", ("mechanics",), ".pickle")
KERNELS = Kind("kernels", ("mechanics", "numeric"), ".json")
CDYNAMICS = Kind("cdynamics", ("mechanics", "numeric"), ".so")
EXPORTS = Kind("exports", ("mechanics", "export.py"), ".json")
# a lesson's {compare} verdicts: the checker's comparison of two parsed formulas
COMPARES = Kind("compares", ("mathtext", "exercises"), ".json")
KINDS: tuple[Kind, ...] = (DERIVATIONS, PUMA_CONSTANTS, KERNELS, CDYNAMICS, EXPORTS, COMPARES)

# folders of earlier layouts, emptied by clear() (their entries are never read)
_OLD_FOLDERS = ("compiled",)

MAGIC = b"LLC1"
TAG_BYTES = 32
HEADER_BYTES = len(MAGIC) + TAG_BYTES
KEY_FILE = "hmac.key"


# --- where ---------------------------------------------------------------------------------
def cache_dir() -> Path:
    """The cache folder (``$LAGRANGELAB_CACHE``, else ``$XDG_CACHE_HOME/lagrangelab``)."""
    root = os.environ.get("LAGRANGELAB_CACHE")
    if root:
        return Path(root)
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "lagrangelab"


# --- the key: caller's parts + the engine that builds the entry ---------------------------------
@functools.cache
def _source_digest(part: str) -> str:
    """sha256 of one package's ``.py`` files (paths and bytes, in sorted order)."""
    h = hashlib.sha256()
    base = PACKAGE / part
    files = [base] if base.suffix == ".py" else sorted(base.rglob("*.py"))
    for f in files:
        h.update(f.relative_to(PACKAGE).as_posix().encode())
        h.update(b"\0")
        h.update(f.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def code_hash(parts: Sequence[str]) -> str:
    """A hash of the source of the given parts of ``lagrangelab`` (read once a process).

    >>> code_hash(("mechanics",)) == code_hash(("mechanics",)) != code_hash(("numeric",))
    True
    """
    return hashlib.sha256(" ".join(_source_digest(p) for p in parts).encode()).hexdigest()


def _engine(kind: Kind) -> tuple[str, ...]:
    py = sys.version_info
    return (
        f"python {py[0]}.{py[1]}",
        f"sympy {sympy.__version__}",  # read each time: a test may pretend an upgrade
        f"numpy {numpy.__version__}",
        f"code {code_hash(kind.code)}",
    )


def entry_key(kind: Kind, key_parts: Sequence[object]) -> str:
    """The hex key of an entry: its kind, the caller's parts and :func:`_engine`."""
    h = hashlib.sha256()
    for part in (kind.name, *map(str, key_parts), *_engine(kind)):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()[:32]


def entry_path(kind: Kind, key_parts: Sequence[object], *, label: str = "entry") -> Path:
    """Where the entry of ``key_parts`` lives (``<folder>/<kind>/<label>-<key><suffix>``).

    ``label`` (a system id) is only for people listing the folder; it is kept to letters,
    digits, ``_`` and ``-`` so it can never name a path elsewhere.
    """
    label = "".join(c if c.isalnum() or c in "_-" else "_" for c in label)[:64] or "entry"
    return cache_dir() / kind.name / f"{label}-{entry_key(kind, key_parts)}{kind.suffix}"


# --- trust: the folder and the key ------------------------------------------------------------
_LOGGED: set[str] = set()


def _warn_once(message: str) -> None:
    if message not in _LOGGED:
        _LOGGED.add(message)
        log.warning(message)


def _untrusted(st: os.stat_result, what: Path) -> str | None:
    """Why a folder or file of the cache cannot be trusted, or None."""
    if st.st_uid != os.geteuid():
        return f"{what} is owned by uid {st.st_uid}, not by this user (uid {os.geteuid()})"
    if st.st_mode & 0o022:
        return f"{what} is writable by group or others (mode {stat.S_IMODE(st.st_mode):04o})"
    return None


def _private_dir(path: Path, *, root: bool) -> str | None:
    """Create ``path`` 0700 if absent; why it cannot be trusted, or None.

    The root may need its parents made and may be a symlink the user set up; a
    sub-folder must be a real folder of its own.
    """
    try:
        try:
            path.mkdir(mode=0o700, parents=root)
            os.chmod(path, 0o700)  # whatever the umask
        except FileExistsError:
            pass
        st = os.stat(path) if root else os.lstat(path)
    except OSError as exc:
        return f"{path} cannot be created ({exc})"
    if not stat.S_ISDIR(st.st_mode):
        return f"{path} is not a folder"
    return _untrusted(st, path)


def refusal(kind: Kind | None = None) -> str | None:
    """Why the cache folder (and ``kind``'s sub-folder) is refused, or None when it is usable."""
    folder = cache_dir()
    reason = _private_dir(folder, root=True)
    if reason is None and kind is not None:
        reason = _private_dir(folder / kind.name, root=False)
    return reason


_KEYS: dict[Path, bytes] = {}
_KEYS_GUARD = threading.Lock()


def secret_key() -> bytes:
    """The HMAC key of this cache folder: 32 random bytes in ``hmac.key``, mode 0600.

    Created once (atomically: two processes starting together agree on one key); refused
    like a folder when it is not this user's own private file.
    """
    path = cache_dir() / KEY_FILE
    with _KEYS_GUARD:
        key = _KEYS.get(path)
        if key is not None:
            return key
        try:
            key = _read_key(path)
        except FileNotFoundError:
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".key-")  # 0600
            try:
                with os.fdopen(fd, "wb") as fh:
                    fh.write(secrets.token_bytes(32))
                with contextlib.suppress(FileExistsError):  # another process won: use its key
                    os.link(tmp, path)
            finally:
                os.unlink(tmp)
            key = _read_key(path)
        _KEYS[path] = key
        return key


def _read_key(path: Path) -> bytes:
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    with os.fdopen(fd, "rb") as fh:
        st = os.fstat(fh.fileno())
        reason = _untrusted(st, path)
        if reason is None and st.st_mode & 0o077:
            reason = f"{path} is readable by others (mode {stat.S_IMODE(st.st_mode):04o})"
        if reason is None and not stat.S_ISREG(st.st_mode):
            reason = f"{path} is not a regular file"
        if reason:
            raise PermissionError(reason)
        key = fh.read()
    if len(key) != 32:
        raise PermissionError(f"{path} is not a cache key ({len(key)} bytes)")
    return key


def _tag(key: bytes, kind: Kind, name: str, payload: bytes) -> bytes:
    mac = hmac.new(key, MAGIC + kind.name.encode() + b"\0" + name.encode() + b"\0", "sha256")
    mac.update(payload)
    return mac.digest()


def seal(key: bytes, kind: Kind, payload: bytes, path: Path) -> bytes:
    """The bytes of an entry file: ``MAGIC | HMAC tag | payload``, bound to ``path``'s name."""
    return MAGIC + _tag(key, kind, path.name, payload) + payload


def authenticate(key: bytes, kind: Kind, raw: bytes, path: Path) -> bytes:
    """The payload of an entry file's bytes; ``ValueError`` unless the tag is right."""
    if len(raw) < HEADER_BYTES or not raw.startswith(MAGIC):
        raise ValueError("not an authenticated cache entry")
    payload = raw[HEADER_BYTES:]
    expected = _tag(key, kind, path.name, payload)
    if not hmac.compare_digest(raw[len(MAGIC) : HEADER_BYTES], expected):
        raise ValueError("its authentication tag does not match (tampered or foreign)")
    return payload


# --- get or build ------------------------------------------------------------------------------
# One lock per entry: the page of a system asks for its derivation, its session's compiled
# model and its substituted equations at once; the first request builds, the others wait
# and load the entry it wrote instead of building the same thing again.
_BUILDING: dict[Path, threading.Lock] = {}
_BUILDING_GUARD = threading.Lock()


def _identity(x: Any) -> Any:  # the default (de)serializer: T is bytes then
    return x


def get_or_build(
    kind: Kind,
    key_parts: Sequence[object],
    build: Callable[[], T],
    *,
    serialize: Callable[[T], bytes] = _identity,
    deserialize: Callable[[bytes], T] = _identity,
    label: str = "entry",
) -> T:
    """The cached value of ``key_parts``, or ``build()`` stored atomically for next time.

    ``deserialize`` gets authenticated bytes only; any exception it raises makes the entry
    a miss. A refused folder, a failing ``serialize`` or a full disk never stop the build:
    the value is returned uncached. Concurrent calls for one entry build it once, across
    threads and across processes sharing the folder.
    """
    reason = refusal(kind)
    if reason is None:
        try:
            key = secret_key()
        except OSError as exc:
            reason = str(exc)
    if reason is not None:
        _warn_once(
            f"cache folder not used: {reason}; working without a disk cache (make it "
            f"yours and private, `chmod 700`, or set LAGRANGELAB_CACHE to a new folder)"
        )
        return build()
    path = entry_path(kind, key_parts, label=label)
    found = _load(kind, key, path, deserialize)
    if found is not None:
        return found[0]
    with _BUILDING_GUARD:
        lock = _BUILDING.setdefault(path, threading.Lock())
    with lock, _across_processes(path):
        found = _load(kind, key, path, deserialize)  # built by whoever we waited for
        if found is not None:
            return found[0]
        value = build()
        try:
            _write(path, seal(key, kind, serialize(value), path))
        except Exception as exc:  # a value that does not store is still a value
            _warn_once(f"cannot write cache entry {path}: {exc}")
        return value


@contextlib.contextmanager
def _across_processes(path: Path) -> Iterator[None]:
    """Hold an exclusive ``flock`` on ``<entry>.lock`` while one entry is built, so the
    workers of a server (or of a parallel test run) that ask for the same derivation at
    once build it once: the others wait, then load it. Locks are taken from the outer
    artefact inwards (kernels, then their derivation) by every process, so they cannot
    deadlock; a process that dies releases its lock. Without ``fcntl`` (Windows) each
    process builds on its own, as before."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    try:
        fd = os.open(path.with_name(path.name + ".lock"), os.O_RDWR | os.O_CREAT, 0o600)
    except OSError:  # a read-only cache folder: build without the lock
        yield
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing releases the lock


def _load(kind: Kind, key: bytes, path: Path, deserialize: Callable[[bytes], T]) -> tuple[T] | None:
    """``(value,)`` of an authentic entry, or None (absent, tampered or not readable)."""
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        return None
    except OSError as exc:
        _warn_once(f"cache entry {path} not read ({exc}); rebuilding")
        return None
    try:
        payload = authenticate(key, kind, raw, path)
    except ValueError as exc:
        _warn_once(f"cache entry {path} not used: {exc}; rebuilding")
        return None
    try:
        return (deserialize(payload),)
    except Exception as exc:  # authentic but of no use (a bug): rebuild
        _warn_once(f"cache entry {path} does not load ({exc}); rebuilding")
        return None


def _write(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def private_copy(data: bytes, suffix: str) -> Iterator[Path]:
    """A file holding ``data`` in a fresh 0700 folder of this process, removed afterwards.

    For ``ctypes`` (which loads a path, not bytes): the library loaded is the one whose
    bytes were authenticated, whatever happens to the cache file meanwhile. The folder is
    made inside the cache folder when it can be (``/tmp`` may be mounted ``noexec``).
    """
    parent = cache_dir() if refusal() is None else None
    try:
        folder = tempfile.mkdtemp(prefix=".load-", dir=parent)
    except OSError:
        folder = tempfile.mkdtemp(prefix="lagrangelab-load-")
    try:
        path = Path(folder) / f"lib{suffix}"
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        yield path
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def clear() -> dict[str, int]:
    """Delete every cache entry; returns how many files were removed, per kind.

    Only the cache's own sub-folders are emptied (``$LAGRANGELAB_CACHE`` may be any folder);
    the HMAC key stays.
    """
    root = cache_dir()
    counts: dict[str, int] = {}
    for name in (*(k.name for k in KINDS), *_OLD_FOLDERS):
        folder = root / name
        n = 0
        if folder.is_dir() and not folder.is_symlink():
            for f in folder.iterdir():
                if f.is_file() or f.is_symlink():
                    f.unlink(missing_ok=True)
                    n += not f.name.endswith(".lock")  # entries, not their build locks
        counts[name] = n
    for leftover in root.glob(".load-*"):  # a process killed while loading a library
        shutil.rmtree(leftover, ignore_errors=True)
    return counts


# --- the derivation kind ------------------------------------------------------------------------
def cache_path(spec: SystemSpec) -> Path:
    """The file of ``spec``'s cached derivation."""
    return entry_path(DERIVATIONS, _derivation_key(spec), label=spec.id)


def _derivation_key(spec: SystemSpec) -> tuple[str, str]:
    return (spec.id, spec.fingerprint())


# Fields larger than this are stored as separate pickles and unpickled on first use
# (Derivation.from_stored): rebuilding the PUMA 560's Christoffel symbols and C from a
# pickle takes ~0.5 s, and most users of a cached derivation (the API's JSON, a compiled
# model) need a few fields.
LAZY_BYTES = 4096


# the classes an entry may name (an authenticated entry still never picks any other class)
_STORED_CLASSES: dict[str, type[Derivation]] = {
    c.__qualname__: c for c in (Derivation, FreeBodyDerivation)
}


def _dump_derivation(der: Derivation) -> bytes:
    eager, lazy = {}, {}
    for f in dataclasses.fields(der):
        if f.name == "spec":
            continue
        blob = pickle.dumps(getattr(der, f.name), protocol=pickle.HIGHEST_PROTOCOL)
        if len(blob) > LAZY_BYTES:
            lazy[f.name] = blob
        else:
            eager[f.name] = getattr(der, f.name)
    outer = {"class": type(der).__qualname__, "eager": eager, "lazy": lazy}
    return pickle.dumps(outer, protocol=pickle.HIGHEST_PROTOCOL)


def _load_derivation(payload: bytes, spec: SystemSpec) -> Derivation:
    """The derivation of ``spec`` from an authenticated entry, big fields still pickled."""
    outer = pickle.loads(payload)
    cls = _STORED_CLASSES[outer["class"]]
    return cls.from_stored(spec, outer["eager"], outer["lazy"])


def load_or_derive(spec: SystemSpec, build: Callable[[], Derivation]) -> Derivation:
    """Return the cached derivation of ``spec`` or build it and store it.

    Concurrent calls for the same spec in one process build it once.
    """
    return get_or_build(
        DERIVATIONS,
        _derivation_key(spec),
        build,
        serialize=_dump_derivation,
        deserialize=lambda payload: _load_derivation(payload, spec),
        label=spec.id,
    )
