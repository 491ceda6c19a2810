"""The derivation disk cache: keyed by the spec's hash, rebuilt when it does not load."""

from __future__ import annotations

import time

import pytest

import lagrangelab as ll
from lagrangelab.mechanics import cache


@pytest.fixture
def tmp_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LAGRANGELAB_CACHE", str(tmp_path))
    return tmp_path


def test_cached_derivation_round_trips_and_loads_fast(tmp_cache):
    spec = ll.load_system("planar_elbow")
    first = ll.derive(spec)
    path = cache.cache_path(spec)
    assert path.exists() and path.is_relative_to(tmp_cache)
    t0 = time.perf_counter()
    again = ll.derive(spec)
    elapsed = time.perf_counter() - t0
    assert again is not first and again.mass_matrix == first.mass_matrix
    assert [s.id for s in again.steps] == [s.id for s in first.steps]
    assert elapsed < 1.0  # generous; the benchmark measures the real figure


def test_corrupt_cache_entry_is_rebuilt_not_trusted(tmp_cache):
    spec = ll.load_system("cartpole")
    ll.derive(spec)
    path = cache.cache_path(spec)
    path.write_bytes(b"not a pickle")
    der = ll.derive(spec)
    assert der.mass_matrix.shape == (2, 2)
    assert path.read_bytes() != b"not a pickle"


def test_entry_of_another_spec_is_not_trusted(tmp_cache):
    pend, cart = ll.load_system("inverted_pendulum"), ll.load_system("cartpole")
    ll.derive(pend)
    ll.derive(cart)
    cache.cache_path(cart).write_bytes(cache.cache_path(pend).read_bytes())
    assert ll.derive(cart).spec.id == "cartpole"


def test_fingerprint_changes_with_the_spec():
    import dataclasses

    spec = ll.load_system("cartpole")
    other = dataclasses.replace(spec, title="x", potential=None)
    assert other.fingerprint() == spec.fingerprint()  # the title does not change physics
    heavier = dataclasses.replace(spec, up=(0.0, -1.0, 0.0))
    assert heavier.fingerprint() != spec.fingerprint()


def test_clear_removes_entries(tmp_cache):
    ll.derive(ll.load_system("falling_mass"))
    assert cache.clear() >= 1
    assert not list((tmp_cache / "derivations").glob("*.pickle"))


def test_large_fields_load_lazily_and_equal_the_original(tmp_cache):
    import pickle

    spec = ll.load_system("mls_3link")
    first = ll.derive(spec)
    again = ll.derive(spec)
    lazy = set(again.__dict__["_lazy_blobs"])
    assert lazy and not lazy & set(again.__dict__)  # still pickles until used
    for name in lazy:
        assert getattr(again, name) == getattr(first, name)
    assert again.christoffel == first.christoffel
    plain = pickle.loads(pickle.dumps(again))
    assert type(plain) is type(first) and plain.mass_matrix == first.mass_matrix


def test_corrupt_lazy_field_is_detected_and_rebuilt(tmp_cache):
    import pickle

    spec = ll.load_system("mls_3link")
    ll.derive(spec)
    path = cache.cache_path(spec)
    outer = pickle.loads(path.read_bytes())
    name, (digest, blob) = next(iter(outer["lazy"].items()))
    outer["lazy"][name] = (digest, blob[:-10] + b"0123456789")
    path.write_bytes(pickle.dumps(outer))
    der = ll.derive(spec)
    assert name in der.__dict__ or getattr(der, name) is not None
    assert der.checks["skew_symmetry"].ok


def test_free_body_is_cached_too(tmp_cache):
    spec = ll.load_system("free_body")
    first = ll.derive(spec)
    assert cache.cache_path(spec).exists()
    again = ll.derive(spec)
    assert again.equations.shape == (6, 1) and again.mass_matrix == first.mass_matrix


def test_concurrent_cache_misses_derive_once(tmp_cache):
    """A page asks for a system's derivation, model and substitution at once: one build."""
    import threading

    spec = ll.load_system("cartpole")
    builds = []

    def build():
        builds.append(1)
        time.sleep(0.2)  # a derivation in progress while the others arrive
        return ll.derive(spec, cache=False)

    out = []
    threads = [
        threading.Thread(target=lambda: out.append(cache.load_or_derive(spec, build)))
        for _ in range(3)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(builds) == 1 and len(out) == 3
    assert all(d.mass_matrix == out[0].mass_matrix for d in out)
