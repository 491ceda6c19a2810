"""Answer checking by meaning, with the specific feedback a tutor would give."""

from __future__ import annotations

import sympy as sp

import lagrangelab as ll
from lagrangelab.exercises.checker import Checker, FeedbackRule

q2, l1, lc2, m2, I2 = sp.symbols("q2 l1 lc2 m2 I2")
RANGES = {"q2": (-3, 3), "l1": (0.2, 2), "lc2": (0.1, 1), "m2": (0.1, 5), "I2": (0.01, 1)}
C = Checker(RANGES)
D12 = m2 * (lc2**2 + l1 * lc2 * sp.cos(q2)) + I2  # Spong 6.4.18


def test_correct_in_any_form():
    for text in (
        "m2 (lc2^2 + l1 lc2 cos(q2)) + I2",
        "I2 + m2 lc2^2 + m2 l1 lc2 cos(q2)",
        r"m_2 \ell_{c2}^2 + I_2 + m_2 l_1 l_{c2} \cos q_2".replace(r"\ell_{c2}", "l_{c2}"),
    ):
        v = C.check(text, D12)
        assert v.correct and v.score == 1.0, (text, v)


def test_specific_feedback():
    assert C.check("-(m2 (lc2^2 + l1 lc2 cos(q2)) + I2)", D12).diagnosis == "sign"
    v = C.check("2 m2 (lc2^2 + l1 lc2 cos(q2)) + 2 I2", D12)
    assert v.diagnosis == "factor" and "$2$ times" in v.message
    v = C.check("m2 (lc2^2 + l1 lc2 cos(q2))", D12)
    assert v.diagnosis == "missing-term" and v.score == 0.5
    v = C.check("m2 lc2^2 + I2 + q2", D12)
    assert v.diagnosis == "symbols" and "$l_{1}$" in v.message
    assert C.check("m2 (", D12).diagnosis == "parse"
    assert C.check("[m2, I2]", D12).diagnosis == "kind"


def test_instructor_rules_with_partial_score():
    wrong_cos = m2 * (lc2**2 + l1 * lc2 * sp.sin(q2)) + I2
    rule = FeedbackRule(wrong_cos, "d12 involves cos q2: check J_v2.", 0.3)
    v = C.check("m2 (lc2^2 + l1 lc2 sin(q2)) + I2", D12, rules=[rule])
    assert not v.correct and v.score == 0.3 and "cos q2" in v.message


def test_equations_up_to_a_constant_factor():
    th, thdd, m, l, g, f = sp.symbols("theta theta_ddot m l g f")
    c = Checker(
        {
            "theta": (-3, 3),
            "theta_ddot": (-5, 5),
            "m": (0.1, 3),
            "l": (0.1, 2),
            "g": (1, 20),
            "f": (-5, 5),
        }
    )
    expected = sp.Eq(m * l * thdd, -f * sp.cos(th) + m * g * sp.sin(th))  # the lecture's
    assert c.check("m l^2 theta_ddot + f l cos(theta) - m g l sin(theta) = 0", expected).correct
    assert not c.check("m l theta_ddot = f cos(theta) + m g sin(theta)", expected).correct


def test_matrix_answers_name_the_wrong_entries():
    der = ll.derive(ll.load_system("planar_elbow"))
    c = Checker(
        {n: (0.1, 2) for n in ("q1", "q2", "m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2", "g")}
    )
    d22 = "m2 lc2^2 + I2"
    d12 = "m2 (lc2^2 + l1 lc2 cos(q2)) + I2"
    d11 = "m1 lc1^2 + m2 (l1^2 + lc2^2 + 2 l1 lc2 cos(q2)) + I1 + I2"
    assert c.check(f"[[{d11}, {d12}], [{d12}, {d22}]]", der.mass_matrix).correct
    v = c.check(f"[[{d11}, {d12}], [{d12}, m2 lc2^2]]", der.mass_matrix)
    assert not v.correct and "(2, 2)" in v.message and v.score == 0.75


def test_a_transposed_matrix_and_a_flipped_term_are_named():
    der = ll.derive(ll.load_system("planar_elbow"))
    names = ("q1", "q2", "q1_dot", "q2_dot", "m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2")
    c = Checker({n: (0.1, 2) for n in names})
    C_T = der.coriolis_matrix.T  # C is not symmetric: its transpose is a different matrix
    v = c.compare(sp.ImmutableMatrix(C_T), der.coriolis_matrix)
    assert v.diagnosis == "transpose" and "transpose" in v.message
    v = C.check("m2 (lc2^2 - l1 lc2 cos(q2)) + I2", D12)
    assert v.diagnosis == "term-sign" and v.score == 0.5


def test_equation_mistakes_are_diagnosed_up_to_a_factor():
    th, thdd, m, l, g, f = sp.symbols("theta theta_ddot m l g f")
    c = Checker(
        {
            "theta": (-3, 3),
            "theta_ddot": (-5, 5),
            "m": (0.1, 3),
            "l": (0.1, 2),
            "g": (1, 20),
            "f": (-5, 5),
        }
    )
    expected = sp.Eq(m * l**2 * thdd - m * g * l * sp.sin(th), -f * l * sp.cos(th))
    # the lecture's scaling (÷ l), one term dropped: still "one term missing"
    v = c.check("m l theta_ddot = -f cos(theta)", expected)
    assert v.diagnosis == "missing-term", v
    v = c.check("m l theta_ddot + m g sin(theta) = -f cos(theta)", expected)
    assert v.diagnosis == "term-sign", v
    rule = FeedbackRule(sp.Eq(m * l**2 * thdd, f * l * sp.cos(th)), "Gravity is missing.", 0.2)
    v = c.check("2 m l^2 theta_ddot = 2 f l cos(theta)", expected, rules=[rule])
    assert v.diagnosis == "rule" and v.score == 0.2


def test_equations_rescaled_by_parameters_are_accepted_but_not_by_the_state():
    q, qdd, m1, m2, g, f = sp.symbols("q1 q1_ddot m1 m2 g f1")
    ranges = {
        "q1": (-1, 1),
        "q1_ddot": (-3, 3),
        "m1": (0.5, 2),
        "m2": (0.5, 2),
        "g": (1, 20),
        "f1": (-5, 5),
    }
    c = Checker(ranges, state=["q1", "q1_ddot", "f1"])
    expected = sp.Eq((m1 + m2) * qdd + (m1 + m2) * g, f)
    assert c.check("q1_ddot = f1/(m1 + m2) - g", expected).correct  # ÷ (m1 + m2)
    v = c.check("q1 q1_ddot = q1 (f1/(m1 + m2) - g)", expected)  # × q1: state-dependent
    assert not v.correct
