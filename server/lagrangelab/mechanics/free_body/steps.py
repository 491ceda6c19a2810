"""The free body's lesson steps, in the lecture's order (L9, "Single-Object Dynamics"): each
quotes the derivation's results and ticks the check that backs it."""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from ..results import FreeBodyDerivation, Step
from ..steps import latex_of
from .pose import body_velocity_latex

__all__ = ["free_body_steps"]


def _rows(
    labels: Sequence[str], values: Sequence[sp.Expr], names: dict[sp.Symbol, str], label: str
) -> str:
    body = r" \\ ".join(
        f"{a} &= {latex_of(e, names, label=label)}" for a, e in zip(labels, values, strict=True)
    )
    return r"\begin{aligned}" + body + r"\end{aligned}"


def free_body_steps(der: FreeBodyDerivation) -> tuple[Step, ...]:
    """The lesson's steps, in the lecture's order (L9, "Single-Object Dynamics")."""
    spec, bf = der.spec, der.body_form
    names = {sp.Symbol(k): v for k, v in body_velocity_latex().items()}
    names.update(spec.latex_names())

    def L(e: sp.Basic, label: str = "") -> str:
        return latex_of(e, names, label=label)

    qlat = ", ".join(names[s] for s in spec.q)
    xi = bf["body_velocity"]
    xlat = [names[s] for s in xi]
    chk = der.checks

    def tick(key: str) -> str:
        return r"\checkmark" if chk[key].ok else r"\times"

    steps: list[Step] = []

    def add(id_: str, title: str, latex: str, text: str) -> None:
        steps.append(Step(id_, title, latex, text))

    add(
        "coordinates",
        "Pose and body velocity",
        rf"q = ({qlat})^T,\quad q_w^2 + q_x^2 + q_y^2 + q_z^2 = 1,\quad "
        rf"\xi = \begin{{pmatrix}} v^b \\ \omega^b \end{{pmatrix}} = ({', '.join(xlat)})^T",
        "The pose is the position p of the centre of mass (world axes, metres) and a unit "
        "quaternion: 7 coordinates for 6 degrees of freedom. The velocity is the body twist "
        "ξ = (v_b, ω_b) in body axes. ω_b is not the time derivative of any coordinate (a "
        "quasi-velocity), so Lagrange's equations are written in ξ, not in q̇.",
    )
    add(
        "kinematics",
        "Rotation and pose rates",
        r"R_{\mathrm{world\,body}} = "
        + L(bf["rotation"], "R")
        + r",\quad \dot p = R\,v^b,\quad \dot{\mathbf q} = \tfrac12\,\mathbf q\otimes"
        r"(0, \omega^b),\quad R^T\dot R = "
        + L(bf["frame_rate"])
        + r" = [\omega^b]_\times\ "
        + tick("frozen_frame_rate"),
        "R turns body components into world components, R v = vec(q ⊗ (0, v) ⊗ q*), written "
        "on |q| = 1. The quaternion rate keeps |q| = 1, and RᵀṘ = [ω_b]× follows by reducing "
        "modulo |q|² − 1 (checked symbolically): the body frame turns at ω_b.",
    )
    add(
        "kinetic_energy",
        "Kinetic energy",
        r"T = \tfrac12\,\xi^T\mathfrak{M}\,\xi = "
        + L(der.kinetic_energy, "T")
        + r",\quad \mathfrak{M} = \begin{pmatrix} m\,\mathrm{Id}_{3\times3} & 0 \\ 0 & I^b "
        r"\end{pmatrix}",
        "The lecture's kinetic energy of a rigid body with its frame at the centre of mass: "
        "½ m |v_b|² + ½ ω_bᵀ I_b ω_b. 𝔐 is the body inertia matrix (6×6).",
    )
    add(
        "potential_energy",
        "Potential energy",
        "V = " + L(der.potential_energy, "V"),
        "Gravity acts along −z of the world: V = m g p_z. The lecture's body feels only the "
        "wrench (no potential energy): that is g = 0, the default.",
    )
    add(
        "lagrangian",
        "Lagrangian",
        "L = T - V = " + L(der.lagrangian, "L"),
        "The Lagrangian is the kinetic minus the potential energy.",
    )
    add(
        "dL_dqdot",
        "Momentum",
        r"\frac{\partial L}{\partial \xi} = \mathfrak{M}\,\xi = "
        + L(der.dL_dqdot, "p")
        + r":\quad \frac{\partial L}{\partial v^b} = m\,v^b,\ "
        r"\frac{\partial L}{\partial \omega^b} = I^b\omega^b",
        "Differentiate L with respect to the body velocities: the linear momentum m v_b and "
        "the angular momentum I_b ω_b about the centre of mass, both in body axes.",
    )
    ddt_rows = _rows(
        [rf"\frac{{d}}{{dt}}\frac{{\partial L}}{{\partial {x}}}" for x in xlat],
        der.ddt_dL_dqdot,
        names,
        r"\dot p",
    )
    add(
        "ddt",
        "Rate of the momentum in the moving frame",
        r"\frac{d}{dt}\Big|_{b(t_0)}\frac{\partial L}{\partial \xi} = \mathfrak{M}\dot\xi + "
        r"\begin{pmatrix}[\omega^b]_\times & 0 \\ 0 & [\omega^b]_\times\end{pmatrix}"
        r"\mathfrak{M}\,\xi:\quad " + ddt_rows,
        "The momentum must be differentiated in a frame that does not move: the frozen copy "
        "b(t₀) of the body frame. R_{b(t₀)b(t)} = R(t₀)ᵀR(t), so d/dt (R_{b(t₀)b(t)} 𝔐ξ) at "
        "t₀ = 𝔐ξ̇ + RᵀṘ 𝔐ξ with RᵀṘ = [ω_b]× — the lecture's body-frame acceleration rule, "
        "whose extra term is the Coriolis acceleration.",
    )
    add(
        "dL_dq",
        "Partial derivatives with respect to the pose",
        r"J^T\frac{\partial L}{\partial q} = " + L(der.dL_dq, "f") + r",\quad \dot q = J(q)\,\xi",
        "The pose part of Lagrange's equations is the change of L along the motion each ξ_k "
        "produces, Jᵀ ∂L/∂q with q̇ = J(q) ξ (Boltzmann–Hamel). T depends on ξ only, so "
        "only gravity appears: −(m g Rᵀ e_z, 0).",
    )
    eq_rows = [
        L(e, "E") + " &= " + L(f, "F")
        for e, f in zip(der.equations, der.generalized_forces, strict=True)
    ]
    add(
        "equations",
        "Body-frame Newton–Euler equations",
        r"\begin{aligned} m\dot v^b + \omega^b\times m v^b + m g R^T e_z &= f^b \\ "
        r"I^b\dot\omega^b + \omega^b\times I^b\omega^b &= \tau^b \end{aligned}\qquad"
        r"\begin{aligned}" + r" \\ ".join(eq_rows) + r"\end{aligned}",
        "Set d/dt ∂L/∂ξ − Jᵀ∂L/∂q equal to the body wrench F = (f_b, τ_b) about the centre "
        "of mass; F and ξ are dual (the input power is f_b·v_b + τ_b·ω_b = Fᵀξ), so "
        "B is the identity. These are the body-frame Newton–Euler equations.",
    )
    add(
        "matrix_form",
        "Matrix form",
        r"D\dot\xi + C(\xi)\,\xi + g(q) = B u,\quad D = \mathfrak{M} = " + L(der.mass_matrix, "d"),
        "Collect the ξ̇ terms: D is the body inertia matrix 𝔐, constant, symmetric and "
        "positive definite (it does not depend on the pose).",
    )
    add(
        "christoffel",
        "Christoffel symbols",
        r"c_{ijk}:\ \text{not applicable}",
        "No Christoffel symbols here: ξ are quasi-velocities, not rates of coordinates, and "
        "D = 𝔐 is constant, so c_ijk built from ∂D/∂q would all vanish and miss the ω_b× "
        "terms. The velocity terms come from the rotating frame instead (RᵀṘ = [ω_b]×).",
    )
    Cxi = der.coriolis_matrix * sp.Matrix(xi)
    add(
        "coriolis",
        "Coriolis matrix",
        r"C = \begin{pmatrix} m[\omega^b]_\times & 0 \\ 0 & -[I^b\omega^b]_\times"
        r"\end{pmatrix} = "
        + L(der.coriolis_matrix, "C")
        + r",\quad C\xi = \begin{pmatrix}\underbrace{\omega^b\times m v^b}_{\text{Coriolis}}"
        r" \\ \underbrace{\omega^b\times I^b\omega^b}_{\text{gyroscopic}}\end{pmatrix} = "
        + L(Cxi, "b")
        + r"\ "
        + tick("coriolis_bias"),
        "Write the ω_b× terms as C ξ. The linear block is ∂(ω_b × m v_b)/∂v_b = m[ω_b]×; "
        "the angular one uses ω × h = −[h]× ω with h = I_b ω_b, so both blocks are "
        "skew-symmetric ([ω_b]× I_b gives the same C ξ but is not skew). ω_b × m v_b is the "
        "Coriolis term of the body-frame acceleration, ω_b × I_b ω_b the gyroscopic torque.",
    )
    add(
        "gravity",
        "Gravity vector",
        r"g(q) = J^T\frac{\partial V}{\partial q} = \begin{pmatrix} m g R^T e_z \\ 0 "
        r"\end{pmatrix} = " + L(der.gravity, "g"),
        "Gravity in body components: the world force −m g e_z seen from the body, moved to "
        "the left-hand side. Through the centre of mass it has no torque.",
    )
    I_s = r"I^s = R I^b R^T"
    add(
        "spatial_frame",
        "Spatial-frame Newton–Euler equations",
        r"v^s = \dot p = R v^b,\ \omega^s = R\omega^b,\ "
        + I_s
        + r":\quad T = \tfrac12 m\|v^s\|^2 + \tfrac12 (\omega^s)^T I^s\omega^s,\quad "
        r"\frac{\partial L}{\partial \omega^s} = I^s\omega^s,\quad \dot I^s = [\omega^s]_\times"
        r" I^s - I^s[\omega^s]_\times,\quad \begin{pmatrix} m\,\mathrm{Id} & 0 \\ 0 & I^s "
        r"\end{pmatrix}\begin{pmatrix}\dot v^s \\ \dot\omega^s\end{pmatrix} + \begin{pmatrix}"
        r" m g e_z \\ \omega^s\times I^s\omega^s\end{pmatrix} = \begin{pmatrix} f^s \\ \tau^s"
        r"\end{pmatrix}\ " + tick("spatial_newton_euler"),
        "The same T in world velocities (checked). In the world frame the momentum I_s ω_s "
        "is differentiated directly; I_s changes as the body turns, İ_s = [ω_s]× I_s − "
        "I_s [ω_s]× (from q̇ = ½ (0, ω_s) ⊗ q), which gives the gyroscopic term ω_s × I_s ω_s "
        "and no Coriolis term. Rotating the body-frame equations by R gives exactly these, "
        "with f_s = R f_b and τ_s = R τ_b (checked symbolically).",
    )
    add(
        "skew_symmetry",
        "Skew-symmetry of Ḋ − 2C",
        r"\dot D - 2C = -2C,\quad (-2C)^T = 2C\ " + tick("skew_symmetry"),
        "D is constant, so Ḋ − 2C = −2C, skew because both blocks of C are: ξᵀ C ξ = 0, "
        "the velocity terms do no work (the kinetic energy changes only through F and g).",
    )
    reg = der.regressor
    if reg is not None and reg.ok:
        theta = r",\ ".join(sp.latex(t, symbol_names=names) for t in reg.theta)
        add(
            "regressor",
            "Linearity in the parameters",
            r"Y(q,\xi,\dot\xi)\,\theta = F,\quad \theta = ("
            + theta
            + r")^T,\quad Y = "
            + L(reg.Y, "y"),
            f"The equations are linear in {len(reg.theta)} products of parameters: the mass, "
            "the mass times g and the six entries of I_b"
            + ("; all of them are identifiable from the motion." if der.base is not None else "."),
        )
    return tuple(steps)
