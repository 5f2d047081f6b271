name: street-grid
description: >
  Seven robots with heterogeneous sensor suites track four targets through a street grid
  (docs/model.md section 13): nine 4 m city blocks with 3 m streets between them. One target
  circles the central block, one drives up the outer street on the right, one drives along a
  cross street, one wanders (a random walk that slides along the walls); per-robot risk on.
sensors:
  - {name: h1, h: [1, 0], w: 1.8, lam: 0.1}
  - {name: h2, h: [0, 1], w: 1.8, lam: 0.1}
  # a long-range, noisier sensor and a short-range, precise one
  - {name: far, h: [1, 1], w: 1.0, lam: 0.05}
  - {name: near, h: [1, -1], w: 3.0, lam: 0.25}
robots:
  - {start: [-10.5, -10.5], sensors: [h1, h2, far]}
  - {start: [-3.5, -10.5], sensors: [far]}
  - {start: [3.5, -10.5], sensors: [h1, near]}
  - {start: [7.0, -10.5], sensors: [h2, near]}
  - {start: [-10.5, 0.0], sensors: [h1, h2]}
  - {start: [0.0, 10.5], sensors: [h2, far, near]}
  - {start: [10.5, 7.0], sensors: [h1, far]}
targets:
  - start: [3.5, -3.5]
    path: {kind: waypoints, points: [[3.5, 3.5], [-3.5, 3.5], [-3.5, -3.5]], speed: 0.05,
           loop: true}
    risk: {c: 1.0, sigma: [[4.0, 0.0], [0.0, 4.0]]}
  - start: [10.5, -10.5]
    path: {kind: line, velocity: [0.0, 0.06]}
    risk: {c: 1.0, sigma: [[4.0, 0.0], [0.0, 4.0]]}
  - start: [-10.5, -3.5]
    path: {kind: line, velocity: [0.04, 0.0]}
    risk: {c: 1.0, sigma: [[4.0, 0.0], [0.0, 4.0]]}
  - start: [3.5, 8.0]
    path: {kind: random_walk, step_std: 0.05}
    risk: {c: 1.0, sigma: [[4.0, 0.0], [0.0, 4.0]]}
obstacles:
  - {kind: rect, center: [-7.0, -7.0], half: [2.0, 2.0], height: 6.0}
  - {kind: rect, center: [0.0, -7.0], half: [2.0, 2.0]}
  - {kind: rect, center: [7.0, -7.0], half: [2.0, 2.0], height: 4.0}
  - {kind: rect, center: [-7.0, 0.0], half: [2.0, 2.0]}
  - {kind: rect, center: [0.0, 0.0], half: [2.0, 2.0], height: 10.0}
  - {kind: rect, center: [7.0, 0.0], half: [2.0, 2.0]}
  - {kind: rect, center: [-7.0, 7.0], half: [2.0, 2.0], height: 4.0}
  - {kind: rect, center: [0.0, 7.0], half: [2.0, 2.0]}
  - {kind: rect, center: [7.0, 7.0], half: [2.0, 2.0], height: 6.0}
program:
  d_m: 0.33
  d_n: 2.0
  rho1: [0.45, 0.45, 0.45, 0.45]
  rho2: 0.1
  w1: 1.0
  w2: 500.0
  horizon: 1
  delta_floor: 0.01
  rho3: 0.002
  risk_aware: true
arena: [[-12.0, -12.0], [12.0, 12.0]]
failure_scale: 1.0
steps: 200
seed: 0
control_period: 0.1
timestep: 0.002
initial_cov: 1.0
