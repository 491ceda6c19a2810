# A pendulum with a viscous damper at its pivot: Rayleigh's dissipation function R gives
# the friction torque −∂R/∂θ̇ = −b θ̇. θ is the angle from the downward vertical.
id: damped_pendulum
title: Damped pendulum
description: A point mass on a massless rod of length l, with a viscous damper b at the pivot.
coordinates:
  - {name: th, latex: '\theta', unit: rad, description: angle from the downward vertical, initial: 1.0}
parameters:
  - {name: m, latex: m, default: 1.0, min: 0.01, max: 10, unit: kg, positive: true}
  - {name: l, latex: l, default: 1.0, min: 0.1, max: 3, unit: m, positive: true}
  - {name: b, latex: b, default: 0.3, min: 0, max: 5, unit: N m s, description: damping coefficient}
  - {name: g, latex: g, default: 9.81, min: 0, max: 30, unit: m/s^2}
inputs:
  - {name: tau, latex: '\tau', unit: N m, description: torque at the pivot}
gravity: g
up: [0, 1, 0]
bodies:
  - name: bob
    mass: m
    position: ['l sin(th)', '-l cos(th)']
dissipation: '1/2 b th_dot^2'
visual:
  - {name: rod, shape: rod, from: [0, 0], to: bob, radius: 0.012, color: '#8a8f98'}
  - {name: pivot, shape: box, at: [0, 0], size: [0.3, 0.04, 0.1], color: '#3c3c42'}
  - {name: ball, shape: sphere, at: bob, radius: '0.08 m^(1/3)', color: '#dc7828'}
