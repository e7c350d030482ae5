# The sensor suites' study of the README: uav_payload_campaign config/campaign_sensors.yaml --out out/sensors
# The paper's law with integral action and shaped references, flown on each sensor suite over the plant's
# payload mass, link length and a side wind: how well the filter sees the swing from what the vehicle
# senses (theta_estimate_rms_rad), and what it costs in accuracy and in torque chatter.
scenarios:
  - number: 1
    name: lateral_and_climb
    description: 1 m to the right, then at 10 s 1.5 m back and 0.5 m up
    duration_s: 20.0
    initial_state: [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    setpoints:
      - {t: 0.0, y: 1.0, z: 2.0}
      - {t: 10.0, y: -0.5, z: 2.5}
samples: 64
seed: 2028
sampler: sobol
batch_size: 8
variants:
  paper: {controller_type: hinf, integral_action: true, sensor_suite: paper}
  encoder: {controller_type: hinf, integral_action: true, sensor_suite: encoder}
  payload_gnss: {controller_type: hinf, integral_action: true, sensor_suite: payload_gnss}
  camera: {controller_type: hinf, integral_action: true, sensor_suite: camera}
  vehicle_imu: {controller_type: hinf, integral_action: true, sensor_suite: vehicle_imu}
uncertain:
  payload_mass_ratio: {uniform: [0.5, 1.5]}
  link_length_ratio: {uniform: [0.8, 1.2]}
  wind_y_n: {uniform: [0.0, 1.0]}
success:
  max_steady_error_m: 0.05
  max_final_swing_rad: 0.05
