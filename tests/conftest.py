"""Shared fixtures: derivations are built once per test session (uncached, so a stale disk
cache can never hide a regression)."""

from __future__ import annotations

import pytest

import lagrangelab as ll


@pytest.fixture(scope="session")
def derived():
    """``derived(system_id)`` → the derivation of a built-in system, derived once."""
    cache: dict = {}

    def get(system_id: str):
        if system_id not in cache:
            cache[system_id] = ll.derive(ll.load_system(system_id), cache=False)
        return cache[system_id]

    return get
