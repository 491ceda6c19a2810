"""The safe parser: what it accepts, what it refuses, and that it never runs code."""

from __future__ import annotations

import re
import time

import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from lagrangelab.exercises.parser import MAX_LENGTH, ParseError, Parser, tokenize

NAMES = [
    "q1",
    "q2",
    "q1_dot",
    "q2_dot",
    "q1_ddot",
    "m1",
    "m2",
    "l1",
    "lc1",
    "lc2",
    "I1",
    "g",
    "theta",
    "theta_dot",
    "lambda",
    "beta",
    "E",
    "N",
]
SYM = {n: sp.Symbol(n) for n in NAMES}
P = Parser(SYM)
S = SYM


def same(a, b) -> bool:
    return sp.simplify(a - b) == 0


@pytest.mark.parametrize(
    "text, expected",
    [
        ("2 l1 lc2 cos(q2)", 2 * S["l1"] * S["lc2"] * sp.cos(S["q2"])),
        ("m1*lc1^2 + I1", S["m1"] * S["lc1"] ** 2 + S["I1"]),
        ("m1 lc1**2", S["m1"] * S["lc1"] ** 2),
        ("-x", None),
        ("-q1^2", -(S["q1"] ** 2)),
        ("2^3^2", sp.Integer(2) ** 9),
        ("1/2 m1 q1_dot^2", S["m1"] * S["q1_dot"] ** 2 / 2),
        ("0.5 m1", S["m1"] / 2),
        ("1e-3 g", S["g"] / 1000),
        ("l_c1 + l_{c2}", S["lc1"] + S["lc2"]),
        ("sin(q1)^2 + cos(q1)^2", sp.sin(S["q1"]) ** 2 + sp.cos(S["q1"]) ** 2),
        ("m2l1", S["m2"] * S["l1"]),
        ("θ_dot + θ", S["theta_dot"] + S["theta"]),
        ("sqrt(g/l1)", sp.sqrt(S["g"] / S["l1"])),
        ("pi/2", sp.pi / 2),
        ("lambda + beta + E + N", S["lambda"] + S["beta"] + S["E"] + S["N"]),
        (r"\frac{1}{2} m_1 \dot{q}_1^2", S["m1"] * S["q1_dot"] ** 2 / 2),
        (r"\left( m_1 + m_2 \right) g \cos q_1", (S["m1"] + S["m2"]) * S["g"] * sp.cos(S["q1"])),
        (r"\ddot{q}_1 \cdot m_1", S["q1_ddot"] * S["m1"]),
        (r"\sin^2 q_1", sp.sin(S["q1"]) ** 2),
        (r"\sqrt{l_{1}}", sp.sqrt(S["l1"])),
        (r"\dot{\theta}", S["theta_dot"]),
        ("2(q1 + q2)", 2 * (S["q1"] + S["q2"])),
        ("(q1)(q2)", S["q1"] * S["q2"]),
    ],
)
def test_accepted_expressions(text, expected):
    if expected is None:
        with pytest.raises(ParseError, match="unknown name 'x'"):
            P.parse(text)
        return
    assert same(P.parse(text), expected)


def test_equations_vectors_and_matrices():
    eq = P.parse("m1 q1_ddot + m1 g = 0")
    assert isinstance(eq, sp.Eq) and same(eq.lhs, S["m1"] * S["q1_ddot"] + S["m1"] * S["g"])
    v = P.parse("[q1, 2 q2]")
    assert v == sp.ImmutableMatrix([[S["q1"]], [2 * S["q2"]]])
    M = P.parse("[[m1 + m2, 0], [0, m2]]")
    assert M == sp.ImmutableMatrix([[S["m1"] + S["m2"], 0], [0, S["m2"]]])
    assert P.parse("[m1 + m2, 0; 0, m2]") == M
    assert P.parse("2 [[1, 0], [0, 1]]") == 2 * sp.eye(2)


def test_sympy_default_names_are_not_special():
    """I is not the imaginary unit, E not Euler's number, unless the lesson says so."""
    assert P.parse("I1") == S["I1"]
    with pytest.raises(ParseError, match="unknown name 'I'"):
        P.parse("I")
    assert P.parse("E") == S["E"] and P.parse("E").is_Symbol
    with pytest.raises(ParseError, match="unknown name 'S'"):
        P.parse("S")
    with pytest.raises(ParseError, match="unknown name 'gamma'"):
        P.parse("gamma")


@pytest.mark.parametrize(
    "text, message",
    [
        ("__import__('os').system('true')", "unexpected character"),
        ("q1.__class__", "unexpected character"),
        ("lambda: 1", "unexpected character"),
        ("exec(q1)", "unknown name 'exec'"),
        ("eval", "unknown name 'eval'"),
        ("open(q1)", "unknown name 'open'"),
        ("Symbol(q1)", "unknown name 'Symbol'"),
        ("q1 +", "ends too early"),
        ("(q1", "expected ')'"),
        ("q1)", "unexpected ')'"),
        ("q1 / 0", "division by zero"),
        ("2^1000", "exponents are limited"),
        ("q1^(10^10)", "exponents are limited"),
        ("9" * 60, "too many digits"),
        ("[q1, q2; q1]", "different lengths"),
        ("", "empty"),
        (r"\input{x}", "not supported"),
        ("q1'", "primes"),
        ("sin", "needs an argument"),
        ("[1, 2] / [1, 2]", "cannot divide"),
    ],
)
def test_refused_with_a_message(text, message):
    with pytest.raises(ParseError, match=re.escape(message)):
        P.parse(text)


def test_bounded_input():
    with pytest.raises(ParseError, match=f"longer than {MAX_LENGTH}"):
        P.parse("q1+" * 1000 + "q1")
    with pytest.raises(ParseError, match="nested deeper"):
        P.parse("(" * 200 + "q1" + ")" * 200)


def test_error_names_the_column():
    with pytest.raises(ParseError) as e:
        P.parse("m1 + foo")
    assert e.value.column == 6 and "allowed: " in str(e.value)


def test_never_calls_sympify_or_parse_expr(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("sympify/parse_expr must never be called")

    import sympy.parsing.sympy_parser as spp

    monkeypatch.setattr(sp, "sympify", boom)
    monkeypatch.setattr(spp, "parse_expr", boom)
    monkeypatch.setattr(sp, "parse_expr", boom, raising=False)
    assert same(P.parse(r"\frac{m_1}{2} \dot{q}_1^2"), S["m1"] * S["q1_dot"] ** 2 / 2)
    assert P.parse("[[m1, 0], [0, m2]] = [[m1, 0], [0, m2]]") is not None


def test_tokens():
    toks = [(t.kind, t.text) for t in tokenize(r"2 l_{c1} \cos(q_2)")]
    assert toks == [
        ("num", "2"),
        ("name", "l"),
        ("op", "_"),
        ("op", "{"),
        ("name", "c1"),
        ("op", "}"),
        ("latex", r"\cos"),
        ("op", "("),
        ("name", "q_2"),
        ("op", ")"),
        ("end", ""),
    ]


@pytest.mark.parametrize(
    "text, expected",
    [
        (r"\ell_{c1}", "lc1"),
        ("ℓ_1", "l1"),
        (r"\dot\theta", "theta_dot"),
        (r"\dot q_1", "q1_dot"),
        ("θ̇", "theta_dot"),
        ("q̇_1", "q1_dot"),
        ("q̈1", "q1_ddot"),
        ("\u1e59", "r_dot"),  # ṙ, one precomposed character
        (r"\frac12 m_1", "m1/2"),
        (r"\operatorname{sin}\mleft(q_1\mright)", "sin(q1)"),
    ],
)
def test_what_math_fields_and_copied_formulas_write(text, expected):
    """MathLive writes \\mleft, \\operatorname and \\frac12; the page shows ℓ and θ̇."""
    names = {**SYM, "l1": sp.Symbol("l1"), "r_dot": sp.Symbol("r_dot")}
    parsed = Parser(names).parse(text)
    assert sp.simplify(parsed - _plain(expected, names)) == 0


def _plain(text, names):  # the expected value, built by the parser from plain ASCII
    return Parser(names).parse(text)


def test_math_field_matrices():
    """MathLive writes vectors and matrices as LaTeX environments."""
    m = P.parse(r"\begin{bmatrix} m_1 & 0 \\ 0 & \dot{q}_1 \end{bmatrix}")
    assert m == sp.ImmutableMatrix([[S["m1"], 0], [0, S["q1_dot"]]])
    v = P.parse(r"\begin{pmatrix} q_1 \\ q_2 \\ \end{pmatrix}")  # a trailing \\ too
    assert v == sp.ImmutableMatrix([[S["q1"]], [S["q2"]]])
    with pytest.raises(ParseError, match="different lengths"):
        P.parse(r"\begin{bmatrix} q_1 & 0 \\ 0 \end{bmatrix}")
    with pytest.raises(ParseError, match="ends with 'pmatrix'"):
        P.parse(r"\begin{bmatrix} q_1 \end{pmatrix}")
    with pytest.raises(ParseError, match="'align' is not supported"):
        P.parse(r"\begin{align} q_1 \end{align}")


def test_node_count_and_symbolic_powers_are_bounded():
    with pytest.raises(ParseError, match="more than 1000 parts"):
        Parser({"x": sp.Symbol("x")}).parse("+".join(["x"] * 700))
    with pytest.raises(ParseError, match="symbolic power"):
        P.parse("9^(9^q1)")


HOSTILE = [
    "__import__('os').system('touch {marker}')",
    "().__class__.__bases__[0].__subclasses__()",
    "q1.__class__.__mro__",
    "lambda: open('{marker}', 'w')",
    "exec(\"open('{marker}','w')\")",
    "eval('1')",
    "getattr(q1, '__class__')",
    "[x for x in ()]",
    "9^9^9^9",
    "q1!" * 5,
    "factorial(100000)",
    "(" * 5000 + "q1" + ")" * 5000,
    "q1" * 50_000,
    "\\input{/etc/passwd}",
    "`touch {marker}`",
    "$(touch {marker})",
    "q1; import os",
]


@pytest.mark.parametrize("text", HOSTILE)
def test_hostile_inputs_are_refused_without_side_effects(text, tmp_path):
    marker = tmp_path / "MARKER"
    with pytest.raises(ParseError) as e:
        P.parse(text.replace("{marker}", str(marker)))
    assert str(e.value)  # a message for the student
    assert not marker.exists()


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet=st.characters(codec="utf-8"), max_size=300))
def test_any_text_parses_or_gives_a_parse_error_quickly(text):
    start = time.perf_counter()
    try:
        P.parse(text)
    except ParseError:
        pass
    assert time.perf_counter() - start < 0.5


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.sampled_from(
            [
                "q1",
                "m1",
                "2",
                "+",
                "-",
                "*",
                "/",
                "^",
                "(",
                ")",
                "sin",
                " ",
                "\\frac",
                "{",
                "}",
                "_",
                "1",
                "[",
                "]",
                ",",
                "=",
                "\\dot",
                "θ",
            ]
        ),
        max_size=60,
    )
)
def test_grammar_shaped_noise_parses_or_gives_a_parse_error(parts):
    try:
        P.parse("".join(parts))
    except ParseError:
        pass
