# Kapitza's pendulum: a pendulum whose pivot is shaken up and down as A cos(W t). The time t
# appears explicitly in the bob's position, so L = L(θ, θ̇, t): d/dt takes ∂/∂t too, the
# drive does work, and neither T + V nor the Jacobi integral is conserved. θ is the angle
# from the downward vertical; θ = π is upright. Shaken fast enough — A² W² > 2 g l — the
# upright position becomes stable (Kapitza 1951; Landau & Lifshitz, Mechanics §30).
id: kapitza_pendulum
title: Kapitza pendulum (driven pivot)
description: A point mass on a massless rod of length l whose pivot moves vertically as A cos(W t).
coordinates:
  - {name: th, latex: '\theta', unit: rad, description: angle from the downward vertical, initial: 3.0}
parameters:
  - {name: m, latex: m, default: 1.0, min: 0.01, max: 10, unit: kg, positive: true}
  - {name: l, latex: l, default: 0.5, min: 0.1, max: 3, unit: m, positive: true}
  - {name: A, latex: A, default: 0.05, min: 0, max: 0.2, unit: m, description: amplitude of the pivot's motion}
  - {name: W, latex: '\Omega', default: 100, min: 0, max: 300, unit: rad/s, description: angular frequency of the pivot's motion}
  - {name: g, latex: g, default: 9.81, min: 0, max: 30, unit: m/s^2}
inputs:
  - {name: tau, latex: '\tau', unit: N m, description: torque at the pivot}
gravity: g
up: [0, 1, 0]
bodies:
  - name: bob
    mass: m
    position: ['l sin(th)', 'A cos(W t) - l cos(th)']
visual:
  - {name: rail, shape: rod, from: [0, '-0.25'], to: [0, '0.25'], radius: 0.004, color: '#c8ccd2'}
  - {name: rod, shape: rod, from: [0, 'A cos(W t)'], to: bob, radius: 0.01, color: '#8a8f98'}
  - {name: pivot, shape: box, at: [0, 'A cos(W t)'], size: [0.16, 0.03, 0.06], color: '#3c3c42'}
  - {name: ball, shape: sphere, at: bob, radius: '0.06 m^(1/3)', color: '#dc7828'}
