name: mixed-team
description: >
  Robots with their own dynamics (docs/model.md section 14) among obstacles (section 13): three
  differential-drive ground robots (Pioneer 3-DX defaults) and a quadrotor (Skydio X2
  defaults, 2.5 m up) with different sensor suites track two targets. A low wall (1.5 m)
  lies between the quadrotor and the targets, which it flies over and the ground robots must
  drive around; a tall block, a pillar and a box (3 m, above the quadrotor's altitude) stand
  among them. Per-robot risk on (rho3 = 0.002), as section 13 advises among obstacles; the
  rest of the program is the paper's second experiment. Physics at 10 ms, the platforms'
  controllers at 50 Hz.
sensors:
  - {name: h1, h: [1, 0], w: 1.8, lam: 0.1}
  - {name: h2, h: [0, 1], w: 1.8, lam: 0.1}
  - {name: h3, h: [1, 1], w: 1.8, lam: 0.1}
robots:
  - {start: [-6.0, -6.0], sensors: [h1, h2, h3], platform: {kind: unicycle, heading: 0.785}}
  - {start: [4.0, -7.0], sensors: [h1, h2], platform: {kind: unicycle, heading: 3.14}}
  - {start: [11.0, 1.0], sensors: [h3], platform: {kind: unicycle, heading: -1.57}}
  - {start: [-1.0, 8.5], sensors: [h1, h3], platform: {kind: quadrotor, heading: -1.57}}
targets:
  - start: [0.0, 0.0]
    path: {kind: line, velocity: [0.03, 0.0]}
    process_noise: 0.001
    filter_q: 2.0
    risk: {c: 1.0, sigma: [[4.0, 0.0], [0.0, 4.0]]}
  - start: [4.0, 0.5]
    path: {kind: circle, center: [4.0, 2.0], period: 200}
    process_noise: 0.001
    filter_q: 2.0
    risk: {c: 1.0, sigma: [[4.0, 0.0], [0.0, 4.0]]}
obstacles:
  # the low wall between the quadrotor and the targets: it flies over, the others go round
  - {kind: rect, center: [-1.0, 5.5], half: [4.0, 0.15], yaw: 0.0, height: 1.5}
  # a tall block between the first ground robot and target 1
  - {kind: rect, center: [-4.5, -2.5], half: [0.9, 1.4], yaw: 0.3}
  # a pillar before the second ground robot, and a box above the quadrotor's altitude
  - {kind: disc, center: [6.5, -3.5], radius: 0.8, height: 2.0}
  - {kind: rect, center: [9.0, 5.0], half: [0.8, 0.8], yaw: 0.4, height: 3.0}
program:
  d_m: 0.33
  d_n: 2.0
  rho1: [0.45, 0.45]
  rho2: 0.1
  w1: 1.0
  w2: 500.0
  horizon: 1
  delta_floor: 0.01
  rho3: 0.002
  clearance: 0.6
  visibility: {kappa: 10.0, margin: 0.3}
  risk_aware: true
arena: [[-12.0, -11.0], [15.0, 12.0]]
failure_scale: 1.0
steps: 200
seed: 0
control_period: 0.1
timestep: 0.01
initial_cov: 1.0
