"""System specifications: what a mechanical system *is*, before anything is derived.

A :class:`SystemSpec` names the generalized coordinates ``q``, the parameters with their
allowed ranges, the inputs, and gives the energies either directly (``kinetic`` and
``potential`` as sympy expressions in ``q``, ``q_dot`` and the parameters) or through
``bodies`` (point masses and rigid bodies whose pose is a function of ``q``):

    T = Σ ½ m v·v + ½ ωᵀ I ω,    V = Σ m g h.

Inputs ``u`` act through the input power ``P(q, q̇, u)``; the generalized forces are
``τ = ∂P/∂q̇`` and the input matrix is ``B = ∂τ/∂u`` (the lecture's rule: the generalized
force and the coordinate rate are dual, ``τᵀ q̇ = P``).

Symbol conventions (DESIGN.md): coordinates are plain Symbols, velocities and accelerations
are Symbols named ``<name>_dot`` and ``<name>_ddot``. The time is the Symbol :data:`TIME`
(``t``); a spec whose expressions name it is :attr:`~SystemSpec.time_dependent`.

>>> import sympy as sp
>>> th, th_dot = sp.symbols("theta theta_dot")
>>> m, l, g, f = sp.symbols("m l g f")
>>> spec = SystemSpec(
...     id="pendulum", title="Pendulum",
...     coordinates=(Coordinate("theta", r"\\theta", "rad"),),
...     parameters=(Parameter("m", "m", 1.0, 0.01, 10.0, "kg", positive=True),
...                 Parameter("l", "l", 1.0, 0.05, 5.0, "m", positive=True),
...                 Parameter("g", "g", 9.81, 0.0, 30.0, "m/s^2")),
...     kinetic=m * l**2 * th_dot**2 / 2, potential=m * g * l * sp.cos(th))
>>> spec.n
1
>>> [s.name for s in spec.q_dot]
['theta_dot']
"""

from __future__ import annotations

import functools
import hashlib
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import sympy as sp

__all__ = [
    "TIME",
    "Body",
    "Coordinate",
    "Input",
    "LecturePart",
    "Parameter",
    "RegressorForm",
    "SpecError",
    "SystemSpec",
    "Visual",
    "acc_symbol",
    "power_of_force",
    "vel_symbol",
]


class SpecError(ValueError):
    """A system specification is malformed; the message names the problem."""


TIME = sp.Symbol("t")
"""The time t, which positions, energies, the dissipation and the input power may name
(a driven support: a pivot moving as ``A cos(W t)``). Reserved: no coordinate, parameter
or input may be called ``t``."""


def vel_symbol(q: sp.Symbol) -> sp.Symbol:
    """The velocity symbol of a coordinate: ``theta`` → ``theta_dot``."""
    return sp.Symbol(f"{q.name}_dot")


def acc_symbol(q: sp.Symbol) -> sp.Symbol:
    """The acceleration symbol of a coordinate: ``theta`` → ``theta_ddot``."""
    return sp.Symbol(f"{q.name}_ddot")


@dataclass(frozen=True)
class Coordinate:
    """A generalized coordinate: its name (a valid identifier), LaTeX and unit."""

    name: str
    latex: str
    unit: str = "rad"
    description: str = ""

    @property
    def symbol(self) -> sp.Symbol:
        return sp.Symbol(self.name)


@dataclass(frozen=True)
class Parameter:
    """A physical parameter with its default and allowed range ``[min, max]``.

    ``positive`` marks quantities that must stay > 0 (masses, inertias, lengths).
    """

    name: str
    latex: str
    default: float
    min: float
    max: float
    unit: str = ""
    description: str = ""
    positive: bool = False

    @property
    def symbol(self) -> sp.Symbol:
        return sp.Symbol(self.name)


INPUT_LIMIT = 20.0
"""Default range ±20 (N or N m) of an input that declares none."""


@dataclass(frozen=True)
class Input:
    """A physical input ``u_a`` (a force or torque that a slider or controller sets).

    ``[min, max]`` is the range a person sets it in (the page's slider), in SI; it must
    contain 0, "no input". Controllers compute u themselves and are not clipped to it.
    """

    name: str
    latex: str
    unit: str = ""
    description: str = ""
    min: float = -INPUT_LIMIT
    max: float = INPUT_LIMIT

    @property
    def symbol(self) -> sp.Symbol:
        return sp.Symbol(self.name)


@dataclass(frozen=True)
class Body:
    """A point mass (no ``inertia``) or a rigid body.

    ``position`` is the world position of the centre of mass as a 3-vector of expressions
    in q; ``rotation`` is ``R_world_body`` (3×3) and ``inertia`` the inertia tensor about the
    COM in body axes. ``omega_jacobian`` (3×n, world components) may be given when it is
    known from the kinematics (joint axes of a chain); otherwise it is computed from
    ``ω^ = Ṙ Rᵀ``. ``height`` is the coordinate that gravity acts against (index 0, 1, 2).
    """

    name: str
    mass: sp.Expr
    position: tuple[sp.Expr, sp.Expr, sp.Expr]
    rotation: sp.Matrix | None = None
    inertia: sp.Matrix | None = None
    omega_jacobian: sp.Matrix | None = None
    position_jacobian: sp.Matrix | None = None


@dataclass(frozen=True)
class RegressorForm:
    """A hand-chosen parametrization ``θ = (θ_1 … θ_p)`` as a lecture writes it.

    ``theta`` are expressions of the parameters; ``derive`` finds the ``Y`` with
    ``Y θ = τ`` or reports that this θ cannot express the equations. Parameters named in
    ``known`` (typically ``g``) stay inside Y, as the lecture's 6-parameter form keeps g.
    """

    name: str
    title: str
    theta: tuple[sp.Expr, ...]
    source: str = ""
    known: tuple[str, ...] = ()


@dataclass(frozen=True)
class Visual:
    """A shape of a system's 3D view that an instructor declares (YAML systems).

    ``kind`` is ``sphere`` (``size = (radius,)``) or ``box`` (``size = (dx, dy, dz)``) at
    the point ``at``, turned by the planar ``angle`` about z; or ``rod`` (``size =
    (radius,)``) from ``start`` to ``end``. Points are 3 expressions in q and the
    parameters, sizes expressions of the parameters; ``color`` is RGB 0–255. Drawing only:
    never part of the derivation.
    """

    name: str
    kind: str
    size: tuple[sp.Expr, ...]
    at: tuple[sp.Expr, sp.Expr, sp.Expr] | None = None
    angle: sp.Expr | None = None
    start: tuple[sp.Expr, sp.Expr, sp.Expr] | None = None
    end: tuple[sp.Expr, sp.Expr, sp.Expr] | None = None
    color: tuple[int, int, int] | None = None


@dataclass(frozen=True)
class Camera:
    """Where the 3D view's camera starts, as an instructor declares it (``camera:``):
    ``position`` and ``look_at`` in the system's coordinates (metres), ``fov`` the
    vertical field of view in degrees. Drawing only: never part of the derivation."""

    position: tuple[float, float, float]
    look_at: tuple[float, float, float] = (0.0, 0.0, 0.0)
    fov: float | None = None


@dataclass(frozen=True)
class LecturePart:
    """A formula the transcript prints, kept for the printed-vs-derived comparison."""

    key: str
    latex: str
    source: str


@dataclass(frozen=True)
class SystemSpec:
    """Everything ``derive`` needs to know about one mechanical system."""

    id: str
    title: str
    coordinates: tuple[Coordinate, ...]
    parameters: tuple[Parameter, ...]
    description: str = ""
    inputs: tuple[Input, ...] = ()
    kinetic: sp.Expr | None = None
    potential: sp.Expr | None = None
    bodies: tuple[Body, ...] = ()
    gravity: sp.Expr | None = None
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    power: sp.Expr | None = None
    dissipation: sp.Expr | None = None
    """Rayleigh's dissipation function R(q, q̇) ≥ 0: the equations gain +∂R/∂q̇ on the left
    (a viscous damper b on θ: R = ½ b θ̇², the torque −b θ̇)."""
    extra_mass_matrix: sp.Matrix | None = None
    regressor_forms: tuple[RegressorForm, ...] = ()
    chain: object | None = None
    source: str = ""
    notes: tuple[str, ...] = ()
    kind: str = "lagrangian"
    symbol_latex: dict[str, str] = field(default_factory=dict, compare=False, hash=False)
    # how to show it (not part of the derivation, nor of its cache key):
    initial_q: tuple[float, ...] | None = field(default=None, compare=False)
    """The state a new simulation starts from (default: all zeros)."""
    visual: tuple[Visual, ...] = field(default=(), compare=False)
    """Declared shapes of the 3D view (default: a sphere per body, rods between them)."""
    camera: Camera | None = field(default=None, compare=False)
    """The declared start of the 3D view's camera (default: fitted to the scene)."""

    def __post_init__(self) -> None:
        self.validate()

    # --- symbols -------------------------------------------------------------------------
    @property
    def n(self) -> int:
        return len(self.coordinates)

    @property
    def q(self) -> tuple[sp.Symbol, ...]:
        return tuple(c.symbol for c in self.coordinates)

    @property
    def q_dot(self) -> tuple[sp.Symbol, ...]:
        return tuple(vel_symbol(s) for s in self.q)

    @property
    def q_ddot(self) -> tuple[sp.Symbol, ...]:
        return tuple(acc_symbol(s) for s in self.q)

    @property
    def params(self) -> tuple[sp.Symbol, ...]:
        return tuple(p.symbol for p in self.parameters)

    @property
    def u(self) -> tuple[sp.Symbol, ...]:
        return tuple(i.symbol for i in self.inputs)

    def parameter(self, name: str) -> Parameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(name)

    def defaults(self) -> dict[str, float]:
        return {p.name: p.default for p in self.parameters}

    def latex_names(self) -> dict[sp.Symbol, str]:
        """``symbol_names`` for ``sympy.latex``: θ, \\dot{θ}, l_{c1} … for every symbol."""
        names: dict[sp.Symbol, str] = {}
        for c, s, sd, sdd in zip(self.coordinates, self.q, self.q_dot, self.q_ddot, strict=True):
            names[s] = c.latex
            names[sd] = rf"\dot{{{c.latex}}}"
            names[sdd] = rf"\ddot{{{c.latex}}}"
            if "_" in c.latex and not c.latex.startswith("{"):
                base, sub = c.latex.split("_", 1)
                names[sd] = rf"\dot{{{base}}}_{sub}"
                names[sdd] = rf"\ddot{{{base}}}_{sub}"
        for p in self.parameters:
            names[p.symbol] = p.latex
        for i in self.inputs:
            names[i.symbol] = i.latex
        for k, v in self.symbol_latex.items():
            names[sp.Symbol(k)] = v
        return names

    # --- checks --------------------------------------------------------------------------
    def validate(self) -> None:
        """Raise :class:`SpecError` naming the first problem found."""
        if not self.id.replace("_", "").isalnum():
            raise SpecError(f"system id {self.id!r} must be letters, digits and '_'")
        if not self.coordinates:
            raise SpecError(f"{self.id}: a system needs at least one generalized coordinate")
        if self.initial_q is not None and len(self.initial_q) != len(self.coordinates):
            raise SpecError(
                f"{self.id}: initial_q has {len(self.initial_q)} values for "
                f"{len(self.coordinates)} coordinates"
            )
        for v in self.visual:
            if v.kind not in ("sphere", "box", "rod"):
                raise SpecError(f"{self.id}: visual {v.name!r}: kind is sphere, box or rod")
            if (v.kind == "rod") != (v.start is not None and v.end is not None) or (
                v.kind != "rod" and v.at is None
            ):
                raise SpecError(
                    f"{self.id}: visual {v.name!r}: a rod needs start and end, "
                    "a sphere or box needs at"
                )
        names = [c.name for c in self.coordinates] + [p.name for p in self.parameters]
        names += [i.name for i in self.inputs]
        for nm in names:
            if not nm.isidentifier():
                raise SpecError(f"{self.id}: {nm!r} is not a valid symbol name")
        if TIME.name in names:
            raise SpecError(
                f"{self.id}: the name 't' is the time; call the coordinate, parameter or "
                "input something else"
            )
        dup = {nm for nm in names if names.count(nm) > 1}
        if dup:
            raise SpecError(f"{self.id}: names declared twice: {sorted(dup)}")
        for p in self.parameters:
            for bound in ("min", "max", "default"):
                v = getattr(p, bound)
                if v is None or not isinstance(v, int | float) or v != v:
                    raise SpecError(
                        f"{self.id}: parameter {p.name!r} needs a numeric {bound} "
                        "(every parameter has a default and an allowed range)"
                    )
            if not p.min <= p.default <= p.max:
                raise SpecError(
                    f"{self.id}: parameter {p.name!r}: default {p.default} is outside "
                    f"its range [{p.min}, {p.max}]"
                )
            if p.positive and p.min < 0:
                raise SpecError(f"{self.id}: parameter {p.name!r} is positive but min < 0")
        for i in self.inputs:
            ok = all(isinstance(v, int | float) and math.isfinite(v) for v in (i.min, i.max))
            if not ok or not i.min <= 0 <= i.max or i.min == i.max:
                raise SpecError(
                    f"{self.id}: input {i.name!r}: range [{i.min}, {i.max}] must be finite "
                    "and contain 0 (no input)"
                )
        if self.kind == "lagrangian":
            has_direct = self.kinetic is not None
            if has_direct == bool(self.bodies):
                raise SpecError(
                    f"{self.id}: give the kinetic energy either directly (kinetic=…) "
                    "or through bodies, not both and not neither"
                )
        allowed = set(self.q) | set(self.q_dot) | set(self.params) | set(self.u) | {TIME}
        for label, expr in self._expressions():
            free: set[sp.Symbol] = getattr(expr, "free_symbols", set())
            extra = {s for s in free if s not in allowed}
            if extra:
                raise SpecError(
                    f"{self.id}: {label} uses undeclared symbol(s) "
                    f"{', '.join(sorted(map(str, extra)))}; declare them as coordinates, "
                    "parameters or inputs (t is the time)"
                )
        qd = set(self.q_dot)
        if self.potential is not None and set(self.potential.free_symbols) & qd:
            raise SpecError(
                f"{self.id}: the potential energy V depends on velocities "
                f"({', '.join(sorted(str(s) for s in self.potential.free_symbols & qd))}); "
                "V must be a function of q only"
            )
        if self.dissipation is not None and set(self.dissipation.free_symbols) & set(self.u):
            raise SpecError(
                f"{self.id}: the dissipation function R may depend on q, q̇ and parameters "
                "only, not on the inputs"
            )
        for b in self.bodies:
            for label, e in (("mass", b.mass), *(("position", x) for x in b.position)):
                if set(sp.sympify(e).free_symbols) & (qd | set(self.u)):
                    raise SpecError(
                        f"{self.id}: body {b.name!r}: {label} may depend on q and parameters only"
                    )

    @functools.cached_property
    def time_dependent(self) -> bool:
        """Whether any expression names the time t explicitly (a driven support): then
        ``L = L(q, q̇, t)``, d/dt gains ∂/∂t and the compiled model takes t."""
        if self.extra_mass_matrix is not None and TIME in self.extra_mass_matrix.free_symbols:
            return True
        return any(TIME in getattr(e, "free_symbols", ()) for _, e in self._expressions())

    def _expressions(self) -> Iterator[tuple[str, sp.Expr]]:
        if self.kinetic is not None:
            yield "kinetic energy T", sp.sympify(self.kinetic)
        if self.potential is not None:
            yield "potential energy V", sp.sympify(self.potential)
        if self.power is not None:
            yield "input power P", sp.sympify(self.power)
        if self.dissipation is not None:
            yield "dissipation function R", sp.sympify(self.dissipation)
        if self.gravity is not None:
            yield "gravity", sp.sympify(self.gravity)
        for b in self.bodies:
            yield f"body {b.name} mass", sp.sympify(b.mass)
            for x in b.position:
                yield f"body {b.name} position", sp.sympify(x)
            for M in (b.rotation, b.inertia):
                if M is not None:
                    for e in M:
                        yield f"body {b.name}", sp.sympify(e)

    def fingerprint(self) -> str:
        """A stable hash of everything in the spec that changes the derivation or a
        compiled model (for the caches): coordinates, bodies, energies, inputs and each
        parameter's name, LaTeX, unit, default and range (the checks sample the range,
        the base parameters are found at the defaults, D is collected by the masses).
        Not the title, descriptions or notes. The engine's own code and library versions
        are keyed separately (:mod:`.cache`).

        Memoized on the (immutable) spec: hashing the PUMA's bodies takes ~70 ms.
        """
        return self._fingerprint

    @functools.cached_property
    def _fingerprint(self) -> str:
        h = hashlib.sha256()
        parts: list[str] = [self.id, self.kind, repr(self.up)]
        parts += [repr(c) for c in self.coordinates]
        parts += [
            repr((p.name, p.latex, p.unit, p.default, p.min, p.max, p.positive))
            for p in self.parameters
        ]
        parts += [repr(i) for i in self.inputs]
        parts += [sp.srepr(e) for _, e in self._expressions()]
        for b in self.bodies:
            for M in (b.omega_jacobian, b.position_jacobian):
                parts.append(sp.srepr(M) if M is not None else "-")
        if self.extra_mass_matrix is not None:
            parts.append(sp.srepr(self.extra_mass_matrix))
        parts += [f"{r.name}:{[sp.srepr(t) for t in r.theta]}" for r in self.regressor_forms]
        parts.append(repr(sorted(self.symbol_latex.items())))
        for p in parts:
            h.update(p.encode())
            h.update(b"\0")
        return h.hexdigest()[:24]


def power_of_force(
    force: Sequence[sp.Expr],
    point: Sequence[sp.Expr],
    q: Sequence[sp.Symbol],
) -> sp.Expr:
    """Power ``P = F · dp/dt`` of a force ``F`` acting at a point ``p(q)``.

    ``dp/dt = Σ ∂p/∂q_i q̇_i`` (chain rule on symbols), so ``P`` is linear in ``q̇``.

    >>> import sympy as sp
    >>> th, l, f = sp.symbols("theta l f")
    >>> power_of_force([f, 0], [-l * sp.sin(th), l * sp.cos(th)], [th])
    -f*l*theta_dot*cos(theta)
    """
    v = [sum(sp.diff(x, qi) * vel_symbol(qi) for qi in q) for x in point]
    return sp.expand(sum(fi * vi for fi, vi in zip(force, v, strict=True)))
