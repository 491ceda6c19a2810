# A pendulum on a spring (elastic pendulum), defined without Python: the engine derives
# everything from these lines. r is the length of the spring, θ its angle from the
# downward vertical.
id: spring_pendulum
title: Pendulum on a spring
description: A mass on a spring of rest length r0 and stiffness k, swinging in a vertical plane.
coordinates:
  - {name: r, latex: r, unit: m, description: length of the spring, initial: 1.2}
  - {name: theta, latex: '\theta', unit: rad, description: angle from the downward vertical, initial: 0.6}
parameters:
  - {name: m, latex: m, default: 1.0, min: 0.01, max: 10, unit: kg, positive: true}
  - {name: k, latex: k, default: 40.0, min: 0.1, max: 500, unit: N/m, positive: true}
  - {name: r0, latex: 'r_0', default: 1.0, min: 0.1, max: 3, unit: m, positive: true}
  - {name: g, latex: g, default: 9.81, min: 0, max: 30, unit: m/s^2}
gravity: g
up: [0, 1, 0]
bodies:
  - name: bob
    mass: m
    position: ['r sin(theta)', '-r cos(theta)']
potential: '1/2 k (r - r0)^2'
# What the 3D view draws (optional; without it: a ball per body and rods between them)
visual:
  - {name: spring, shape: rod, from: [0, 0], to: bob, radius: 0.012, color: '#8a8f98'}
  - {name: pivot, shape: box, at: [0, 0], size: [0.3, 0.04, 0.1], color: '#3c3c42'}
  - {name: ball, shape: sphere, at: bob, radius: '0.08 m^(1/3)', color: '#dc7828'}
