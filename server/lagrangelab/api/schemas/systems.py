"""Answers of ``/api/systems``: a system, its derivation (steps, results, checks), and
its equations with parameter values substituted."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from .common import Params, integer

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


Digits = integer(2, 8)


class SubstituteIn(BaseModel):
    """Parameter values to put into the equations."""

    model_config = ConfigDict(extra="forbid")
    params: Params | None = Field(
        None, description="parameter values by name; missing ones take their defaults"
    )
    digits: Digits = Field(4, description="significant digits of the numbers, 2 … 8")


class SubstitutedResult(BaseModel):
    latex: str | None = Field(description="LaTeX with the numbers in; None if not substituted")
    substituted: int = Field(description="entries (rows, for the equations) substituted")
    total: int = Field(description="entries in all")
    note: str | None = None


class ThetaValues(BaseModel):
    values: list[float] = Field(description="θ_j evaluated at the parameters, in θ's order")
    latex: list[str] = Field(description="the same numbers as LaTeX, rounded to `digits`")


class SubstitutedResults(BaseModel):
    mass_matrix: SubstitutedResult
    coriolis_matrix: SubstitutedResult
    gravity: SubstitutedResult
    input_matrix: SubstitutedResult
    equations: SubstitutedResult


class SubstituteOut(BaseModel):
    system: str
    params: dict[str, float] = Field(description="every parameter's value used")
    digits: int
    results: SubstitutedResults
    parameter_vector: ThetaValues | None = Field(
        description="θ of the regressor Y θ = τ (derivation results.regressor.theta)"
    )
    base_parameters: ThetaValues | None = Field(
        description="the base parameters (derivation results.base_parameters)"
    )
    notes: list[str] = Field(description="what was left out, e.g. entries too large")
