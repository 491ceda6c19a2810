"""The derivation's LaTeX in two layouts (mechanics/steps.py): broken lines that fit.

A sum broken into aligned lines must still be the same sum — the breaks add layout, never
change a term, its sign or its order — and each line must fit the width it was broken
for; the narrow layout lists a matrix entry by entry, a symmetric one by its upper
triangle.
"""

from __future__ import annotations

import re

import pytest
import sympy as sp

from lagrangelab.mechanics.steps import (
    NARROW,
    WIDE,
    BrokenLatex,
    in_layout,
    latex_of,
    latex_width,
)

SYSTEMS = ["cartpole", "planar_elbow", "planar_elbow_remote", "mls_3link"]


def _flat(tex: str) -> str:
    """``tex`` without the line-breaking markup and without spaces."""
    tex = re.sub(r"\\begin\{aligned\}&|\\end\{aligned\}", "", tex)
    tex = re.sub(r"\\\\&(\\quad|\\;) \{\}", "", tex)
    return re.sub(r"\s+", "", tex)


def _expressions(der):
    yield der.kinetic_energy
    yield der.potential_energy
    yield der.lagrangian
    yield from (e for e in der.mass_matrix if sp.count_ops(e) < 400)
    yield from der.gravity


@pytest.mark.parametrize("system_id", SYSTEMS)
@pytest.mark.parametrize("width", [WIDE.width, NARROW.width, 5.0])
def test_a_broken_sum_reads_as_sympys_own_latex(derived, system_id, width) -> None:
    der = derived(system_id)
    broken = 0
    for e in _expressions(der):
        tex = BrokenLatex({}, width).doprint(e)
        broken += r"\begin{aligned}" in tex
        assert _flat(tex) == re.sub(r"\s+", "", sp.latex(e)), (e, tex)
    if width < WIDE.width or system_id != "cartpole":
        assert broken, "no sum of the system was long enough to break"


@pytest.mark.parametrize("width", [8.0, 12.0, 20.0])  # never below NESTED_MIN (7 em)
def test_every_line_of_a_broken_sum_fits_its_width(width) -> None:
    terms = sp.symbols("a1:31")
    tex = BrokenLatex({}, width).doprint(sp.Add(*terms))
    body = tex.removeprefix(r"\begin{aligned}&").removesuffix(r"\end{aligned}")
    lines = [re.sub(r"^\\quad \{\}", "", line) for line in body.split(r"\\&")]
    assert len(lines) > 1
    assert all(latex_width(line) <= width for line in lines), lines
    assert sum(line.count("a_{") for line in lines) == 30  # every term, once


def test_the_narrow_layout_lists_a_symmetric_matrix_by_its_upper_triangle(derived) -> None:
    der = derived("planar_elbow")
    wide = latex_of(der.mass_matrix, {}, label="d")
    narrow = in_layout(NARROW, lambda: latex_of(der.mass_matrix, {}, label="d"))
    assert wide.startswith(r"\begin{pmatrix}")
    assert "d_{11} &=" in narrow and "d_{12} = d_{21} &=" in narrow and "d_{22} &=" in narrow
    assert not re.search(r"(?<!= )d_\{21\} &=", narrow)  # the lower triangle: not repeated
    step = next(s for s in der.steps if s.id == "matrix_form")
    assert "d_{12} = d_{21}" in step.narrow and r"\begin{pmatrix}" in step.latex
