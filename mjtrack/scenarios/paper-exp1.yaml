name: paper-exp1
description: >
  The paper's first experiment: two robots carrying all three sensor types track two targets.
  Printed parameters from the paper; the unprinted ones (paths, starts, Q, T, run length) as
  chosen in docs/model.md section 11.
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
program:
  d_m: 0.33
  d_n: 2.0
  rho1: [0.5, 0.5]
  rho2: 0.1
  w1: 1.0
  w2: 100.0
  horizon: 1
  delta_floor: 0.01
  risk_aware: true
arena: [[-10.0, -10.0], [14.0, 10.0]]
failure_scale: 1.0
steps: 150
seed: 0
control_period: 0.1
timestep: 0.002
initial_cov: 1.0
