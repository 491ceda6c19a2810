"""A student's answer in motion (simulation/answer_motion/): each diagnosis with the typical
mistake it is for, the answers that make no model, and the whitelist of the tree.

The exercises are the course's own (lessons/), so a test reads as "on this exercise, this
mistake shows this"; the motions are short (1–2 s) to keep the file fast.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from lagrangelab.content.course import Course
from lagrangelab.simulation import answer_motion as motion
from lagrangelab.simulation.answer_motion import MotionJob, NoModel, Piece, piece_of
from lagrangelab.simulation.answer_motion.diagnoses import ENERGY_TOLERANCE
from lagrangelab.simulation.answer_motion.reading import check_tree
from lagrangelab.simulation.answer_motion.worker import PROBE_INPUT


@pytest.fixture(scope="module")
def course() -> Course:
    return Course()


def move(course: Course, exercise_id: str, answer: str, **start) -> dict:
    exercise = course.exercise(exercise_id)
    lesson = course.lesson(exercise.lesson)
    spec = course.spec_of(lesson.meta["system"])
    start.setdefault("duration", 2.0)
    job = MotionJob.for_exercise(exercise, spec, answer, lesson_meta=lesson.meta, **start)
    return motion.run(job)


def kinds(reply: dict) -> list[str]:
    assert reply["ok"], reply
    return [d["kind"] for d in reply["diagnoses"]]


def message(reply: dict, kind: str) -> str:
    return next(d["message"] for d in reply["diagnoses"] if d["kind"] == kind)


def max_dq(reply: dict) -> float:
    a = np.array(reply["answer"]["q"], float)
    e = np.array(reply["expected"]["q"], float)
    return float(np.max(np.abs(a - e)))


# --- a correct answer moves as one -----------------------------------------------------------
@pytest.mark.parametrize(
    ("exercise_id", "answer"),
    [
        ("pendulum-eom", "m l theta_ddot = -f cos(theta) + m g sin(theta)"),  # rescaled
        ("arm-d12", "I2 + m2*lc2**2 + m2*l1*lc2*(cos(q1)*cos(q1+q2) + sin(q1)*sin(q1+q2))"),
        ("lagrange-spring-v", "k r^2/2 - k r r_0 + k r_0^2/2 - g m r cos(θ)"),
        ("cart-D", "[m2 + m1, 0; 0, m2]"),
        ("pendulum-fd", "(m g sin(theta) - f cos(theta))/(m l)"),
        ("arm-c12-mls", "-m2*l1*lc2*q1_dot*sin(q2) - m2*l1*lc2*q2_dot*sin(q2)"),
        ("remote-c221", "-m2 l1 lc2 (sin(p2) cos(p1) - cos(p2) sin(p1))"),
    ],
)
def test_a_correct_answer_in_another_form_moves_exactly_as_the_true_model(
    course, exercise_id, answer
):
    reply = move(course, exercise_id, answer)
    assert kinds(reply) == ["same"]
    assert max_dq(reply) < 1e-6
    assert reply["diverges_at"] is None
    mine, true = np.array(reply["answer"]["energy"]), np.array(reply["expected"]["energy"])
    assert np.max(np.abs(mine - true)) < 1e-8 * max(1.0, abs(true[0]))


# --- each diagnosis and its typical mistake ------------------------------------------------
def test_sign_of_gravity_flipped_the_pendulum_falls_up(course):
    # the inverted pendulum's θ = 0 is upright: the true one falls from it, a flipped
    # gravity term makes it swing about it
    reply = move(course, "pendulum-eom", "m l^2 theta_ddot + m g l sin(theta) = -f l cos(theta)")
    assert kinds(reply)[0] == "restoring"
    text = message(reply, "restoring")
    assert "falls up" in text and r"$\theta$ = 0" in text
    q = np.array(reply["answer"]["q"])[:, 0]
    assert np.max(np.abs(q)) <= 0.3 + 1e-6  # it swings within its start angle: never falls


def test_sign_of_gravity_flipped_the_mass_falls_up(course):
    # no rest pose at all: the pull at rest points the other way
    reply = move(course, "falling-eom", "m h_ddot - m g = F")
    assert "restoring" in kinds(reply)
    assert "falls up" in message(reply, "restoring")
    h = np.array(reply["answer"]["q"])[:, 0]
    assert h[-1] > np.array(reply["expected"]["q"])[-1, 0]


def test_missing_half_in_T_does_not_conserve_energy(course):
    reply = move(course, "lagrange-spring-t", "m (r_dot^2 + r^2 theta_dot^2)")
    assert "energy" in kinds(reply)
    text = message(reply, "energy")
    assert text.startswith("Your answer does not conserve energy: the total T + V")
    # the sentence's number is the run's: read it back from the energy series
    e = np.array(reply["answer"]["energy"])
    scale = max(abs(reply["expected"]["energy"][0]), 1e-9)
    assert np.max(np.abs(e - e[0])) > ENERGY_TOLERANCE * scale


def test_missing_centrifugal_term_does_not_conserve_energy(course):
    # equation 2 of the elbow arm without m2 l1 lc2 sin(q2) q1_dot^2
    answer = (
        "(m2 (lc2^2 + l1 lc2 cos(q2)) + I2) q1_ddot + (m2 lc2^2 + I2) q2_ddot "
        "+ m2 g lc2 cos(q1 + q2) = tau2"
    )
    reply = move(course, "arm-eom2", answer, qd0=[2.0, 0.0])
    assert "energy" in kinds(reply) and "divergence" in kinds(reply)


def test_a_christoffel_symbol_with_the_wrong_sign_does_not_conserve_energy(course):
    # Γ_122 of the elbow (MLS: multiplies q̇_2² in equation 1) with its sign flipped
    reply = move(course, "arm-gamma122", "m2 l1 lc2 sin(q2)")
    assert "energy" in kinds(reply) and reply["diverges_at"] is not None


def test_a_term_on_a_joint_at_rest_is_shown_from_a_moving_start(course):
    # the MLS arm's Γ_311 multiplies θ̇_1², and θ_1 starts at rest: nothing shows until
    # every joint starts moving
    answer = (
        "(Iy3 - Iz3) cos(theta2 + theta3) sin(theta2 + theta3) "
        "- m3 r2 sin(theta2 + theta3) (l1 cos(theta2) + r2 cos(theta2 + theta3))"
    )
    reply = move(course, "mls-gamma311", answer, duration=1.0)
    assert kinds(reply)[0] == "velocity"
    assert reply["qd0"] == [1.0, 1.0, 1.0]


def test_a_centrifugal_term_missing_from_rest_is_shown_from_a_moving_start(course):
    # from the lesson's start (almost at rest) r θ̇² does nothing: the motion starts moving
    reply = move(course, "lagrange-spring-radial", "m r_ddot + k (r - r0) - m g cos(theta) = 0")
    assert kinds(reply)[0] == "velocity"
    assert reply["qd0"] != [0.0, 0.0]
    assert reply["diverges_at"] is not None


def test_wrong_index_in_D_is_not_positive_definite(course):
    # d11's 2 l1 lc2 cos q2 written into d12: D(q) is indefinite where cos q2 ≈ 1
    reply = move(course, "arm-d12", "m2 (lc2^2 + 2 l1 lc2 cos(q2)) + I2")
    assert "mass-matrix" in kinds(reply)
    assert "not positive definite" in message(reply, "mass-matrix")


def test_an_asymmetric_D_is_named(course):
    reply = move(course, "cart-D", "[[m1 + m2, m2], [0, m2]]")
    assert "mass-matrix" in kinds(reply)
    assert "not symmetric" in message(reply, "mass-matrix")


def test_cos_for_sin_moves_the_rest_pose(course):
    # ∂L/∂θ = m g l cos θ: the gravity term vanishes at θ = ±π/2, not at 0 and π
    reply = move(course, "pendulum-dl-dtheta", "m g l cos(theta)")
    assert "equilibrium" in kinds(reply)
    text = message(reply, "equilibrium")
    assert "1.57" in text or "no rest pose" in text


def test_a_moved_rest_pose_is_where_the_answers_gravity_vanishes(course):
    # g2 of the elbow with sin for cos: link 2 rests where sin(q1 + q2) = 0
    reply = move(course, "elbow-phi2", "m2 g lc2 sin(q1 + q2)")
    assert "equilibrium" in kinds(reply)
    assert "Your model rests at" in message(reply, "equilibrium")


def test_divergence_time_is_the_first_sample_beyond_0_1_rad(course):
    reply = move(course, "pendulum-eom", "m l^2 theta_ddot - m g l cos(theta) = -f l cos(theta)")
    t = np.array(reply["t"])
    dq = np.abs(np.array(reply["answer"]["q"])[:, 0] - np.array(reply["expected"]["q"])[:, 0])
    first = t[np.argmax(dq > 0.1)]
    assert reply["diverges_at"] == pytest.approx(first)
    assert np.all(dq[t < first] <= 0.1)
    assert "divergence" in kinds(reply)


def test_a_mistake_only_in_the_input_terms_moves_with_the_input_held(course):
    reply = move(course, "pendulum-fd", "g sin(theta)/l + f cos(theta)/(m l)")
    assert kinds(reply)[0] == "input"
    assert reply["input"] == [PROBE_INPUT]
    assert reply["diverges_at"] is not None


def test_a_mistake_hidden_by_the_lessons_parameters_says_so(course):
    # F − m g = (F/m − g) m: the same at the lesson's m = 1, not for other masses
    reply = move(course, "falling-fd", "F - m g")
    assert kinds(reply) == ["parameters"]
    assert "$m$" in message(reply, "parameters")


def test_a_runaway_answer_stops_and_says_when(course):
    reply = move(course, "lagrange-spring-v", "-1/2 k (r - r0)^2 + m g r cos(theta)")
    assert "stopped" in kinds(reply)
    rows = reply["answer"]["q"]
    assert rows[-1] is None and len(rows) == len(reply["t"])


# --- answers that make no model ---------------------------------------------------------------
@pytest.mark.parametrize(
    ("exercise_id", "answer", "reason"),
    [
        ("pendulum-eom", "m l^2 theta_ddot - m g l sin(theta)", "has an '=' sign"),
        ("pendulum-eom", "theta_ddot^2 = g/l", "not linear in"),
        ("pendulum-eom", "m g l sin(theta) = f", "no acceleration"),
        ("lagrange-spring-t", "1/2 m r_dot^2", "singular"),
        ("elbow-d11", "m2 lc2^2 q1_dot", "cannot depend on"),
        ("cart-hold", "(m1 + m2) g + f1", "cannot depend on"),
        ("pendulum-fd", "theta_ddot", "I could not read your answer"),
        ("pendulum-eom", "m l^2 theta_ddot = zeta", "I could not read your answer"),
        ("cart-D", "m1 + m2", "a matrix of size 2×2"),
        ("pendulum-eom", "theta_ddot = theta_ddot", "holds for any motion"),
        ("pendulum-eom", "log(-1) theta_ddot = 0", "complex number"),
        (
            "pendulum-eom",
            "theta_ddot = sqrt(theta - 10)",
            r"not a finite real number at the start state ($\theta$ = 0.3)",
        ),
        ("arm-d12", "[m2, 0]", "one expression"),
    ],
)
def test_an_answer_that_makes_no_model_says_why(course, exercise_id, answer, reason):
    reply = move(course, exercise_id, answer)
    assert reply["ok"] is False and reply["field"] == "answer"
    assert reason in reply["reason"]
    assert reply["reason"].count(". ") == 0  # one sentence


def test_an_exercise_whose_answer_is_no_model_piece_has_no_motion(course):
    reply = move(course, "pendulum-hold", "m g tan(theta)")
    assert reply == {
        "ok": False,
        "reason": "this exercise's answer is not a piece of a model of motion",
        "field": "exercise_id",
    }


def test_the_pieces_of_the_course_are_read_from_the_references():
    assert piece_of("derivation.gravity[1]") == Piece("g", (1,))
    assert piece_of(" derivation.euler_lagrange[0] ") == Piece("equation", (0,))
    assert piece_of("derivation.T") == Piece("T")
    assert piece_of("derivation.christoffel_mls[0][1][1]") == Piece("christoffel_mls", (0, 1, 1))
    assert piece_of("derivation.coriolis_matrix[0][1]") == Piece("C", (0, 1))
    assert piece_of("derivation.mass_matrix[0]") is None  # a row is no piece
    assert piece_of("derivation.gravity[1] - derivation.gravity[2]") is None


@pytest.mark.parametrize(
    "node",
    [
        sp.Function("system")(sp.Symbol("m")),
        sp.Integral(sp.Symbol("m"), sp.Symbol("m")),
        sp.Derivative(sp.Function("f")(sp.Symbol("m")), sp.Symbol("m")),
        sp.Symbol("__import__"),
        sp.oo,
        sp.zoo,
    ],
)
def test_the_tree_whitelist_refuses_what_the_parser_never_builds(node):
    with pytest.raises(NoModel):
        check_tree(node + sp.Symbol("m"), {sp.Symbol("m")})


def test_the_whitelist_admits_the_parsers_functions():
    m = sp.Symbol("m")
    tree = sp.sin(m) + sp.sqrt(m) * sp.Abs(m) ** sp.Rational(1, 3) + sp.exp(m) * sp.pi
    check_tree(sp.Eq(tree, sp.atan(m) * sp.Float(0.5)), {m})
