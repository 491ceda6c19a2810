"""The free rigid body: Lagrange's equations in body velocities give Newton–Euler.

Lecture L9, "Example: Single-Object Dynamics"; Lynch & Park, *Modern Robotics* §8.2
("Dynamics of a Single Rigid Body"). One rigid body with its frame at the centre of mass:

* pose ``q = (p, 𝐪)``: the COM position ``p = (x, y, z)`` in world axes and the unit
  quaternion ``𝐪 = (qw, qx, qy, qz)`` of ``R_world_body`` (7 coordinates, 6 degrees of
  freedom, ``|𝐪| = 1``);
* velocity ``ξ = (v_b, ω_b)`` in body axes, symbols ``vx_b … wz_b`` and rates
  ``vx_b_dot … wz_b_dot``. ``ω_b`` is not the rate of any coordinate (a quasi-velocity),
  so the equations are written in ``ξ``, and the pose follows from
  ``ṗ = R v_b``, ``𝐪̇ = ½ 𝐪 ⊗ (0, ω_b)``.

The derivation (every line computed here, none typed in):

    T = ½ ξᵀ 𝔐 ξ,  𝔐 = blockdiag(m·1, I_b),  V = m g p_z,  L = T − V
    ∂L/∂ξ = 𝔐 ξ = (m v_b, I_b ω_b)                      (momentum in body axes)
    d/dt|_{b(t₀)} 𝔐 ξ = 𝔐 ξ̇ + blockdiag([ω_b]×, [ω_b]×) 𝔐 ξ   (RᵀṘ = [ω_b]×)

so that, with the wrench ``F = (f_b, τ_b)`` dual to ``ξ`` (power ``Fᵀ ξ``), the body-frame
Newton–Euler equations

    m v̇_b + ω_b × m v_b + m g Rᵀ e_z = f_b
    I_b ω̇_b + ω_b × I_b ω_b          = τ_b

In DESIGN's form ``D ξ̇ + C ξ + g = B u``: ``D = 𝔐``, ``C = blockdiag(m[ω_b]×, −[I_b ω_b]×)``
(skew, so ``Ḋ − 2C = −2C`` is skew), ``g = (m g Rᵀ e_z, 0)``, ``B = 1``. Rotated to the world
(``v_s = ṗ = R v_b``, ``ω_s = R ω_b``, ``I_s = R I_b Rᵀ``) they are the spatial Newton–Euler
equations ``m v̇_s + m g e_z = f_s``, ``I_s ω̇_s + ω_s × I_s ω_s = τ_s`` (``body_form``).

The quaternion identities (``RᵀR = 1``, ``RᵀṘ = [ω_b]×``, ``İ_s = [ω_s]× I_s − I_s [ω_s]×``)
hold on ``|𝐪| = 1`` only; they are established exactly by reducing polynomials modulo
``qw² + qx² + qy² + qz² − 1`` (a remainder, not a simplification: it is unique).

The modules: :mod:`.ring` (polynomials on |𝐪| = 1), :mod:`.pose` (R, the pose rates, the
body and spatial velocity names), :mod:`.derivation` (:func:`.derivation.derive_free_body`:
energies, Lagrange's equations in ξ, D, C, g, B, the checks, the regressor), :mod:`.spatial`
(the world-frame form and its check) and :mod:`.steps` (the lesson's steps).
"""
