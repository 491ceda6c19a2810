"""sympy → Python source with common-subexpression elimination (pydy-style code generation).

One *kernel* evaluates several outputs that share subexpressions (e.g. D(q) and the bias
C q̇ + g). Two variants are generated from the same CSE:

* ``batched`` — numpy code; every argument may carry leading batch dimensions
  (``q`` of shape ``(..., n)``), outputs are ``(..., *shape)``;
* ``scalar`` — ``math`` code on Python floats for one state: no numpy call per operation,
  which is what makes single-state evaluation fast.

>>> import sympy as sp, numpy as np
>>> x, y, a = sp.symbols("x y a")
>>> k = build_kernel("demo", {"out": sp.Matrix([[a*sp.sin(x)**2, a*sp.sin(x)*y]])},
...                  (("q", (x,)), ("qd", (y,)), ("p", (a,))))
>>> k.scalar([0.5], [2.0], [3.0])["out"].round(6)
array([[0.689547, 2.876553]])
>>> k.batched(np.array([[0.5], [0.0]]), np.array([[2.0], [1.0]]), np.array([3.0]))["out"].shape
(2, 1, 2)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy
import sympy as sp
from numpy.typing import ArrayLike
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.pycode import PythonCodePrinter

__all__ = ["Kernel", "build_kernel", "kernel_from_source"]

ArgSpec = tuple[tuple[str, tuple[sp.Symbol, ...]], ...]


@dataclass(frozen=True)
class Kernel:
    """A compiled group of outputs. ``source`` is kept so the kernel can be cached."""

    name: str
    arg_names: tuple[str, ...]
    shapes: dict[str, tuple[int, ...]]
    source: str
    batched: Callable[..., dict[str, numpy.ndarray]]
    """numpy code: every argument an array with leading batch dimensions."""
    scalar: Callable[..., dict[str, numpy.ndarray]]
    """``math`` code for one state (1-D arguments): no numpy overhead per call."""
    ops: int

    def __call__(self, *args: ArrayLike) -> dict[str, numpy.ndarray]:
        """Dispatch: 1-D arguments → scalar code, anything batched → numpy code."""
        for a in args:
            if numpy.ndim(a) > 1:
                break
        else:
            return self.scalar(*args)
        return self.batched(*(numpy.asarray(a, float) for a in args))


def _identifier(i: int) -> str:
    return f"_a{i}"


def build_kernel(name: str, outputs: dict[str, sp.MatrixBase | sp.Expr], args: ArgSpec) -> Kernel:
    """Generate and compile a kernel; ``args`` = ((arg_name, symbols), …) in call order."""
    names: list[str] = []
    flat: list[sp.Expr] = []
    shapes: dict[str, tuple[int, ...]] = {}
    for out, value in outputs.items():
        M = value if isinstance(value, sp.MatrixBase) else sp.Matrix([[value]])
        shapes[out] = (M.rows, M.cols) if isinstance(value, sp.MatrixBase) else ()
        names.append(out)
        flat.extend(list(M))
    repl, reduced = sp.cse(
        flat,
        symbols=sp.numbered_symbols("_x"),
    )
    # Rename argument symbols to safe identifiers (parameter names like `lambda` or `I`
    # must never reach the generated source as names).
    rename: dict[sp.Symbol, sp.Symbol] = {}
    unpack_b, unpack_s = [], []
    for a_name, syms in args:
        for j, s in enumerate(syms):
            ident = _identifier(len(rename))
            rename[s] = sp.Symbol(ident)
            unpack_b.append(f"    {ident} = {a_name}[..., {j}]")
            unpack_s.append(f"    {ident} = {a_name}[{j}]")
    repl = [(lhs, rhs.xreplace(rename)) for lhs, rhs in repl]
    reduced = [e.xreplace(rename) for e in reduced]
    free = set().union(*(e.free_symbols for _, e in repl), *(e.free_symbols for e in reduced))
    known = set(rename.values()) | {lhs for lhs, _ in repl}
    if free - known:
        raise ValueError(f"kernel {name}: unbound symbols {sorted(map(str, free - known))}")
    arg_list = ", ".join(a for a, _ in args)
    npp, pyp = NumPyPrinter({"fully_qualified_modules": True}), PythonCodePrinter()

    def body(printer: PythonCodePrinter, unpack: list[str], batched: bool) -> list[str]:
        lines = [f"def {name}_{'batched' if batched else 'scalar'}({arg_list}):"]
        if not batched:
            lines += [f"    {a} = list(map(float, {a}))" for a, _ in args]
        lines += unpack
        lines += [f"    {lhs} = {printer.doprint(rhs)}" for lhs, rhs in repl]
        if batched:
            lines.append(
                "    _shape = numpy.broadcast_shapes("
                + ", ".join(f"numpy.shape({a})[:-1]" for a, _ in args)
                + ")"
            )
        pos = 0
        results = []
        for out in names:
            shp = shapes[out]
            size = math.prod(shp) if shp else 1
            exprs = reduced[pos : pos + size]
            pos += size
            if batched:
                lines.append(f"    _{out} = numpy.empty(_shape + {shp!r})")
                for idx, e in enumerate(exprs):
                    at = numpy.unravel_index(idx, shp) if shp else ()
                    sub = ", ".join(["...", *map(str, at)])
                    lines.append(f"    _{out}[{sub}] = {printer.doprint(e)}")
            else:
                vals = ", ".join(printer.doprint(e) for e in exprs)
                lines.append(f"    _{out} = numpy.array([{vals}], dtype=float).reshape({shp!r})")
            results.append(f"{out!r}: _{out}")
        lines.append("    return {" + ", ".join(results) + "}")
        return lines

    source = "\n".join([*body(npp, unpack_b, True), "", *body(pyp, unpack_s, False)]).replace(
        "math.", "_m."
    )
    ops = sum(sp.count_ops(rhs) for _, rhs in repl) + sum(sp.count_ops(e) for e in reduced)
    # the argument order, as a docstring of the generated functions (pydy-style)
    doc = [f"Generated kernel {name!r} ({len(repl)} common subexpressions).", "", "Arguments:"]
    doc += [f"  {a}[..., {len(syms)}] = ({', '.join(map(str, syms))})" for a, syms in args]
    doc += ["Returns a dict:"] + [
        f"  {o}: shape (..., {', '.join(map(str, shapes[o]))})" for o in names
    ]
    source = f"__doc__ = {chr(10).join(doc)!r}\n" + source
    return kernel_from_source(name, tuple(a for a, _ in args), shapes, source, ops)


def kernel_from_source(
    name: str, arg_names: Sequence[str], shapes: dict[str, tuple[int, ...]], source: str, ops: int
) -> Kernel:
    """Compile generated source (our own, from :func:`build_kernel` or its cache)."""
    namespace: dict[str, Any] = {"numpy": numpy, "_m": math}
    code = compile(source, f"<lagrangelab kernel {name}>", "exec")
    # generated by build_kernel from sympy expressions, never user text; from the disk
    # cache only once its HMAC is checked (mechanics/cache.py)
    exec(code, namespace)
    batched, scalar = namespace[f"{name}_batched"], namespace[f"{name}_scalar"]
    batched.__doc__ = scalar.__doc__ = namespace.get("__doc__")
    return Kernel(name, tuple(arg_names), shapes, source, batched, scalar, ops)
