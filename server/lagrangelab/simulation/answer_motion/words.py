"""How the sentences about a motion name things: a symbol as inline math, a number to
three figures, a pose (``θ = 3.14, x = 0.2``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from .models import TrueSystem

__all__ = ["fmt", "pose_text", "tex"]


def tex(name: str, latex: Mapping[str, str]) -> str:
    return f"${latex.get(name, name)}$"


def fmt(x: float) -> str:
    return f"{x:.3g}"


def pose_text(system: TrueSystem, q: np.ndarray, latex, only: Sequence[int] | None = None) -> str:
    """``θ = 3.14, x = 0.2`` (angles in (−π, π], so the hanging pose reads as π)."""
    idx = range(system.n) if only is None else only
    shown = [
        math.pi if c.unit == "rad" and abs(x + math.pi) < 1e-9 else x
        for x, c in zip(q, system.spec.coordinates, strict=True)
    ]
    return ", ".join(f"{tex(system.q[i].name, latex)} = {fmt(shown[i])}" for i in idx)
