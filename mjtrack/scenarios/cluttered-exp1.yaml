name: cluttered-exp1
description: >
  The paper's first experiment among obstacles (docs/model.md section 13): a wall, two discs and a
  box, placed so that both robots start hidden from target 1 behind the wall; per-robot risk on
  (rho3 = 0.002), as docs/model.md section 13 advises among obstacles. Everything else is
  paper-exp1's.
sensors:
  - {name: h1, h: [1, 0], w: 1.8, lam: 0.1}
  - {name: h2, h: [0, 1], w: 1.8, lam: 0.1}
  - {name: h3, h: [1, 1], w: 1.8, lam: 0.1}
robots:
  - {start: [-3.0, -4.0], sensors: [h1, h2, h3]}
  - {start: [3.0, -4.0], sensors: [h1, h2, h3]}
targets:
  - start: [0.0, 0.0]
    path: {kind: line, velocity: [0.04, 0.0]}
    process_noise: 0.001
    filter_q: 2.0
    risk: {c: 3.0, sigma: [[2.0, 0.0], [0.0, 2.0]]}
  - start: [4.0, 0.5]
    path: {kind: circle, center: [4.0, 2.0], period: 200}
    process_noise: 0.001
    filter_q: 2.0
    risk: {c: 3.0, sigma: [[2.0, 0.0], [0.0, 2.0]]}
obstacles:
  # a wall between both robots and target 1: each starts hidden from it (robot 1 just, at
  # the wall's left end; robot 2 deep in its shadow), and below it the target stays hidden
  - {kind: rect, center: [1.5, -2.5], half: [3.5, 0.15], yaw: 0.0}
  # a disc to the right of the targets, one to the left, and a box above them
  - {kind: disc, center: [7.0, 1.6], radius: 0.5}
  - {kind: disc, center: [-4.0, -0.5], radius: 0.7}
  - {kind: rect, center: [1.0, 3.2], half: [0.6, 0.6], yaw: 0.4}
program:
  d_m: 0.33
  d_n: 2.0
  rho1: [0.5, 0.5]
  rho2: 0.1
  w1: 1.0
  w2: 100.0
  horizon: 1
  delta_floor: 0.01
  rho3: 0.002
  clearance: 0.4
  visibility: {kappa: 10.0, margin: 0.3}
  risk_aware: true
arena: [[-10.0, -10.0], [14.0, 10.0]]
failure_scale: 1.0
steps: 150
seed: 0
control_period: 0.1
timestep: 0.002
initial_cov: 1.0
