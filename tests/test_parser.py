"""The safe parser: what it accepts, what it refuses, and that it never runs code."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import textwrap

import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from lagrangelab.mathtext.bounds import MAX_EXPONENT, MAX_NUMBER_DIGITS
from lagrangelab.mathtext.errors import ParseError
from lagrangelab.mathtext.parser import Parser
from lagrangelab.mathtext.tokens import MAX_LENGTH, MAX_POWER_OF_TEN, tokenize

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


class TooMuchWork(Exception):
    pass


def calls(fn, *, limit: int) -> int:
    """Run ``fn`` and count the function calls it makes (Python and C): a measure of work
    that does not depend on the machine's load. Stops ``fn`` with :class:`TooMuchWork`
    past ``limit``, so that an exponential search fails the test instead of hanging it."""
    count = 0

    def profile(frame, event, arg):
        nonlocal count
        if event in ("call", "c_call"):
            count += 1
            if count > limit:
                raise TooMuchWork(f"more than {limit} calls")

    sys.setprofile(profile)
    try:
        fn()
    finally:
        sys.setprofile(None)
    return count


def in_a_child(code: str, timeout: float = 120.0):
    """Run ``code`` in a fresh interpreter and return what it prints as JSON. A hang guard
    only: a literal like ``1e999999999`` spins inside one C call (building 10^999999999)
    that no in-process limit can interrupt; the timeout is generous and nothing is timed."""
    out = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=True,
    )
    return json.loads(out.stdout)


TINY_BUT_HUGE = [
    ("1e999999999", f"powers of ten are limited to ±{MAX_POWER_OF_TEN}"),
    ("1E-999999999", f"powers of ten are limited to ±{MAX_POWER_OF_TEN}"),
    ("2.5e+400", f"powers of ten are limited to ±{MAX_POWER_OF_TEN}"),
    ("9^9^9^9", f"exponents are limited to ±{MAX_EXPONENT}"),
    ("q1^1e9", f"exponents are limited to ±{MAX_EXPONENT}"),
    ("((((((10^6)^3)^3)^3)^3)^3)^3", f"numbers are limited to {MAX_NUMBER_DIGITS} digits"),
    ("(1e300)^2", f"numbers are limited to {MAX_NUMBER_DIGITS} digits"),
    ("1e300 1e300", f"numbers are limited to {MAX_NUMBER_DIGITS} digits"),
    ("1e300/1e-300", f"numbers are limited to {MAX_NUMBER_DIGITS} digits"),
    ("(99^99)^99", f"numbers are limited to {MAX_NUMBER_DIGITS} digits"),
    ("(10^99 + 1)^5", f"numbers are limited to {MAX_NUMBER_DIGITS} digits"),
    ("9" * 41, "too many digits (at most 40)"),
    # sympy keeps these unevaluated; sp.N of the first never returns (10^43-digit numbers)
    ("exp(exp(exp(100)))", "limited to about 10^308"),
    ("cosh(1000) q1", "limited to about 10^308"),
    ("exp(100)^100", f"numbers are limited to {MAX_NUMBER_DIGITS} digits"),
]


def test_tiny_inputs_with_huge_numbers_are_refused_before_the_number_is_built():
    """Each is refused with a message naming the limit; the child process is only there
    so that a regression hangs no test run (10^999999999 cannot be interrupted)."""
    results = in_a_child(
        f"""
        import json, sympy as sp
        from lagrangelab.mathtext.errors import ParseError
        from lagrangelab.mathtext.parser import Parser
        p = Parser({{"q1": sp.Symbol("q1")}})
        out = []
        for text in {[t for t, _ in TINY_BUT_HUGE]!r}:
            try:
                out.append(["parsed", str(p.parse(text))[:40]])
            except ParseError as exc:
                out.append([str(exc), exc.start, exc.end])
        print(json.dumps(out))
        """
    )
    for (text, limit), (message, *span) in zip(TINY_BUT_HUGE, results, strict=True):
        assert limit in message, (text, message)
        assert span[0] is not None and 0 <= span[0] < span[1] <= len(text), (text, span)


def test_numbers_below_the_limits_are_exact():
    assert P.parse("1e300") == sp.Integer(10) ** 300
    assert P.parse("2.5e-3") == sp.Rational(1, 400)
    assert P.parse("(((10^6)^3)^3)^3") == sp.Integer(10) ** 162  # 163 digits: allowed
    assert P.parse("2^100") == sp.Integer(2) ** 100
    assert P.parse("q1^1e2") == S["q1"] ** 100
    assert P.parse("exp(709) + sin(1e300)").is_number  # within the floats: kept as typed
    assert P.parse("log(0)") == sp.zoo  # undefined, for the checker to say so


def test_splitting_run_together_names_takes_linear_work():
    """``aaa…ab`` with the names a, aa, … a×30: a search of all ways to split it takes
    ~2^39 steps (seconds already at 30 names); the dynamic program ~len × names."""
    names = {"a" * k: sp.Symbol("a" * k) for k in range(1, 31)}
    p = Parser(names)

    def parse():
        with pytest.raises(ParseError, match="unknown name"):
            p.parse("a" * 39 + "b")

    assert calls(parse, limit=200_000) < 200_000
    # still the unique split when there is one, and none when there are several
    x, xy, y = sp.symbols("x xy y")
    assert Parser({"xy": xy, "z": sp.Symbol("z")}).parse("xyz") == xy * sp.Symbol("z")
    with pytest.raises(ParseError, match="unknown name 'xyz'"):
        Parser({"x": x, "xy": xy, "y": y, "yz": sp.Symbol("yz"), "z": sp.Symbol("z")}).parse("xyz")


@pytest.mark.parametrize(
    ("text", "bad"),
    [
        ("m1 + foo", "foo"),
        ("m1 + l_{x7}", "l_{x7}"),
        ("ẋ + q1", "ẋ"),  # a precomposed letter is two characters inside the parser
        ("q̇1 + ℓ1 + θ̇ + zz", "zz"),
        ("m1 + (q1", ""),
        ("m1 # q1", "#"),
        ("q1^1e9", "^1e9"),
    ],
)
def test_errors_carry_the_span_of_the_text_as_typed(text, bad):
    with pytest.raises(ParseError) as e:
        P.parse(text)
    start, end = e.value.start, e.value.end
    assert text[start:end] == bad, (text, start, end, str(e.value))
    assert e.value.column == start + 1 and e.value.span == {"start": start, "end": end}


def test_spans_after_a_precomposed_dotted_letter_are_in_the_typed_text():
    x, xd = sp.symbols("x x_dot")
    text = "ẋ ẋ + x zz"  # each ẋ is read as x + a combining dot: one more character
    with pytest.raises(ParseError) as e:
        Parser({"x": x, "x_dot": xd}).parse(text)
    assert text[e.value.start : e.value.end] == "zz"


def test_a_quantity_may_stand_alone_on_one_side_of_an_equation():
    """The name of what an exercise asks for (``F``) is allowed as one side of ``=`` and
    nowhere else: ``F = m (h_ddot + g)`` is an answer, ``F`` inside a formula is unknown."""
    F, m, g, hdd = sp.symbols("F m g h_ddot")
    p = Parser({"m": m, "g": g, "h_ddot": hdd}, quantities={"F": F})
    eq = p.parse("F = m(h_ddot + g)")
    assert isinstance(eq, sp.Eq) and eq.lhs == F and same(eq.rhs, m * (hdd + g))
    assert p.parse("m g = F").rhs == F
    for text, message in [
        ("F", "unknown name 'F'"),
        ("F + m = g", "may only stand alone"),
        ("2 F = m g", "may only stand alone"),
        ("m = F m g", "may only stand alone"),
    ]:
        with pytest.raises(ParseError, match=message):
            p.parse(text)
    th, thdd = sp.symbols("theta theta_ddot")
    p = Parser({"theta": th}, quantities={"theta_ddot": thdd})
    assert p.parse(r"\ddot{\theta} = sin(theta)").lhs == thdd
    assert p.parse("θ̈ = sin(theta)").lhs == thdd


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
def test_any_text_parses_or_gives_a_parse_error_with_bounded_work(text):
    # 300 characters of the worst shape measured ("q1+" × 100) take ~2·10^5 calls
    def parse():
        try:
            P.parse(text)
        except ParseError:
            pass

    assert calls(parse, limit=2_000_000) <= 2_000_000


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
