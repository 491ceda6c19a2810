"""A student's answer in motion: the model with their piece in place of the true one.

(The simulation stage: it reads the answer with the safe parser, a leaf, and compiles and
integrates with :mod:`lagrangelab.numeric`; the sandboxed worker of
:mod:`lagrangelab.exercises.sandbox` runs :func:`run` by reference, and the lessons ask it
which exercises have motion.)

When an exercise asks for a piece of a model — an Euler–Lagrange equation, a q̈, an entry
of D(q), of g(q), T, V, L, ∂L/∂q or a generalized force — this module builds the model a
student's answer implies, simulates it beside the true one from the same state, and reads
the difference in plain sentences (energy drift, a flipped restoring term, a moved rest
pose, a D that is not positive definite, when the motions part).

**Model surgery from the parsed tree.** The answer is read by the safe parser
(:mod:`lagrangelab.mathtext`) into a sympy tree over the system's symbols; every node of
that tree is checked against a whitelist (:func:`~.reading.check_tree`) before anything is built
from it. The
student's model is the true one plus a correction, in the form of Spong 6.3.12
``D(q) q̈ + C(q, q̇) q̇ + g(q) = τ`` written as ``M q̈ + r = 0`` with ``M = D`` and
``r = C q̇ + g − τ``:

* T, V or L: ΔL = L_student − L; the Euler–Lagrange equations of ΔL are linear in L, so
  ``ΔM = ∂²ΔL/∂q̇∂q̇ᵀ`` and ``Δr = (∂²ΔL/∂q̇∂qᵀ) q̇ − ∂ΔL/∂q`` (Spong 6.3.5–6.3.6);
* an entry d_ij of D: ΔL = ½ q̇ᵀ ΔD q̇ with ΔD at (i, j) and (j, i) — so the Christoffel
  terms of the student's D come along, as they would in their own derivation;
* g_i, ∂L/∂q_i or τ_i: that entry of r changes by the difference;
* a Christoffel symbol (Spong's c_ijk, in equation k times q̇_i q̇_j, or MLS's Γ_ijk, in
  equation i times q̇_j q̇_k — each with its symmetric twin) or an entry C_ij (times q̇_j):
  the velocity terms of that equation change by the difference;
* equation i (``lhs = rhs``, or ``τ_i = expr``): row i of ``M q̈ + r = 0`` is replaced by
  the student's equation, which must be linear in q̈ (any scaling of it moves alike);
* q̈_i: the forward dynamics of coordinate i is the student's expression.

The true model's D, C q̇ + g, B and energies are the engine's own compiled kernels
(:mod:`lagrangelab.numeric.model`); the correction is compiled by the project's code
generation (:func:`lagrangelab.numeric.codegen.build_kernel`), which prints a whitelisted
tree with every symbol renamed to a generated identifier. No text of the answer is ever evaluated.

**Motion.** Both models are integrated with the same fixed-step RK4 from the same state,
so a correct answer (the same model in another form) gives motion equal to rounding.
When a wrong answer moves exactly as the true model from the lesson's start — its terms
act on velocities the start does not have, or only on an input — both are run again from
a moving start, or with a constant input held, and a note says so.
The energy shown for both is the *true* system's T + V (minus the work of the inputs) along
each motion: conserved by the true model, and a witness of every wrong one.

>>> import lagrangelab as ll
>>> spec = ll.load_system("inverted_pendulum")
>>> job = MotionJob("theta_ddot = -g sin(theta)/l", "derivation.euler_lagrange[0]", spec,
...                 names=("theta", "theta_dot", "theta_ddot", "m", "l", "g", "f"),
...                 q0=(0.3,), qd0=(0.0,), duration=1.0)
>>> reply = run(job)
>>> reply["ok"], [d["kind"] for d in reply["diagnoses"]][:1]
(True, ['restoring'])

The package, in the order a job goes through it: :mod:`~.job` (what is asked),
:mod:`~.reading` (the answer parsed and whitelisted), :mod:`~.models` and :mod:`~.surgery`
(the true model and the student's), :mod:`~.runs` (the two motions),
:mod:`~.diagnoses` and :mod:`~.words` (the difference in sentences), :mod:`~.worker` (the
entry point).
"""

from __future__ import annotations

from .job import MAX_DURATION, MotionJob, NoModel, Piece, piece_of
from .worker import EQUATION_OF_MOTION, motion_piece, offers_motion, run

__all__ = [
    "EQUATION_OF_MOTION",
    "MAX_DURATION",
    "MotionJob",
    "NoModel",
    "Piece",
    "motion_piece",
    "offers_motion",
    "piece_of",
    "run",
]
