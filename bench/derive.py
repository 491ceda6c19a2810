"""Benchmark: the full Lagrange Lab derivation vs sympy's ``LagrangesMethod``, side by side.

For each system both start from the same Lagrangian L(q, q̇) (ours from the spec, theirs
from our T and V rewritten in ``dynamicsymbols``). Ours does everything the lesson shows
(steps, D, Christoffel symbols, C, g, B, regressor, checks); sympy's
``form_lagranges_equations`` yields the mass matrix and forcing only, unsimplified.
sympy's cache is cleared before every run so neither side reuses the other's work.
Also: loading a cached derivation from disk.

    python bench/derive.py                 # all systems, 5 runs (PUMA reference: 1 run)
    python bench/derive.py --quick         # skip the PUMA reference (~90 s)
    python bench/derive.py --systems cartpole planar_elbow --repeat 7
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import sympy as sp
from sympy.core.cache import clear_cache
from sympy.physics.mechanics import LagrangesMethod, dynamicsymbols

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "server"))

import lagrangelab as ll
from lagrangelab.mechanics import cache as der_cache
from lagrangelab.mechanics.lagrange import derive_uncached

DEFAULT = ("cartpole", "planar_elbow", "mls_3link", "puma560")


def timed(fn, repeat: int) -> list[float]:
    out = []
    for _ in range(repeat):
        clear_cache()
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def reference(spec, der):
    """sympy LagrangesMethod on the same L, rewritten in dynamicsymbols."""
    qs = dynamicsymbols(" ".join(s.name for s in spec.q))
    qs = qs if isinstance(qs, list | tuple) else [qs]
    sub = {s: f for s, f in zip(spec.q, qs, strict=True)}
    sub |= {s: f.diff() for s, f in zip(spec.q_dot, qs, strict=True)}
    L = der.lagrangian.xreplace(sub)

    def run():
        lm = LagrangesMethod(L, qs)
        lm.form_lagranges_equations()
        return lm.mass_matrix, lm.forcing

    return run


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--systems", nargs="*", default=list(DEFAULT))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="skip the PUMA 560 reference")
    args = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        import os

        os.environ["LAGRANGELAB_CACHE"] = tmp
        for sid in args.systems:
            spec = ll.load_system(sid)
            print(f"… {sid}", file=sys.stderr, flush=True)
            big = sid == "puma560"
            rep = 1 if big else args.repeat
            ours = timed(lambda spec=spec: derive_uncached(spec), rep)
            der = derive_uncached(spec)
            if big and args.quick:
                ref = [float("nan")]
            else:
                ref = timed(reference(spec, der), rep)
            ll.derive(spec)  # store in the cache
            der_cache.cache_path(spec)
            load = timed(lambda spec=spec: ll.derive(spec), max(rep, 5))
            rows.append(
                (sid, statistics.median(ours), statistics.median(ref), statistics.median(load), rep)
            )
    print()
    print(
        f"{'system':<22}{'Lagrange Lab (full)':>22}{'LagrangesMethod':>18}{'ratio':>9}"
        f"{'cached load':>14}{'runs':>6}"
    )
    for sid, ours, ref, load, rep in rows:
        ratio = ref / ours if ref == ref else float("nan")
        print(
            f"{sid:<22}{ours * 1e3:>19.1f} ms{ref * 1e3:>15.1f} ms{ratio:>8.1f}×"
            f"{load * 1e3:>11.2f} ms{rep:>6}"
        )
    print(
        "\nratio = LagrangesMethod time / Lagrange Lab time (higher is better for us); "
        f"sympy {sp.__version__}, medians."
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
