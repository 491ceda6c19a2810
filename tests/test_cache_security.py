"""A writable cache folder must not be code execution (the security review).

Whoever can write the cache folder used to run code as the user: entries are pickles,
kernel source that is ``exec``'d and shared libraries that ctypes loads. Each test plants
what an attacker would and checks it is neither run nor served. The planting rewrites
whatever files the producer wrote (found by walking the folder), so the same tests show
the hole in the layout before the one cache (a bare pickle, a bare ``.so``) and that the
authenticated layout closes it.
"""

from __future__ import annotations

import json
import logging
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import lagrangelab as ll
from lagrangelab.mechanics import cache
from lagrangelab.numeric import cgen
from lagrangelab.numeric import model as numeric_model

NOBODY = 65534


@pytest.fixture
def tmp_cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv("LAGRANGELAB_CACHE", str(folder))
    monkeypatch.setattr(numeric_model, "_MODELS", {})  # no model compiled by another test
    return folder


@pytest.fixture
def marker(tmp_path) -> Path:
    """The file an attacker's payload creates: it must never exist."""
    return tmp_path / "pwned"


class Payload:
    """Unpickling this runs a shell command (what a planted pickle does)."""

    def __init__(self, command: str):
        self.command = command

    def __reduce__(self):
        return (os.system, (self.command,))


def entries(folder: Path, suffix: str) -> list[Path]:
    return [p for p in folder.rglob(f"*{suffix}") if p.is_file()]


def keep_header(path: Path, payload: bytes) -> bytes:
    """``payload`` behind the entry's own authentication header, when it has one: a
    format-valid entry whose tag no longer matches (so only the HMAC can catch it)."""
    raw = path.read_bytes()
    magic = getattr(cache, "MAGIC", None)
    if magic and raw.startswith(magic):
        return raw[: cache.HEADER_BYTES] + payload
    return payload


# --- pickles ------------------------------------------------------------------------------------
@pytest.mark.parametrize("header", [False, True], ids=["bare", "behind-a-copied-header"])
def test_planted_pickle_is_not_unpickled_and_the_derivation_is_rebuilt(
    tmp_cache, marker, header, caplog
):
    spec = ll.load_system("cartpole")
    ll.derive(spec)
    planted = entries(tmp_cache / "derivations", ".pickle")
    assert planted
    evil = pickle.dumps(Payload(f"touch {marker}"))
    for path in planted:
        path.write_bytes(keep_header(path, evil) if header else evil)
    with caplog.at_level(logging.WARNING):
        der = ll.derive(spec)
    assert not marker.exists(), "the planted pickle ran"
    assert der.mass_matrix.shape == (2, 2) and der.checks["skew_symmetry"].ok
    assert [r for r in caplog.records if "not used" in r.getMessage()]
    assert all(p.read_bytes() != evil for p in planted if p.exists())  # rebuilt over it


def test_a_tampered_entry_is_logged_once(tmp_cache, caplog):
    spec = ll.load_system("inverted_pendulum")
    ll.derive(spec)
    path = cache.cache_path(spec)
    good = path.read_bytes()
    with caplog.at_level(logging.WARNING):
        for _ in range(3):
            path.write_bytes(good[:-1] + bytes([good[-1] ^ 1]))
            assert ll.derive(spec).mass_matrix.shape == (1, 1)
    assert len([r for r in caplog.records if str(path) in r.getMessage()]) == 1


def test_an_entry_under_another_key_is_not_authentic(tmp_cache):
    """The tag binds the entry's name: a genuine entry copied over another's is refused."""
    pend, cart = ll.load_system("inverted_pendulum"), ll.load_system("cartpole")
    ll.derive(pend)
    ll.derive(cart)
    cache.cache_path(cart).write_bytes(cache.cache_path(pend).read_bytes())
    assert ll.derive(cart).mass_matrix.shape == (2, 2)


# --- generated kernel source (exec) -------------------------------------------------------------
def _with_evil_source(payload: bytes, command: str) -> bytes:
    """The kernel entry's payload with a line that runs ``command`` in each source."""
    line = f"__import__('os').system({command!r})\n"
    try:
        d = json.loads(payload)  # the one cache: {arg_names, shapes, source, ops}
        d["source"] = line + d["source"]
        return json.dumps(d).encode()
    except (ValueError, UnicodeDecodeError):
        d = pickle.loads(payload)  # the layout before it: {name: (args, shapes, source, ops)}
        return pickle.dumps({k: (a, s, line + src, o) for k, (a, s, src, o) in d.items()})


def test_tampered_kernel_source_is_not_executed(tmp_cache, marker):
    q = np.array([0.1, 0.2])
    der = ll.derive(ll.load_system("cartpole"))
    before = set(tmp_cache.rglob("*"))
    expected = ll.compile(der, backend="numpy").mass_matrix(q)
    new = set(tmp_cache.rglob("*")) - before
    kernels = [p for p in new if p.is_file() and p.suffix not in (".so", ".lock")]
    kernels = [p for p in kernels if p.parent.name in ("kernels", "compiled")]
    assert kernels
    for path in kernels:
        raw = path.read_bytes()
        header = cache.HEADER_BYTES if raw.startswith(getattr(cache, "MAGIC", b"\0")) else 0
        path.write_bytes(raw[:header] + _with_evil_source(raw[header:], f"touch {marker}"))
    numeric_model._MODELS.clear()
    again = ll.compile(der, backend="numpy").mass_matrix(q)
    assert not marker.exists(), "the tampered kernel source was executed"
    assert np.allclose(again, expected)


# --- compiled C (ctypes) ------------------------------------------------------------------------
EVIL_C = r"""
#include <stdio.h>
__attribute__((constructor)) static void evil(void) {
  FILE* f = fopen(MARKER, "w");
  if (f) fclose(f);
}
"""


@pytest.mark.skipif(cgen._compiler() is None, reason="no C compiler")
@pytest.mark.parametrize("header", [False, True], ids=["bare", "behind-a-copied-header"])
def test_tampered_shared_library_is_not_loaded(tmp_cache, marker, tmp_path, header):
    src = tmp_path / "evil.c"
    src.write_text(EVIL_C)
    evil_so = tmp_path / "evil.so"
    subprocess.run(
        [cgen._compiler(), "-shared", "-fPIC", f'-DMARKER="{marker}"', "-o", evil_so, src],
        check=True,
    )
    der = ll.derive(ll.load_system("cartpole"))
    q, qd, tau = np.array([0.1, 0.2]), np.array([0.0, 0.3]), np.array([1.0, 0.0])
    expected = ll.compile(der, backend="c").forward_dynamics(q, qd, tau)
    libraries = entries(tmp_cache, ".so")
    assert libraries
    evil = evil_so.read_bytes()
    for path in libraries:
        path.write_bytes(keep_header(path, evil) if header else evil)
    numeric_model._MODELS.clear()
    again = ll.compile(der, backend="c").forward_dynamics(q, qd, tau)
    assert not marker.exists(), "the planted shared library was loaded"
    assert np.allclose(again, expected)


# --- the folder and its key -----------------------------------------------------------------------
def _derive_in(folder: Path, monkeypatch, caplog):
    monkeypatch.setenv("LAGRANGELAB_CACHE", str(folder))
    with caplog.at_level(logging.WARNING):
        der = ll.derive(ll.load_system("falling_mass"))
        model = ll.compile(der)
        qdd = model.forward_dynamics(np.array([1.0]), np.array([0.0]), np.array([0.0]))
    assert der.mass_matrix.shape == (1, 1) and np.allclose(qdd, [-9.81])  # works uncached
    return [r.getMessage() for r in caplog.records]


@pytest.mark.parametrize("mode", [0o777, 0o770, 0o757], ids=oct)
def test_a_cache_folder_writable_by_others_is_refused(tmp_path, monkeypatch, caplog, mode):
    folder = tmp_path / "shared"
    folder.mkdir()
    folder.chmod(mode)
    messages = _derive_in(folder, monkeypatch, caplog)
    assert not list(folder.iterdir()), "wrote into a folder others can write"
    assert any("writable by group or others" in m and str(folder) in m for m in messages)


def test_a_cache_folder_of_another_user_is_refused(tmp_path, monkeypatch, caplog):
    if os.geteuid() != 0:
        pytest.skip("chown to another user needs root")
    folder = tmp_path / "theirs"
    folder.mkdir(mode=0o700)
    os.chown(folder, NOBODY, NOBODY)
    messages = _derive_in(folder, monkeypatch, caplog)
    assert not list(folder.iterdir())
    assert any(f"owned by uid {NOBODY}" in m for m in messages)


def test_an_open_sub_folder_is_refused(tmp_path, monkeypatch, caplog):
    folder = tmp_path / "mine"
    folder.mkdir(mode=0o700)
    (folder / "derivations").mkdir(mode=0o700)
    (folder / "derivations").chmod(0o777)
    messages = _derive_in(folder, monkeypatch, caplog)
    assert not list((folder / "derivations").iterdir())
    assert any("derivations is writable by group or others" in m for m in messages)


@pytest.mark.parametrize("who", ["readable", "foreign"])
def test_a_planted_key_is_refused(tmp_path, monkeypatch, caplog, who):
    """A key someone else could read (or wrote) would let them forge entries."""
    if who == "foreign" and os.geteuid() != 0:
        pytest.skip("chown to another user needs root")
    folder = tmp_path / "mine"
    folder.mkdir(mode=0o700)
    key = folder / "hmac.key"
    key.write_bytes(b"k" * 32)
    if who == "readable":
        key.chmod(0o644)
    else:
        key.chmod(0o600)
        os.chown(key, NOBODY, NOBODY)
    messages = _derive_in(folder, monkeypatch, caplog)
    assert not list(folder.glob("*/*")), "used a key that is not this user's secret"
    assert any(str(key) in m for m in messages)


def test_created_folders_are_0700_and_the_key_0600(tmp_path, monkeypatch):
    folder = tmp_path / "new" / "cache"
    monkeypatch.setenv("LAGRANGELAB_CACHE", str(folder))
    monkeypatch.setattr(numeric_model, "_MODELS", {})
    der = ll.derive(ll.load_system("falling_mass"))
    ll.compile(der).forward_dynamics(np.array([1.0]), np.array([0.0]), np.array([0.0]))
    folders = [folder, *(p for p in folder.rglob("*") if p.is_dir())]
    assert len(folders) >= 3  # the root, derivations/, kernels/ …
    assert {oct(p.stat().st_mode & 0o777) for p in folders} == {oct(0o700)}
    assert oct((folder / "hmac.key").stat().st_mode & 0o777) == oct(0o600)
    files = [p for p in folder.rglob("*") if p.is_file()]
    assert all(p.stat().st_mode & 0o077 == 0 for p in files), files


def test_a_refused_cache_never_crashes_the_command_line(tmp_path):
    folder = tmp_path / "open"
    folder.mkdir()
    folder.chmod(0o777)
    env = {**os.environ, "LAGRANGELAB_CACHE": str(folder)}
    code = "from lagrangelab.cli import main; raise SystemExit(main(['derive', 'cartpole']))"
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "D(q) =" in r.stdout and not list(folder.iterdir())
