"""Benchmark: what the authenticated disk cache costs (``lagrangelab.mechanics.cache``).

Three figures, each the median of ``--repeat`` fresh processes (the cache's work is once
per process, so a warm loop in one process would hide it):

* hashing the engine's code (every ``.py`` under ``mechanics/`` and ``numeric/``), the
  first time a process asks for a key;
* HMAC-SHA256 over the PUMA 560's cached derivation entry, before it is unpickled;
* ``ll.derive(puma560)`` from a warm cache (read, authenticate, unpickle the eager fields),
  wall and CPU time.

    python bench/cache_load.py                        # derives the PUMA once into a temp cache
    python bench/cache_load.py --cache DIR            # reuse a cache folder (0700, yours)
    python bench/cache_load.py --server OTHER/server  # the same load with another checkout

The last form measures the load before a change (an older checkout, which has no code
hash and no HMAC: those two lines are then skipped).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

SERVER = Path(__file__).resolve().parents[1] / "server"

# One run in a fresh interpreter; prints a JSON dict of milliseconds.
PROBE = r"""
import json, time
import lagrangelab as ll
from lagrangelab.mechanics import cache

out = {}
spec = ll.load_system("puma560")
spec.fingerprint()  # memoized on the spec: not part of the cache's cost
t0, c0 = time.perf_counter(), time.process_time()
der = ll.derive(spec)  # the first key of the process: includes hashing mechanics/
out["load_ms"] = (time.perf_counter() - t0) * 1e3
out["load_cpu_ms"] = (time.process_time() - c0) * 1e3
assert der.mass_matrix.shape == (6, 6)
if hasattr(cache, "code_hash"):
    t0, c0 = time.perf_counter(), time.process_time()
    for part in ("mechanics", "numeric"):
        cache._source_digest.__wrapped__(part)  # what the first key of a process pays
    out["code_hash_ms"] = (time.perf_counter() - t0) * 1e3
    out["code_hash_cpu_ms"] = (time.process_time() - c0) * 1e3
    raw = cache.cache_path(spec).read_bytes()
    key = cache.secret_key()
    t0 = time.perf_counter()
    cache.authenticate(key, cache.DERIVATIONS, raw, cache.cache_path(spec))
    out["hmac_ms"] = (time.perf_counter() - t0) * 1e3
    out["entry_bytes"] = len(raw)
print(json.dumps(out))
"""


def run(server: Path, cache_dir: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(server), "LAGRANGELAB_CACHE": cache_dir}
    r = subprocess.run(
        [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(r.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--cache", help="cache folder to use (default: a fresh temporary one)")
    ap.add_argument("--server", type=Path, default=SERVER, help="the checkout's server/ folder")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.cache or tmp
        print(f"… warming {folder} (derives the PUMA 560 if absent)", file=sys.stderr)
        run(args.server, folder)
        runs = [run(args.server, folder) for _ in range(args.repeat)]
    print(f"{args.server}: medians of {args.repeat} fresh processes")
    for name, label in (
        ("code_hash_ms", "hash of mechanics/ + numeric/ (once a process)"),
        ("code_hash_cpu_ms", "  the same, CPU time"),
        ("hmac_ms", "HMAC-SHA256 of the PUMA 560 derivation entry"),
        ("load_ms", "ll.derive(puma560) from the warm cache, cold process"),
        ("load_cpu_ms", "  the same, CPU time (steadier on a busy machine)"),
    ):
        values = [r[name] for r in runs if name in r]
        if values:
            print(f"  {label:<50} {statistics.median(values):8.2f} ms")
    if "entry_bytes" in runs[0]:
        print(f"  {'entry size':<50} {runs[0]['entry_bytes'] / 1e3:8.0f} kB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
