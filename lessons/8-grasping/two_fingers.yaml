# Two planar fingers, each a two-link arm, hanging from a palm: the grasp of lesson 15.
# Finger 1 hangs from (-w/2, 0), finger 2 from (w/2, 0); q1 and q3 are the angles of the
# first links from +x, q2 and q4 the second links relative to the first (CCW positive),
# gravity along -y. The inputs are the four joint torques and a force applied at each
# fingertip from outside (by a held object, say): its generalized forces come from the
# input power F · ṗ_tip, so the engine finds τ = J(q)ᵀ F itself.
id: two_fingers
title: Two fingers
description: >-
  Two planar two-link fingers with their bases w apart: joint torques τ1…τ4 and a force
  (f_x, f_y) at each fingertip, whose generalized forces are Jᵀ f.
coordinates:
  - {name: q1, latex: q_1, unit: rad, description: 'finger 1: first link, from +x'}
  - {name: q2, latex: q_2, unit: rad, description: 'finger 1: second link, relative to the first'}
  - {name: q3, latex: q_3, unit: rad, description: 'finger 2: first link, from +x'}
  - {name: q4, latex: q_4, unit: rad, description: 'finger 2: second link, relative to the first'}
parameters:
  - {name: l1, latex: '\ell_1', default: 0.12, min: 0.02, max: 0.3, unit: m, positive: true,
     description: "length of each finger's first link"}
  - {name: l2, latex: '\ell_2', default: 0.1, min: 0.02, max: 0.3, unit: m, positive: true,
     description: "length of each finger's second link"}
  - {name: w, latex: w, default: 0.2, min: 0.05, max: 0.5, unit: m, positive: true,
     description: distance between the finger bases}
  - {name: m1, latex: m_1, default: 0.04, min: 0.005, max: 1, unit: kg, positive: true,
     description: mass of each first link}
  - {name: m2, latex: m_2, default: 0.03, min: 0.005, max: 1, unit: kg, positive: true,
     description: mass of each second link}
  - {name: g, latex: g, default: 9.81, min: 0, max: 30, unit: m/s^2,
     description: gravitational acceleration}
inputs:
  - {name: tau1, latex: '\tau_1', unit: N m, min: -1, max: 1, description: 'torque of joint 1 (finger 1)'}
  - {name: tau2, latex: '\tau_2', unit: N m, min: -1, max: 1, description: 'torque of joint 2 (finger 1)'}
  - {name: tau3, latex: '\tau_3', unit: N m, min: -1, max: 1, description: 'torque of joint 3 (finger 2)'}
  - {name: tau4, latex: '\tau_4', unit: N m, min: -1, max: 1, description: 'torque of joint 4 (finger 2)'}
  - {name: f1x, latex: 'f_{1x}', unit: N, min: -10, max: 10, description: 'force on fingertip 1, x'}
  - {name: f1y, latex: 'f_{1y}', unit: N, min: -10, max: 10, description: 'force on fingertip 1, y'}
  - {name: f2x, latex: 'f_{2x}', unit: N, min: -10, max: 10, description: 'force on fingertip 2, x'}
  - {name: f2y, latex: 'f_{2y}', unit: N, min: -10, max: 10, description: 'force on fingertip 2, y'}
gravity: g
up: [0, 1, 0]
bodies:
  # slender links: the centre of mass halfway, I = m l^2 / 12 about it
  - name: finger1_link1
    mass: m1
    position: ['-w/2 + l1/2 cos(q1)', 'l1/2 sin(q1)']
    angle: q1
    inertia: m1 l1^2 / 12
  - name: finger1_link2
    mass: m2
    position: ['-w/2 + l1 cos(q1) + l2/2 cos(q1 + q2)', 'l1 sin(q1) + l2/2 sin(q1 + q2)']
    angle: q1 + q2
    inertia: m2 l2^2 / 12
  - name: finger2_link1
    mass: m1
    position: ['w/2 + l1/2 cos(q3)', 'l1/2 sin(q3)']
    angle: q3
    inertia: m1 l1^2 / 12
  - name: finger2_link2
    mass: m2
    position: ['w/2 + l1 cos(q3) + l2/2 cos(q3 + q4)', 'l1 sin(q3) + l2/2 sin(q3 + q4)']
    angle: q3 + q4
    inertia: m2 l2^2 / 12
# τ q̇ for the motors, plus f · ṗ_tip for the fingertip forces (ṗ_tip written out by the
# chain rule from the tip positions of 'visual' below)
power: >-
  tau1 q1_dot + tau2 q2_dot + tau3 q3_dot + tau4 q4_dot
  + f1x (-(l1 sin(q1) + l2 sin(q1 + q2)) q1_dot - l2 sin(q1 + q2) q2_dot)
  + f1y ((l1 cos(q1) + l2 cos(q1 + q2)) q1_dot + l2 cos(q1 + q2) q2_dot)
  + f2x (-(l1 sin(q3) + l2 sin(q3 + q4)) q3_dot - l2 sin(q3 + q4) q4_dot)
  + f2y ((l1 cos(q3) + l2 cos(q3 + q4)) q3_dot + l2 cos(q3 + q4) q4_dot)
visual:
  - {name: palm, shape: box, at: [0, 0.015], size: ['w + 0.06', 0.03, 0.06], color: '#8a8f98'}
  - {name: base1, shape: sphere, at: ['-w/2', 0], radius: 0.012, color: '#3c3c42'}
  - {name: base2, shape: sphere, at: ['w/2', 0], radius: 0.012, color: '#3c3c42'}
  - {name: elbow1, shape: sphere, at: ['-w/2 + l1 cos(q1)', 'l1 sin(q1)'], radius: 0.01, color: '#3c3c42'}
  - {name: elbow2, shape: sphere, at: ['w/2 + l1 cos(q3)', 'l1 sin(q3)'], radius: 0.01, color: '#3c3c42'}
  - {name: tip1, shape: sphere, at: ['-w/2 + l1 cos(q1) + l2 cos(q1 + q2)', 'l1 sin(q1) + l2 sin(q1 + q2)'], radius: 0.01, color: '#d8573b'}
  - {name: tip2, shape: sphere, at: ['w/2 + l1 cos(q3) + l2 cos(q3 + q4)', 'l1 sin(q3) + l2 sin(q3 + q4)'], radius: 0.01, color: '#d8573b'}
  # the links as rods (a rod runs between two points: a body or [x, y])
  - {name: finger1_link1, shape: rod, from: ['-w/2', 0], to: ['-w/2 + l1 cos(q1)', 'l1 sin(q1)'], radius: 0.008}
  - {name: finger1_link2, shape: rod, from: ['-w/2 + l1 cos(q1)', 'l1 sin(q1)'], to: ['-w/2 + l1 cos(q1) + l2 cos(q1 + q2)', 'l1 sin(q1) + l2 sin(q1 + q2)'], radius: 0.007}
  - {name: finger2_link1, shape: rod, from: ['w/2', 0], to: ['w/2 + l1 cos(q3)', 'l1 sin(q3)'], radius: 0.008}
  - {name: finger2_link2, shape: rod, from: ['w/2 + l1 cos(q3)', 'l1 sin(q3)'], to: ['w/2 + l1 cos(q3) + l2 cos(q3 + q4)', 'l1 sin(q3) + l2 sin(q3 + q4)'], radius: 0.007}
