"""The disk cache: keyed by the spec's hash and the engine's code, rebuilt when it does not load."""

from __future__ import annotations

import time

import pytest
import sympy

import lagrangelab as ll
from lagrangelab import export
from lagrangelab.mechanics import cache, lagrange
from lagrangelab.numeric import model as numeric_model


@pytest.fixture
def tmp_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LAGRANGELAB_CACHE", str(tmp_path))
    return tmp_path


def test_cached_derivation_round_trips_without_deriving_again(tmp_cache, monkeypatch):
    spec = ll.load_system("planar_elbow")
    first = ll.derive(spec)
    path = cache.cache_path(spec)
    assert path.exists() and path.is_relative_to(tmp_cache)

    def no_derivation(*args, **kwargs):
        raise AssertionError("derived again instead of loading the cache entry")

    monkeypatch.setattr(lagrange, "derive_uncached", no_derivation)
    again = ll.derive(spec)
    assert again is not first and again.mass_matrix == first.mass_matrix
    assert [s.id for s in again.steps] == [s.id for s in first.steps]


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


def test_a_changed_default_or_range_is_a_new_fingerprint_and_a_new_model(tmp_cache):
    """The checks sample the ranges, the base parameters are found at the defaults and a
    compiled model carries the defaults: a lesson that edits them gets none of the old."""
    import dataclasses

    spec = ll.load_system("cartpole")
    M, *rest = spec.parameters
    heavier = dataclasses.replace(spec, parameters=(dataclasses.replace(M, default=2.5), *rest))
    wider = dataclasses.replace(spec, parameters=(dataclasses.replace(M, max=99.0), *rest))
    kg = dataclasses.replace(spec, parameters=(dataclasses.replace(M, unit="g"), *rest))
    reworded = dataclasses.replace(
        spec, parameters=(dataclasses.replace(M, description="the cart"), *rest)
    )
    prints = {s.fingerprint() for s in (spec, heavier, wider, kg)}
    assert len(prints) == 4 and reworded.fingerprint() == spec.fingerprint()
    assert ll.compile(ll.derive(spec)).defaults[0] == M.default
    assert ll.compile(ll.derive(heavier)).defaults[0] == 2.5


def test_an_edited_title_is_exported_fresh(tmp_cache):
    """The title is not in the fingerprint (the same derivation serves both), so the
    exported ``system`` block is never taken from the cache."""
    import dataclasses

    spec = ll.load_system("cartpole")
    assert export.derivation_to_dict(ll.derive(spec))["system"]["title"] == spec.title
    edited = dataclasses.replace(spec, title="Cart and pole, edited")
    d = export.derivation_to_dict(ll.derive(edited))
    assert d["system"]["title"] == "Cart and pole, edited"
    assert list(d) == ["system", "steps", "results", "checks"]


def test_clear_removes_entries_of_every_kind_and_keeps_the_key(tmp_cache):
    der = ll.derive(ll.load_system("falling_mass"))
    export.clear_cache()  # this process's copy: export it to the disk cache again
    export.derivation_to_dict(der)
    (tmp_cache / "unrelated.txt").write_text("not the cache's")
    counts = cache.clear()
    assert counts["derivations"] == 1 and counts["exports"] == 1
    assert not [p for p in tmp_cache.rglob("*") if p.is_file() and p.parent != tmp_cache]
    assert (tmp_cache / "unrelated.txt").exists() and (tmp_cache / cache.KEY_FILE).exists()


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


def test_a_stored_derivation_is_of_the_class_it_was_built_as(tmp_cache):
    """No class made at run time (it was a ``LazyDerivation`` subclass that found its base
    through ``__mro__``): the loaded object is a plain Derivation with the built one's fields,
    and ``dataclasses.replace`` gives a new one without touching it."""
    import dataclasses

    from lagrangelab.mechanics.results import Derivation

    spec = ll.load_system("mls_3link")
    first = ll.derive(spec)
    again = ll.derive(spec)
    assert again.__dict__["_lazy_blobs"]  # loaded from the entry, large fields pickled
    assert type(again) is type(first) is Derivation
    assert type(again).__mro__ == (Derivation, object)
    assert again.mass_matrix == first.mass_matrix and again.checks == first.checks
    edited = dataclasses.replace(again, steps=())
    assert edited.steps == () and again.steps == first.steps
    with pytest.raises(dataclasses.FrozenInstanceError):
        again.steps = ()  # type: ignore[misc]


def test_corrupt_lazy_field_is_detected_and_rebuilt(tmp_cache):
    spec = ll.load_system("mls_3link")
    ll.derive(spec)
    path = cache.cache_path(spec)
    raw = bytearray(path.read_bytes())
    raw[-20:-10] = b"0123456789"  # inside the last (large, lazily loaded) field
    path.write_bytes(bytes(raw))
    der = ll.derive(spec)
    assert "_lazy_blobs" not in der.__dict__  # rebuilt, not the corrupt entry
    assert der.checks["skew_symmetry"].ok
    assert path.read_bytes() != bytes(raw)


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


# --- the key is the engine: code and library versions ------------------------------------------
def counting_build(spec, builds: list):
    def build():
        builds.append(spec.id)
        return ll.derive(spec, cache=False)

    return build


def test_same_inputs_hit_and_a_code_change_misses(tmp_cache, monkeypatch):
    spec = ll.load_system("cartpole")
    builds: list = []
    cache.load_or_derive(spec, counting_build(spec, builds))
    cache.load_or_derive(spec, counting_build(spec, builds))
    assert builds == ["cartpole"]  # the second call was a hit
    old_path = cache.cache_path(spec)
    real = cache.code_hash
    monkeypatch.setattr(cache, "code_hash", lambda parts: real(parts) + "-edited")
    cache.load_or_derive(spec, counting_build(spec, builds))
    assert builds == ["cartpole", "cartpole"]  # mechanics/ changed: derived again
    assert cache.cache_path(spec) != old_path and old_path.exists()


def test_a_sympy_upgrade_misses(tmp_cache, monkeypatch):
    spec = ll.load_system("cartpole")
    builds: list = []
    cache.load_or_derive(spec, counting_build(spec, builds))
    monkeypatch.setattr(sympy, "__version__", sympy.__version__ + ".post1")
    cache.load_or_derive(spec, counting_build(spec, builds))
    assert builds == ["cartpole", "cartpole"]


def test_a_stale_entry_is_not_served_after_the_engine_changed(tmp_cache, monkeypatch):
    """An authentic entry written by the old engine (here: wrong equations on purpose,
    the pendulum's under the cart-pole's key) is served while the engine is the same, and
    never once the engine's code or sympy changed."""
    cart, pend = ll.load_system("cartpole"), ll.load_system("inverted_pendulum")
    cache.load_or_derive(cart, lambda: ll.derive(pend, cache=False))
    assert ll.derive(cart).mass_matrix.shape == (1, 1)  # the same engine: a hit
    monkeypatch.setattr(sympy, "__version__", sympy.__version__ + ".post1")
    assert ll.derive(cart).mass_matrix.shape == (2, 2)


def test_code_hash_covers_the_source_of_each_kind(monkeypatch):
    parts = ("cartpole", "abc")
    before = {k.name: cache.entry_key(k, parts) for k in cache.KINDS}
    assert len(set(before.values())) == len(cache.KINDS)  # kinds never share a key
    real = cache._source_digest
    for kind in cache.KINDS:
        for package in kind.code:  # an edit of any one of its packages changes the key
            with monkeypatch.context() as m:
                m.setattr(cache, "_source_digest", lambda p, x=package: real(p) + (p == x) * "!")
                assert cache.entry_key(kind, parts) != before[kind.name], (kind, package)
    assert "mechanics" in cache.DERIVATIONS.code and "numeric" in cache.KERNELS.code


def test_every_artefact_goes_through_the_one_cache(tmp_cache, monkeypatch):
    """Derivation, kernel source, compiled C and export: after a code change each is built
    again under a new key (a new file beside the old one, which is not read)."""
    import numpy as np

    from lagrangelab.numeric import cgen

    def produce():
        monkeypatch.setattr(numeric_model, "_MODELS", {})
        export.clear_cache()
        der = ll.derive(ll.load_system("cartpole"))
        model = ll.compile(der)
        model.mass_matrix(np.zeros(2))
        model.forward_dynamics(np.zeros(2), np.zeros(2), np.zeros(2))
        export.derivation_to_dict(der)

    def entries():
        return {k.name: len(list((tmp_cache / k.name).glob(f"*{k.suffix}"))) for k in cache.KINDS}

    kinds = {"derivations", "kernels", "exports"}
    if cgen._compiler() is not None:
        kinds.add("cdynamics")
    produce()
    first = entries()
    assert all(first[k] >= 1 for k in kinds), first
    produce()
    assert entries() == first  # the same engine: every artefact a hit
    real = cache.code_hash
    monkeypatch.setattr(cache, "code_hash", lambda parts: real(parts) + "-edited")
    produce()
    again = entries()
    for k in kinds:
        assert again[k] == 2 * first[k], (k, first, again)


def test_puma_constants_use_the_one_cache(monkeypatch):
    """The PUMA's constants (15 s to match: tests/test_puma_constants.py runs them) go
    through ``get_or_build`` with their kind and the spec's fingerprint in the key."""
    from lagrangelab.mechanics import puma_constants as pc

    calls = []

    def record(kind, key_parts, build, **kwargs):
        calls.append((kind, tuple(key_parts)))
        return "from the cache"

    monkeypatch.setattr(cache, "get_or_build", record)
    der = ll.derive(ll.load_system("cartpole"), cache=False)
    assert pc.puma_constants(der) == "from the cache"
    [(kind, parts)] = calls
    assert kind is cache.PUMA_CONSTANTS and der.spec.fingerprint() in parts


def test_processes_sharing_the_folder_build_an_entry_once(tmp_cache):
    """Two processes asking for the same entry at once (the workers of a server or of a
    parallel test run): one builds, the other waits for its lock and loads the entry."""
    import subprocess
    import sys
    import textwrap

    script = textwrap.dedent(
        """
        import sys, time
        from lagrangelab.mechanics import cache
        def build():
            print("built", flush=True)
            time.sleep(1.0)  # long enough for the other process to arrive and wait
            return b"value"
        assert cache.get_or_build(cache.EXPORTS, ("shared",), build, label="t") == b"value"
        """
    )
    runs = [
        subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    outs = [r.communicate(timeout=120)[0] for r in runs]
    assert all(r.returncode == 0 for r in runs), outs
    assert sum(out.count("built") for out in outs) == 1, outs
