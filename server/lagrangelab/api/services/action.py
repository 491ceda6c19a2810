"""The action widget's formulas in a system's own symbols (sympy → LaTeX): the
Lagrangian, the action, the perturbation δ(t), the first and second variation and the
discrete Lagrangian. The ones that depend on the system only are made once per system."""

from __future__ import annotations

import threading

import numpy as np
import sympy as sp

from ...mechanics.action import action_terms, perturbation_symbols, second_variation_integrand

__all__ = ["formulas", "perturbation_latex"]


def _names(spec) -> tuple[dict, tuple, tuple]:
    """LaTeX names of the system's symbols and of the perturbation symbols δ, δ̇."""
    names = dict(spec.latex_names())
    deltas, deltas_dot = perturbation_symbols(spec.q)
    for c, d, dd in zip(spec.coordinates, deltas, deltas_dot, strict=True):
        sub = "" if len(deltas) == 1 else f"_{{{c.latex}}}"
        names[d] = rf"\delta{sub}"
        names[dd] = rf"\dot\delta{sub}"
    return names, deltas, deltas_dot


_FORMULAS: dict[tuple[str, str], dict[str, str]] = {}


_FORMULAS_LOCK = threading.Lock()


def formulas(spec, der) -> dict[str, str]:
    """The formulas that depend on the system only (sympy → LaTeX), once per system."""
    key = (spec.id, spec.fingerprint())
    with _FORMULAS_LOCK:
        hit = _FORMULAS.get(key)
        if hit is not None:
            return hit
        terms = action_terms(der)
        names, deltas, deltas_dot = _names(spec)
        dLdq = [sp.Symbol(f"dLdq{i}") for i in range(len(deltas))]
        dLdv = [sp.Symbol(f"dLdv{i}") for i in range(len(deltas))]
        first = sp.Add(
            *(a * d + b * dd for a, b, d, dd in zip(dLdq, dLdv, deltas, deltas_dot, strict=True))
        )
        first_names = dict(names)
        for a, b, c, qd in zip(dLdq, dLdv, spec.coordinates, spec.q_dot, strict=True):
            first_names[a] = rf"\frac{{\partial L}}{{\partial {c.latex}}}"
            first_names[b] = rf"\frac{{\partial L}}{{\partial {names[qd]}}}"
        T = sp.latex(der.kinetic_energy, symbol_names=names)
        V = der.potential_energy
        V_tex = sp.latex(V, symbol_names=names)
        V_tex = rf"\left({V_tex}\right)" if isinstance(V, sp.Add) else V_tex
        out = {
            "lagrangian": rf"L = T - V = {T} - {V_tex}" if V != 0 else f"L = T = {T}",
            "action": r"S[q + \varepsilon\delta] = \int_0^{t_f} L\big(q + \varepsilon\delta,"
            r"\ \dot q + \varepsilon\dot\delta\big)\,dt",
            "first_variation": r"\frac{dS}{d\varepsilon}\Big|_0 = \int_0^{t_f} \Big("
            + sp.latex(first, symbol_names=first_names)
            + r"\Big)\,dt",
            "second_variation": r"\frac{d^2S}{d\varepsilon^2}\Big|_0 = \int_0^{t_f} \Big("
            + _quadratic_form(second_variation_integrand(terms), deltas_dot, deltas, names)
            + r"\Big)\,dt",
            "discrete_lagrangian": r"S_d = \sum_k h\,L\Big(\tfrac{q_k + q_{k+1}}{2},"
            r"\ \tfrac{q_{k+1} - q_k}{h}\Big)",
        }
        _FORMULAS[key] = out
        return out


def _quadratic_form(expr: sp.Expr, rates: tuple, values: tuple, names: dict) -> str:
    """A quadratic form in δ, δ̇ written coefficient × monomial: the δ̇ terms first."""
    monomials = []
    for group in ((rates, rates), (values, rates), (values, values)):
        for i, a in enumerate(group[0]):
            for b in group[1][(i if group[0] is group[1] else 0) :]:
                monomials.append(a * b)
    poly = sp.Poly(expr, *values, *rates)
    parts = []
    for mono in monomials:
        coeff = sp.factor_terms(poly.coeff_monomial(mono))
        if coeff == 0:
            continue
        sign = " - " if coeff.could_extract_minus_sign() else " + "
        coeff = -coeff if sign == " - " else coeff
        c = sp.latex(coeff, symbol_names=names)
        if isinstance(coeff, sp.Add):
            c = rf"\left({c}\right)"
        elif coeff == 1:
            c = ""
        parts.append(sign + c + r"\," + sp.latex(mono, symbol_names=names))
    text = "".join(parts)
    return (text[3:] if text.startswith(" + ") else "-" + text[3:]) if text else "0"


def perturbation_latex(spec, amplitudes: np.ndarray) -> str:
    """δ_i(t) = Σ_k a_ik sin(kπt/t_f) with the amplitudes rounded to 3 digits."""
    names, deltas, _ = _names(spec)
    t, tf = sp.Symbol("t"), sp.Symbol("t_f")
    rows = []
    for d, row in zip(deltas, amplitudes, strict=True):
        expr = sp.Add(
            *(
                sp.Float(round(float(a), 3), 3) * sp.sin(sp.Integer(k + 1) * sp.pi * t / tf)
                for k, a in enumerate(row)
                if round(float(a), 3) != 0
            )
        )
        rows.append(rf"{names[d]}(t) = {sp.latex(expr)}")
    return r",\quad ".join(rows)
