"""Recursive Newton–Euler inverse dynamics of a serial chain, numerically (numpy).

The second method: it never forms D, C or g. For given joint positions, velocities and
accelerations it propagates velocities and accelerations from the base to the tip and
forces and moments from the tip back to the base (Spong 7.5, Craig 6.5, Featherstone's
RNEA), all in world coordinates:

* forward, link i turning about the axis ``z_i`` through ``o_i``::

      ω_i = ω_{i-1} + z_i q̇_i                    α_i = α_{i-1} + z_i q̈_i + ω_{i-1} × z_i q̇_i
      a_{o_i} = a_{c,i-1} + α_{i-1} × (o_i − c_{i-1}) + ω_{i-1} × (ω_{i-1} × (o_i − c_{i-1}))
      a_{c,i} = a_{o_i} + α_i × (c_i − o_i) + ω_i × (ω_i × (c_i − o_i))

  (prismatic: ω, α unchanged and ``a_{c,i}`` gains ``2 ω_{i-1} × z_i q̇_i + z_i q̈_i``).
  Gravity enters as an upward acceleration of the base, ``a_base = −g⃗`` (Craig 6.5).
* backward, with ``F_i = m_i a_{c,i}``, ``N_i = I_i α_i + ω_i × I_i ω_i`` (``I_i = R I Rᵀ``)::

      f_i = F_i + f_{i+1}
      n_i = N_i + n_{i+1} + (o_{i+1} − o_i) × f_{i+1} + (c_i − o_i) × F_i   (about o_i)
      τ_i = z_i · n_i  (revolute)   or   z_i · f_i  (prismatic),   plus  J_{a,i} q̈_i

  where ``J_{a,i}`` is the link's armature (``J_m G²``, added to D's diagonal).

The kinematics (DH, modified DH, PoE) are evaluated here in float64 from the chain's
description, independently of the sympy Jacobians, so comparing τ with
``D q̈ + C q̇ + g`` from :func:`~.lagrange.derive` is a real test.

>>> import sympy as sp
>>> from lagrangelab.mechanics.kinematics import DH, Chain, Link
>>> q, l, m = sp.symbols("q l m")
>>> pendulum = Chain((q,), (Link.of(DH(a=l), mass=m, com=(0, 0, 0)),))   # point mass at the tip
>>> nc = numeric_chain(pendulum, {"l": 2.0, "m": 3.0})
>>> round(float(rnea(nc, [0.0], [0.0], [1.0], gravity=(0, 0, 0))[0]), 9)   # m l² q̈
12.0
>>> round(float(rnea(nc, [0.0], [0.0], [0.0], gravity=(0, -9.81, 0))[0]), 9)  # m g l cos q
58.86
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp

from .kinematics import DH, Chain, ModifiedDH

__all__ = [
    "NumericChain",
    "forward_kinematics",
    "gravity_torque",
    "mass_matrix_rnea",
    "numeric_chain",
    "potential_energy",
    "rnea",
]


DHRow = tuple[float, float, float, float]
"""``(d, a, alpha, theta)`` of a DH or modified DH joint."""
ScrewRow = tuple[np.ndarray, np.ndarray, np.ndarray]
"""``(axis, point, home)`` of a product-of-exponentials joint."""
ParamValues = Mapping[str, float] | Mapping[sp.Symbol, float] | Mapping[str | sp.Symbol, float]
"""Parameter values keyed by name or by Symbol."""


@dataclass(frozen=True)
class NumericChain:
    """A :class:`~.kinematics.Chain` with every parameter replaced by its value (float64).

    ``geometry[i]`` is ``(d, a, alpha, theta)`` for DH and modified DH, and
    ``(axis, point, home)`` for PoE; ``com`` (n, 3), ``inertia`` (n, 3, 3), ``mass``,
    ``armature`` (n,); ``base`` (4, 4).
    """

    convention: str
    kinds: tuple[str, ...]
    geometry: tuple[DHRow | ScrewRow, ...]
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    armature: np.ndarray
    base: np.ndarray

    @property
    def n(self) -> int:
        return len(self.kinds)


def numeric_chain(chain: Chain, params: ParamValues) -> NumericChain:
    """Substitute parameter values (keys: names or Symbols) into a chain's description."""
    subs = {(sp.Symbol(k) if isinstance(k, str) else k): sp.Float(v) for k, v in params.items()}

    def num(e: sp.Expr | float) -> float:
        v = sp.sympify(e).xreplace(subs)
        if v.free_symbols:
            raise ValueError(f"no value for {sorted(map(str, v.free_symbols))} in {e}")
        return float(v)

    def arr(M: sp.MatrixBase) -> np.ndarray:
        return np.array([[num(x) for x in row] for row in sp.Matrix(M).tolist()], dtype=float)

    geometry: list[DHRow | ScrewRow] = []
    for lk in chain.links:
        j = lk.joint
        if isinstance(j, DH | ModifiedDH):
            geometry.append((num(j.d), num(j.a), num(j.alpha), num(j.theta)))
        else:
            geometry.append(
                (
                    np.array([num(c) for c in j.axis]),
                    np.array([num(c) for c in j.point]),
                    arr(j.home),
                )
            )
    return NumericChain(
        convention=chain.convention,
        kinds=tuple(lk.kind for lk in chain.links),
        geometry=tuple(geometry),
        mass=np.array([num(lk.mass) for lk in chain.links]),
        com=np.array([[num(c) for c in lk.com] for lk in chain.links]).reshape(-1, 3),
        inertia=np.array([arr(lk.inertia) for lk in chain.links]).reshape(-1, 3, 3),
        armature=np.array([num(lk.armature) for lk in chain.links]),
        base=arr(chain.base),
    )


# --- numeric transforms -----------------------------------------------------------------
def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1]])


def _tr(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def _exp(axis: np.ndarray, point: np.ndarray, th: float, kind: str) -> np.ndarray:
    """``e^{[ξ]θ}`` (Rodrigues; MLS 2.36)."""
    T = np.eye(4)
    if kind == "P":
        T[:3, 3] = axis * th
        return T
    W = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    R = np.eye(3) + np.sin(th) * W + (1 - np.cos(th)) * W @ W
    T[:3, :3] = R
    T[:3, 3] = (np.eye(3) - R) @ point
    return T


def forward_kinematics(
    nc: NumericChain, q: Sequence[float] | np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World frames ``T_world_link_i`` (n, 4, 4) and joint axes ``z_i``, points ``o_i`` (n, 3).

    Standard DH: joint i turns about ``z_{i-1}`` through ``o_{i-1}``; modified DH: ``z_i``
    through ``o_i``; PoE: ``ω_i, p_i`` moved by the joints before i.
    """
    n = nc.n
    frames = np.empty((n, 4, 4))
    z = np.empty((n, 3))
    o = np.empty((n, 3))
    T = nc.base.copy()
    for i in range(n):
        kind, geo = nc.kinds[i], nc.geometry[i]
        if len(geo) == 3:  # PoE (nc.convention == "poe"): (axis, point, home)
            axis, point, home = geo
            z[i] = T[:3, :3] @ axis
            o[i] = T[:3, :3] @ point + T[:3, 3]
            T = T @ _exp(axis, point, q[i], kind)
            frames[i] = T @ home
            continue
        d, a, alpha, theta = geo
        th, dd = (theta + q[i], d) if kind == "R" else (theta, d + q[i])
        if nc.convention == "dh":
            z[i], o[i] = T[:3, 2], T[:3, 3]
            T = T @ _rz(th) @ _tr(z=dd) @ _tr(x=a) @ _rx(alpha)
        else:
            T = T @ _rx(alpha) @ _tr(x=a) @ _rz(th) @ _tr(z=dd)
            z[i], o[i] = T[:3, 2], T[:3, 3]
        frames[i] = T
    return frames, z, o


def _coms(nc: NumericChain, frames: np.ndarray) -> np.ndarray:
    coms: np.ndarray = np.einsum("nij,nj->ni", frames[:, :3, :3], nc.com) + frames[:, :3, 3]
    return coms


def _default_gravity(params: ParamValues | None) -> tuple[float, float, float]:
    g = 9.81
    if params is not None:
        for k, v in params.items():
            if str(k) == "g":
                g = float(v)
    return (0.0, 0.0, -g)


def rnea(
    chain: NumericChain | Chain,
    q: Sequence[float] | np.ndarray,
    q_dot: Sequence[float] | np.ndarray,
    q_ddot: Sequence[float] | np.ndarray,
    params: ParamValues | None = None,
    *,
    gravity: Sequence[float] | None = None,
) -> np.ndarray:
    """Joint torques/forces ``τ`` (n,) that produce ``q̈`` at ``(q, q̇)`` (see module doc).

    ``chain`` is a :class:`NumericChain` or a symbolic :class:`~.kinematics.Chain` with
    ``params``; ``gravity`` is the world vector g⃗ (default ``(0, 0, −g)`` with ``g`` from
    ``params``, else 9.81).
    """
    nc = chain if isinstance(chain, NumericChain) else numeric_chain(chain, params or {})
    gvec = np.asarray(gravity if gravity is not None else _default_gravity(params), float)
    q, qd, qdd = (np.asarray(v, dtype=float) for v in (q, q_dot, q_ddot))
    n = nc.n
    frames, z, o = forward_kinematics(nc, q)
    c = _coms(nc, frames)
    w = np.zeros((n, 3))
    al = np.zeros((n, 3))
    ac = np.zeros((n, 3))
    w_prev, al_prev, a_prev, c_prev = np.zeros(3), np.zeros(3), -gvec, np.zeros(3)
    for i in range(n):
        if nc.kinds[i] == "R":
            w[i] = w_prev + z[i] * qd[i]
            al[i] = al_prev + z[i] * qdd[i] + np.cross(w_prev, z[i]) * qd[i]
            r = o[i] - c_prev
            a_o = a_prev + np.cross(al_prev, r) + np.cross(w_prev, np.cross(w_prev, r))
            s = c[i] - o[i]
            ac[i] = a_o + np.cross(al[i], s) + np.cross(w[i], np.cross(w[i], s))
        else:
            w[i], al[i] = w_prev, al_prev
            r = c[i] - c_prev  # the point of link i-1 under c_i, plus the sliding
            ac[i] = (
                a_prev
                + np.cross(al_prev, r)
                + np.cross(w_prev, np.cross(w_prev, r))
                + 2 * np.cross(w_prev, z[i]) * qd[i]
                + z[i] * qdd[i]
            )
        w_prev, al_prev, a_prev, c_prev = w[i], al[i], ac[i], c[i]
    tau = np.zeros(n)
    f_next, n_next, o_next = np.zeros(3), np.zeros(3), np.zeros(3)
    for i in range(n - 1, -1, -1):
        R = frames[i, :3, :3]
        Iw = R @ nc.inertia[i] @ R.T
        F = nc.mass[i] * ac[i]
        N = Iw @ al[i] + np.cross(w[i], Iw @ w[i])
        f = F + f_next
        m = N + n_next + np.cross(o_next - o[i], f_next) + np.cross(c[i] - o[i], F)
        tau[i] = (z[i] @ m if nc.kinds[i] == "R" else z[i] @ f) + nc.armature[i] * qdd[i]
        f_next, n_next, o_next = f, m, o[i]
    return tau


def gravity_torque(
    chain: NumericChain | Chain,
    q: Sequence[float] | np.ndarray,
    params: ParamValues | None = None,
    *,
    gravity: Sequence[float] | None = None,
) -> np.ndarray:
    """``g(q) = RNEA(q, 0, 0)``: the torques that hold the arm still (Spong 6.3.10)."""
    zero = np.zeros(len(q))
    return rnea(chain, q, zero, zero, params, gravity=gravity)


def mass_matrix_rnea(
    chain: NumericChain | Chain, q: Sequence[float] | np.ndarray, params: ParamValues | None = None
) -> np.ndarray:
    """``D(q)`` column by column: ``D e_j = RNEA(q, 0, e_j)`` without gravity (Walker–Orin)."""
    nc = chain if isinstance(chain, NumericChain) else numeric_chain(chain, params or {})
    n = nc.n
    zero = np.zeros(n)
    return np.column_stack(
        [rnea(nc, q, zero, np.eye(n)[j], gravity=(0.0, 0.0, 0.0)) for j in range(n)]
    )


def potential_energy(
    chain: NumericChain | Chain,
    q: Sequence[float] | np.ndarray,
    params: ParamValues | None = None,
    *,
    gravity: Sequence[float] | None = None,
) -> float:
    """``V(q) = −Σ m_i g⃗ · c_i(q)`` from the numeric forward kinematics (for finite differences)."""
    nc = chain if isinstance(chain, NumericChain) else numeric_chain(chain, params or {})
    gvec = np.asarray(gravity if gravity is not None else _default_gravity(params), float)
    frames, _, _ = forward_kinematics(nc, np.asarray(q, dtype=float))
    return float(-np.sum(nc.mass * (_coms(nc, frames) @ gvec)))
