"""The PUMA 560's Coriolis constants b_ijk as numbers, beside the lecture's Table A5.

AKB (the lecture's Tables A4–A5) split the velocity terms of ``D q̈ + C(q, q̇) q̇ + g = τ``
into products of two different rates and squares of one::

    C(q, q̇) q̇ = B(q) [q̇q̇] + C_A(q) [q̇²],   [q̇q̇] = (q̇1q̇2, q̇1q̇3, …, q̇5q̇6),
    b_ijk = Γ_ijk + Γ_ikj = ∂d_ij/∂q_k + ∂d_ik/∂q_j − ∂d_jk/∂q_i   (j < k),
    c_ij  = Γ_ijj,

with MLS's Christoffel symbols ``Γ_ijk = ½(∂d_ij/∂q_k + ∂d_ik/∂q_j − ∂d_jk/∂q_i)`` (the
engine's ``christoffel`` kernel holds Spong's ``c_jki = Γ_ijk``). The lecture's first entry
fixes this convention: its ``b112 = 2{−I3 SC2 + …}`` is ``∂a11/∂q2``.

Each numeric line of Table A5 (:data:`~lagrangelab.mechanics.puma_tables.PRINTED_B`)
is a sum of printed constants times trigonometric products. The engine's constants for
the same products are a least-squares fit of its b_ijk over a uniform grid of poses; on
that grid the fit is the exact projection onto the printed products (the grid integrates
every product of two of the arm's trigonometric terms exactly), so a term the printed line
leaves out does not leak into a fitted constant. Angles: the engine's ``q`` is the
lecture's plus :data:`~lagrangelab.mechanics.puma_tables.ANGLE_SHIFT`; velocities are
the same in both.

>>> PAIRS[:3], len(PAIRS)
(((1, 2), (1, 3), (1, 4)), 15)
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import sympy as sp

from ..mechanics.puma_tables import ANGLE_SHIFT, PRINTED_B, PrintedCoriolis, Q, akb_term

if TYPE_CHECKING:
    from .model import CompiledModel, Params

__all__ = [
    "PAIRS",
    "CoriolisRow",
    "coriolis_comparison",
    "coriolis_split",
    "lecture_grid",
    "velocity_products",
]

PAIRS = tuple((j, k) for j in range(1, 7) for k in range(j + 1, 7))
"""The 15 rate products (j, k), j < k, 1-based, in AKB's order of [q̇q̇]."""

GRID_POINTS = 10  # per angle: exact for trigonometric products up to degree 9 in one angle


def coriolis_split(
    model: CompiledModel, q: npt.ArrayLike, params: Params = None
) -> tuple[np.ndarray, np.ndarray]:
    """``(B, C_A)`` at the engine's angles ``q`` (shape (..., 6)): ``B[..., i, p]`` is
    ``b_i,jk`` for ``(j, k) = PAIRS[p]`` (shape (..., 6, 15)), ``C_A[..., i, j] = c_ij``
    (shape (..., 6, 6)), so that ``C(q, q̇) q̇ = B [q̇q̇] + C_A [q̇²]``."""
    c = model.christoffel(q, params)  # Spong's c[j, k, i]: q̇_j q̇_k in τ_i, symmetric in j, k
    B = np.stack([c[..., j - 1, k - 1, :] + c[..., k - 1, j - 1, :] for j, k in PAIRS], -1)
    CA = np.diagonal(c, axis1=-3, axis2=-2)  # c[j, j, i] → [i, j] (diagonal axis last)
    return B, CA


def velocity_products(qd_in: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """``([q̇q̇], [q̇²])``: the 15 products ``q̇_j q̇_k`` (j < k) and the 6 squares."""
    qd = np.asarray(qd_in, float)
    pairs = np.stack([qd[..., j - 1] * qd[..., k - 1] for j, k in PAIRS], -1)
    return pairs, qd**2


def lecture_grid(points: int = GRID_POINTS) -> np.ndarray:
    """A uniform grid of the lecture's angles: q2 … q5 over [0, 2π) (``points`` each), q1 =
    q6 = 0 — neither enters D when link 6 is symmetric (test_puma_constants checks it)."""
    g = np.linspace(0.0, 2 * np.pi, points, endpoint=False)
    return np.array([(0.0, *x, 0.0) for x in itertools.product(g, g, g, g)])


@cache
def _term_kernel(factors: tuple[tuple[str, ...], ...]) -> Callable[..., list[Any]]:
    fn: Callable[..., list[Any]] = sp.lambdify([Q], [akb_term(f) for f in factors], "numpy")
    return fn


def _design(line: PrintedCoriolis, ql: np.ndarray) -> np.ndarray:
    cols = _term_kernel(tuple(t.factors for t in line.terms))(list(ql.T))
    return np.stack([np.broadcast_to(np.asarray(c, float), ql.shape[:1]) for c in cols], 1)


@dataclass(frozen=True)
class CoriolisRow:
    """One printed constant of Table A5 beside the engine's."""

    label: str  # the transcript's label of the line
    entry: str  # the b_ijk the line is (best match with the engine), e.g. "b112"
    distance: float  # ‖printed line − engine's b‖ / ‖printed line‖ on the grid (AKB's data)
    runner_up: tuple[str, float]  # the next-best entry and its distance
    term: str  # the printed term
    factors: tuple[str, ...]
    garbled: str
    printed: float
    number: str  # the printed number as the transcript has it ("0.60": its digits count)
    rounding: float  # half a unit of the printed last digit
    engine: float  # fitted from the engine's (Corke's) link data
    akb: float  # fitted from AKB's own link data (carried into the engine's frames)
    verdict_engine: str  # agrees | differs (beyond the printed rounding)
    verdict_akb: str
    left_out: float  # what the printed products miss of b (AKB's data): relative rms


def _fit(A: np.ndarray, y: np.ndarray) -> np.ndarray:
    x: np.ndarray = np.linalg.lstsq(A, y, rcond=None)[0]
    return x


def identify(line: PrintedCoriolis, B: np.ndarray, ql: np.ndarray) -> list[tuple[str, float]]:
    """Every b_ijk of ``B`` (on the grid ``ql``) by its distance from the printed line,
    nearest first: ``‖A x_printed − b‖ / ‖A x_printed‖``."""
    A = _design(line, ql)
    printed = A @ np.array([t.value for t in line.terms])
    scale = np.linalg.norm(printed)
    out = []
    for i in range(6):
        for p, (j, k) in enumerate(PAIRS):
            out.append((f"b{i + 1}{j}{k}", float(np.linalg.norm(printed - B[:, i, p]) / scale)))
    out.sort(key=lambda t: t[1])
    return out


def _column(B: np.ndarray, entry: str) -> np.ndarray:
    i, j, k = (int(c) for c in entry[1:])
    return B[:, i - 1, PAIRS.index((j, k))]


def coriolis_comparison(
    model: CompiledModel, engine_params: Mapping[str, float], akb_params: Mapping[str, float]
) -> list[CoriolisRow]:
    """Every printed constant of Table A5's numeric lines, with the engine's constant for
    the same trigonometric product (both parameter sets) and the verdict: ``differs`` when
    the fitted constant is outside the printed number's rounding."""
    ql = lecture_grid()
    shift = np.array([float(s) for s in ANGLE_SHIFT])
    B_engine, _ = coriolis_split(model, ql + shift, model.params_array(engine_params))
    B_akb, _ = coriolis_split(model, ql + shift, model.params_array(akb_params))
    rows = []
    for line in PRINTED_B:
        ranked = identify(line, B_akb, ql)
        entry, distance = ranked[0]
        A = _design(line, ql)
        y_e, y_a = _column(B_engine, entry), _column(B_akb, entry)
        x_e, x_a = _fit(A, y_e), _fit(A, y_a)
        left_out = float(np.linalg.norm(A @ x_a - y_a) / np.linalg.norm(y_a))
        for t, e, a in zip(line.terms, x_e, x_a, strict=True):
            tol = t.rounding * (1 + 1e-9)
            rows.append(
                CoriolisRow(
                    line.label,
                    entry,
                    distance,
                    ranked[1],
                    t.printed,
                    t.factors,
                    t.garbled,
                    t.value,
                    t.number,
                    t.rounding,
                    float(e),
                    float(a),
                    "agrees" if abs(e - t.value) <= tol else "differs",
                    "agrees" if abs(a - t.value) <= tol else "differs",
                    left_out,
                )
            )
    return rows
