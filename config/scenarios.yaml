# Setpoint scenarios for the offline runner and the demo. The seed paper's Figs. 3-14 show six
# runs without numbers; these six cover the same kinds of motion.
# initial_state: [y, ydot, z, zdot, theta, thetadot, phi, phidot] (m, m/s, rad, rad/s)
# setpoints: from time t (s) on, the desired UAV position is (y, z) in m.
scenarios:
  - number: 1
    name: climb
    description: climb from hover at 1 m to 2 m, then to 4 m
    duration_s: 20.0
    initial_state: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    setpoints:
      - {t: 0.0, y: 0.0, z: 2.0}
      - {t: 10.0, y: 0.0, z: 4.0}
  - number: 2
    name: lateral
    description: lateral moves of 1 m right, then 2 m left
    duration_s: 24.0
    initial_state: [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    setpoints:
      - {t: 0.0, y: 1.0, z: 2.0}
      - {t: 12.0, y: -1.0, z: 2.0}
  - number: 3
    name: combined
    description: diagonal moves, climbing while moving sideways
    duration_s: 24.0
    initial_state: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    setpoints:
      - {t: 0.0, y: 1.0, z: 2.0}
      - {t: 12.0, y: -0.5, z: 3.0}
  - number: 4
    name: descent
    description: descent from 5 m to 3 m, then to 1.5 m (the payload 0.7 m above the ground, clear of it under every law's overshoot)
    duration_s: 24.0
    initial_state: [0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    setpoints:
      - {t: 0.0, y: 0.0, z: 3.0}
      - {t: 12.0, y: 0.0, z: 1.5}
  - number: 5
    name: large_lateral_step
    description: a 4 m lateral step that swings the payload hard
    duration_s: 16.0
    initial_state: [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    setpoints:
      - {t: 0.0, y: 4.0, z: 2.0}
  - number: 6
    name: swinging_start
    description: starts with the payload swinging at 0.5 rad, holds position, then moves
    duration_s: 24.0
    initial_state: [0.0, 0.0, 2.0, 0.0, 0.5, 0.0, 0.0, 0.0]
    setpoints:
      - {t: 0.0, y: 0.0, z: 2.0}
      - {t: 12.0, y: 1.0, z: 2.5}
