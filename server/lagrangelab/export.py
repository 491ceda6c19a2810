"""Specs and derivations as JSON-able dicts: the payload of the API and of ``derive --format json``.

Two functions, both pure (no I/O, no web framework):

* :func:`system_to_dict` — what a system *is*: coordinates, parameters with their ranges,
  inputs (DESIGN.md, "HTTP API contract", ``GET /api/systems``).
* :func:`derivation_to_dict` — what :func:`lagrangelab.derive` found: the lesson's steps,
  the results and the property checks (``GET /api/systems/{id}/derivation``).

Every result carries ``latex`` (in the system's own symbols, θ, ℓ_{c1} …; huge entries are
summarised by :func:`~lagrangelab.mechanics.steps.latex_of`) and ``expr``: sympy's ``str()``
of the entries, so that any computer-algebra system can re-read the very quantity the engine
derived. The shape of ``expr`` follows the quantity, not the sympy object:

=================================  =========================================================
quantity                           ``expr``
=================================  =========================================================
matrix (D, C, B, Y)                list of rows, ``[["m1 + m2", "…"], …]`` — also when 1×1
vector (g, τ, θ, equations)        flat list of n strings
Christoffel symbols                n×n×n nested lists, ``expr[i][j][k]`` = c_ijk (0-based)
scalar (T, V, L)                   one string
=================================  =========================================================

A result that could not be computed — the symbolic regressor of the PUMA 560 is not
expanded, the free body has no Christoffel symbols — keeps its keys with ``latex`` and
``expr`` set to ``None`` and says why in ``note``.

>>> from lagrangelab.systems import load_system
>>> sys = system_to_dict(load_system("inverted_pendulum"))
>>> sys["id"], [c["name"] for c in sys["coordinates"]], sys["inputs"][0]["unit"]
('inverted_pendulum', ['theta'], 'N')
"""

from __future__ import annotations

import json
import logging
from collections.abc import Mapping, Sequence
from functools import lru_cache
from typing import Any

import sympy as sp
from sympy.printing.latex import LatexPrinter

from .mechanics import cache as disk_cache
from .mechanics.results import Derivation, RegressorResult
from .mechanics.spec import SystemSpec
from .mechanics.steps import NARROW, count_ops_fast, in_layout, latex_of

log = logging.getLogger(__name__)

__all__ = [
    "RESULT_KEYS",
    "SUBSTITUTE_KEYS",
    "clear_cache",
    "derivation_to_dict",
    "expr_of",
    "substitute_to_dict",
    "system_to_dict",
    "text_of",
]

RESULT_KEYS: tuple[str, ...] = (
    "mass_matrix",
    "coriolis_matrix",
    "gravity",
    "input_matrix",
    "christoffel",
    "christoffel_mls",
    "regressor",
    "parameter_vector",
    "equations",
    "kinetic_energy",
    "potential_energy",
    "lagrangian",
    "generalized_forces",
    "base_parameters",
    "regressor_forms",
)
"""The keys of ``derivation_to_dict(der)["results"]`` (``body_form`` is added when present)."""

# (spec.id, spec.fingerprint()) → dict. The fingerprint covers everything that changes the
# derivation, so a changed spec (a lesson file edited on disk) never gets a stale answer.
_CACHE: dict[tuple[str, str], dict[str, Any]] = {}


def clear_cache() -> None:
    """Forget every exported derivation and substitution (the next call rebuilds them)."""
    _CACHE.clear()
    _SUBSTITUTED.clear()


# --- systems -------------------------------------------------------------------------------
def system_to_dict(spec: SystemSpec) -> dict[str, Any]:
    """The description of a system (no derivation): ids, names, LaTeX, units and ranges.

    Keys: ``id, title, description, kind, n, coordinates, parameters, inputs, source,
    notes``; each coordinate is ``{name, latex, unit, description}``, each parameter
    ``{name, latex, default, min, max, unit, description, positive}``, each input
    ``{name, latex, unit, description, min, max}`` (the range a person sets it in). Names
    are the sympy symbol names used in every ``expr`` of the derivation (velocities are
    ``<name>_dot``, accelerations ``<name>_ddot``).

    >>> from lagrangelab.systems import load_system
    >>> d = system_to_dict(load_system("cartpole"))
    >>> [(p["name"], p["default"]) for p in d["parameters"]]
    [('M', 1.0), ('m', 0.1), ('l', 0.5), ('g', 9.81)]
    """
    return {
        "id": spec.id,
        "title": spec.title,
        "description": spec.description,
        "kind": spec.kind,
        "n": spec.n,
        "coordinates": [
            {"name": c.name, "latex": c.latex, "unit": c.unit, "description": c.description}
            for c in spec.coordinates
        ],
        "parameters": [
            {
                "name": p.name,
                "latex": p.latex,
                "default": float(p.default),
                "min": float(p.min),
                "max": float(p.max),
                "unit": p.unit,
                "description": p.description,
                "positive": p.positive,
            }
            for p in spec.parameters
        ],
        "inputs": [
            {
                "name": i.name,
                "latex": i.latex,
                "unit": i.unit,
                "description": i.description,
                "min": float(i.min),
                "max": float(i.max),
            }
            for i in spec.inputs
        ],
        "source": spec.source,
        "notes": list(spec.notes),
    }


# --- expressions -----------------------------------------------------------------------------
def text_of(e: Any) -> str:
    """sympy's ``str(e)``; a large expression's terms are printed unsorted.

    Sorting the terms of an ``Add`` dominates printing (the PUMA 560's equations: ~20 s
    sorted, ~3 s unsorted), so expressions of more than ``SORTED_NODES`` nodes are printed
    with ``order="none"``: the same expression, re-read identically, in sympy's own order.

    >>> import sympy as sp
    >>> text_of(sp.Symbol("l")**2 * sp.Symbol("m"))
    'l**2*m'
    """
    return _text(e) if isinstance(e, sp.Basic) else str(e)


# The Christoffel symbols repeat (c_ijk = c_jik, Γ_kji = c_ijk): print each expression once.
@lru_cache(maxsize=4096)
def _text(e: sp.Basic) -> str:
    return sp.sstr(e, order="none") if _larger_than(e, SORTED_NODES) else str(e)


SORTED_NODES = 4000
"""Expressions with more nodes than this are printed with unsorted terms."""


def _larger_than(e: sp.Basic, limit: int) -> bool:
    # A node count that stops early: count_ops on the PUMA's equations costs seconds.
    for k, _ in enumerate(sp.preorder_traversal(e)):
        if k >= limit:
            return True
    return False


def expr_of(value: Any, *, vector: bool = False) -> Any:
    """sympy ``str()`` of a quantity as nested lists (see the module's table).

    ``vector=True`` flattens an n×1 (or 1×n) matrix into a list of n strings; matrices
    otherwise stay lists of rows. Tuples and lists are converted element-wise, dicts
    value-wise.

    >>> import sympy as sp
    >>> m, x = sp.symbols("m x")
    >>> expr_of(sp.Matrix([[m, 0], [0, m * x**2]]))
    [['m', '0'], ['0', 'm*x**2']]
    >>> expr_of(sp.Matrix([m * x, 2]), vector=True)
    ['m*x', '2']
    """
    if isinstance(value, sp.MatrixBase):
        if vector:
            return [text_of(e) for e in value]
        return [[text_of(value[r, c]) for c in range(value.cols)] for r in range(value.rows)]
    if isinstance(value, Mapping):
        return {str(k): expr_of(v, vector=vector) for k, v in value.items()}
    if isinstance(value, Sequence) and not isinstance(value, str):
        return [expr_of(v, vector=vector) for v in value]
    return text_of(value)


def _matrix(M: sp.MatrixBase, names: dict, label: str, *, vector: bool = False) -> dict:
    if 0 in M.shape:  # e.g. B of a system without inputs: n×0
        return {
            "latex": rf"0_{{{M.rows}\times {M.cols}}}",
            "expr": [] if vector else [[] for _ in range(M.rows)],
            "shape": list(M.shape),
            "note": "empty: the system has no inputs" if M.cols == 0 else "empty",
        }
    return {
        "latex": latex_of(M, names, label=label),
        "narrow": in_layout(NARROW, lambda: latex_of(M, names, label=label)),
        "expr": expr_of(M, vector=vector),
        "shape": [M.rows] if vector else list(M.shape),
    }


def _scalar(e: sp.Expr, names: dict, label: str) -> dict:
    return {
        "latex": latex_of(e, names, label=label),
        "narrow": in_layout(NARROW, lambda: latex_of(e, names, label=label)),
        "expr": text_of(e),
        "shape": [],
    }


def _missing(note: str, **extra: Any) -> dict:
    return {"latex": None, "expr": None, "note": note, **extra}


def _christoffel(c: tuple, names: dict, symbol: str, n: int, formula: str) -> dict:
    """The 3-index symbols as n matrices ``[symbol_{ij k}]_{ij}``, one per last index k."""
    if not c:
        return _missing(
            "no Christoffel symbols: this system is not written in generalized "
            "coordinates with a configuration-dependent D(q) (see body_form)"
        )
    parts = []
    for k in range(n):
        Mk = sp.Matrix(n, n, lambda i, j, k=k: c[i][j][k])
        parts.append(rf"{symbol}_{{ij{k + 1}}} = " + latex_of(Mk, names, label=symbol))
    return {
        "latex": r",\quad ".join(parts),
        "expr": [[[text_of(c[i][j][k]) for k in range(n)] for j in range(n)] for i in range(n)],
        "shape": [n, n, n],
        "formula": formula,
    }


def _regressor(reg: RegressorResult, names: dict) -> dict:
    theta = [str(t) for t in reg.theta]
    theta_latex = [sp.latex(t, symbol_names=names) for t in reg.theta]
    head = {
        "name": reg.name,
        "title": reg.title,
        "ok": reg.ok,
        "source": reg.source,
        "theta": theta,
        "theta_latex": theta_latex,
    }
    if not reg.ok:
        return {**_missing(reg.message or "no regressor"), **head, "message": reg.message}
    return {**_matrix(reg.Y, names, "y"), **head, "message": reg.message}


_NO_REGRESSOR = (
    "the symbolic regressor is not expanded for a system this large; the numeric stage "
    "evaluates Y(q, q̇, q̈) instead"
)


def _base(der: Derivation, names: dict) -> dict:
    base = der.base
    if base is None:
        why = (
            _NO_REGRESSOR
            if der.regressor is None
            else "no base parameter set was found for this regressor"
        )
        return _missing(why)
    return {
        "latex": latex_of(sp.Matrix(base.theta), names, label=r"\theta"),
        "expr": [str(t) for t in base.theta],
        "shape": [len(base.theta)],
        "theta_latex": [sp.latex(t, symbol_names=names) for t in base.theta],
        "regressor": _matrix(base.Y, names, "y"),
        "kept": list(base.kept),
        "K": expr_of(base.K),
        "relations": list(base.relations),
    }


def _forms(der: Derivation, names: dict) -> dict:
    forms = [_regressor(f, names) for f in der.regressor_forms]
    if not forms:
        return {
            "latex": "",
            "expr": [],
            "forms": [],
            "note": "this system declares no hand-chosen parametrization",
        }
    lines = [rf"\text{{{f['name']}}}:\ Y = {f['latex']}" for f in forms if f["latex"]]
    return {
        "latex": r",\quad ".join(lines),
        "expr": [f["expr"] for f in forms],
        "forms": forms,
    }


def _equations(der: Derivation, names: dict) -> dict:
    tau = der.generalized_forces
    try:
        lhs = der.equations
    except (ValueError, TypeError) as exc:  # D q̈ needs as many q̈ as rows of D
        log.warning("%s: no equations D q̈ + C q̇ + g: %s", der.spec.id, exc)
        return _missing(
            f"D q̈ + C q̇ + g is not defined for this system ({exc})", rhs=expr_of(tau, vector=True)
        )

    def rows() -> str:
        return r" \\ ".join(
            latex_of(lhs[k], names, label="E") + " &= " + latex_of(tau[k], names, label=r"\tau")
            for k in range(lhs.rows)
        )

    return {
        "latex": r"\begin{aligned}" + rows() + r"\end{aligned}",
        "narrow": r"\begin{aligned}" + in_layout(NARROW, rows) + r"\end{aligned}",
        "expr": expr_of(lhs, vector=True),
        "rhs": expr_of(tau, vector=True),
        "rhs_latex": latex_of(tau, names, label=r"\tau"),
        "shape": [lhs.rows],
        "form": _form(der),
    }


def _form(der: Derivation) -> str:
    """The form of the equations, with the terms beyond the natural one where present."""
    form = "D(q) q_ddot + C(q, q_dot) q_dot"
    if der.kinetic_parts is not None:
        form += " + G(q) q_dot + g(q) - dT0/dq"
    else:
        form += " + g(q)"
    if der.damping is not None:
        form += " + dR/dq_dot"
    if der.explicit_time is not None:
        form += " + ∂/∂t (D q_dot + a)"
    return form + " = tau"


def _body_form(body_form: Mapping, names: dict) -> dict:
    parts = {}
    for key, value in body_form.items():
        if isinstance(value, sp.MatrixBase):
            parts[str(key)] = _matrix(value, names, str(key), vector=1 in value.shape)
        elif isinstance(value, sp.Basic):
            parts[str(key)] = _scalar(value, names, str(key))
        else:
            parts[str(key)] = {"latex": None, "expr": expr_of(value)}
    lines = [rf"\text{{{k}}} = {p['latex']}" for k, p in parts.items() if p["latex"]]
    return {
        "latex": r",\quad ".join(lines),
        "expr": {k: p["expr"] for k, p in parts.items()},
        "parts": parts,
    }


# --- derivations ------------------------------------------------------------------------------
def derivation_to_dict(der: Derivation) -> dict[str, Any]:
    """The whole derivation as plain data: ``{system, steps, results, checks}``.

    ``steps`` is the lesson's sequence ``[{id, title, latex, text}]`` (coordinates → T → V →
    L → … → regressor); ``results`` has the keys of :data:`RESULT_KEYS` (each with ``latex``
    and ``expr``, see the module doc) and ``body_form`` when the derivation has one;
    ``checks`` maps a check name to ``{ok, method, detail, title}``.

    Everything but ``system`` is built once per spec (keyed by ``(spec.id,
    spec.fingerprint())``, and on disk by the engine's code too) and then shared: treat
    it as read-only. ``system`` (titles, descriptions: not in the fingerprint) is made
    fresh each call.

    >>> from lagrangelab import derive, load_system
    >>> d = derivation_to_dict(derive(load_system("falling_mass"), cache=False))
    >>> d["results"]["mass_matrix"]["expr"], d["results"]["gravity"]["expr"]
    ([['m']], ['g*m'])
    >>> d["results"]["equations"]["rhs"], d["checks"]["skew_symmetry"]["ok"]
    (['F'], True)
    """
    spec = der.spec
    key = (spec.id, spec.fingerprint())
    cached = _CACHE.get(key)
    if cached is None:  # the PUMA's takes ~8 s to build: kept on disk too
        cached = disk_cache.get_or_build(
            disk_cache.EXPORTS,
            key,
            lambda: _build(der),
            serialize=lambda data: json.dumps(data).encode(),
            deserialize=_exported,
            label=spec.id,
        )
        _CACHE[key] = cached
    return {"system": system_to_dict(spec), **cached}


def _exported(payload: bytes) -> dict[str, Any]:
    data = json.loads(payload)
    if not (isinstance(data, dict) and data.keys() == {"steps", "results", "checks"}):
        raise ValueError("not an exported derivation")
    return data


def _build(der: Derivation) -> dict[str, Any]:
    spec = der.spec
    names = spec.latex_names()
    n = spec.n
    reg = der.regressor
    results: dict[str, Any] = {
        "mass_matrix": _matrix(der.mass_matrix, names, "d"),
        "coriolis_matrix": _matrix(der.coriolis_matrix, names, "C"),
        "gravity": _matrix(der.gravity, names, "g", vector=True),
        "input_matrix": _matrix(der.input_matrix, names, "B"),
        "christoffel": _christoffel(
            der.christoffel,
            names,
            "c",
            n,
            "c_ijk = 1/2 (d d_kj/d q_i + d d_ki/d q_j - d d_ij/d q_k), C_kj = sum_i c_ijk "
            "q_dot_i (Spong 6.3.9, 6.3.13)",
        ),
        "christoffel_mls": _christoffel(
            der.christoffel_mls,
            names,
            r"\Gamma",
            n,
            "Gamma_ijk = 1/2 (d M_ij/d theta_k + d M_ik/d theta_j - d M_jk/d theta_i), "
            "C_ij = sum_k Gamma_ijk theta_dot_k (Murray-Li-Sastry 4.23); Gamma_kji = c_ijk",
        ),
        "regressor": (
            _regressor(reg, names) if reg is not None else _missing(_NO_REGRESSOR, ok=False)
        ),
        "parameter_vector": (
            {
                "latex": latex_of(sp.Matrix(reg.theta), names, label=r"\theta"),
                "expr": [str(t) for t in reg.theta],
                "shape": [len(reg.theta)],
            }
            if reg is not None and reg.theta
            else _missing(_NO_REGRESSOR if reg is None else (reg.message or "no parameters"))
        ),
        "equations": _equations(der, names),
        "kinetic_energy": _scalar(der.kinetic_energy, names, "T"),
        "potential_energy": _scalar(der.potential_energy, names, "V"),
        "lagrangian": _scalar(der.lagrangian, names, "L"),
        "generalized_forces": _matrix(der.generalized_forces, names, r"\tau", vector=True),
        "base_parameters": _base(der, names),
        "regressor_forms": _forms(der, names),
    }
    if der.body_form:
        results["body_form"] = _body_form(der.body_form, names)
    # beyond the natural form, only where present (a natural system's results are as before)
    if der.gyroscopic is not None:
        results["gyroscopic_matrix"] = _matrix(der.gyroscopic, names, "G")
        results["rate_free_force"] = _matrix(der.rate_free_force, names, "f", vector=True)
    if der.damping is not None:
        results["dissipation"] = _scalar(der.dissipation, names, "R")
        results["damping_force"] = _matrix(der.damping, names, "r", vector=True)
    if der.explicit_time is not None and der.drive_power is not None:
        results["explicit_time_force"] = _matrix(der.explicit_time, names, "e", vector=True)
        results["drive_power"] = _scalar(der.drive_power, names, "P")
    return {  # without "system": derivation_to_dict adds it fresh
        "steps": [
            {"id": s.id, "title": s.title, "latex": s.latex, "narrow": s.narrow, "text": s.text}
            for s in der.steps
        ],
        "results": results,
        "checks": {
            key: {"ok": bool(c.ok), "method": c.method, "detail": c.detail, "title": c.name}
            for key, c in der.checks.items()
        },
    }


# --- the numbers substituted ------------------------------------------------------------------
SUBSTITUTE_OPS = 600
"""A matrix of D, C, g, B with an entry of more operations is not substituted (PUMA 560)."""

SUBSTITUTE_KEYS: tuple[str, ...] = (
    "mass_matrix",
    "coriolis_matrix",
    "gravity",
    "input_matrix",
    "equations",
)
"""The keys of ``substitute_to_dict(...)["results"]``."""


class _RoundedLatex(LatexPrinter):
    """sympy's LaTeX with every Float at ``digits`` significant digits, 1.2 · 10^{-4} style."""

    def __init__(self, names: dict, digits: int, *, order: str | None = None):
        super().__init__({"symbol_names": names, "order": order})
        self.names = names
        """The LaTeX of each symbol, as the printer writes it."""
        self.digits = digits

    def _print_Float(self, expr: sp.Float) -> str:
        text = f"{float(expr):.{self.digits}g}"
        mantissa, _, exponent = text.partition("e")
        return rf"{mantissa} \cdot 10^{{{int(exponent)}}}" if exponent else mantissa


def _number(value: float) -> sp.Number:
    """An integral value as an Integer (``1·x`` prints as ``x``), any other as a Float."""
    return sp.Integer(int(value)) if float(value).is_integer() else sp.Float(value)


def substitute_to_dict(
    der: Derivation, values: Mapping[str, float], *, digits: int = 4
) -> dict[str, Any]:
    """D(q), C(q, q̇), g(q), B and the equations with the parameter ``values`` put in, as
    LaTeX in the system's symbols, and θ (regressor and base parameters) as numbers.

    ``values`` are already validated (every parameter of the spec, inside its range).
    The parameters are replaced by numbers with ``xreplace`` — no simplification, so the
    entries keep the derivation's form with their numeric coefficients merged. Numbers are
    printed to ``digits`` significant digits. A matrix with an entry of more than
    :data:`SUBSTITUTE_OPS` operations (the PUMA 560's D and C) is not substituted at all:
    its ``latex`` is ``None`` and its ``note`` (and ``notes``) says why; the PUMA's g and
    B are. The equations need D, C and g.

    Keys: ``system``, ``params`` (the values used), ``digits``, ``results`` (the keys of
    :data:`SUBSTITUTE_KEYS`, each ``{latex, substituted, total}``: entries substituted of
    all), ``parameter_vector`` and ``base_parameters`` (``{values, latex}``: θ evaluated and
    its numbers as LaTeX, or ``None`` when the derivation has none), ``notes``. Built once
    per (spec, values, digits) and then shared: treat it as read-only.

    >>> from lagrangelab import derive, load_system
    >>> der = derive(load_system("cartpole"), cache=False)
    >>> out = substitute_to_dict(der, {"M": 1.0, "m": 0.1, "l": 0.5, "g": 9.81})
    >>> print(out["results"]["gravity"]["latex"])
    \\begin{pmatrix}0 \\\\ - 0.4905 \\sin{\\left(\\theta \\right)}\\end{pmatrix}
    >>> out["parameter_vector"]["latex"]  # θ = (M, m, m l, m l², m g l)
    ['1', '0.1', '0.05', '0.025', '0.4905']
    """
    spec = der.spec
    ordered = tuple((p.name, float(values[p.name])) for p in spec.parameters)
    key = (spec.id, spec.fingerprint(), ordered, digits)
    hit = _SUBSTITUTED.get(key)
    if hit is None:
        hit = _substituted(der, ordered, digits)
        _SUBSTITUTED[key] = hit
        while len(_SUBSTITUTED) > SUBSTITUTED_KEEP:  # oldest first: a slider's past values
            _SUBSTITUTED.pop(next(iter(_SUBSTITUTED)))
    return hit


SUBSTITUTED_KEEP = 256
"""How many substituted answers are kept (a slider dragged back and forth repeats values)."""
_SUBSTITUTED: dict[tuple, dict[str, Any]] = {}


_SIZES: dict[tuple[str, str, str], list[int]] = {}


def _big_entries(spec: SystemSpec, name: str, M: sp.MatrixBase) -> list[int]:
    """Operation counts of the entries of M above :data:`SUBSTITUTE_OPS`, once per spec
    (counting the PUMA's C takes longer than substituting its g)."""
    key = (spec.id, spec.fingerprint(), name)
    if key not in _SIZES:
        _SIZES[key] = [k for k in map(count_ops_fast, M) if k > SUBSTITUTE_OPS]
    return _SIZES[key]


def _substituted(der: Derivation, values: tuple[tuple[str, float], ...], digits: int) -> dict:
    spec = der.spec
    printer = _RoundedLatex(spec.latex_names(), digits)
    rep = {sp.Symbol(name): _number(v) for name, v in values}
    notes: list[str] = []

    def matrix(M: sp.MatrixBase, name: str) -> tuple[sp.Matrix | None, dict]:
        total = M.rows * M.cols
        if total == 0:
            return None, {"latex": r"\text{(none)}", "substituted": 0, "total": 0}
        # all or nothing: a matrix of numbers mixed with "[1827 ops]" placeholders reads
        # as neither the formula nor the numbers
        big = _big_entries(spec, name, M)
        if big:
            largest = max(big)
            note = (
                f"{name} is not substituted: {len(big)} of its {total} entries have more than "
                f"{SUBSTITUTE_OPS} operations (up to {largest}); its numbers at the live "
                "state are in the numbers view"
            )
            notes.append(note)
            return None, {"latex": None, "substituted": 0, "total": total, "note": note}
        out = M.xreplace(rep)
        rows = [
            " & ".join(printer.doprint(out[r, c]) for c in range(M.cols)) for r in range(M.rows)
        ]
        latex = r"\begin{pmatrix}" + r" \\ ".join(rows) + r"\end{pmatrix}"
        return out, {"latex": latex, "substituted": total, "total": total}

    D, d = matrix(der.mass_matrix, "D")
    C, c = matrix(der.coriolis_matrix, "C")
    g, gg = matrix(der.gravity, "g")
    B, b = matrix(der.input_matrix, "B")
    results = {"mass_matrix": d, "coriolis_matrix": c, "gravity": gg, "input_matrix": b}
    results["equations"] = _substituted_equations(der, D, C, g, rep, printer)
    return {
        "system": spec.id,
        "params": dict(values),
        "digits": digits,
        "results": results,
        "parameter_vector": _theta(der.regressor.theta if der.regressor else (), rep, printer),
        "base_parameters": _theta(der.base.theta if der.base else (), rep, printer),
        "notes": notes,
    }


def _beyond_natural(der: Derivation) -> sp.Matrix | None:
    """``G q̇ − ∂T₀/∂q + ∂R/∂q̇ + ∂/∂t (D q̇ + a)``: the terms of the equations beyond
    D q̈ + C q̇ + g, or None."""
    terms = []
    if der.gyroscopic is not None:
        terms += [der.gyroscopic * sp.Matrix(der.q_dot), der.rate_free_force]
    if der.damping is not None:
        terms.append(der.damping)
    if der.explicit_time is not None:
        terms.append(der.explicit_time)
    if not terms:
        return None
    return sp.Matrix([sp.Add(*[t[k] for t in terms]) for k in range(der.mass_matrix.rows)])


def _substituted_equations(der, D, C, g, rep, printer: _RoundedLatex) -> dict:
    """Row k: τ_k = Σ_j D_kj q̈_j + Σ_j C_kj q̇_j + g_k with the numbers in.

    The terms come in the order of the matrix form, not in sympy's sorted order: each D_kj
    stays one factor in front of its q̈_j, then the C q̇ terms, then g. τ on the left lets a
    long row continue on the next line (``\\\\ &\\qquad + …``) at about :data:`LINE_LATEX`
    characters of LaTeX, so that the equations fit a column.
    """
    qdd, qd = der.q_ddot, der.q_dot
    rows_n = der.mass_matrix.rows
    if D is None or C is None or g is None:
        return {
            "latex": None,
            "substituted": 0,
            "total": rows_n,
            "note": "not substituted: D, C or g has entries too large to print",
        }
    tau = der.generalized_forces.xreplace(rep)
    names = printer.names
    extra = _beyond_natural(der)
    if extra is not None:
        extra = extra.xreplace(rep)
    rows = []
    for k in range(D.rows):
        parts = [_times(printer, D[k, j], names[qdd[j]]) for j in range(D.cols) if D[k, j] != 0]
        parts += [printer.doprint(C[k, j] * qd[j]) for j in range(C.cols) if C[k, j] != 0]
        parts += [printer.doprint(t) for t in sp.Add.make_args(g[k]) if t != 0]
        if extra is not None:  # G q̇, −∂T₀/∂q and ∂R/∂q̇, after g
            parts += [printer.doprint(t) for t in sp.Add.make_args(extra[k]) if t != 0]
        rows.append(printer.doprint(tau[k]) + " &= " + _joined(parts))
    return {
        "latex": r"\begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}",
        "substituted": D.rows,
        "total": rows_n,
    }


def _times(printer: LatexPrinter, coefficient: sp.Expr, symbol: str) -> str:
    """``coefficient · symbol`` with the symbol last: ``(1.3 + 0.64 cos q₂) q̈₁``."""
    if coefficient == 1:
        return symbol
    if coefficient == -1:
        return f"- {symbol}"
    text = printer.doprint(coefficient)
    if isinstance(coefficient, sp.Add):
        text = rf"\left({text}\right)"
    return f"{text} {symbol}"


LINE_LATEX = 140
"""About this many characters of LaTeX per line of a substituted equation."""


def _joined(parts: list[str]) -> str:
    """Terms joined with + and −, as sympy prints a sum (``a - b``, not ``a + - b``),
    broken into lines of about :data:`LINE_LATEX` characters inside ``aligned``."""
    if not parts:
        return "0"
    out, line = parts[0], len(parts[0])
    for p in parts[1:]:
        term = f"- {p[2:]}" if p.startswith("- ") else f"+ {p}"
        if line + len(term) > LINE_LATEX:
            out += r" \\ &\qquad " + term
            line = len(term)
        else:
            out += " " + term
            line += len(term) + 1
    return out


def _theta(theta: Sequence, rep: dict, printer: LatexPrinter) -> dict | None:
    if not theta:
        return None
    values = [float(t.xreplace(rep)) if isinstance(t, sp.Basic) else float(t) for t in theta]
    return {"values": values, "latex": [printer.doprint(sp.Float(v)) for v in values]}
