name: team-30x10
description: >
  A large heterogeneous team for benchmarking: 30 robots with six different sensor suites
  around 10 targets on mixed paths (lines, circles, waypoints, random walks); the paper's
  second-experiment program and sensor noise.
sensors:
  - {name: h1, h: [1, 0], w: 1.8, lam: 0.1}
  - {name: h2, h: [0, 1], w: 1.8, lam: 0.1}
  - {name: h3, h: [1, 1], w: 1.8, lam: 0.1}
robots:
  - {start: [-15.0, -16.0], sensors: [h1, h2, h3]}
  - {start: [-9.0, -16.0], sensors: [h1, h2]}
  - {start: [-3.0, -16.0], sensors: [h3]}
  - {start: [3.0, -16.0], sensors: [h1, h3]}
  - {start: [9.0, -16.0], sensors: [h2, h3]}
  - {start: [15.0, -16.0], sensors: [h1, h2, h3]}
  - {start: [-15.0, -8.0], sensors: [h1, h2, h3]}
  - {start: [-9.0, -8.0], sensors: [h1, h2]}
  - {start: [-3.0, -8.0], sensors: [h3]}
  - {start: [3.0, -8.0], sensors: [h1, h3]}
  - {start: [9.0, -8.0], sensors: [h2, h3]}
  - {start: [15.0, -8.0], sensors: [h1, h2, h3]}
  - {start: [-15.0, 8.0], sensors: [h1, h2, h3]}
  - {start: [-9.0, 8.0], sensors: [h1, h2]}
  - {start: [-3.0, 8.0], sensors: [h3]}
  - {start: [3.0, 8.0], sensors: [h1, h3]}
  - {start: [9.0, 8.0], sensors: [h2, h3]}
  - {start: [15.0, 8.0], sensors: [h1, h2, h3]}
  - {start: [-15.0, 12.0], sensors: [h1, h2, h3]}
  - {start: [-9.0, 12.0], sensors: [h1, h2]}
  - {start: [-3.0, 12.0], sensors: [h3]}
  - {start: [3.0, 12.0], sensors: [h1, h3]}
  - {start: [9.0, 12.0], sensors: [h2, h3]}
  - {start: [15.0, 12.0], sensors: [h1, h2, h3]}
  - {start: [-15.0, 16.0], sensors: [h1, h2, h3]}
  - {start: [-9.0, 16.0], sensors: [h1, h2]}
  - {start: [-3.0, 16.0], sensors: [h3]}
  - {start: [3.0, 16.0], sensors: [h1, h3]}
  - {start: [9.0, 16.0], sensors: [h2, h3]}
  - {start: [15.0, 16.0], sensors: [h1, h2, h3]}
targets:
  - start: [-12.0, 0.0]
    path: {kind: line, velocity: [0.04, 0.0]}
    process_noise: 0.001
    filter_q: 2.0
    risk: {c: 1.0, sigma: [[4.0, 0.0], [0.0, 4.0]]}
  - start: [12.0, -2.0]
    path: {kind: line, velocity: [-0.04, 0.01]}
    process_noise: 0.001
    filter_q: 2.0
    risk: {c: 1.0, sigma: [[4.0, 0.0], [0.0, 4.0]]}
  - start: [-6.0, -4.0]
    path: {kind: circle, center: [-6.0, -2.0], period: 200}
    process_noise: 0.001
    filter_q: 2.0
    risk: {c: 1.0, sigma: [[4.0, 0.0], [0.0, 4.0]]}
  - start: [6.0, 2.0]
    path: {kind: circle, center: [6.0, 0.0], period: 150, clockwise: true}
    process_noise: 0.001
    filter_q: 2.0
    risk: {c: 1.0, sigma: [[4.0, 0.0], [0.0, 4.0]]}
  - start: [0.0, -6.0]
    path: {kind: waypoints, points: [[0.0, -6.0], [8.0, -6.0], [8.0, 4.0]], speed: 0.05, loop: true}
    process_noise: 0.001
    filter_q: 2.0
    risk: {c: 1.0, sigma: [[4.0, 0.0], [0.0, 4.0]]}
  - start: [-10.0, 4.0]
    path: {kind: waypoints, points: [[-10.0, 4.0], [-2.0, 4.0]], speed: 0.03}
    process_noise: 0.001
    filter_q: 2.0
    risk: {c: 1.0, sigma: [[4.0, 0.0], [0.0, 4.0]]}
  - start: [2.0, 0.0]
    path: {kind: random_walk, step_std: 0.03}
    process_noise: 0.001
    filter_q: 2.0
    risk: {c: 1.0, sigma: [[4.0, 0.0], [0.0, 4.0]]}
  - start: [-2.0, -8.0]
    path: {kind: random_walk, step_std: 0.03}
    process_noise: 0.001
    filter_q: 2.0
    risk: {c: 1.0, sigma: [[4.0, 0.0], [0.0, 4.0]]}
  - start: [14.0, 4.0]
    path: {kind: circle, center: [12.0, 4.0], period: 250}
    process_noise: 0.001
    filter_q: 2.0
    risk: {c: 1.0, sigma: [[4.0, 0.0], [0.0, 4.0]]}
  - start: [-14.0, -6.0]
    path: {kind: line, velocity: [0.03, 0.02]}
    process_noise: 0.001
    filter_q: 2.0
    risk: {c: 1.0, sigma: [[4.0, 0.0], [0.0, 4.0]]}
program:
  d_m: 0.33
  d_n: 2.0
  rho1: [0.45, 0.45, 0.45, 0.45, 0.45, 0.45, 0.45, 0.45, 0.45, 0.45]
  rho2: 0.1
  w1: 1.0
  w2: 500.0
  horizon: 1
  delta_floor: 0.01
  risk_aware: true
arena: [[-25.0, -25.0], [25.0, 25.0]]
failure_scale: 1.0
steps: 150
seed: 0
control_period: 0.1
timestep: 0.002
initial_cov: 1.0
