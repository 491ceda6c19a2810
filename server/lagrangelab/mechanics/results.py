"""What the derivation produces: its steps, checks, regressors and the Derivation itself.

Plain frozen records and nothing that computes them, so every stage can name them without
importing another: :mod:`.lagrange` and :mod:`.free_body` build a :class:`Derivation`,
:mod:`.properties` a :class:`Check`, :mod:`.regressor` a :class:`RegressorResult`,
:mod:`.steps` the :class:`Step` list, and :mod:`.cache` stores and loads them.

A derivation loaded from the disk cache may keep its large fields pickled until they are
first read (:meth:`Derivation.from_stored`): the PUMA 560's Christoffel symbols take half a
second to unpickle and most readers need a few other fields. The object is the same class
as one built in memory, equal to it, and pickles as it; only the first read of such a field
costs the unpickling.

>>> import sympy as sp
>>> Check("D(q) symmetric", True, "symbolic")
Check(name='D(q) symmetric', ok=True, method='symbolic', detail='')
"""

from __future__ import annotations

import dataclasses
import pickle
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import sympy as sp

from .simplify import expands_small
from .spec import SystemSpec

__all__ = [
    "BaseParameters",
    "Check",
    "Derivation",
    "FreeBodyDerivation",
    "RegressorResult",
    "Step",
]


@dataclass(frozen=True)
class Step:
    """One step of the derivation as the lesson shows it.

    ``latex`` fits a desktop column; ``narrow`` is the same step for a phone: matrices
    entry by entry, sums in shorter lines, its parts one per line (see :mod:`.steps`).
    """

    id: str
    title: str
    latex: str
    text: str
    narrow: str = ""


@dataclass(frozen=True)
class Check:
    """The outcome of one property check, and how it was established."""

    name: str
    ok: bool
    method: str
    detail: str = ""


@dataclass(frozen=True)
class RegressorResult:
    """``Y θ = τ``: ``Y`` is n×p, ``theta`` a p-tuple of parameter expressions."""

    name: str
    title: str
    theta: tuple[sp.Expr, ...]
    Y: sp.ImmutableMatrix
    ok: bool = True
    message: str = ""
    source: str = ""


@dataclass(frozen=True)
class BaseParameters:
    """A minimal set of identifiable parameter combinations.

    ``theta[k] = Σ_j K[k, j] θ_full[j]`` and ``Y_base K = Y_full``; ``relations`` are
    plain sentences naming the merged parameters.
    """

    theta: tuple[sp.Expr, ...]
    Y: sp.ImmutableMatrix
    kept: tuple[int, ...]
    K: sp.ImmutableMatrix
    relations: tuple[str, ...]


_PICKLED = "_lazy_blobs"
"""The instance attribute holding the still-pickled fields of a stored derivation."""


@dataclass(frozen=True)
class Derivation:
    """Immutable result of :func:`~.lagrange.derive`. Matrices are sympy ``ImmutableMatrix``.

    ``christoffel[i][j][k]`` is Spong's ``c_ijk``; ``christoffel_mls[i][j][k]`` is MLS's
    ``Γ_ijk``; both 0-based.
    """

    spec: SystemSpec
    kinetic_energy: sp.Expr
    potential_energy: sp.Expr
    lagrangian: sp.Expr
    dL_dqdot: sp.ImmutableMatrix
    ddt_dL_dqdot: sp.ImmutableMatrix
    dL_dq: sp.ImmutableMatrix
    generalized_forces: sp.ImmutableMatrix
    mass_matrix: sp.ImmutableMatrix
    christoffel: tuple[tuple[tuple[sp.Expr, ...], ...], ...]
    christoffel_mls: tuple[tuple[tuple[sp.Expr, ...], ...], ...]
    coriolis_matrix: sp.ImmutableMatrix
    gravity: sp.ImmutableMatrix
    input_matrix: sp.ImmutableMatrix
    regressor: RegressorResult | None
    regressor_forms: tuple[RegressorResult, ...]
    base: BaseParameters | None
    checks: dict[str, Check]
    steps: tuple[Step, ...]
    body_form: dict[str, Any] = field(default_factory=dict, compare=False)
    # --- beyond the natural form (None where T is a quadratic form and nothing dissipates) --
    kinetic_parts: tuple[sp.Expr, sp.Expr, sp.Expr] | None = None
    """``(T₂, T₁, T₀)``, the parts of T of degree 2, 1 and 0 in q̇, where T₁ or T₀ ≠ 0."""
    gyroscopic: sp.ImmutableMatrix | None = None
    """``G = (∂a/∂q) − (∂a/∂q)ᵀ`` from ``T₁ = aᵀ q̇``: skew, its force G q̇ does no work."""
    rate_free_force: sp.ImmutableMatrix | None = None
    """``−∂T₀/∂q``: T₀ acts as the potential −T₀ (the centrifugal potential of a frame)."""
    dissipation: sp.Expr | None = None
    """Rayleigh's ``R(q, q̇)``, as the spec gives it."""
    damping: sp.ImmutableMatrix | None = None
    """``∂R/∂q̇`` (n×1): the equations carry ``+∂R/∂q̇``; its power q̇ᵀ ∂R/∂q̇ is lost."""
    # --- explicit time (None where nothing names t) ------------------------------------------
    explicit_time: sp.ImmutableMatrix | None = None
    """``∂/∂t (D q̇ + a)`` (n×1), the part of d/dt ∂L/∂q̇ that the time itself makes (a
    driven pivot's acceleration), with ``T₁ = aᵀ q̇``."""
    drive_power: sp.Expr | None = None
    """``−∂L/∂t``: the power of the drive on the Jacobi integral h = T₂ − T₀ + V, which
    obeys ``dh/dt = τᵀ q̇ − q̇ᵀ ∂R/∂q̇ − ∂L/∂t`` along every motion."""

    @property
    def q(self) -> tuple[sp.Symbol, ...]:
        return self.spec.q

    @property
    def q_dot(self) -> tuple[sp.Symbol, ...]:
        return self.spec.q_dot

    @property
    def q_ddot(self) -> tuple[sp.Symbol, ...]:
        return self.spec.q_ddot

    @property
    def equations(self) -> sp.ImmutableMatrix:
        """Left-hand side ``D q̈ + C q̇ + g`` of ``… = τ`` (Spong 6.3.12), with the terms
        beyond the natural form where there are any (see :attr:`bias`)."""
        qdd = sp.Matrix(self.q_ddot)
        return sp.ImmutableMatrix(self.mass_matrix * qdd + self.bias)

    @property
    def bias(self) -> sp.Matrix:
        """Everything of the equations but ``D q̈``: ``C q̇ + g`` and, where present, the
        gyroscopic ``G q̇``, the rate-free part ``−∂T₀/∂q``, the damping ``∂R/∂q̇`` and
        the explicit-time term ``∂/∂t (D q̇ + a)``.
        The numeric stage solves ``D q̈ = τ − bias``."""
        qd = sp.Matrix(self.q_dot)
        h = self.coriolis_matrix * qd + self.gravity
        if self.gyroscopic is not None:
            h += self.gyroscopic * qd
        if self.rate_free_force is not None:
            h += self.rate_free_force
        if self.damping is not None:
            h += self.damping
        if self.explicit_time is not None:
            h += self.explicit_time
        return h

    @property
    def ledger_energies(self) -> tuple[sp.Expr, sp.Expr]:
        """The kinetic and potential parts of the energy that the ledger balances against
        the inputs' work: ``(T, V)``; where T has parts linear in or free of q̇, the
        Jacobi integral's ``(T₂, V − T₀)`` (``h = T₂ − T₀ + V`` is conserved, T + V not).
        Where L names the time, h is not conserved either: the drive adds
        :attr:`drive_power` ``−∂L/∂t``, which the ledger counts as work."""
        if self.kinetic_parts is None:
            return self.kinetic_energy, self.potential_energy
        T2, _, T0 = self.kinetic_parts
        return T2, self.potential_energy - T0

    @property
    def small(self) -> bool:
        return all(expands_small(e) for e in self.mass_matrix)

    # --- stored with some fields still pickled ---------------------------------------------
    @classmethod
    def from_stored(
        cls, spec: SystemSpec, values: Mapping[str, Any], pickled: Mapping[str, bytes]
    ) -> Derivation:
        """The derivation of ``spec`` from its stored fields: ``values`` as they are,
        ``pickled`` as pickles (of an authenticated cache entry) unpickled on first read.

        Every field but ``spec`` must be in exactly one of the two (``ValueError``
        otherwise: an entry of another version of this class).
        """
        names = {f.name for f in dataclasses.fields(cls)}
        given = [*values, *pickled, "spec"]
        if len(given) != len(set(given)) or set(given) != names:
            raise ValueError("the stored fields do not match this version of the class")
        der = object.__new__(cls)
        # the instance's own dictionary, as dataclasses' frozen __init__ fills it
        der.__dict__.update(values, spec=spec)
        der.__dict__[_PICKLED] = dict(pickled)
        return der

    def __getattr__(self, name: str) -> Any:
        """A field still pickled (called only for names the instance does not hold)."""
        pickled = self.__dict__.get(_PICKLED)
        if pickled is None or name not in pickled:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        value = pickle.loads(pickled[name])
        # memoized as functools.cached_property does: the field reads the same before and after
        self.__dict__[name] = value
        return value

    def __getstate__(self) -> dict[str, Any]:
        """Pickle every field as a value (a stored derivation pickles as a built one)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class FreeBodyDerivation(Derivation):
    """A :class:`Derivation` whose velocities are the body twist ``ξ``.

    ``q`` are the 7 pose coordinates, but ``D``, ``C``, ``g`` act on ``ξ = (v_b, ω_b)``: so
    ``q_dot`` / ``q_ddot`` are ``ξ`` / ``ξ̇`` here, and ``equations`` is ``D ξ̇ + C ξ + g``.
    The pose rates ``q̇(q, ξ)`` are in ``body_form["pose_rate"]``.
    """

    @property
    def q_dot(self) -> tuple[sp.Symbol, ...]:
        return tuple(self.body_form["body_velocity"])

    @property
    def q_ddot(self) -> tuple[sp.Symbol, ...]:
        return tuple(self.body_form["body_acceleration"])
