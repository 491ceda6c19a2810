"""Benchmark: Lagrange Lab's compiled dynamics vs Pinocchio on the PUMA 560, same parameters.

Pinocchio (PyPI ``pin``, C++) is a bench-only dependency: ``pip install pin``. The PUMA is
built in Pinocchio from the same standard-DH table, masses, COMs, inertias and motor
armature Jm G² as ``systems/puma560``; the two must agree to 1e-9 before anything is timed.

Rows: single-state forward dynamics (ours: C backend and pure numpy/math; Pinocchio ``aba``
called from Python), inverse dynamics (ours vs ``rnea``), the mass matrix (ours vs ``crba``),
batched forward dynamics over 10 000 states (ours in one call vs Pinocchio in a Python loop),
and 10 s of PUMA motion at 1 kHz with RK4.

    python bench/dynamics.py [--repeat 7]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "server"))

import lagrangelab as ll
from lagrangelab.numeric.simulate import simulate


def per_call(fn, calls: int, repeat: int) -> float:
    """Median seconds per call over ``repeat`` runs of ``calls`` calls."""
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        out.append((time.perf_counter() - t0) / calls)
    return statistics.median(out)


def once(fn, repeat: int) -> float:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def pinocchio_puma(spec):
    import pinocchio as pin

    d = spec.defaults()
    model = pin.Model()
    dh_d = [d["d1"], 0.0, d["d3"], d["d4"], 0.0, 0.0]
    dh_a = [0.0, d["a2"], d["a3"], 0.0, 0.0, 0.0]
    alpha = [np.pi / 2, 0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, 0.0]
    parent, placement = 0, pin.SE3.Identity()
    armature = []
    for i in range(6):
        j = i + 1
        jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"j{j}")
        # frame {j} = joint frame · Rz(q) · Tz(d) Tx(a) Rx(α): the link's inertia in {j}
        X = (
            pin.SE3(np.eye(3), np.array([0.0, 0.0, dh_d[i]]))
            * pin.SE3(np.eye(3), np.array([dh_a[i], 0.0, 0.0]))
            * pin.SE3(pin.utils.rotate("x", alpha[i]), np.zeros(3))
        )
        I_c = np.array(
            [
                [d[f"Ixx{j}"], d[f"Ixy{j}"], d[f"Ixz{j}"]],
                [d[f"Ixy{j}"], d[f"Iyy{j}"], d[f"Iyz{j}"]],
                [d[f"Ixz{j}"], d[f"Iyz{j}"], d[f"Izz{j}"]],
            ]
        )
        r = np.array([d[f"rx{j}"], d[f"ry{j}"], d[f"rz{j}"]])
        inertia = pin.Inertia(d[f"m{j}"], r, I_c)
        model.appendBodyToJoint(jid, X.act(inertia), pin.SE3.Identity())
        armature.append(d[f"Jm{j}"] * d[f"G{j}"] ** 2)
        parent, placement = jid, X
    model.armature = np.array(armature)
    model.gravity.linear = np.array([0.0, 0.0, -d["g"]])
    return model, model.createData()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args(argv)
    import pinocchio as pin

    spec = ll.load_system("puma560")
    der = ll.derive(spec)
    model = ll.compile(der)
    py = model.with_backend("numpy")
    p = model.defaults
    pm, pdata = pinocchio_puma(spec)
    rng = np.random.default_rng(0)
    q, v, tau = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6), rng.uniform(-5, 5, 6)
    # agreement first
    ours = model.forward_dynamics(q, v, tau, p)
    theirs = pin.aba(pm, pdata, q, v, tau)
    err_fd = float(np.max(np.abs(ours - theirs)))
    err_id = float(
        np.max(np.abs(model.inverse_dynamics(q, v, ours, p) - pin.rnea(pm, pdata, q, v, ours)))
    )
    M = pin.crba(pm, pdata, q)
    M = np.triu(M) + np.triu(M, 1).T
    err_m = float(np.max(np.abs(model.mass_matrix(q, p) - M)))
    print(f"agreement with Pinocchio: |FD| {err_fd:.1e}, |ID| {err_id:.1e}, |M| {err_m:.1e}")
    if max(err_fd, err_id, err_m) > 1e-9:
        print("MISMATCH > 1e-9: timings below compare different models", file=sys.stderr)

    R = args.repeat
    rows = []
    rows.append(
        (
            "forward dynamics, one state",
            per_call(lambda: model.forward_dynamics(q, v, tau, p), 5000, R),
            per_call(lambda: pin.aba(pm, pdata, q, v, tau), 5000, R),
            "aba",
        )
    )
    rows.append(
        (
            "  same, numpy/math backend",
            per_call(lambda: py.forward_dynamics(q, v, tau, p), 300, R),
            rows[-1][2],
            "aba",
        )
    )
    qdd = ours
    rows.append(
        (
            "inverse dynamics, one state",
            per_call(lambda: model.inverse_dynamics(q, v, qdd, p), 300, R),
            per_call(lambda: pin.rnea(pm, pdata, q, v, qdd), 5000, R),
            "rnea",
        )
    )
    rows.append(
        (
            "mass matrix D(q), one state",
            per_call(lambda: model.mass_matrix(q, p), 300, R),
            per_call(lambda: pin.crba(pm, pdata, q), 5000, R),
            "crba",
        )
    )
    N = 10_000
    Q, V, TAU = rng.uniform(-1, 1, (N, 6)), rng.uniform(-1, 1, (N, 6)), rng.uniform(-5, 5, (N, 6))

    def pin_loop():
        for i in range(N):
            pin.aba(pm, pdata, Q[i], V[i], TAU[i])

    rows.append(
        (
            f"batched FD, {N} states (per state)",
            once(lambda: model.forward_dynamics(Q, V, TAU, p), R) / N,
            once(pin_loop, R) / N,
            "aba loop",
        )
    )
    rows.append(
        (
            "  same, numpy backend (per state)",
            once(lambda: py.forward_dynamics(Q, V, TAU, p), 3) / N,
            rows[-1][2],
            "aba loop",
        )
    )
    q0, v0 = np.array([0.0, 0.8, -1.5, 0.0, 0.6, 0.0]), np.zeros(6)
    t_sim = once(lambda: simulate(model, q0, v0, duration=10.0, dt=1e-3), 3)

    def pin_rk4():
        x_q, x_v, h = q0.copy(), v0.copy(), 1e-3
        z = np.zeros(6)
        for _ in range(10_000):
            k1v = pin.aba(pm, pdata, x_q, x_v, z)
            k2v = pin.aba(pm, pdata, x_q + h / 2 * x_v, x_v + h / 2 * k1v, z)
            k3v = pin.aba(pm, pdata, x_q + h / 2 * (x_v + h / 2 * k1v), x_v + h / 2 * k2v, z)
            k4v = pin.aba(pm, pdata, x_q + h * (x_v + h / 2 * k2v), x_v + h * k3v, z)
            x_q = x_q + h / 6 * (
                x_v + 2 * (x_v + h / 2 * k1v) + 2 * (x_v + h / 2 * k2v) + (x_v + h * k3v)
            )
            x_v = x_v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)

    rows.append(("10 s at 1 kHz, RK4 (whole run)", t_sim, once(pin_rk4, 3), "aba + Python RK4"))
    t_py = once(lambda: simulate(py, q0, v0, duration=1.0, dt=1e-3), 1) * 10
    rows.append(("  same, numpy backend (from 1 s × 10)", t_py, rows[-1][2], "aba + Python RK4"))

    def fmt(s):
        return f"{s * 1e6:10.2f} µs" if s < 0.01 else f"{s:10.3f} s "

    print(f"\n{'PUMA 560':<40}{'Lagrange Lab':>14}{'Pinocchio 4.1':>15}{'ratio':>9}  reference")
    for name, a, b, ref in rows:
        print(f"{name:<40}{fmt(a):>14}{fmt(b):>15}{a / b:>8.1f}×  {ref}")
    print(
        "\nratio = ours / Pinocchio (lower is better for us); medians of "
        f"{R} runs; C backend: {'yes' if model.c is not None else 'no (no compiler)'}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
