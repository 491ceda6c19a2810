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
