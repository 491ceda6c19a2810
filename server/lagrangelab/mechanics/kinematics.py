"""Kinematics of serial chains: rotations, transforms, DH and PoE, Jacobians (sympy only).

A :class:`Chain` is a list of :class:`Link` s, each with one joint (revolute ``"R"`` or
prismatic ``"P"``) described in one of three ways:

* :class:`DH` — standard Denavit–Hartenberg (Spong 3.2, Corke's toolbox ``RevoluteDH``):
  ``A_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)``; frame {i} sits at the *distal* end of link i and
  joint i turns about ``z_{i-1}``.
* :class:`ModifiedDH` — Craig's convention: ``T_{i-1,i} = Rx(α_{i-1}) Tx(a_{i-1}) Rz(θ_i)
  Tz(d_i)``; frame {i} sits on joint i and the joint turns about ``z_i``.
* :class:`Screw` — product of exponentials (Murray–Li–Sastry 3.2, Modern Robotics 4.1):
  the joint axis ``ω`` and a point ``p`` on it in the base frame at the zero configuration,
  and the link frame at ``q = 0`` (``home``); ``T_world_link_i = e^{[ξ_1]q_1} ⋯
  e^{[ξ_i]q_i} M_i``.

Each link carries its mass ``m``, the COM ``r`` in the link frame, the inertia tensor about
the COM in link-frame axes, and an optional armature term (a motor's reflected inertia
``J_m G²``) that adds to ``D_ii``.

The inertia matrix is the lecture's (MLS 4.19) ``D(q) = Σ_i J_iᵀ 𝔐_i J_i`` with the body
Jacobian ``J_i`` of a frame at the COM of link i (link axes) and ``𝔐_i = diag(m_i 𝟙, I_i)``
(:func:`mass_matrix_body_jacobians`). The body Jacobian is computed from the joint axes
expressed in the link frame, so a column involves only the joints between the axis and the
link: the expressions stay small (the world-frame Jacobians of :func:`spong_jacobians`
contain all the joints before). ``derive`` takes D from here when a ``SystemSpec`` has
``chain=``; :func:`chain_bodies` gives the same links as ``Body`` objects (COM positions for
V, poses for the 3D view, world Jacobians for readers).

Notation: ``T_a_b`` is the pose of frame b in frame a (4×4), ``R_a_b`` its rotation; all
lengths in m, angles in rad.

>>> import sympy as sp
>>> q1, q2, l1, l2 = sp.symbols("q1 q2 l1 l2")
>>> arm = Chain((q1, q2), (Link(DH(a=l1)), Link(DH(a=l2))))   # planar 2R, frames at the tips
>>> link_frames(arm)[1][:3, 3].T
Matrix([[l1*cos(q1) + l2*cos(q1 + q2), l1*sin(q1) + l2*sin(q1 + q2), 0]])
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from typing import TypeAlias

import sympy as sp

from .spec import Body

# `sympy.simplify.fu` the attribute is the function `fu`; the module holds the TR rules.
_fu = importlib.import_module("sympy.simplify.fu")

__all__ = [
    "DH",
    "Chain",
    "Link",
    "ModifiedDH",
    "Screw",
    "body_jacobian",
    "chain_bodies",
    "com_positions",
    "dh_modified",
    "dh_standard",
    "exp_twist",
    "joint_axes",
    "link_frames",
    "mass_matrix_body_jacobians",
    "rot_x",
    "rot_y",
    "rot_z",
    "skew",
    "spatial_inertia",
    "spong_jacobians",
    "trans",
    "transform",
]

Vec3 = tuple[sp.Expr, sp.Expr, sp.Expr]
_ZERO = sp.Integer(0)
_ORIGIN: Vec3 = (_ZERO, _ZERO, _ZERO)


# --- rotations and transforms -----------------------------------------------------------
def rot_x(a: sp.Expr) -> sp.Matrix:
    """``R_x(a)``, rotation by ``a`` about +x (Spong 2.2.6).

    >>> rot_x(sp.pi / 2)
    Matrix([
    [1, 0,  0],
    [0, 0, -1],
    [0, 1,  0]])
    """
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: sp.Expr) -> sp.Matrix:
    """``R_y(a)``, rotation by ``a`` about +y (Spong 2.2.7)."""
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a: sp.Expr) -> sp.Matrix:
    """``R_z(a)``, rotation by ``a`` about +z (Spong 2.2.8).

    >>> rot_z(sp.Symbol("q")) * sp.Matrix([1, 0, 0])
    Matrix([
    [cos(q)],
    [sin(q)],
    [     0]])
    """
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def skew(w: Sequence[sp.Expr]) -> sp.Matrix:
    """``[w]×``, the matrix with ``[w]× v = w × v`` (MLS 2.7).

    >>> skew([1, 2, 3]) * sp.Matrix([4, 5, 6]) == sp.Matrix([1, 2, 3]).cross(sp.Matrix([4, 5, 6]))
    True
    """
    x, y, z = (sp.sympify(c) for c in w)
    return sp.Matrix([[0, -z, y], [z, 0, -x], [-y, x, 0]])


def transform(R: sp.Matrix | None = None, p: Sequence[sp.Expr] = (0, 0, 0)) -> sp.Matrix:
    """The homogeneous transform ``[[R, p], [0, 1]]`` (Spong 2.7.1)."""
    T = sp.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = sp.Matrix(p)
    return T


def trans(x: sp.Expr = 0, y: sp.Expr = 0, z: sp.Expr = 0) -> sp.Matrix:
    """A pure translation ``Trans(x, y, z)``."""
    return transform(None, (x, y, z))


def _hrot(axis: str, a: sp.Expr) -> sp.Matrix:
    return transform({"x": rot_x, "y": rot_y, "z": rot_z}[axis](a))


def _fold(e: sp.Expr) -> sp.Expr:
    """Expand, then fold ``sin a cos b + cos a sin b → sin(a + b)`` (Fu's TR10i).

    Expanded entries are sums of trig monomials, so exact zeros (α = ±π/2) cancel at once;
    folding gives the textbook ``c_23`` of parallel joints and keeps later products short.
    """
    e = sp.expand(e)
    return _fu.TR10i(e) if e.has(sp.sin, sp.cos) else e


def _mul(A: sp.Matrix, B: sp.Matrix) -> sp.Matrix:
    """``A B`` with folded entries (see :func:`_fold`)."""
    return (A * B).applyfunc(_fold)


def dh_standard(theta: sp.Expr, d: sp.Expr, a: sp.Expr, alpha: sp.Expr) -> sp.Matrix:
    """Standard DH link transform ``A_i = Rz(θ) Tz(d) Tx(a) Rx(α)`` (Spong 3.10).

    >>> q, d, a = sp.symbols("q d a")
    >>> dh_standard(q, d, a, sp.pi / 2)
    Matrix([
    [cos(q), 0,  sin(q), a*cos(q)],
    [sin(q), 0, -cos(q), a*sin(q)],
    [     0, 1,       0,        d],
    [     0, 0,       0,        1]])
    """
    A = _hrot("z", theta) * trans(z=d) * trans(x=a) * _hrot("x", alpha)
    return A.applyfunc(sp.expand)


def dh_modified(alpha_prev: sp.Expr, a_prev: sp.Expr, theta: sp.Expr, d: sp.Expr) -> sp.Matrix:
    """Modified (Craig) DH transform ``T_{i-1,i} = Rx(α_{i-1}) Tx(a_{i-1}) Rz(θ_i) Tz(d_i)``
    (Craig 3.6).

    >>> q, a = sp.symbols("q a")
    >>> dh_modified(0, a, q, 0)[:2, 3].T
    Matrix([[a, 0]])
    """
    T = _hrot("x", alpha_prev) * trans(x=a_prev) * _hrot("z", theta) * trans(z=d)
    return T.applyfunc(sp.expand)


def exp_twist(
    omega: Sequence[sp.Expr], point: Sequence[sp.Expr], theta: sp.Expr, kind: str = "R"
) -> sp.Matrix:
    """``e^{[ξ]θ}`` of a joint twist (MLS 2.36, Rodrigues 2.14).

    Revolute (unit axis ω through the point p): ``R = 𝟙 + sin θ [ω] + (1 − cos θ)[ω]²``,
    translation ``(𝟙 − R) p``. Prismatic (unit direction ω): ``R = 𝟙``, translation ``ω θ``.

    >>> th = sp.Symbol("theta")
    >>> exp_twist((0, 0, 1), (1, 0, 0), th)[:3, 3].T   # a turn about a vertical axis at x = 1
    Matrix([[1 - cos(theta), -sin(theta), 0]])
    """
    w = sp.Matrix([sp.sympify(c) for c in omega])
    if kind == "P":
        return transform(None, list(w * theta))
    W = skew(w)
    R = (sp.eye(3) + sp.sin(theta) * W + (1 - sp.cos(theta)) * W * W).applyfunc(sp.expand)
    p = ((sp.eye(3) - R) * sp.Matrix(point)).applyfunc(sp.expand)
    return transform(R, list(p))


# --- chain description ------------------------------------------------------------------
MatrixLike: TypeAlias = "sp.MatrixBase | Sequence[Sequence[sp.Expr | float]]"
_EYE4 = sp.ImmutableMatrix(sp.eye(4))
_ZERO33 = sp.ImmutableMatrix.zeros(3, 3)


def _imm(M: MatrixLike) -> sp.ImmutableMatrix:
    return sp.ImmutableMatrix(M)


def _vec(v: Sequence[sp.Expr | float]) -> Vec3:
    x, y, z = (sp.sympify(c) for c in v)
    return (x, y, z)


def _require(
    obj: object,
    *,
    vectors: Sequence[str] = (),
    matrices: Sequence[str] = (),
    scalars: Sequence[str] = (),
    tuples: Sequence[str] = (),
) -> None:
    """Refuse a field that is not in its normal form (the constructor stores what it is
    given; the ``of`` factories normalize): sympy scalars, 3-tuples of them, immutable
    matrices, tuples."""
    name = type(obj).__name__
    for f in vectors:
        v = getattr(obj, f)
        if not (isinstance(v, tuple) and len(v) == 3 and all(isinstance(c, sp.Basic) for c in v)):
            raise TypeError(f"{name}.{f} is {v!r}, not 3 sympy scalars: use {name}.of(…)")
    for f in matrices:
        if not isinstance(getattr(obj, f), sp.ImmutableMatrix):
            raise TypeError(f"{name}.{f} is not an ImmutableMatrix: use {name}.of(…)")
    for f in scalars:
        if not isinstance(getattr(obj, f), sp.Basic):
            raise TypeError(f"{name}.{f} is {getattr(obj, f)!r}, not sympy: use {name}.of(…)")
    for f in tuples:
        if not isinstance(getattr(obj, f), tuple):
            raise TypeError(f"{name}.{f} is not a tuple: use {name}.of(…)")


@dataclass(frozen=True)
class DH:
    """A standard DH row. ``theta`` is an offset added to q (revolute) or the fixed angle
    (prismatic); ``d`` is the fixed offset (revolute) or added to q (prismatic)."""

    d: sp.Expr = _ZERO
    a: sp.Expr = _ZERO
    alpha: sp.Expr = _ZERO
    theta: sp.Expr = _ZERO

    def transform(self, q: sp.Expr, kind: str) -> sp.Matrix:
        th, d = (self.theta + q, self.d) if kind == "R" else (self.theta, self.d + q)
        return dh_standard(th, d, self.a, self.alpha)

    def axis_frame_inverse(self, kind: str) -> sp.Matrix:
        """``B⁻¹`` where ``A = Z(q) B`` and ``Z`` turns about / slides along ``z_{i-1}``.

        Revolute: ``B = Tz(d) Tx(a) Rx(α)``; prismatic: ``B = Rz(θ) Tx(a) Rx(α)`` (``Rz``
        and ``Tz`` commute). ``Z`` leaves the joint axis fixed, so it drops out of J_b.
        """
        T = _hrot("x", -self.alpha) * trans(x=-self.a)
        T = T * (trans(z=-self.d) if kind == "R" else _hrot("z", -self.theta))
        return T.applyfunc(_fold)


@dataclass(frozen=True)
class ModifiedDH:
    """A modified (Craig) DH row: ``alpha`` and ``a`` are α_{i-1} and a_{i-1}."""

    alpha: sp.Expr = _ZERO
    a: sp.Expr = _ZERO
    d: sp.Expr = _ZERO
    theta: sp.Expr = _ZERO

    def transform(self, q: sp.Expr, kind: str) -> sp.Matrix:
        th, d = (self.theta + q, self.d) if kind == "R" else (self.theta, self.d + q)
        return dh_modified(self.alpha, self.a, th, d)


@dataclass(frozen=True)
class Screw:
    """A product-of-exponentials joint: unit ``axis`` ω and a ``point`` on it, both in the base
    frame at q = 0, and ``home`` = T_base_link at q = 0 (MLS 3.3: g_st(0)).

    :meth:`of` takes any sequences and matrix and normalizes them; the constructor takes
    the normal form only (3-tuples of sympy scalars, an ImmutableMatrix)."""

    axis: Vec3
    point: Vec3 = _ORIGIN
    home: sp.ImmutableMatrix = _EYE4

    @classmethod
    def of(
        cls,
        axis: Sequence[sp.Expr | float],
        point: Sequence[sp.Expr | float] = _ORIGIN,
        home: MatrixLike = _EYE4,
    ) -> Screw:
        return cls(_vec(axis), _vec(point), _imm(home))

    def __post_init__(self) -> None:
        _require(self, vectors=("axis", "point"), matrices=("home",))


@dataclass(frozen=True)
class Link:
    """One link and the joint that moves it.

    ``com`` is the centre of mass in the link frame; ``inertia`` the inertia tensor about the
    COM in link-frame axes; ``armature`` a reflected motor inertia added to ``D_ii``.
    :meth:`of` normalizes numbers, sequences and matrices; the constructor takes sympy
    scalars, a 3-tuple of them and an ImmutableMatrix.
    """

    joint: DH | ModifiedDH | Screw
    kind: str = "R"
    mass: sp.Expr = _ZERO
    com: Vec3 = _ORIGIN
    inertia: sp.ImmutableMatrix = _ZERO33
    armature: sp.Expr = _ZERO
    name: str = ""

    @classmethod
    def of(
        cls,
        joint: DH | ModifiedDH | Screw,
        kind: str = "R",
        mass: sp.Expr | float = _ZERO,
        com: Sequence[sp.Expr | float] = _ORIGIN,
        inertia: MatrixLike = _ZERO33,
        armature: sp.Expr | float = _ZERO,
        name: str = "",
    ) -> Link:
        return cls(
            joint, kind, sp.sympify(mass), _vec(com), _imm(inertia), sp.sympify(armature), name
        )

    def __post_init__(self) -> None:
        if self.kind not in ("R", "P"):
            raise ValueError(f"joint kind is 'R' (revolute) or 'P' (prismatic), not {self.kind!r}")
        _require(self, vectors=("com",), matrices=("inertia",), scalars=("mass", "armature"))


@dataclass(frozen=True)
class Chain:
    """A serial chain: joint variables ``q`` (one per link) and the links, base to tip.

    ``base`` is ``T_world_base`` (4×4). All links use the same description (DH, modified DH
    or Screw). :meth:`of` takes any sequences and matrix; the constructor tuples and an
    ImmutableMatrix.
    """

    q: tuple[sp.Symbol, ...]
    links: tuple[Link, ...]
    base: sp.ImmutableMatrix = _EYE4

    @classmethod
    def of(cls, q: Sequence[sp.Symbol], links: Sequence[Link], base: MatrixLike = _EYE4) -> Chain:
        return cls(tuple(q), tuple(links), _imm(base))

    def __post_init__(self) -> None:
        _require(self, tuples=("q", "links"), matrices=("base",))
        if len(self.q) != len(self.links):
            raise ValueError(f"{len(self.q)} joint variables for {len(self.links)} links")
        kinds = {type(lk.joint) for lk in self.links}
        if len(kinds) > 1:
            raise ValueError("all links of a chain use the same joint description")

    @property
    def n(self) -> int:
        return len(self.links)

    @property
    def convention(self) -> str:
        """``"dh"``, ``"mdh"`` or ``"poe"``."""
        j = self.links[0].joint
        return "dh" if isinstance(j, DH) else "mdh" if isinstance(j, ModifiedDH) else "poe"

    def armature_matrix(self) -> sp.Matrix:
        """``diag(armature_i)``, e.g. ``J_m G²``: the motors' share of D(q)."""
        return sp.diag(*[lk.armature for lk in self.links])


# --- forward kinematics -----------------------------------------------------------------
@cache
def _local(chain: Chain) -> tuple[sp.Matrix, ...]:
    """Per-joint transforms: A_i (DH), T_{i-1,i} (modified DH) or e^{[ξ_i]q_i} (PoE)."""
    out = []
    for qi, lk in zip(chain.q, chain.links, strict=True):
        j = lk.joint
        if isinstance(j, Screw):
            out.append(exp_twist(j.axis, j.point, qi, lk.kind))
        else:
            out.append(j.transform(qi, lk.kind))
    return tuple(sp.ImmutableMatrix(A) for A in out)


@cache
def link_frames(chain: Chain) -> tuple[sp.Matrix, ...]:
    """``T_world_link_i(q)`` for i = 1 … n (4×4, entries expanded).

    DH: ``T_0^i = base A_1 ⋯ A_i`` (Spong 3.2.3); PoE: ``base e^{[ξ_1]q_1} ⋯ e^{[ξ_i]q_i} M_i``
    (MLS 3.3).

    >>> th = sp.symbols("t1 t2")
    >>> l1 = sp.Symbol("l1")
    >>> arm = Chain(th, (Link(Screw.of((0, 0, 1))), Link(Screw.of((0, 0, 1), (l1, 0, 0),
    ...                                                    transform(None, (l1, 0, 0))))))
    >>> link_frames(arm)[1][:2, 3].T
    Matrix([[l1*cos(t1), l1*sin(t1)]])
    """
    T = sp.Matrix(chain.base)
    frames = []
    for lk, A in zip(chain.links, _local(chain), strict=True):
        T = _mul(T, A)
        if isinstance(lk.joint, Screw):
            frames.append(_mul(T, sp.Matrix(lk.joint.home)))
        else:
            frames.append(T)
    return tuple(sp.ImmutableMatrix(F) for F in frames)


@cache
def joint_axes(chain: Chain) -> tuple[tuple[sp.Matrix, sp.Matrix], ...]:
    """World unit axis ``z`` and a point ``o`` on it for each joint, as 3×1 matrices.

    Standard DH: joint i turns about ``z_{i-1}`` through ``o_{i-1}`` (Spong 4.6); modified DH:
    about ``z_i`` through ``o_i``; PoE: ``ω_i, p_i`` moved by the joints before it.
    """
    out = []
    T = sp.Matrix(chain.base)
    frames = link_frames(chain)
    for i, (lk, A) in enumerate(zip(chain.links, _local(chain), strict=True)):
        if isinstance(lk.joint, DH):
            F = sp.Matrix(chain.base) if i == 0 else frames[i - 1]
            out.append((F[:3, 2], F[:3, 3]))
        elif isinstance(lk.joint, ModifiedDH):
            out.append((frames[i][:3, 2], frames[i][:3, 3]))
        else:
            R, t = T[:3, :3], T[:3, 3]
            w = (R * sp.Matrix(lk.joint.axis)).applyfunc(_fold)
            p = (R * sp.Matrix(lk.joint.point) + t).applyfunc(_fold)
            out.append((w, p))
            T = _mul(T, A)
    return tuple((sp.ImmutableMatrix(z), sp.ImmutableMatrix(o)) for z, o in out)


def com_positions(chain: Chain) -> tuple[sp.Matrix, ...]:
    """World position of the COM of every link: ``T_world_link · (r, 1)``."""
    out = []
    for lk, T in zip(chain.links, link_frames(chain), strict=True):
        p = T * sp.Matrix([*lk.com, 1])
        out.append(p[:3, 0].applyfunc(_fold))
    return tuple(out)


def spong_jacobians(
    chain: Chain, i: int, point: Sequence[sp.Expr] | None = None
) -> tuple[sp.Matrix, sp.Matrix]:
    """``(J_v, J_ω)`` (3×n each, world components) of a point fixed in link ``i`` (0-based;
    default its COM), so that ``v = J_v q̇`` and ``ω = J_ω q̇`` (Spong 4.6).

    ``J_ω`` has the joint axes ``z_j`` as columns (revolute; 0 for prismatic), so no
    trigonometric simplification of ``Ṙ Rᵀ`` is needed. ``J_v = ∂p/∂q``, whose column j is
    ``z_j × (p − o_j)`` (revolute) or ``z_j`` (prismatic); the derivative of the expanded
    position is the shorter form of the same thing. Columns j > i are zero.

    >>> q1, q2, l1, l2 = sp.symbols("q1 q2 l1 l2")
    >>> arm = Chain((q1, q2), (Link(DH(a=l1)), Link(DH(a=l2))))
    >>> Jv, Jw = spong_jacobians(arm, 1, point=(0, 0, 0))   # the tip of link 2
    >>> Jw
    Matrix([
    [0, 0],
    [0, 0],
    [1, 1]])
    >>> Jv[:, 1].T
    Matrix([[-l2*sin(q1 + q2), l2*cos(q1 + q2), 0]])
    >>> z, o = joint_axes(arm)[1]                       # the same column as z_2 × (p − o_2)
    >>> p = link_frames(arm)[1][:3, 3]
    >>> sp.simplify(z.cross(p - o) - Jv[:, 1]).T
    Matrix([[0, 0, 0]])
    """
    lk = chain.links[i]
    T = link_frames(chain)[i]
    local = lk.com if point is None else point
    p = (T * sp.Matrix([*local, 1]))[:3, 0].applyfunc(sp.expand)
    n = chain.n
    Jv = p.jacobian(chain.q)
    Jw = sp.zeros(3, n)
    for j, (z, _o) in enumerate(joint_axes(chain)[: i + 1]):
        if chain.links[j].kind == "R":
            Jw[:, j] = z
    return Jv, Jw


@cache
def _axes_in_link(chain: Chain, i: int) -> tuple[tuple[sp.Matrix, sp.Matrix], ...]:
    """Axis ``ω_j`` and a point ``p_j`` on it of every joint j ≤ i, in link-frame-i coordinates.

    ``H = T_link_axisframe`` maps the frame the axis is fixed in to link frame i. It is built
    as a product of *inverse* joint transforms, ``H = X_i⁻¹ ⋯ X_{j+1}⁻¹ B_j⁻¹`` (each
    inverse written out, e.g. ``A⁻¹ = Rx(−α) Tx(−a) Tz(−d) Rz(−θ)``), and leaves out the
    factor of joint j that turns about (or slides along) the axis itself, which fixes it.
    So column j involves q_{j+1} … q_i only and no ``sin² + cos²`` ever needs folding.
    """
    links = chain.links
    H = sp.eye(4)
    last = links[i].joint
    if isinstance(last, Screw):  # the convention is one for the whole chain
        H = _inverse(sp.Matrix(last.home))
    out = []
    for j in range(i, -1, -1):
        lj = links[j].joint
        if isinstance(lj, Screw):
            w, p, Hj = sp.Matrix(lj.axis), sp.Matrix(lj.point), H
        else:
            w, p = sp.Matrix([0, 0, 1]), sp.zeros(3, 1)
            Hj = _mul(H, lj.axis_frame_inverse(links[j].kind)) if isinstance(lj, DH) else H
        R, t = Hj[:3, :3], Hj[:3, 3]
        out.append(
            (
                sp.ImmutableMatrix((R * w).applyfunc(_fold)),
                sp.ImmutableMatrix((R * p + t).applyfunc(_fold)),
            )
        )
        H = _mul(H, _joint_inverse(links[j], chain.q[j]))
    return tuple(reversed(out))


def _inverse(T: sp.Matrix) -> sp.Matrix:
    """``T⁻¹ = [[Rᵀ, −Rᵀ p], [0, 1]]`` (for constant transforms such as M_i)."""
    R, p = T[:3, :3], T[:3, 3]
    return transform(R.T, list((-R.T * p).applyfunc(_fold)))


def _joint_inverse(link: Link, q: sp.Symbol) -> sp.Matrix:
    """The inverse of a link's joint transform, written out so that it needs no folding."""
    j = link.joint
    if isinstance(j, Screw):
        return exp_twist(j.axis, j.point, -q, link.kind)  # e^{−[ξ]q}
    th, d = (j.theta + q, j.d) if link.kind == "R" else (j.theta, j.d + q)
    if isinstance(j, DH):  # (Rz(θ) Tz(d) Tx(a) Rx(α))⁻¹
        T = _hrot("x", -j.alpha) * trans(x=-j.a) * trans(z=-d) * _hrot("z", -th)
    else:  # (Rx(α) Tx(a) Rz(θ) Tz(d))⁻¹
        T = trans(z=-d) * _hrot("z", -th) * trans(x=-j.a) * _hrot("x", -j.alpha)
    return T.applyfunc(_fold)


def body_jacobian(chain: Chain, i: int) -> sp.Matrix:
    """Body Jacobian ``J_i`` (6×n) of the COM frame of link ``i`` (0-based; link axes):
    ``ξ^b = (v^b, ω^b) = J_i q̇`` (MLS 3.55).

    Column j ≤ i, revolute: ``(ω_j × (r − p_j), ω_j)`` with the axis ``ω_j`` and a point
    ``p_j`` on it in link coordinates and ``r`` the COM; prismatic: ``(ω_j, 0)``.

    >>> q1, q2, l1, l2 = sp.symbols("q1 q2 l1 l2")
    >>> arm = Chain((q1, q2), (Link(DH(a=l1)), Link(DH(a=l2))))
    >>> body_jacobian(arm, 1)    # frame at the tip of link 2, axes along link 2
    Matrix([
    [     l1*sin(q2),  0],
    [l1*cos(q2) + l2, l2],
    [              0,  0],
    [              0,  0],
    [              0,  0],
    [              1,  1]])
    """
    r = sp.Matrix(chain.links[i].com)
    J = sp.zeros(6, chain.n)
    for j, (w, p) in enumerate(_axes_in_link(chain, i)):
        if chain.links[j].kind == "R":
            # only ω × (−p) can fold (ω and p share the angles); ω × r is linear in r
            J[:3, j] = w.cross(r).applyfunc(sp.expand) - w.cross(p).applyfunc(_fold)
            J[3:, j] = w
        else:
            J[:3, j] = w
    return J


def spatial_inertia(link: Link) -> sp.Matrix:
    """``𝔐 = diag(m 𝟙₃, I)``, the generalized inertia of a frame at the COM (MLS 4.15)."""
    M = sp.zeros(6, 6)
    M[:3, :3] = link.mass * sp.eye(3)
    M[3:, 3:] = sp.Matrix(link.inertia)
    return M


def mass_matrix_body_jacobians(chain: Chain, *, armature: bool = True) -> sp.Matrix:
    """``D(q) = Σ_i J_iᵀ 𝔐_i J_i`` (+ ``diag(armature)``) — the lecture's formula (MLS 4.19).

    Written as ``m J_vᵀ J_v + J_ωᵀ I J_ω`` per link so zero blocks cost nothing; entries are
    not expanded (products of short sums).

    >>> q1, q2, l1, l2, m1, m2 = sp.symbols("q1 q2 l1 l2 m1 m2")
    >>> arm = Chain((q1, q2), (Link(DH(a=l1), mass=m1), Link(DH(a=l2), mass=m2)))
    >>> D = mass_matrix_body_jacobians(arm)   # point masses at the link tips
    >>> sp.expand(D[0, 1])
    l1*l2*m2*cos(q2) + l2**2*m2
    """
    n = chain.n
    terms: dict[tuple[int, int], list[sp.Expr]] = {
        (r, c): [] for r in range(n) for c in range(r, n)
    }
    for i, lk in enumerate(chain.links):
        J = body_jacobian(chain, i)
        Jv, Jw = J[:3, :], J[3:, :]
        In = sp.Matrix(lk.inertia)
        IJw = In * Jw
        for r in range(i + 1):  # columns beyond link i are zero
            for c in range(r, i + 1):
                terms[r, c].append(lk.mass * Jv[:, r].dot(Jv[:, c]))
                if not In.is_zero_matrix:
                    terms[r, c].append(Jw[:, r].dot(IJw[:, c]))
    D = sp.zeros(n, n)
    for (r, c), ts in terms.items():  # fill both triangles with the same object: D = Dᵀ
        D[r, c] = D[c, r] = sp.Add(*ts)
    if armature:
        D += chain.armature_matrix()
    return D


def chain_bodies(chain: Chain) -> tuple[Body, ...]:
    """:class:`~.spec.Body` objects for a :class:`~.spec.SystemSpec` (world frame).

    Each has the COM position, ``R_world_link``, the inertia about the COM in link axes, and
    the Spong Jacobians ``J_v`` (``position_jacobian``) and ``J_ω`` (``omega_jacobian``, its
    columns are joint axes, so no trigonometric simplification of ``Ṙ Rᵀ`` is needed). The
    armature is not a body: pass :meth:`Chain.armature_matrix` as ``extra_mass_matrix``.
    """
    out = []
    frames = link_frames(chain)
    coms = com_positions(chain)
    for i, lk in enumerate(chain.links):
        Jv, Jw = spong_jacobians(chain, i)
        out.append(
            Body(
                lk.name or f"link{i + 1}",
                lk.mass,
                tuple(coms[i]),
                rotation=frames[i][:3, :3],
                inertia=sp.Matrix(lk.inertia),
                omega_jacobian=Jw,
                position_jacobian=Jv,
            )
        )
    return tuple(out)
