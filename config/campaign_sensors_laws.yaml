# Which sensor suite each law needs (README, Sensor suites): uav_payload_campaign config/campaign_sensors_laws.yaml --out out/sensors_laws
# Every law on every suite, step references, over the plant's payload mass, link length and a side wind.
# Success is about flying on what the vehicle senses, as in the margin studies: a run fails if it ends
# more than 0.5 m off, swinging more than 0.05 rad, or with more than 5 % of its last second saturated
# (the laws without integral action end some centimetres off in the wind whatever they sense: the
# steady error and the swing estimate's RMS error are in the report beside it).
scenarios:
  - number: 1
    name: lateral_and_climb
    description: 1 m to the right, then at 10 s 1.5 m back and 0.5 m up
    duration_s: 20.0
    initial_state: [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    setpoints:
      - {t: 0.0, y: 1.0, z: 2.0}
      - {t: 10.0, y: -0.5, z: 2.5}
samples: 16
seed: 2028
sampler: sobol
batch_size: 8
variants:
  hinf/paper: {controller_type: hinf, reference_mode: step, sensor_suite: paper}
  hinf/encoder: {controller_type: hinf, reference_mode: step, sensor_suite: encoder}
  hinf/payload_gnss: {controller_type: hinf, reference_mode: step, sensor_suite: payload_gnss}
  hinf/camera: {controller_type: hinf, reference_mode: step, sensor_suite: camera}
  hinf/vehicle_imu: {controller_type: hinf, reference_mode: step, sensor_suite: vehicle_imu}
  hinf+integral/paper: {controller_type: hinf, integral_action: true, reference_mode: step, sensor_suite: paper}
  hinf+integral/encoder: {controller_type: hinf, integral_action: true, reference_mode: step, sensor_suite: encoder}
  hinf+integral/payload_gnss: {controller_type: hinf, integral_action: true, reference_mode: step, sensor_suite: payload_gnss}
  hinf+integral/camera: {controller_type: hinf, integral_action: true, reference_mode: step, sensor_suite: camera}
  hinf+integral/vehicle_imu: {controller_type: hinf, integral_action: true, reference_mode: step, sensor_suite: vehicle_imu}
  lqr/paper: {controller_type: lqr, reference_mode: step, sensor_suite: paper}
  lqr/encoder: {controller_type: lqr, reference_mode: step, sensor_suite: encoder}
  lqr/payload_gnss: {controller_type: lqr, reference_mode: step, sensor_suite: payload_gnss}
  lqr/camera: {controller_type: lqr, reference_mode: step, sensor_suite: camera}
  lqr/vehicle_imu: {controller_type: lqr, reference_mode: step, sensor_suite: vehicle_imu}
  nmpc/paper: {controller_type: nmpc, reference_mode: step, sensor_suite: paper, samples: 4}
  nmpc/encoder: {controller_type: nmpc, reference_mode: step, sensor_suite: encoder, samples: 4}
  nmpc/payload_gnss: {controller_type: nmpc, reference_mode: step, sensor_suite: payload_gnss, samples: 4}
  nmpc/camera: {controller_type: nmpc, reference_mode: step, sensor_suite: camera, samples: 4}
  nmpc/vehicle_imu: {controller_type: nmpc, reference_mode: step, sensor_suite: vehicle_imu, samples: 4}
  geometric/paper: {controller_type: geometric, reference_mode: step, sensor_suite: paper}
  geometric/encoder: {controller_type: geometric, reference_mode: step, sensor_suite: encoder}
  geometric/payload_gnss: {controller_type: geometric, reference_mode: step, sensor_suite: payload_gnss}
  geometric/camera: {controller_type: geometric, reference_mode: step, sensor_suite: camera}
  geometric/vehicle_imu: {controller_type: geometric, reference_mode: step, sensor_suite: vehicle_imu}
  swing_damper/paper: {controller_type: swing_damper, reference_mode: step, sensor_suite: paper}
  swing_damper/encoder: {controller_type: swing_damper, reference_mode: step, sensor_suite: encoder}
  swing_damper/payload_gnss: {controller_type: swing_damper, reference_mode: step, sensor_suite: payload_gnss}
  swing_damper/camera: {controller_type: swing_damper, reference_mode: step, sensor_suite: camera}
  swing_damper/vehicle_imu: {controller_type: swing_damper, reference_mode: step, sensor_suite: vehicle_imu}
  # the wind in the filter's state (estimator wind_force_noise_n2_s) on the suite without a payload sensor
  hinf+integral/vehicle_imu+wind: {controller_type: hinf, integral_action: true, reference_mode: step, sensor_suite: vehicle_imu, estimator: {wind_force_noise_n2_s: 0.01}}
  hinf/vehicle_imu+wind: {controller_type: hinf, reference_mode: step, sensor_suite: vehicle_imu, estimator: {wind_force_noise_n2_s: 0.01}}
  lqr/vehicle_imu+wind: {controller_type: lqr, reference_mode: step, sensor_suite: vehicle_imu, estimator: {wind_force_noise_n2_s: 0.01}}
  nmpc/vehicle_imu+wind: {controller_type: nmpc, reference_mode: step, sensor_suite: vehicle_imu, estimator: {wind_force_noise_n2_s: 0.01}, samples: 4}
  geometric/vehicle_imu+wind: {controller_type: geometric, reference_mode: step, sensor_suite: vehicle_imu, estimator: {wind_force_noise_n2_s: 0.01}}
  swing_damper/vehicle_imu+wind: {controller_type: swing_damper, reference_mode: step, sensor_suite: vehicle_imu, estimator: {wind_force_noise_n2_s: 0.01}}
  # the tuned law (the `hinf+integral tuned` variant of campaign.yaml, tuned on the paper's sensors) on each suite
  hinf+integral tuned/paper: {Q_diag: [0.8511309611953187, 0.9852420054220781, 0.8511309611953187, 0.9852420054220781, 1.4675609642810081, 0.2814643182378694, 0.003234807220566471, 0.27946135125673893], controller_type: hinf, estimator: {process_noise_diag: [6.0725359492569934e-09, 6.072535949256994e-06, 6.0725359492569934e-09, 6.072535949256994e-06, 6.73293095983578e-10, 6.732930959835781e-07, 6.73293095983578e-10, 6.732930959835781e-07], wind_force_noise_n2_s: 0.016808102765415178}, integral_action: true, integral_weight_diag: [1.2146929180205626, 1.2146929180205626], position_error_clamp_m: 0.4713157222186192, r: 0.04199321635339564, reference_mode: step, rho: 28.075873314351266, sensor_suite: paper}
  hinf+integral tuned/encoder: {Q_diag: [0.8511309611953187, 0.9852420054220781, 0.8511309611953187, 0.9852420054220781, 1.4675609642810081, 0.2814643182378694, 0.003234807220566471, 0.27946135125673893], controller_type: hinf, estimator: {process_noise_diag: [6.0725359492569934e-09, 6.072535949256994e-06, 6.0725359492569934e-09, 6.072535949256994e-06, 6.73293095983578e-10, 6.732930959835781e-07, 6.73293095983578e-10, 6.732930959835781e-07], wind_force_noise_n2_s: 0.016808102765415178}, integral_action: true, integral_weight_diag: [1.2146929180205626, 1.2146929180205626], position_error_clamp_m: 0.4713157222186192, r: 0.04199321635339564, reference_mode: step, rho: 28.075873314351266, sensor_suite: encoder}
  hinf+integral tuned/payload_gnss: {Q_diag: [0.8511309611953187, 0.9852420054220781, 0.8511309611953187, 0.9852420054220781, 1.4675609642810081, 0.2814643182378694, 0.003234807220566471, 0.27946135125673893], controller_type: hinf, estimator: {process_noise_diag: [6.0725359492569934e-09, 6.072535949256994e-06, 6.0725359492569934e-09, 6.072535949256994e-06, 6.73293095983578e-10, 6.732930959835781e-07, 6.73293095983578e-10, 6.732930959835781e-07], wind_force_noise_n2_s: 0.016808102765415178}, integral_action: true, integral_weight_diag: [1.2146929180205626, 1.2146929180205626], position_error_clamp_m: 0.4713157222186192, r: 0.04199321635339564, reference_mode: step, rho: 28.075873314351266, sensor_suite: payload_gnss}
  hinf+integral tuned/camera: {Q_diag: [0.8511309611953187, 0.9852420054220781, 0.8511309611953187, 0.9852420054220781, 1.4675609642810081, 0.2814643182378694, 0.003234807220566471, 0.27946135125673893], controller_type: hinf, estimator: {process_noise_diag: [6.0725359492569934e-09, 6.072535949256994e-06, 6.0725359492569934e-09, 6.072535949256994e-06, 6.73293095983578e-10, 6.732930959835781e-07, 6.73293095983578e-10, 6.732930959835781e-07], wind_force_noise_n2_s: 0.016808102765415178}, integral_action: true, integral_weight_diag: [1.2146929180205626, 1.2146929180205626], position_error_clamp_m: 0.4713157222186192, r: 0.04199321635339564, reference_mode: step, rho: 28.075873314351266, sensor_suite: camera}
  hinf+integral tuned/vehicle_imu: {Q_diag: [0.8511309611953187, 0.9852420054220781, 0.8511309611953187, 0.9852420054220781, 1.4675609642810081, 0.2814643182378694, 0.003234807220566471, 0.27946135125673893], controller_type: hinf, estimator: {process_noise_diag: [6.0725359492569934e-09, 6.072535949256994e-06, 6.0725359492569934e-09, 6.072535949256994e-06, 6.73293095983578e-10, 6.732930959835781e-07, 6.73293095983578e-10, 6.732930959835781e-07], wind_force_noise_n2_s: 0.016808102765415178}, integral_action: true, integral_weight_diag: [1.2146929180205626, 1.2146929180205626], position_error_clamp_m: 0.4713157222186192, r: 0.04199321635339564, reference_mode: step, rho: 28.075873314351266, sensor_suite: vehicle_imu}
uncertain:
  payload_mass_ratio: {uniform: [0.5, 1.5]}
  link_length_ratio: {uniform: [0.8, 1.2]}
  wind_y_n: {uniform: [0.0, 1.0]}
success:
  max_steady_error_m: 0.5
  max_final_swing_rad: 0.05
  max_final_saturated_fraction: 0.05
  require_settled: false
