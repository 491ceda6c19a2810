"""Test-only jobs for the sandbox pool: a worker imports this module by name (``tests/`` is
on ``sys.path`` under pytest) — never reachable from the API."""

from __future__ import annotations

import os
import time


def echo(value):
    return value


def pid(_=None) -> int:
    return os.getpid()


def spin(_=None):
    """Burn CPU forever (the wall limit must stop it)."""
    n = 0
    while True:
        n += 1


def sleep_forever(_=None):
    """Use no CPU and never answer (only the wall limit can stop it)."""
    time.sleep(10**6)


def allocate(megabytes: int) -> int:
    """Ask for more memory than the worker may have: MemoryError under RLIMIT_AS."""
    block = bytearray(megabytes * 2**20)
    return len(block)


def die(_=None):
    os._exit(3)


def boom(_=None):
    raise RuntimeError("a bug in the checker")


def marker(path: str):
    """The side effect the hostile-input tests look for."""
    with open(path, "w") as f:
        f.write("x")


def timed_grade(job):
    """``grade(job)`` and the CPU seconds it took in the worker (for bench/checks.py: CPU
    time does not depend on what else runs on the machine, wall time does)."""
    from lagrangelab.exercises.grading import grade

    start = time.process_time()
    reply = grade(job)
    return reply, time.process_time() - start


def nap(arg):
    """Sleep ``seconds`` and give ``label`` back: a job of a known length (the fairness
    tests see which client a free worker went to from the order the labels come back)."""
    seconds, label = arg
    time.sleep(seconds)
    return label
