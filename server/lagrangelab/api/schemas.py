"""Pydantic models of the HTTP API: the contract of DESIGN.md, as OpenAPI shows it at ``/docs``.

The routes build plain dicts with :mod:`lagrangelab.export`; these models validate them on
the way out and document every field. Result models allow extra fields, so the engine can
add a quantity without breaking a client that ignores it.

Every number a request carries has a finite range, checked here: a 422 names the field
(``loc``) and says its range, for ``1e300``, ``NaN``, ``Infinity`` (Python's JSON reader
takes them) and integers too large for a float alike. The state's ranges are wide but
finite, so that nothing downstream overflows a double:

=================================  ========================  ===========================
field                              range                     unit
=================================  ========================  ===========================
coordinates ``q``, ``q0``, ``q*``  ``|q| ≤ 1e6``             rad or m
velocities ``qd``, ``qd0``         ``|q̇| ≤ 1e6``             rad/s or m/s
accelerations ``qdd``              ``|q̈| ≤ 1e9``             rad/s² or m/s²
generalized forces ``tau``         ``|τ| ≤ 1e9``             N m or N
parameters ``params``              the system's ``[min, max]`` (``GET /api/systems/{id}``)
=================================  ========================  ===========================

>>> from pydantic import TypeAdapter, ValidationError
>>> TypeAdapter(CoordinateValue).validate_python(0.5)
0.5
>>> try:
...     TypeAdapter(CoordinateValue).validate_python(float("nan"))
... except ValidationError as e:
...     print(e.errors()[0]["msg"])
Value error, must be a finite number in [-1e+06, 1e+06] (rad or m); got nan
"""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field

__all__ = [
    "AccelerationValue",
    "Check",
    "Coordinate",
    "CoordinateValue",
    "DerivationOut",
    "ErrorOut",
    "ForceValue",
    "Input",
    "ParamValue",
    "Parameter",
    "Result",
    "Results",
    "Step",
    "SystemOut",
    "VelocityValue",
    "integer",
    "real",
]

COORDINATE_LIMIT = 1e6
VELOCITY_LIMIT = 1e6
ACCELERATION_LIMIT = 1e9
FORCE_LIMIT = 1e9


def _as_number(x: Any) -> Any:
    """An integer too large for a float (``10**400`` in the JSON) becomes ±inf, which the
    range check then refuses with the range, instead of a bare 'not a valid number'."""
    if isinstance(x, int) and not isinstance(x, bool):
        try:
            return float(x)
        except OverflowError:
            return math.inf if x > 0 else -math.inf
    return x


def _interval(lo: float, hi: float, unit: str, lo_open: bool) -> str:
    return f"{'(' if lo_open else '['}{lo:g}, {hi:g}]" + (f" ({unit})" if unit else "")


def real(lo: float, hi: float, unit: str = "", *, lo_open: bool = False) -> Any:
    """A float in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``) whose 422 says the range.

    NaN, ±Infinity and numbers outside the range all get the same message; OpenAPI shows
    the range as ``minimum`` / ``maximum``.
    """
    where = _interval(lo, hi, unit, lo_open)

    def check(x: float) -> float:
        inside = (lo < x if lo_open else lo <= x) and x <= hi  # False for NaN
        if not (math.isfinite(x) and inside):
            raise ValueError(f"must be a finite number in {where}; got {x:g}")
        return x

    bounds = {"exclusiveMinimum" if lo_open else "minimum": lo, "maximum": hi}
    return Annotated[
        float, BeforeValidator(_as_number), AfterValidator(check), Field(json_schema_extra=bounds)
    ]


def integer(lo: int, hi: int) -> Any:
    """An int in ``[lo, hi]`` whose 422 says the range (for 1e300, NaN and 10**400 too)."""
    where = f"[{lo}, {hi}]"

    def before(x: Any) -> Any:
        if isinstance(x, float) and not (math.isfinite(x) and x.is_integer() and lo <= x <= hi):
            raise ValueError(f"must be an integer in {where}; got {x:g}")
        return x

    def check(x: int) -> int:
        if not lo <= x <= hi:
            # str() of a huge int is slow (and refused past 4300 digits): say its size
            shown = (
                f"{x}"
                if abs(x) < 10**15
                else f"~{'-' if x < 0 else ''}1e{int(x.bit_length() * 0.30103)}"
            )
            raise ValueError(f"must be an integer in {where}; got {shown}")
        return x

    return Annotated[
        int,
        BeforeValidator(before),
        AfterValidator(check),
        Field(json_schema_extra={"minimum": lo, "maximum": hi}),
    ]


CoordinateValue = real(-COORDINATE_LIMIT, COORDINATE_LIMIT, "rad or m")
VelocityValue = real(-VELOCITY_LIMIT, VELOCITY_LIMIT, "rad/s or m/s")
AccelerationValue = real(-ACCELERATION_LIMIT, ACCELERATION_LIMIT, "rad/s² or m/s²")
ForceValue = real(-FORCE_LIMIT, FORCE_LIMIT, "N m or N")
ParamValue = Annotated[
    float,
    BeforeValidator(_as_number),
    Field(description="inside the system's [min, max], checked against its spec"),
]
"""A parameter's value: any number gets through here, NaN and ±inf included, because
only the system's spec knows the range the 422 must name (``check_params`` does)."""

EXPR_DOC = (
    "sympy str() of the entries, in the coordinate / `_dot` / `_ddot` / parameter names: "
    "a list of rows for a matrix, a flat list for a vector, n×n×n nested lists for the "
    "Christoffel symbols, one string for a scalar; null when not computed (see `note`)"
)


class Coordinate(BaseModel):
    """A generalized coordinate q_i; velocity `<name>_dot`, acceleration `<name>_ddot`."""

    name: str = Field(examples=["theta"], description="sympy symbol name")
    latex: str = Field(examples=[r"\theta"])
    unit: str = Field(examples=["rad"], description="SI unit (radians for angles)")
    description: str = ""


class Parameter(BaseModel):
    """A physical parameter with its default and allowed range [min, max]."""

    name: str = Field(examples=["m"])
    latex: str = Field(examples=["m"])
    default: float = Field(examples=[1.0])
    min: float = Field(examples=[0.001])
    max: float = Field(examples=[50.0])
    unit: str = Field("", examples=["kg"])
    description: str = ""
    positive: bool = Field(False, description="must stay > 0 (masses, lengths, inertias)")


class Input(BaseModel):
    """A physical input u_a; the generalized forces are τ = B(q) u."""

    name: str = Field(examples=["f"])
    latex: str = Field(examples=["f"])
    unit: str = Field("", examples=["N"])
    description: str = ""
    min: float = Field(examples=[-10.0], description="lower end of its slider range (≤ 0)")
    max: float = Field(examples=[10.0], description="upper end of its slider range (≥ 0)")


class SystemOut(BaseModel):
    """A built-in system: what it is, before anything is derived."""

    model_config = ConfigDict(extra="allow")

    id: str = Field(examples=["cartpole"])
    title: str = Field(examples=["Cart-pole"])
    description: str = ""
    kind: str = Field("lagrangian", description="`lagrangian` or `free_body`")
    n: int = Field(description="number of generalized coordinates")
    coordinates: list[Coordinate]
    parameters: list[Parameter]
    inputs: list[Input]
    source: str = Field("", description="textbook or lecture reference")
    notes: list[str] = Field(default_factory=list, description="misprints, conventions")


class Step(BaseModel):
    """One step of the derivation as a lesson shows it."""

    id: str = Field(examples=["kinetic_energy"])
    title: str = Field(examples=["Kinetic energy"])
    latex: str = Field(description="for a desktop column: long sums broken into lines")
    narrow: str = Field(
        "",
        description="the same step for a narrow column: matrices entry by entry, sums in "
        "shorter lines, one part per line (the page shows it when `latex` does not fit)",
    )
    text: str = Field(description="one plain sentence explaining the step")


class Result(BaseModel):
    """One derived quantity, as LaTeX (for people) and as sympy text (for programs)."""

    model_config = ConfigDict(extra="allow")

    latex: str | None = Field(description="LaTeX in the system's symbols; huge entries summarised")
    narrow: str | None = Field(
        None, description="the LaTeX for a narrow column: a matrix entry by entry, sums in lines"
    )
    expr: Any = Field(description=EXPR_DOC)
    shape: list[int] | None = Field(None, description="shape of the quantity ([] for a scalar)")
    note: str | None = Field(None, description="why a quantity is empty or was not computed")


class EquationsResult(Result):
    """`D(q) q̈ + C(q, q̇) q̇ + g(q) = τ` row by row: `expr` the left side, `rhs` the right."""

    rhs: list[str] | None = Field(None, description="generalized forces τ, sympy str()")
    rhs_latex: str | None = None


class RegressorOut(Result):
    """`Y(q, q̇, q̈) θ = τ`: `expr` is Y (rows), `theta` the parameter products θ_j."""

    name: str = ""
    title: str = ""
    ok: bool = True
    message: str = ""
    source: str = ""
    theta: list[str] = Field(default_factory=list)
    theta_latex: list[str] = Field(default_factory=list)


class BaseParametersOut(Result):
    """A minimal identifiable set: `expr` is θ_base, with `θ_base = K θ` and `Y_base K = Y`."""

    theta_latex: list[str] = Field(default_factory=list)
    regressor: Result | None = Field(None, description="Y_base, the kept columns of Y")
    kept: list[int] = Field(default_factory=list, description="indices of the kept columns")
    K: list[list[str]] | None = None
    relations: list[str] = Field(default_factory=list, description="which θ_j merge, in words")


class RegressorFormsOut(Result):
    """The hand-chosen parametrizations a lecture writes (e.g. nine or six θ_j)."""

    forms: list[RegressorOut] = Field(default_factory=list)


class Results(BaseModel):
    """Every derived quantity (DESIGN.md, "HTTP API contract")."""

    model_config = ConfigDict(extra="allow")

    mass_matrix: Result = Field(description="D(q), Spong 6.3.12")
    coriolis_matrix: Result = Field(description="C(q, q̇), C_kj = Σ_i c_ijk q̇_i (6.3.13)")
    gravity: Result = Field(description="g(q) = ∂V/∂q (6.3.10)")
    input_matrix: Result = Field(description="B(q) with τ = B(q) u")
    christoffel: Result = Field(description="Spong's c_ijk; expr[i][j][k], 0-based")
    christoffel_mls: Result = Field(description="Murray–Li–Sastry Γ_ijk = c_kji")
    regressor: RegressorOut
    parameter_vector: Result = Field(description="θ of the regressor")
    equations: EquationsResult
    kinetic_energy: Result
    potential_energy: Result
    lagrangian: Result = Field(description="L = T − V")
    generalized_forces: Result = Field(description="τ = ∂P/∂q̇ from the input power P")
    base_parameters: BaseParametersOut
    regressor_forms: RegressorFormsOut
    body_form: Result | None = Field(None, description="Newton–Euler form (free body only)")


class Check(BaseModel):
    """A property check and how it was established (symbolic or numeric)."""

    ok: bool
    method: str = Field(examples=["symbolic"])
    detail: str = ""
    title: str = Field(examples=["D(q) symmetric"])


class DerivationOut(BaseModel):
    """The derivation of a system: the lesson's steps, the results and the checks."""

    system: SystemOut
    steps: list[Step]
    results: Results
    checks: dict[str, Check]


class ErrorOut(BaseModel):
    """An error with a sentence saying what went wrong and what is allowed."""

    detail: str = Field(examples=["unknown system 'x'; known systems: falling_mass, …"])
