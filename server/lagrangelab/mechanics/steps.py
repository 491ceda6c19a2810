"""The derivation as a lesson shows it: one step per stage, LaTeX in the system's symbols.

Order (the lecture's): coordinates → T → V → L → ∂L/∂q̇ → d/dt → ∂L/∂q → equations →
matrix form → Christoffel symbols → C → g → skew-symmetry → regressor. Terms in q̇_i² are
*centrifugal* and in q̇_i q̇_j (i ≠ j) *Coriolis* (Spong, after 6.3.11).

Large expressions (the PUMA 560) are not printed in full: ``latex_of`` shows a named entry
with its size instead, so a page never receives megabytes of LaTeX.

Every step comes in two layouts (:class:`Layout`), so that equations fit the column they
are read in. ``latex`` is for a desktop column (~34 em of display math): a sum wider than
:data:`WIDE` is broken into aligned lines at its + and − signs. ``narrow`` is for a phone
(~16 em) and for whatever the wide one still does not fit: sums broken at :data:`NARROW`,
matrices listed entry by entry (d₁₁ = …, d₁₂ = …) and the parts of a step one per line.
The breaks are made from the sympy expression tree (:class:`BrokenLatex`), so they hold
for every system, a lesson's YAML system included; the page picks the layout that fits.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, replace
from typing import TypeVar

import sympy as sp
from sympy.printing.latex import LatexPrinter

from .results import Derivation, Step

__all__ = [
    "NARROW",
    "WIDE",
    "BrokenLatex",
    "Layout",
    "build_steps",
    "latex_layout",
    "latex_of",
    "latex_width",
    "stacked",
    "velocity_terms",
]

LATEX_OPS = 600


@dataclass(frozen=True)
class Layout:
    """How wide a line of display math may be, and how matrices are shown.

    ``width`` is in em of KaTeX's display math (1 em ≈ 19 px at a 16 px page): a sum whose
    estimated width (:func:`latex_width`) is larger is broken into lines. ``entries``: a
    matrix is listed entry by entry instead of as one array.
    """

    width: float
    entries: bool
    indent: str = r"\quad"
    """What continuation lines of a broken sum start with (before their + or −)."""
    line: float = 34.0
    """The whole line, in em: an entry ``d_{12} = …`` of a list gets this less its name."""


WIDE = Layout(width=30.0, entries=False)
"""The desktop column: 660 px of display math hold ~34 em; 30 leaves room for ``T =``."""
NARROW = Layout(width=9.0, entries=True, indent=r"\;", line=14.5)
"""A phone's column (~320 px, ~16 em), less room for what precedes a sum on its line
(``d_{12} = d_{21} =``, ``\\frac{∂L}{∂\\dot q_1} =``)."""

NESTED = 0.75
"""The share of the line a sum inside brackets gets, per level of nesting ..."""
NESTED_MIN = 7.0
"""... but never less than this many em (a column of one-term lines reads worse)."""

_LAYOUT: ContextVar[Layout] = ContextVar("latex_layout", default=WIDE)
_T = TypeVar("_T")


@contextmanager
def latex_layout(layout: Layout) -> Iterator[Layout]:
    """Within the block, :func:`latex_of` prints in ``layout`` (the default is :data:`WIDE`).

    >>> x, y = sp.symbols("x y")
    >>> with latex_layout(NARROW):
    ...     print(latex_of(sp.Matrix([x, y]), {}, label="v"))
    \\left(v_{i}\\right):\\quad \\begin{aligned}v_{1} &= x \\\\ v_{2} &= y\\end{aligned}
    """
    token = _LAYOUT.set(layout)
    try:
        yield layout
    finally:
        _LAYOUT.reset(token)


def in_layout(layout: Layout, build: Callable[[], _T]) -> _T:
    """``build()`` with :func:`latex_of` printing in ``layout``."""
    with latex_layout(layout):
        return build()


# --- how wide a piece of LaTeX is -------------------------------------------------------------
_TOKEN = re.compile(r"\\[A-Za-z]+|\\.|[{}^_&]|\s+|.")
# Widths in em (KaTeX's Computer Modern at display size), roughly: a letter ~0.55, a binary
# operator with its spaces ~1.3. The estimate decides where a sum is broken, so it only
# has to be right to ~10 %; over-estimating breaks a line a little early, which is harmless.
_EM = {
    r"\,": 0.17,
    r"\:": 0.22,
    r"\;": 0.28,
    r"\ ": 0.33,
    r"\!": -0.17,
    r"\quad": 1.0,
    r"\qquad": 2.0,
    r"\cdot": 0.8,
    r"\times": 1.3,
    r"\otimes": 1.3,
    r"\partial": 0.6,
    r"\sum": 1.5,
    r"\checkmark": 0.9,
    r"\\": 0.0,
}
_FUNCTIONS = {r"\sin", r"\cos", r"\tan", r"\log", r"\exp", r"\operatorname", r"\ln"}
# Commands that take no width themselves: accents on the next item, font switches.
_TRANSPARENT = {
    r"\dot",
    r"\ddot",
    r"\hat",
    r"\bar",
    r"\tilde",
    r"\vec",
    r"\mathrm",
    r"\mathbf",
    r"\mathit",
    r"\mathfrak",
    r"\boldsymbol",
    r"\text",
    r"\displaystyle",
    r"\underbrace",
    r"\big",
    r"\Big",
}
_BINARY = set("+-=<>")


def latex_width(tex: str) -> float:
    """An estimate of how wide ``tex`` is as display math, in em.

    Fractions count their wider part, sub- and superscripts 70 %, an ``aligned`` or matrix
    block its widest line (the sum of its widest cells).

    >>> latex_width("a + b") < latex_width("a + b + c")
    True
    >>> abs(latex_width(r"\\begin{aligned}&a + b\\\\&+ c\\end{aligned}") - latex_width("a + b"))
    0.0
    """
    tokens = [t for t in _TOKEN.findall(tex) if not t.isspace()]
    pos = 0

    def item() -> float:
        nonlocal pos
        if pos >= len(tokens):
            return 0.0
        t = tokens[pos]
        pos += 1
        if t == "{":
            return run("}")
        if t in ("^", "_"):
            return 0.7 * item()
        if t in (r"\frac", r"\dfrac", r"\tfrac"):
            scale = 0.7 if t == r"\tfrac" else 1.0
            return scale * max(item(), item()) + 0.2
        if t in (r"\left", r"\right", r"\bigl", r"\bigr"):
            delimiter = tokens[pos] if pos < len(tokens) else "."
            pos += 1
            return 0.0 if delimiter == "." else 0.45
        if t == r"\begin":
            return block(name())
        if t in _TRANSPARENT:
            return item()
        if t in _FUNCTIONS:
            return 0.5 * (len(t) - 1) + 0.2
        if t in _EM:
            return _EM[t]
        if t.startswith("\\"):
            return 0.6  # a Greek letter, \ell, …
        if t in _BINARY:
            return 1.3
        if t in ",;:":
            return 0.45
        if t in "()[]|":
            return 0.4
        return 0.55

    def run(stop: str) -> float:
        nonlocal pos
        width = 0.0
        while pos < len(tokens) and tokens[pos] != stop:
            width += item()
        pos += 1
        return width

    def name() -> str:
        """The {name} of an environment."""
        nonlocal pos
        end = tokens.index("}", pos) if "}" in tokens[pos:] else len(tokens)
        text = "".join(tokens[pos + 1 : end])
        pos = end + 1
        return text

    def block(env: str) -> float:
        """An environment up to its \\end: rows split at \\\\, cells at &."""
        nonlocal pos
        columns: list[float] = []
        cell, column = 0.0, 0
        while pos < len(tokens) and tokens[pos] != r"\end":
            t = tokens[pos]
            if t in ("&", r"\\"):
                pos += 1
                columns += [0.0] * (column + 1 - len(columns))
                columns[column] = max(columns[column], cell)
                cell, column = 0.0, (column + 1 if t == "&" else 0)
                continue
            cell += item()
        columns += [0.0] * (column + 1 - len(columns))
        columns[column] = max(columns[column], cell)
        pos += 1  # \end
        name()
        if not env.endswith("matrix"):  # aligned, gathered: no gaps, no delimiters
            return sum(columns)
        return sum(columns) + 1.0 * (len(columns) - 1) + 0.9

    width = 0.0
    while pos < len(tokens):
        width += item()
    return width


class BrokenLatex(LatexPrinter):  # type: ignore[misc]  # sympy ships no types: Any
    """sympy's LaTeX, with every sum wider than ``width`` em broken into aligned lines.

    The lines break between terms, before a + or −, and the continuation lines are indented:
    ``\\begin{aligned}&a + b\\\\&\\quad {}+ c\\end{aligned}`` (the ``{}`` keeps the sign a
    binary operator). A sum inside brackets breaks inside them when it alone is too wide.

    >>> a, b, c, d, e, f = sp.symbols("a:f")
    >>> print(BrokenLatex({}, width=7).doprint(a + b + c + d + e + f))
    \\begin{aligned}&a + b + c + d\\\\&\\quad {}+ e + f\\end{aligned}
    >>> BrokenLatex({}, width=40).doprint(a + b + c) == sp.latex(a + b + c)
    True
    """

    def __init__(
        self, names: dict[sp.Symbol, str], width: float, *, indent: str = r"\quad"
    ) -> None:
        super().__init__({"symbol_names": names})
        self.width = width
        self.indent = indent
        self._depth = 0

    def _print_Add(self, expr: sp.Add, order: str | None = None) -> str:
        # a sum inside a term of a sum shares its line with the factors and the sign
        # before it: it gets a smaller budget, so the outer line fits too
        width = max(self.width * NESTED**self._depth, NESTED_MIN)
        pieces = []
        self._depth += 1
        try:
            for i, term in enumerate(self._as_ordered_terms(expr, order=order)):
                sign = ""
                if i and term.could_extract_minus_sign():
                    sign, term = "- ", -term
                elif i:
                    sign = "+ "
                tex = self._print(term)
                if self._needs_add_brackets(term):
                    tex = rf"\left({tex}\right)"
                pieces.append(sign + tex)
        finally:
            self._depth -= 1
        flat = " ".join(pieces)
        if len(pieces) < 2 or latex_width(flat) <= width:
            return flat
        lines = [pieces[0]]
        for piece in pieces[1:]:
            if latex_width(lines[-1] + " " + piece) > width:
                lines.append("{}" + piece)
            else:
                lines[-1] += " " + piece
        return r"\begin{aligned}&" + rf"\\&{self.indent} ".join(lines) + r"\end{aligned}"


def stacked(tex: str) -> str:
    """The parts of a step one per line: ``A,\\quad B`` → ``A, \\\\ B`` in a ``gathered``.

    Only separators outside every brace and environment split (not those inside a matrix).

    >>> stacked(r"q = (x)^T,\\quad x\\ [m]")
    '\\\\begin{gathered}q = (x)^T, \\\\\\\\ x\\\\ [m]\\\\end{gathered}'
    >>> stacked("a = b")
    'a = b'
    """
    parts, depth, start, i = [], 0, 0, 0
    while i < len(tex):
        if tex.startswith((r"\begin", r"\left"), i) or tex[i] == "{":
            depth += 1
        elif tex.startswith((r"\end", r"\right"), i) or tex[i] == "}":
            depth -= 1
        for sep in (r",\quad", r":\quad"):
            if depth == 0 and tex.startswith(sep, i):
                parts.append(tex[start:i] + sep[0])
                start = i + len(sep)
                i = start - 1
                break
        i += 1
    if not parts:
        return tex
    parts.append(tex[start:])
    return r"\begin{gathered}" + r" \\ ".join(p.strip() for p in parts) + r"\end{gathered}"


def count_ops_fast(expr: sp.Basic | float) -> int:
    """The operation count of the expression tree, like ``sympy.count_ops`` (±1 per node).

    Memoized on the DAG: a shared subexpression is counted as often as it occurs but walked
    once, so the size of a PUMA 560 entry (10⁵ operations) costs milliseconds, not seconds.
    """
    memo: dict[int, int] = {}

    def ops(e: sp.Basic) -> int:
        hit = memo.get(id(e))
        if hit is not None:
            return hit
        args = e.args
        if not args:
            n = 0 if (e.is_Atom and not e.is_Rational) or e.is_Integer else 1
        elif e.is_Add or e.is_Mul:
            n = len(args) - 1 + sum(ops(a) for a in args)
        else:
            n = 1 + sum(ops(a) for a in args)
        memo[id(e)] = n
        return n

    return ops(sp.sympify(expr))


def is_small(expr: sp.Basic | float, limit: int = LATEX_OPS) -> bool:
    """Whether an expression is small enough to print in full."""
    return count_ops_fast(expr) <= limit


def _entry(e: sp.Basic, printer: BrokenLatex, name: str) -> str:
    """One entry in full, or its name and size when it is too large to print."""
    if is_small(e, LATEX_OPS):
        printed: str = printer.doprint(e)
        return printed
    return rf"{name}\,[{count_ops_fast(e)}\ \text{{ops}}]"


def _index(M: sp.MatrixBase, r: int, c: int) -> str:
    return f"{r + 1}" if M.cols == 1 else f"{r + 1}{c + 1}"


def latex_of(expr: sp.Basic, names: dict[sp.Symbol, str], *, label: str = "") -> str:
    """LaTeX of an expression or matrix in the system's own symbols; summaries when huge.

    Printed in the current :class:`Layout` (:func:`latex_layout`): long sums in lines, and
    in the narrow layout a matrix as its list of entries ``label_{ij} = …`` (a symmetric
    one as its upper triangle, ``d_{12} = d_{21} = …``).
    """
    layout = _LAYOUT.get()
    if isinstance(expr, sp.MatrixBase):
        if 0 in expr.shape:
            return r"\text{(none)}"
        name = label or "a"
        if layout.entries and expr.shape != (1, 1):
            return _entries(expr, names, name, layout)
        # a cell gets its share of the line (but never so little that every sum breaks)
        printer = BrokenLatex(names, max(layout.width / expr.cols, 12.0), indent=layout.indent)
        rows = []
        for r in range(expr.rows):
            cells = [
                _entry(expr[r, c], printer, f"{name}_{{{_index(expr, r, c)}}}")
                for c in range(expr.cols)
            ]
            rows.append(" & ".join(cells))
        return r"\begin{pmatrix}" + r" \\ ".join(rows) + r"\end{pmatrix}"
    printer = BrokenLatex(names, layout.width, indent=layout.indent)
    if is_small(expr, LATEX_OPS):
        printed: str = printer.doprint(expr)
        return printed
    return rf"{label or 'f'}\,[{count_ops_fast(expr)}\ \text{{operations}}]"


def _entries(M: sp.MatrixBase, names: dict[sp.Symbol, str], label: str, layout: Layout) -> str:
    """``(label_{ij}):`` and one aligned line per entry."""
    symmetric = M.is_square and all(M[r, c] == M[c, r] for r in range(M.rows) for c in range(r))
    rows = []
    for r in range(M.rows):
        for c in range(M.cols):
            if symmetric and c < r:
                continue
            name = f"{label}_{{{_index(M, r, c)}}}"
            if symmetric and c != r:
                name += f" = {label}_{{{c + 1}{r + 1}}}"
            room = max(layout.line - latex_width(name + " ="), NESTED_MIN)
            printer = BrokenLatex(names, room, indent=layout.indent)
            rows.append(f"{name} &= {_entry(M[r, c], printer, '')}")
    index = "i" if M.cols == 1 else "ij"
    # ":\quad" at the top level of a step is where stacked() starts a new line: the list
    # goes below "D(q) = (d_ij):", not beside it
    return (
        rf"\left({label}_{{{index}}}\right):\quad \begin{{aligned}}"
        + r" \\ ".join(rows)
        + (r"\end{aligned}")
    )


def velocity_terms(expr: sp.Expr, q_dot: Sequence[sp.Symbol]) -> dict[str, list[sp.Expr]]:
    """Split a quadratic-in-q̇ expression into centrifugal (q̇_i²) and Coriolis (q̇_i q̇_j)."""
    out: dict[str, list[sp.Expr]] = {"centrifugal": [], "coriolis": [], "other": []}
    for term in sp.Add.make_args(sp.expand(expr)):
        powers = [term.as_powers_dict().get(v, 0) for v in q_dot]
        if sorted(powers)[-1:] == [2] and sum(powers) == 2:
            out["centrifugal"].append(term)
        elif sum(powers) == 2:
            out["coriolis"].append(term)
        elif term != 0:
            out["other"].append(term)
    return out


def _row(entries: Sequence[sp.Expr], names: dict[sp.Symbol, str], label: str) -> str:
    """A vector written as a transposed row, ``(a,\\ b)^T``; entry by entry when narrow."""
    if _LAYOUT.get().entries:
        return latex_of(sp.Matrix(entries), names, label=label)
    return "(" + ",\\ ".join(sp.latex(t, symbol_names=names) for t in entries) + ")^T"


def _vec(entries: Sequence[sp.Expr], names: dict[sp.Symbol, str], label: str) -> str:
    return latex_of(sp.Matrix(entries), names, label=label)


def build_steps(der: Derivation) -> list[Step]:
    """The list of :class:`~.results.Step` for a derivation, each in both layouts.

    ``step.latex`` is printed in :data:`WIDE`, ``step.narrow`` in :data:`NARROW` with the
    step's parts stacked (:func:`stacked`).
    """
    return in_both_layouts(lambda: _build_steps(der))


def in_both_layouts(build: Callable[[], Sequence[Step]]) -> list[Step]:
    """``build()``'s steps with ``narrow`` filled from a second run in :data:`NARROW`."""
    wide = in_layout(WIDE, build)
    narrow = in_layout(NARROW, build)
    return [
        replace(w, latex=_fitted(w.latex), narrow=stacked(n.latex))
        for w, n in zip(wide, narrow, strict=True)
    ]


def _fitted(tex: str) -> str:
    """``tex`` on one line when it fits :data:`WIDE`, else its parts one per line."""
    return tex if latex_width(tex) <= WIDE.width else stacked(tex)


def _build_steps(der: Derivation) -> list[Step]:
    spec = der.spec
    names = spec.latex_names()
    q, qd, n = spec.q, spec.q_dot, spec.n
    qlat = [names[s] for s in q]
    qdlat = [names[s] for s in qd]
    steps: list[Step] = []

    def add(id_: str, title: str, latex: str, text: str) -> None:
        steps.append(Step(id_, title, latex, text))

    coords = ", ".join(f"{c.latex}\\ [\\mathrm{{{c.unit or '-'}}}]" for c in spec.coordinates)
    add(
        "coordinates",
        "Generalized coordinates",
        rf"q = ({', '.join(qlat)})^T,\quad {coords}",
        f"Choose {n} generalized coordinate{'s' if n > 1 else ''}, one per degree of freedom; "
        "velocities and accelerations are written with dots.",
    )
    add(
        "kinetic_energy",
        "Kinetic energy",
        "T = " + latex_of(der.kinetic_energy, names, label="T"),
        "Add up ½ m v·v (and ½ ωᵀ I ω for rigid bodies) over the bodies; T is quadratic "
        "in the velocities.",
    )
    add(
        "potential_energy",
        "Potential energy",
        "V = " + latex_of(der.potential_energy, names, label="V"),
        "Gravity contributes m g h for every mass, h its height; V depends on q only."
        if not spec.time_dependent
        else "Gravity contributes m g h for every mass, h its height; here V depends on q "
        "and on the time t (a support driven in time moves the masses with it).",
    )
    add(
        "lagrangian",
        "Lagrangian",
        "L = T - V = " + latex_of(der.lagrangian, names, label="L"),
        "The Lagrangian is the kinetic minus the potential energy (Spong 6.3.2).",
    )
    rows = [
        rf"\frac{{\partial L}}{{\partial {v}}} &= " + latex_of(e, names, label=r"p")
        for v, e in zip(qdlat, der.dL_dqdot, strict=True)
    ]
    add(
        "dL_dqdot",
        "Partial derivatives with respect to the velocities",
        r"\begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}",
        "Differentiate L with respect to each velocity (the generalized momenta, 6.3.3).",
    )
    rows = [
        rf"\frac{{d}}{{dt}}\frac{{\partial L}}{{\partial {v}}} &= "
        + latex_of(e, names, label=r"\dot p")
        for v, e in zip(qdlat, der.ddt_dL_dqdot, strict=True)
    ]
    add(
        "ddt",
        "Time derivatives",
        r"\begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}",
        "Take d/dt by the chain rule: each q becomes q̇ and each q̇ becomes q̈ (6.3.4)."
        if not spec.time_dependent
        else "Take the total time derivative: by the chain rule each q becomes q̇ and each "
        "q̇ becomes q̈ (6.3.4), and since L names the time t explicitly, ∂/∂t is added too: "
        "d/dt = Σ q̇ ∂/∂q + Σ q̈ ∂/∂q̇ + ∂/∂t.",
    )
    rows = [
        rf"\frac{{\partial L}}{{\partial {v}}} &= " + latex_of(e, names, label="f")
        for v, e in zip(qlat, der.dL_dq, strict=True)
    ]
    add(
        "dL_dq",
        "Partial derivatives with respect to the coordinates",
        r"\begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}",
        "Differentiate L with respect to each coordinate (6.3.5).",
    )
    tau = der.generalized_forces
    rows = []
    eqs = der.equations
    for k in range(n):
        lhs = latex_of(eqs[k], names, label="E")
        rows.append(lhs + " &= " + latex_of(tau[k], names, label=r"\tau"))
    forces = "τ = ∂P/∂q̇, found from the input power P = τᵀ q̇"
    if spec.power is not None:
        forces += f" (P = {latex_free(spec.power)})"
    add(
        "equations",
        "Euler–Lagrange equations",
        r"\begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}",
        f"Set d/dt ∂L/∂q̇ − ∂L/∂q equal to the generalized forces {forces}.",
    )
    add(
        "matrix_form",
        "Matrix form",
        # on a phone the form without its arguments: the (q, q̇) alone are 5 em
        (
            r"D\ddot q + C\dot q + g = Bu"
            if _LAYOUT.get().entries
            else r"D(q)\ddot q + C(q,\dot q)\dot q + g(q) = B(q)u"
        )
        + r",\quad D(q) = "
        + latex_of(der.mass_matrix, names, label="d"),
        "Collect the q̈ terms into the inertia matrix D(q), the Hessian of T in q̇ (6.3.12); "
        "it is symmetric and positive definite.",
    )
    nz = []
    for i in range(n):
        for j in range(i, n):
            for k in range(n):
                e = der.christoffel[i][j][k]
                if e != 0:
                    pair = f"c_{{{i + 1}{j + 1}{k + 1}}}"
                    if i != j:
                        pair += f" = c_{{{j + 1}{i + 1}{k + 1}}}"
                    nz.append(pair + " &= " + latex_of(e, names, label="c"))
    nz_text = (
        (r"\begin{aligned}" + r" \\ ".join(nz[:60]) + r"\end{aligned}")
        if nz
        else (r"c_{ijk} = 0 \text{ for all } i, j, k")
    )
    if len(nz) > 60:
        nz_text += rf"\quad \text{{(and {len(nz) - 60} more)}}"
    add(
        "christoffel",
        "Christoffel symbols",
        r"c_{ijk} = \tfrac12\left(\frac{\partial d_{kj}}{\partial q_i} + \frac{\partial d_{ki}}"
        r"{\partial q_j} - \frac{\partial d_{ij}}{\partial q_k}\right):\quad " + nz_text,
        "Christoffel symbols of the first kind (Spong 6.3.9), symmetric in i and j; in the "
        "Murray–Li–Sastry indexing Γ_kji = c_ijk. Only the non-zero ones are listed.",
    )
    # centrifugal / Coriolis labelling of C q̇
    Cqd = der.coriolis_matrix * sp.Matrix(qd)
    labels = []
    for k in range(n):
        if not is_small(Cqd[k], LATEX_OPS):
            labels.append(rf"(C\dot q)_{{{k + 1}}} &: [{count_ops_fast(Cqd[k])}\ \text{{ops}}]")
            continue
        parts = velocity_terms(Cqd[k], qd)
        cf = sp.Add(*parts["centrifugal"])
        co = sp.Add(*parts["coriolis"])
        layout = _LAYOUT.get()
        # two braces side by side on a wide line; one under the other on a narrow one
        half = BrokenLatex(
            names, layout.width if layout.entries else layout.width / 2, indent=layout.indent
        )
        sign = "+"
        if co.could_extract_minus_sign():  # "a + −b" reads badly: "a − b"
            sign, co = "-", -co
        between = rf" \\ &\quad {{}}{sign} " if layout.entries else f" {sign} "
        labels.append(
            rf"(C\dot q)_{{{k + 1}}} &= \underbrace{{{half.doprint(cf)}}}"
            rf"_{{\text{{centrifugal}}}}{between}\underbrace{{{half.doprint(co)}}}"
            r"_{\text{Coriolis}}"
        )
    add(
        "coriolis",
        "Coriolis matrix",
        r"C_{kj} = \sum_i c_{ijk}\dot q_i,\quad C = "
        + latex_of(der.coriolis_matrix, names, label="C")
        + r",\quad \begin{aligned}"
        + r" \\ ".join(labels)
        + r"\end{aligned}",
        "Build C from the Christoffel symbols (6.3.13). Terms in q̇_i² are centrifugal, terms "
        "in q̇_i q̇_j with i ≠ j are Coriolis.",
    )
    add(
        "gravity",
        "Gravity vector",
        r"g(q) = \frac{\partial V}{\partial q} = " + latex_of(der.gravity, names, label="g"),
        "The potential energy gives g_k = ∂V/∂q_k (6.3.10), φ_k in Spong.",
    )
    chk = der.checks["skew_symmetry"]
    add(
        "skew_symmetry",
        "Skew-symmetry of Ḋ − 2C",
        r"N = \dot D - 2C,\quad N^T = -N \quad"
        + (r"\checkmark" if chk.ok else r"\times")
        + rf"\ \text{{({chk.method})}}",
        "Theorem 6.3.1: with C built from Christoffel symbols, Ḋ − 2C is skew-symmetric, "
        "so xᵀ(Ḋ − 2C)x = 0 for every x.",
    )
    reg = der.regressor
    if reg is not None and reg.ok:
        text = (
            f"τ is linear in {len(reg.theta)} products of parameters θ_j, Y(q, q̇, q̈) "
            "holds the rest."
        )
        lat = (
            r"Y(q,\dot q,\ddot q)\,\theta = \tau,\quad \theta = "
            + _row(reg.theta, names, r"\theta")
            + r",\quad Y = "
            + latex_of(reg.Y, names, label="y")
        )
        if der.base is not None:
            lat += r",\quad \theta_{\text{base}} = " + _row(der.base.theta, names, r"\theta")
            text += (
                f" A minimal base set has {len(der.base.theta)} parameters"
                + (": " + "; ".join(der.base.relations) if der.base.relations else "")
                + "."
            )
        add("regressor", "Linearity in the parameters", lat, text)
    else:
        add(
            "regressor",
            "Linearity in the parameters",
            r"Y(q,\dot q,\ddot q)\,\theta = \tau",
            "The symbolic regressor of this system is not expanded here (too large); see "
            "the numeric regressor of the numeric stage.",
        )
    return steps


def latex_free(expr: sp.Basic) -> str:
    """A short plain-text rendering (for the step sentences)."""
    return str(expr) if is_small(expr, 60) else "…"


def beyond_natural_steps(der: Derivation) -> list[Step]:
    """The steps of the terms beyond ``D q̈ + C q̇ + g = τ``, shown after the matrix form:
    a kinetic energy with parts linear in or free of q̇ (a moving frame), the explicit
    time of a driven support and Rayleigh's dissipation. Empty for a system in the
    natural form."""
    spec = der.spec
    names = spec.latex_names()
    steps: list[Step] = []
    if der.kinetic_parts is not None:
        T2, T1, T0 = der.kinetic_parts
        steps.append(
            Step(
                "kinetic_parts",
                "Kinetic energy by degree in the velocities",
                r"T = T_2 + T_1 + T_0,\quad T_2 = "
                + latex_of(T2, names, label="T_2")
                + r",\quad T_1 = "
                + latex_of(T1, names, label="T_1")
                + r",\quad T_0 = "
                + latex_of(T0, names, label="T_0"),
                "Here T is not a quadratic form in q̇ (the coordinates are measured in a moving "
                "frame): T₂ is quadratic, T₁ linear and T₀ free of the velocities. D(q) is the "
                "Hessian of T₂ alone; T₁ gives a gyroscopic force and T₀ acts as a potential −T₀.",
            )
        )
        steps.append(
            Step(
                "gyroscopic",
                "Gyroscopic and rate-free terms",
                r"D\ddot q + C\dot q + G\dot q + \frac{\partial (V - T_0)}{\partial q} = \tau,"
                r"\quad G = \frac{\partial a}{\partial q} - \frac{\partial a}{\partial q}^T = "
                + latex_of(der.gyroscopic, names, label="G")
                + r",\quad -\frac{\partial T_0}{\partial q} = "
                + latex_of(der.rate_free_force, names, label="f"),
                "With T₁ = aᵀq̇, d/dt ∂T₁/∂q̇ − ∂T₁/∂q = G q̇ with G skew-symmetric: a gyroscopic "
                "force that does no work. T₀ enters like a potential, V − T₀ (the centrifugal "
                "potential of a rotating frame). The frame's motion can do work, so the energy "
                "T + V is not conserved; the Jacobi integral h = T₂ − T₀ + V is, without inputs "
                "and dissipation, and it is the energy the ledger tracks."
                if der.drive_power is None
                else "With T₁ = aᵀq̇, d/dt ∂T₁/∂q̇ − ∂T₁/∂q = G q̇ + ∂a/∂t, with G "
                "skew-symmetric: a gyroscopic force that does no work, and the explicit-time "
                "part ∂a/∂t, shown in the next step. T₀ enters like a potential, V − T₀.",
            )
        )
    if der.explicit_time is not None and der.drive_power is not None:
        steps.append(
            Step(
                "explicit_time",
                "Explicit time: the drive",
                r"\frac{\partial}{\partial t}\left(D\dot q + a\right) = "
                + latex_of(der.explicit_time, names, label="e")
                + r",\quad \frac{dh}{dt} = \tau^T\dot q - \frac{\partial L}{\partial t},"
                r"\quad -\frac{\partial L}{\partial t} = "
                + latex_of(der.drive_power, names, label="P"),
                "The Lagrangian names the time t: the support is moved by a prescribed "
                "motion. So d/dt ∂L/∂q̇ has the part ∂/∂t(D q̇ + a) that the time itself makes "
                "(the support's acceleration), moved into the equations. The energy is not "
                "conserved, because the drive does work on the system; and since ∂L/∂t ≠ 0 "
                "the Jacobi integral h = T₂ − T₀ + V is not conserved either: along every "
                "motion dh/dt = τᵀq̇ − ∂L/∂t (− q̇ᵀ∂R/∂q̇ with a damper). The energy ledger "
                "balances h and counts −∂L/∂t as the work of the drive.",
            )
        )
    if der.damping is not None:
        rows = [
            rf"\frac{{\partial R}}{{\partial {names[v]}}} &= " + latex_of(e, names, label="r")
            for v, e in zip(spec.q_dot, der.damping, strict=True)
        ]
        steps.append(
            Step(
                "dissipation",
                "Rayleigh dissipation",
                r"R = "
                + latex_of(der.dissipation, names, label="R")
                + r",\quad D\ddot q + C\dot q + g + \frac{\partial R}{\partial \dot q} = \tau,"
                r"\quad \begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}",
                "Friction that grows with the velocity is given by Rayleigh's dissipation "
                "function R(q, q̇): its generalized force −∂R/∂q̇ moves to the left-hand side "
                "as +∂R/∂q̇. It takes the power q̇ᵀ ∂R/∂q̇ (2R for a quadratic R) out of the "
                "mechanical energy, which the energy ledger counts.",
            )
        )
    return steps
