# The hard case: 72 ms motors, a 50 ms link with 10 ms of jitter (compensated: the law predicts over the
# mean delay), 0.3 N gusts and the vehicle_imu sensors, around the controller's and filter's model.
#   uav_payload_campaign config/campaign_hard.yaml --out out/campaign_hard
scenarios:
  - number: 1
    name: lateral_and_climb
    description: 1 m to the right, then at 10 s 1.5 m back and 0.5 m up
    duration_s: 20.0
    initial_state: [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    setpoints:
      - {t: 0.0, y: 1.0, z: 2.0}
      - {t: 10.0, y: -0.5, z: 2.5}
samples: 200
seed: 2031
sampler: sobol
batch_size: 10
variants:
  # the law designed for the motors, compensating the link's mean delay and the gust the filter finds
  # (its wind states, a random walk of 10 N^2/s that follows a quicker gust, then force_compensation,
  # predicted 0.2 s ahead), with integral action, the positions weighed 30, the swing's rate 15 and the
  # inputs 0.3; the filter trusts the model between the 10 Hz fixes (process noise 1e-5 on the velocities,
  # 1e-4 on the angles' rates: docs/margins.md)
  hinf designed, compensated:
    controller_type: hinf
    integral_action: true
    sensor_suite: vehicle_imu
    design_motors: true
    compensate_delay: true
    force_compensation: true
    force_lead_s: 0.2
    Q_diag: [30.0, 1.0, 30.0, 1.0, 1.0, 15.0, 1.0, 1.0]
    r: 0.3
    estimator: {wind_force_noise_n2_s: 10.0, process_noise_diag: [1.0e-6, 1.0e-5, 1.0e-6, 1.0e-5, 1.0e-6, 1.0e-4, 1.0e-6, 1.0e-4]}
  # the force taken as estimated, not predicted
  hinf designed, force not predicted:
    controller_type: hinf
    integral_action: true
    sensor_suite: vehicle_imu
    design_motors: true
    compensate_delay: true
    force_compensation: true
    Q_diag: [30.0, 1.0, 30.0, 1.0, 1.0, 15.0, 1.0, 1.0]
    r: 0.3
    estimator: {wind_force_noise_n2_s: 10.0, process_noise_diag: [1.0e-6, 1.0e-5, 1.0e-6, 1.0e-5, 1.0e-6, 1.0e-4, 1.0e-6, 1.0e-4]}
    samples: 20
  # the same without the force compensation (and without the wind states): the gust moves it
  hinf designed, gust uncompensated:
    controller_type: hinf
    integral_action: true
    sensor_suite: vehicle_imu
    design_motors: true
    compensate_delay: true
    Q_diag: [30.0, 1.0, 30.0, 1.0, 1.0, 15.0, 1.0, 1.0]
    r: 0.3
    estimator: {process_noise_diag: [1.0e-6, 1.0e-5, 1.0e-6, 1.0e-5, 1.0e-6, 1.0e-4, 1.0e-6, 1.0e-4]}
    samples: 20
uncertain:
  motor_time_constant_s: 0.072
  command_delay_s: 0.05
  command_delay_jitter_s: 0.01
  gust_amplitude_y_n: 0.3
  gust_period_s: {uniform: [2.0, 8.0]}
  payload_mass_ratio: {uniform: [0.9, 1.1]}
  wind_y_n: {uniform: [0.0, 0.3]}
success:
  max_steady_error_m: 0.02      # the mean distance over the last second of each setpoint
  max_final_swing_rad: 0.05
  require_settled: false        # a gust keeps it moving: the settling band (1 cm) is not the measure here
