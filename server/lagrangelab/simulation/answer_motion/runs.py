"""The motions: both models integrated by the same fixed-step RK4 (:func:`simulate`),
where the two part (:func:`parting`), and whether they are the same model at all
(:func:`same_model`, :func:`parameters_that_tell`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .models import AnswerModel, Surgery, TrueSystem

__all__ = [
    "SAME_TOLERANCE",
    "Run",
    "coincide",
    "parameters_that_tell",
    "parting",
    "same_model",
    "simulate",
    "wrap",
]

SAME_TOLERANCE = 1e-8
"""Relative difference of the accelerations at random states below which two models
are the same model."""


@dataclass
class Run:
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    energy: np.ndarray
    stopped: str | None = None
    stopped_at: float | None = None


def simulate(
    accel, system: TrueSystem, q0, v0, u, p, duration: float, steps: int, every: int
) -> Run:
    """Fixed-step RK4 of ``q̈ = accel(q, q̇, u, p)``; the true energy (minus the true
    inputs' work) at every ``every``-th step. Stops, saying why, on a singular M, a
    non-finite or runaway state."""
    h = duration / steps
    q, v = np.array(q0, float), np.array(v0, float)
    ts, qs, vs, es = [0.0], [q.copy()], [v.copy()], [system.energy(q, v, p)]
    work, power = 0.0, float(system.force(q, u, p) @ v)

    def f(q, v):
        return v, accel(q, v, u, p)

    stopped, at = None, None
    for k in range(1, steps + 1):
        try:
            with np.errstate(all="raise"):
                k1q, k1v = f(q, v)
                k2q, k2v = f(q + h / 2 * k1q, v + h / 2 * k1v)
                k3q, k3v = f(q + h / 2 * k2q, v + h / 2 * k2v)
                k4q, k4v = f(q + h * k3q, v + h * k3v)
                q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
                v = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
                if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
                    raise FloatingPointError
                if np.max(np.abs(v)) > 1e4 or np.max(np.abs(q)) > 1e6:
                    stopped, at = "runaway", (k - 1) * h
                    break
                p_new = float(system.force(q, u, p) @ v)
                work += h * (power + p_new) / 2
                power = p_new
                if k % every == 0 or k == steps:
                    e = system.energy(q, v, p) - work
        except np.linalg.LinAlgError:
            stopped, at = "singular", (k - 1) * h
            break
        except (FloatingPointError, ArithmeticError, ValueError):
            stopped, at = "runaway", (k - 1) * h
            break
        if k % every == 0 or k == steps:
            ts.append(k * h)
            qs.append(q.copy())
            vs.append(v.copy())
            es.append(e)
    return Run(np.array(ts), np.array(qs), np.array(vs), np.array(es), stopped, at)


def wrap(dq: np.ndarray, system: TrueSystem) -> np.ndarray:
    """Differences of angles taken modulo 2π (a full turn is the same pose)."""
    out = np.array(dq, float)
    for i, c in enumerate(system.spec.coordinates):
        if c.unit == "rad":
            out[..., i] = (out[..., i] + math.pi) % (2 * math.pi) - math.pi
    return out


def parting(system: TrueSystem, true: Run, mine: Run):
    """|Δq| along the run, the limits at which the motions part (0.1 rad, or 10 % of the
    true motion's range of a length), and the samples beyond them."""
    k = len(mine.t)
    dq = np.abs(wrap(mine.q - true.q[:k], system))
    excursion = np.ptp(true.q, axis=0)
    limits = np.array(
        [
            0.1 if c.unit == "rad" else max(0.1 * excursion[i], 1e-2)
            for i, c in enumerate(system.spec.coordinates)
        ]
    )
    return dq, limits, np.nonzero(np.any(dq > limits, axis=1))[0]


def coincide(system: TrueSystem, a: Run, b: Run) -> bool:
    """Whether the two motions stay together (never part, never stop)."""
    return len(a.t) == len(b.t) and not len(parting(system, a, b)[2])


def parameters_that_tell(
    system: TrueSystem, answer: AnswerModel, surgery: Surgery, u, p, q0
) -> list[int]:
    """The parameters whose value, changed alone (× 1.37), makes the answer's model
    differ from the true one — the answer coincides only at the lesson's values. Only
    the parameters the surgery touches are tried, and only if changing all of them at
    once tells the models apart."""
    used = set().union(
        *(e.free_symbols for e in (surgery.dM, surgery.dr)),
        *(row.free_symbols | rest.free_symbols for row, rest in surgery.rows.values()),
        *(e.free_symbols for e in surgery.qdd.values()),
    )
    if surgery.rows or surgery.qdd:  # the answer replaces what the true model's params shape
        used |= set(system.p)
    candidates = [i for i, s in enumerate(system.p) if s in used]
    if not candidates:
        return []
    rng = np.random.default_rng(5)
    moved = np.array(p, float)
    for i in candidates:
        moved[i] = moved[i] * rng.uniform(1.2, 1.6) if moved[i] else 0.7
    if same_model(system, answer, u, moved, q0):
        return []
    out = []
    for i in candidates:
        other = np.array(p, float)
        other[i] = other[i] * 1.37 if other[i] else 0.7
        if not same_model(system, answer, u, other, q0):
            out.append(i)
    return out


def same_model(system: TrueSystem, answer: AnswerModel, u, p, q0, *, free: bool = False) -> bool:
    """Whether the two models give the same accelerations at random states (then the
    answer is the true model in another form); ``free``: with the inputs ``u`` only (the
    free motion's model), else with random inputs too."""
    rng = np.random.default_rng(11)
    for k in range(8):
        q = np.asarray(q0, float) + rng.uniform(-1.0, 1.0, system.n)
        v = rng.uniform(-2.0, 2.0, system.n)
        uu = u if free or k % 2 == 0 else rng.uniform(-2.0, 2.0, system.m)
        try:
            a_t, a_s = system.accel(q, v, uu, p), answer.accel(q, v, uu, p)
        except (np.linalg.LinAlgError, ArithmeticError, ValueError):
            return False
        if np.max(np.abs(a_t - a_s)) > SAME_TOLERANCE * (1 + np.max(np.abs(a_t))):
            return False
    return True
