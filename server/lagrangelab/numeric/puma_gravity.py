"""The PUMA 560's gravity torques as numbers: the engine's g(q) and the lecture's abbreviated
form ``G2 = g1 C2 + g2 S23 + g3 S2 + g4 C23 + g5 (S23 C5 + C23 C4 S5)``, … with given
constants (see :mod:`lagrangelab.mechanics.puma_constants`).

Angles are the engine's (Corke's) ``q``; the abbreviated form is written in the lecture's,
``q_lecture = q − ANGLE_SHIFT``. Arrays may carry leading batch dimensions.

>>> import numpy as np
>>> G = abbreviated_gravity({"g1": -37.2, "g2": -8.44, "g3": 1.02, "g4": 0.249,
...                          "g5": -0.0282}, np.zeros(6))
>>> np.round(G, 3) + 0.0  # engine q = 0 is the lecture's q2 = q3 = −π: C2 = −1, C23 = 1
array([ 0.   , 37.449,  0.249,  0.   ,  0.   ,  0.   ])
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from functools import cache
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import sympy as sp

from ..mechanics.puma_constants import abbreviated_entries
from ..mechanics.puma_tables import ANGLE_SHIFT, GRAVITATIONAL, Q

if TYPE_CHECKING:
    from .model import CompiledModel, Params

__all__ = ["abbreviated_gravity", "gravity_sweep"]


@cache
def _kernel() -> Callable[..., list[Any]]:
    entries = abbreviated_entries()
    G = [sp.Integer(0)] + [entries[f"G{i}"] for i in range(2, 6)] + [sp.Integer(0)]
    consts = [sp.Symbol(n) for n in GRAVITATIONAL]
    fn: Callable[..., list[Any]] = sp.lambdify([Q, consts], G, modules="numpy", cse=True)
    return fn


def abbreviated_gravity(constants: Mapping[str, float], q: npt.ArrayLike) -> np.ndarray:
    """``(G1 … G6)`` of the abbreviated form at the engine's angles ``q`` (shape (..., 6))."""
    angles = np.asarray(q, float)
    shift = np.array([float(s) for s in ANGLE_SHIFT])
    ql = np.moveaxis(angles - shift, -1, 0)
    values = [float(constants[n]) for n in GRAVITATIONAL]
    out = _kernel()(list(ql), values)
    return np.stack([np.broadcast_to(np.asarray(x, float), ql.shape[1:]) for x in out], axis=-1)


def gravity_sweep(
    model: CompiledModel, q: npt.ArrayLike, params: Params, joint: int, points: int
) -> tuple[np.ndarray, np.ndarray]:
    """The engine's g along a sweep of joint ``joint`` (1-based) over [−π, π] with the other
    joints at ``q``: ``(angles (points,), g (points, 6))``."""
    angles = np.linspace(-np.pi, np.pi, points)
    Qs = np.repeat(np.asarray(q, float)[None, :], points, axis=0)
    Qs[:, joint - 1] = angles
    return angles, np.asarray(model.gravity(Qs, params), float)
