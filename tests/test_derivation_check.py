"""The live derivation check: the Euler–Lagrange residual |D q̈ + C q̇ + g − τ| along a
session's running motion, with q̈ from the integrator's velocities (not from the forward
dynamics it integrates) — small next to the terms for the true model, large for a
perturbed one."""

from __future__ import annotations

import numpy as np
import pytest

import lagrangelab as ll
from lagrangelab.simulation.derivation_check import checks_derivation, euler_lagrange_residual
from lagrangelab.simulation.session import EL_EVERY, Session


def _model(system_id: str):
    return ll.compile(ll.derive(ll.load_system(system_id)))


def _frames(s: Session, n: int) -> list[tuple]:
    """n display frames of 1/60 s: the integrator's state before and after each."""
    out = []
    for _ in range(n):
        before = (s.q.copy(), s.v.copy(), s.t)
        s.advance(1 / 60)
        out.append((*before, s.q.copy(), s.v.copy(), s.t))
    return out


@pytest.mark.parametrize(
    ("system_id", "q0", "qd0", "input"),
    [
        ("inverted_pendulum", [0.3], [0.0], None),
        ("planar_elbow", [0.6, 0.4], [0.5, -1.0], None),
        ("cartpole", [0.0, 0.2], [0.0, 0.0], {"type": "constant", "values": [2.0]}),
    ],
)
def test_the_running_motion_satisfies_the_derived_equation(system_id, q0, qd0, input):
    s = Session("x", _model(system_id), q0=q0, qd0=qd0, input=input)
    assert checks_derivation(s.model)
    shown = []
    for _ in range(4 * EL_EVERY):
        s.advance(1 / 60)
        snap = s.snapshot()
        shown.append((snap["el_residual"], snap["el_scale"]))
    assert all(r is not None for r, _ in shown)
    worst = max(r / scale for r, scale in shown)
    assert worst < 1e-3, worst  # the discretisation of one 1/60 s frame, not more
    assert min(scale for _, scale in shown) > 0.1  # terms of real size were balanced


def test_a_perturbed_model_leaves_a_large_residual():
    # the states of the true elbow arm, read against models whose g or m2 is 20 % off
    model = _model("planar_elbow")
    s = Session("x", model, q0=[0.6, 0.4], qd0=[0.5, -1.0])
    frames = _frames(s, 30)
    zero = np.zeros(model.n)
    p = s.p

    def worst(params) -> float:
        return max(
            euler_lagrange_residual(model, params, q0, v0, q1, v1, t1 - t0, zero)["relative"]
            for q0, v0, t0, q1, v1, t1 in frames
        )

    true = worst(p)
    names = [q.name for q in s.spec.parameters]
    for name in ("g", "m2"):
        off = p.copy()
        off[names.index(name)] *= 1.2
        assert worst(off) > 20 * true and worst(off) > 1e-2, (name, worst(off), true)
    assert true < 1e-3


def test_no_residual_where_the_motion_is_not_the_integrators_or_the_form_is_another():
    s = Session("x", _model("inverted_pendulum"), q0=[0.3], running=False)
    assert s.snapshot()["el_residual"] is None  # paused: nothing integrated
    free = Session("y", _model("free_body"))
    assert not checks_derivation(free.model)
    free.advance(1 / 60)
    assert free.snapshot()["el_residual"] is None
