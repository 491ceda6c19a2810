# A bead sliding without friction on a circular hoop of radius R that turns at the constant
# rate w about its vertical diameter. θ is the bead's angle from the bottom of the hoop,
# measured in the turning hoop: the kinetic energy has a part free of θ̇, the hoop's own
# motion ½ m R² w² sin²θ, so T is not a quadratic form in θ̇ and the engine splits it
# T = T₂ + T₀. Above w² = g/R the bottom is no longer stable: the bead settles at
# cos θ = g / (R w²).
id: bead_on_hoop
title: Bead on a rotating hoop
description: A bead on a hoop of radius R turning at the constant rate w about its vertical diameter.
coordinates:
  - {name: th, latex: '\theta', unit: rad, description: angle from the bottom of the hoop, initial: 0.5}
parameters:
  - {name: m, latex: m, default: 0.1, min: 0.01, max: 10, unit: kg, positive: true}
  - {name: R, latex: R, default: 0.5, min: 0.05, max: 3, unit: m, positive: true}
  - {name: w, latex: '\omega', default: 6.0, min: 0, max: 30, unit: rad/s, description: turning rate of the hoop}
  - {name: g, latex: g, default: 9.81, min: 0, max: 30, unit: m/s^2}
kinetic: '1/2 m R^2 (th_dot^2 + w^2 sin(th)^2)'
potential: '-m g R cos(th)'
visual:
  - {name: hoop_axis, shape: rod, from: [0, '-1.2 R'], to: [0, '1.2 R'], radius: 0.006, color: '#8a8f98'}
  - {name: bead, shape: sphere, at: ['R sin(th)', '-R cos(th)'], radius: 0.04, color: '#dc7828'}
