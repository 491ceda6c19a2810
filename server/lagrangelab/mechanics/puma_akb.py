"""AKB's own link data (modified DH, ``akb86_modified_dh`` in the data file), as a chain
and as values of the engine's ``puma560`` parameters, carried through the link frames.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import sympy as sp

from .kinematics import Chain, Link, ModifiedDH, link_frames
from .puma_tables import Q

__all__ = ["FRAME_SHIFT", "akb_chain", "akb_names_values", "akb_parameters"]

# the frame map of akb_parameters turns the base by π (q1 + π) as well as q2, q3
FRAME_SHIFT = (sp.pi, sp.pi, sp.pi, 0, 0, 0)


# --- AKB's own parameter set, in the engine's frames ----------------------------------------
def _num(x: float) -> sp.Rational:
    return sp.Rational(repr(float(x)))


def akb_chain(data: Mapping[str, Any]) -> Chain:
    """AKB's modified-DH PUMA (lecture angles), numeric link data from ``akb86_modified_dh``."""
    rows = data["akb86_modified_dh"]
    links = []
    for i in range(6):
        alpha = sp.nsimplify(rows["alpha"][i] / math.pi) * sp.pi
        Ixx, Iyy, Izz, Ixy, Iyz, Ixz = (_num(v) for v in rows["I"][i])
        inertia = sp.Matrix([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])
        links.append(
            Link.of(
                ModifiedDH(alpha=alpha, a=_num(rows["a"][i]), d=_num(rows["d"][i])),
                "R",
                _num(rows["m"][i]),
                tuple(_num(v) for v in rows["r"][i]),
                inertia,
                _num(rows["Jm"][i]) * _num(rows["G"][i]) ** 2,
            )
        )
    return Chain(Q, tuple(links))


def akb_parameters(
    engine_chain: Chain, data: Mapping[str, Any], defaults: Mapping[str, float]
) -> tuple[dict[str, float], list[sp.Matrix]]:
    """AKB's link data as values of the engine's parameters (``puma560`` names).

    The lengths are AKB's (``d3 = d2ᴬ + d3ᴬ``, ``d4 = d4ᴬ``, ``a3 = −a3ᴬ``); each link's COM
    and inertia tensor are carried from AKB's frame {i} into Corke's frame {i} by the
    constant transform between the two frames of the same link,
    ``T = T_world_corke_i⁻¹ T_world_akb_i`` (evaluated where both chains coincide).
    Returns ``(values, transforms)``.
    """
    rows = data["akb86_modified_dh"]
    values = dict(defaults)
    values.update(
        {
            "a2": float(rows["a"][2]),
            "a3": -float(rows["a"][3]),
            "d3": float(rows["d"][1]) + float(rows["d"][2]),
            "d4": float(rows["d"][3]),
        }
    )
    # AKB's base frame sits at the shoulder: compare with Corke's at d1 = 0
    lengths = {sp.Symbol(k): _num(values[k]) for k in ("a2", "a3", "d3", "d4")}
    lengths[sp.Symbol("d1")] = sp.Integer(0)
    akb = akb_chain(data)
    at_a = {q: 0 for q in Q}
    at_c = {q: s for q, s in zip(Q, FRAME_SHIFT, strict=True)}
    transforms = []
    for i, (Fc, Fa) in enumerate(zip(link_frames(engine_chain), link_frames(akb), strict=True)):
        Tc = sp.Matrix(Fc).xreplace(lengths).xreplace(at_c)
        Ta = sp.Matrix(Fa).xreplace(at_a)
        T = (Tc.inv() * Ta).applyfunc(sp.nsimplify)
        R, p = T[:3, :3], T[:3, 3]
        r_a = sp.Matrix([_num(v) for v in rows["r"][i]])
        r_c = R * r_a + p
        Ixx, Iyy, Izz, Ixy, Iyz, Ixz = (_num(v) for v in rows["I"][i])
        I_a = sp.Matrix([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])
        I_c = R * I_a * R.T
        k = i + 1
        values[f"m{k}"] = float(rows["m"][i])
        for ax, v in zip("xyz", r_c, strict=True):
            values[f"r{ax}{k}"] = float(v)
        for key, (r, c) in {
            "Ixx": (0, 0),
            "Iyy": (1, 1),
            "Izz": (2, 2),
            "Ixy": (0, 1),
            "Iyz": (1, 2),
            "Ixz": (0, 2),
        }.items():
            values[f"{key}{k}"] = float(I_c[r, c])
        values[f"Jm{k}"] = float(rows["Jm"][i])
        values[f"G{k}"] = float(rows["G"][i])
        transforms.append(T)
    return values, transforms


def akb_names_values(data: Mapping[str, Any], g: float) -> dict[str, float]:
    """AKB's own parameters under AKB's names (for evaluating the printed formulas)."""
    rows = data["akb86_modified_dh"]
    out = {"g": g}
    for i in range(6):
        k = i + 1
        out[f"m{k}"] = rows["m"][i]
        out[f"d{k}"] = rows["d"][i]
        out[f"a{k}"] = rows["a"][i] if k in (2, 3) else 0.0
        for ax, v in zip("xyz", rows["r"][i], strict=True):
            out[f"r{ax}{k}"] = v
        for key, v in zip(("Ixx", "Iyy", "Izz", "Ixy", "Iyz", "Ixz"), rows["I"][i], strict=True):
            out[f"{key}{k}"] = v
    out["a2"], out["a3"] = rows["a"][2], rows["a"][3]
    return out
