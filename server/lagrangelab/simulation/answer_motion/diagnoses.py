"""The difference read in sentences: a flipped restoring term, a moved rest pose, a D
that is not symmetric or not positive definite, energy not conserved, a motion that stops
or parts from the true one (:func:`diagnose`).
"""

from __future__ import annotations

import math

import numpy as np

from .job import MotionJob
from .models import AnswerModel, Surgery, TrueSystem
from .runs import Run, parting, wrap
from .words import fmt, pose_text, tex

__all__ = ["ENERGY_TOLERANCE", "diagnose"]

ENERGY_TOLERANCE = 0.02
"""Relative change of the true energy along a motion above which it is called not
conserved (the true model keeps it to ~1e-8 at this step)."""


def _rest_accel(accel, system, u, p):
    return lambda q: accel(q, np.zeros(system.n), u, p)


def _jacobian(fun, q: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    f0 = fun(q)
    J = np.empty((len(f0), len(q)))
    for j in range(len(q)):
        dq = np.zeros(len(q))
        dq[j] = eps
        J[:, j] = (fun(q + dq) - fun(q - dq)) / (2 * eps)
    return J


def _newton(fun, q: np.ndarray, iterations: int = 30) -> np.ndarray | None:
    """A root of ``fun`` near ``q`` (None if Newton does not settle)."""
    q = np.array(q, float)
    try:
        with np.errstate(all="raise"):
            for _ in range(iterations):
                f = fun(q)
                if np.max(np.abs(f)) < 1e-10:
                    return q
                step = np.linalg.lstsq(_jacobian(fun, q), -f, rcond=None)[0]
                if np.max(np.abs(step)) > 1.0:
                    step *= 1.0 / np.max(np.abs(step))
                q = q + step
            return q if np.max(np.abs(fun(q))) < 1e-8 else None
    except (np.linalg.LinAlgError, FloatingPointError, ArithmeticError, ValueError):
        return None


def _rest_near(fun, qe: np.ndarray, system: TrueSystem) -> np.ndarray | None:
    """The root of ``fun`` nearest to ``qe``, by Newton from it and from two poses beside
    it (a root of cos θ is not reached from θ = 0, where its slope vanishes)."""
    found = []
    for offset in (0.0, 0.3, -0.3):
        r = _newton(fun, qe + offset)
        if r is not None:
            found.append(r)
        if offset == 0.0 and r is not None:
            break
    if not found:
        return None
    return min(found, key=lambda r: float(np.max(np.abs(wrap(r - qe, system)))))


def _equilibria(system: TrueSystem, u, p, q0) -> list[np.ndarray]:
    """Rest poses of the true model (q̈ = 0 at q̇ = 0) found by Newton from the start pose
    and the poses with every angle at 0 or π (at most 16 seeds)."""
    fun = _rest_accel(system.accel, system, u, p)
    seeds = [np.array(q0, float), np.zeros(system.n)]
    # every angle at 0 or π: 2^k seeds, so only for small systems (a PUMA's Newton runs
    # would cost more than the motion)
    angles = [i for i, c in enumerate(system.spec.coordinates) if c.unit == "rad"]
    angles = angles if len(angles) <= 3 else []
    for mask in range(1, 2 ** len(angles)):
        s = np.array(q0, float)
        for b, i in enumerate(angles):
            s[i] = math.pi if mask >> b & 1 else 0.0
        seeds.append(s)
    found: list[np.ndarray] = []
    for s in seeds:
        r = _newton(fun, s)
        if r is None:
            continue
        r = wrap(r, system)
        if all(np.max(np.abs(wrap(r - f, system))) > 1e-4 for f in found):
            found.append(r)
    # a pose the system rests at (stable) reads better than one it balances on
    return sorted(found, key=lambda r: _stable(system.accel, system, u, p, r) is not True)


def _stable(accel, system, u, p, q) -> bool | None:
    """Whether the rest pose q is stable for ``accel`` (every eigenvalue of ∂q̈/∂q is
    negative: it swings), unstable (one is positive: it falls away), or None (neither)."""
    try:
        with np.errstate(all="raise"):
            lam = np.linalg.eigvals(_jacobian(_rest_accel(accel, system, u, p), q))
    except (np.linalg.LinAlgError, FloatingPointError, ArithmeticError, ValueError):
        return None
    scale = max(1e-9, float(np.max(np.abs(lam))))
    if np.all(lam.real < -1e-6 * scale):
        return True
    if np.any(lam.real > 1e-6 * scale):
        return False
    return None


def diagnose(
    job: MotionJob,
    system: TrueSystem,
    answer: AnswerModel,
    surgery: Surgery,
    true: Run,
    mine: Run,
    u: np.ndarray,
    p: np.ndarray,
    same: bool,
) -> tuple[list[dict[str, str]], float | None]:
    latex = job.latex_names
    out: list[dict[str, str]] = []

    def say(kind: str, message: str) -> None:
        out.append({"kind": kind, "message": message})

    dq, limits, over = parting(system, true, mine)
    diverges_at = float(mine.t[over[0]]) if len(over) else None
    if same:
        largest = float(np.max(dq)) if dq.size else 0.0
        say(
            "same",
            f"Your answer makes the same model as the true one: the two move as one (the "
            f"largest difference over {fmt(job.duration)} s is {largest:.1e}).",
        )
        return out, None

    # the pull at rest: the sign of the restoring (gravity) term
    rest = _rest_accel(system.accel, system, u, p)
    rest_mine = _rest_accel(answer.accel, system, u, p)
    equilibria = _equilibria(system, u, p, job.q0)
    flipped = False
    # the pose nearest the start first: the one whose story the motion tells
    near = sorted(equilibria, key=lambda r: float(np.max(np.abs(wrap(r - job.q0, system)))))
    for qe in near:
        try:
            if np.max(np.abs(rest_mine(qe))) > 1e-6 * (1 + np.max(np.abs(rest(qe + 0.1)))):
                continue
        except (np.linalg.LinAlgError, ArithmeticError, ValueError):
            continue
        st_true = _stable(system.accel, system, u, p, qe)
        st_mine = _stable(answer.accel, system, u, p, qe)
        if st_true is None or st_mine is None or st_true == st_mine:
            continue
        pose = pose_text(system, qe, latex)
        if st_true:
            say(
                "restoring",
                f"At {pose}, where the true system rests and swings about, yours falls away: "
                "the sign of the restoring (gravity) term is flipped.",
            )
        else:
            say(
                "restoring",
                f"With your answer the system swings about {pose}, the pose the true one "
                "falls away from — it falls up: the sign of the restoring (gravity) term is "
                "flipped.",
            )
        flipped = True
        break
    if not equilibria and not flipped:
        try:
            a_t, a_s = rest(np.array(job.q0, float)), rest_mine(np.array(job.q0, float))
        except (np.linalg.LinAlgError, ArithmeticError, ValueError):
            a_t = a_s = None
        if a_t is not None and np.linalg.norm(a_t) > 1e-9:
            cos = float(a_t @ a_s) / (np.linalg.norm(a_t) * max(np.linalg.norm(a_s), 1e-300))
            if cos < -0.5:
                j = int(np.argmax(np.abs(a_t)))
                name = tex(system.a[j].name, latex)
                say(
                    "restoring",
                    f"With your answer the system falls up: at rest your {name} is "
                    f"{fmt(a_s[j])} where the true one is {fmt(a_t[j])} — the sign of the "
                    "gravity term is flipped.",
                )
                flipped = True

    # the rest pose: where the student's model is at rest near a true one
    for qe in equilibria:
        if flipped:
            break
        found = _rest_near(rest_mine, qe, system)
        if found is None:
            say(
                "equilibrium",
                f"Your model has no rest pose near {pose_text(system, qe, latex)}, where the true "
                "one can rest: its gravity term does not vanish there.",
            )
            break
        shift = wrap(found - qe, system)
        moved = [i for i in range(system.n) if abs(shift[i]) > 0.05]
        if moved:
            say(
                "equilibrium",
                f"Your model rests at {pose_text(system, wrap(found, system), latex, moved)}, the "
                f"true one at {pose_text(system, qe, latex, moved)}: the pose where your gravity "
                "term vanishes has moved.",
            )
            break

    # D symmetric and positive definite along the run
    if surgery.asymmetric:
        say(
            "mass-matrix",
            f"Your D(q) is not symmetric ({surgery.asymmetric}): no kinetic "
            "energy ½ q̇ᵀ D q̇ has such a D.",
        )
    if surgery.lagrangian:
        rng = np.random.default_rng(3)
        poses = list(mine.q) + [
            np.asarray(job.q0) + rng.uniform(-math.pi, math.pi, system.n) for _ in range(20)
        ]
        for q in poses:
            try:
                M = answer.mass(q, np.zeros(system.n), u, p)
                lam = np.linalg.eigvalsh((M + M.T) / 2)
            except (np.linalg.LinAlgError, ArithmeticError, ValueError):
                continue
            if lam[0] <= 1e-9 * max(1.0, abs(lam[-1])):
                where = pose_text(system, wrap(q, system), latex)
                say(
                    "mass-matrix",
                    f"Your D(q) is not positive definite at {where}"
                    f" (an eigenvalue is {fmt(lam[0])}): no physical system has that — its "
                    "kinetic energy could be negative.",
                )
                break

    # energy: the true model keeps T + V (minus the inputs' work); does the answer's?
    scale = max(abs(true.energy[0]), _max_kinetic(system, true, p), 1e-9)
    true_drift = float(np.max(np.abs(true.energy - true.energy[0]))) / scale
    rel = (mine.energy - mine.energy[0]) / scale
    if true_drift < 1e-4 and len(rel) > 1 and np.max(np.abs(rel)) > ENERGY_TOLERANCE:
        j = int(np.argmax(np.abs(rel)))
        if abs(rel[-1]) < 0.5 * abs(rel[j]):  # it comes back: an exchange, not a drift
            change = f"swings by up to {abs(rel[j]) * 100:.0f} % (at {fmt(mine.t[j])} s)"
        else:
            verb = "grows" if rel[-1] > 0 else "falls"
            change = f"{verb} by {abs(rel[-1]) * 100:.0f} % in {fmt(mine.t[-1])} s"
        say(
            "energy",
            f"Your answer does not conserve energy: the total T + V {change}, where the "
            "true model keeps it constant.",
        )

    if mine.stopped:
        why = (
            "its equations became singular (no acceleration follows from them)"
            if mine.stopped == "singular"
            else "its state ran away to infinity"
        )
        say("stopped", f"Your model's motion stops at t = {fmt(mine.stopped_at or 0.0)} s: {why}.")
    if diverges_at is not None:
        j = int(np.argmax(dq[over[0]] / limits))
        unit = "rad" if system.spec.coordinates[j].unit == "rad" else "of the true motion's range"
        limit = "0.1 rad" if unit == "rad" else "10 % of the true motion's range"
        say(
            "divergence",
            f"Your motion leaves the true one after {fmt(diverges_at)} s: "
            f"{tex(system.q[j].name, latex)} differs by more than {limit}.",
        )
    if not out:
        largest = float(np.max(dq)) if dq.size else 0.0
        say(
            "hidden",
            f"Over this run your model moves as the true one (the largest difference is "
            f"{largest:.1e}), yet it is a different model: the terms you changed do not "
            "act on this motion. Try another start state.",
        )
    return out, diverges_at


def _max_kinetic(system: TrueSystem, run: Run, p) -> float:
    return max(system.kinetic(q, v, p) for q, v in zip(run.q, run.v, strict=True))
