"""Answer checking by meaning, with the specific feedback a tutor would give."""

from __future__ import annotations

import re

import pytest
import sympy as sp

import lagrangelab as ll
from lagrangelab.content.course import Course
from lagrangelab.content.markdown import feedback_html
from lagrangelab.exercises.checker import Checker, FeedbackRule
from lagrangelab.exercises.grading import grade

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


# --- the course's own exercises: what the prompt invites, and diagnoses that name it ------
# Each test grades a real exercise of lessons/ as the check endpoint does (the lesson
# loader builds the exercise's job: expected answer, ranges, rules, asked quantities).


@pytest.fixture(scope="module")
def course():
    return Course()


def grade_in(course, exercise_id: str, answer: str, fmt: str = "text") -> dict:
    return grade(course.exercise(exercise_id).job(answer, fmt))


def rendered(reply: dict) -> str:
    """The feedback as the page shows it, with the math spans taken out: what is left
    must hold no LaTeX source (no ``$``, no backslash)."""
    html = feedback_html(reply["feedback"], markdown=reply["diagnosis"] == "rule")
    outside = re.sub(r'<span class="math inline">.*?</span>', "", html)
    assert "$" not in outside and "\\" not in outside, html
    return html


def test_an_answer_may_name_the_quantity_the_prompt_asks_for(course):
    """ "Which force $F$ …?" and "write $\\ddot\\theta$ …" invite ``F = …`` and
    ``theta_ddot = …``: the right-hand side is checked (it was "unknown name 'F'")."""
    assert course.exercise("falling-id").quantities == ("F",)
    assert course.exercise("pendulum-fd").quantities == ("theta_ddot",)
    assert course.exercise("elbow-d11").quantities == ()  # d₁₁ is no symbol
    # symbols the prompt only mentions are no label for the answer ("In $\tau_1$ the term
    # …", "the $x$ component", "dual to $\dot\theta$", "its $q_2$")
    for exercise_id in ("regressor-gravity-combination", "body-coriolis-x", "pendulum-gen-force"):
        assert course.exercise(exercise_id).quantities == (), exercise_id
    reply = grade_in(course, "regressor-gravity-combination", "tau1 = m1 lc1 + m2 l1")
    assert reply["status"] == "invalid", reply
    for exercise_id, answer, fmt in [
        ("falling-id", "F = m(h_ddot + g)", "text"),
        ("falling-id", "m (h_ddot + g) = F", "text"),
        ("falling-eom", "F = m(h_ddot + g)", "text"),  # an equation exercise: lhs − rhs
        ("pendulum-fd", "theta_ddot = g sin(theta)/l - f cos(theta)/(m l)", "text"),
        (
            "pendulum-fd",
            r"\ddot{\theta} = \frac{g}{l}\sin\theta - \frac{f\cos\theta}{m l}",
            "latex",
        ),
        ("pendulum-hold", "f = m g tan(theta)", "text"),
    ]:
        reply = grade_in(course, exercise_id, answer, fmt)
        assert reply["status"] == "correct", (exercise_id, answer, reply)
    # the instructor's rules and the diagnoses see the value, not the equation
    reply = grade_in(course, "falling-id", "F = m h_ddot")
    assert reply["diagnosis"] == "rule" and reply["score"] == 0.5, reply
    reply = grade_in(course, "falling-id", "F = -m(h_ddot + g)")
    assert reply["diagnosis"] == "sign", reply
    # the quantity stands alone or not at all: anything else says so, with its place
    reply = grade_in(course, "falling-id", "F - m g = m h_ddot")
    assert reply["status"] == "invalid" and "alone on one side" in reply["feedback"], reply
    assert reply["error_span"] == {"start": 0, "end": 7}, reply
    reply = grade_in(course, "falling-id", "F + 1")
    assert reply["status"] == "invalid" and "unknown name 'F'" in reply["feedback"], reply


def test_a_rounded_number_is_called_rounded_not_off_by_a_factor(course):
    reply = grade_in(course, "action-conjugate-time", "3.14159 sqrt(l/g)")
    assert reply["diagnosis"] == "rounded", reply
    assert "rounded" in reply["feedback"] and "factor" not in reply["feedback"], reply
    assert grade_in(course, "action-conjugate-time", "2 pi sqrt(l/g)")["diagnosis"] == "rule"
    # a pure number: 49995841/50000000 was "off by a constant factor" of π
    c = Checker({})
    v = c.check("3.14133", sp.pi)
    assert v.diagnosis == "rounded" and v.message.startswith("Close, but rounded"), v
    # a wrong number is wrong: 6.4 for 6 is not "16/15 times", 1.17 for acos(0.4004) not
    # "201927093/200000000 times" (a new instructor's trial); a lost ½ or 2 is named
    assert c.check("6.4", sp.Integer(6)).diagnosis == "wrong"
    v = Checker({}, sigfigs=3).check("1.17", sp.acos(sp.Rational(981, 2450)))
    assert not v.correct and v.diagnosis == "wrong" and "frac" not in v.message, v
    v = c.check("12", sp.Integer(6))
    assert v.diagnosis == "factor" and "$2$ times" in v.message, v
    # a symbolic answer off by an odd constant: the factor as a decimal, no long fraction
    m = sp.Symbol("m")
    v = Checker({"m": (1, 2)}).check("0.731 m", m)
    assert v.diagnosis == "factor" and "$0.731$ times" in v.message, v
    # an exercise that declares a tolerance accepts the rounded value
    assert Checker({}, tolerance=1e-3).check("3.1416", sp.pi).correct
    assert not Checker({}, tolerance=1e-3).check("3.15", sp.pi).correct


def test_a_wrong_factor_on_one_term_names_the_term_and_the_factor(course):
    """Planar elbow d₁₁ with ``l1 lc2 cos(q2)`` for ``2 l1 lc2 cos(q2)`` ("Not right
    yet." before)."""
    reply = grade_in(course, "elbow-d11", "m1 lc1^2 + m2 (l1^2 + lc2^2 + l1 lc2 cos(q2)) + I1 + I2")
    assert reply["diagnosis"] == "term-factor" and reply["score"] == 0.5, reply
    html = rendered(reply)
    assert (
        r"2 \ell_1 \ell_{c2} m_2 \cos" in reply["feedback"]
        and r"$\frac{1}{2}$" in reply["feedback"]
    )
    assert html.count('class="math inline"') == 2, html


def test_a_missing_term_is_named(course):
    # arm-eom2 without the elbow's own inertia I₂ q̈₂ (one term of the engine's equation)
    full = (
        "(m2 (lc2^2 + l1 lc2 cos(q2)) + I2) q1_ddot + (m2 lc2^2 + I2) q2_ddot"
        " + m2 l1 lc2 sin(q2) q1_dot^2 + m2 g lc2 cos(q1 + q2) = tau2"
    )
    assert grade_in(course, "arm-eom2", full)["status"] == "correct"
    reply = grade_in(
        course, "arm-eom2", full.replace("(m2 lc2^2 + I2) q2_ddot", "m2 lc2^2 q2_ddot")
    )
    assert reply["diagnosis"] == "missing-term", reply
    assert r"the term $I_2 \ddot{q}_2$ is missing" in reply["feedback"], reply
    rendered(reply)
    # and in an expression: elbow-phi2 without link 2's weight is a rule; d₁₁ without I₁
    reply = grade_in(course, "elbow-d11", "m1 lc1^2 + m2 (l1^2 + lc2^2 + 2 l1 lc2 cos(q2)) + I2")
    assert reply["diagnosis"] == "missing-term" and "$I_1$" in reply["feedback"], reply


def test_a_sign_error_in_one_entry_of_a_vector_says_it_is_a_sign(course):
    reply = grade_in(course, "lagrange-spring-force", "[-f sin(theta), f r cos(theta)]")
    assert reply["diagnosis"] == "entries" and reply["score"] == 0.5, reply
    assert reply["feedback"] == "These entries are not right: entry 1 has the wrong sign.", reply
    reply = grade_in(course, "lagrange-spring-force", "[f sin(theta), 2 f r cos(theta)]")
    assert "entry 2 is $2$ times the expected one" in reply["feedback"], reply
    rendered(reply)


def test_a_sign_error_in_one_term_of_an_equation_names_the_term(course):
    reply = grade_in(course, "falling-eom", "m h_ddot + m g = -F")
    assert reply["diagnosis"] == "term-sign", reply
    assert reply["feedback"] == "Almost: the term $F$ has the wrong sign.", reply
    reply = grade_in(course, "falling-eom", "m h_ddot - m g = -F")  # the lecture's slip ×(−1)
    assert reply["status"] == "incorrect", reply


def test_a_wrong_index_names_the_index(course):
    d11 = "m1 lc1^2 + m2 (l1^2 + lc2^2 + 2 l1 lc2 cos(q2)) + I1 + I2"
    reply = grade_in(course, "elbow-d11", d11.replace("cos(q2)", "cos(q1)"))
    assert reply["diagnosis"] == "index", reply
    assert reply["feedback"] == "Check the indices: you wrote $q_1$ where $q_2$ belongs.", reply
    # lc1 in link 2's term only (link 1's lc1 is right): the slip in one term is found
    reply = grade_in(course, "elbow-d11", d11.replace("lc2^2", "lc1^2"))
    assert reply["diagnosis"] == "index", reply
    assert r"you wrote $\ell_{c1}$ where $\ell_{c2}$ belongs" in reply["feedback"], reply
    rendered(reply)


def test_every_diagnosis_of_the_checker_renders_its_math():
    """The checker's sentences keep every math fragment between single dollars, so the
    page's KaTeX renders it: nothing of the LaTeX is left as text."""
    c = Checker(RANGES, latex_names={"lc2": r"\ell_{c2}", "l1": "l_1", "q2": "q_2"})
    answers = [
        "-(m2 (lc2^2 + l1 lc2 cos(q2)) + I2)",
        "2 m2 (lc2^2 + l1 lc2 cos(q2)) + 2 I2",
        "m2 (lc2^2 + l1 lc2 cos(q2))",
        "m2 (lc2^2 + l1 lc2 cos(q2)) + 2 I2",
        "m2 (lc2^2 - l1 lc2 cos(q2)) + I2",
        "m2 (lc2^2 + 3 l1 lc2 cos(q2)) + I2",
        "m2 lc2^2 + I2 + q2",
        "m2 lc2^2",
        "[m2, I2]",
    ]
    seen = set()
    for text in answers:
        v = c.check(text, D12)
        seen.add(v.diagnosis)
        rendered({"feedback": v.message, "diagnosis": v.diagnosis})
    assert {"sign", "factor", "missing-term", "extra-term", "term-sign", "term-factor"} <= seen
