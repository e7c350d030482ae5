# The robustness study of the README: uav_payload_campaign config/campaign.yaml --out out/campaign
# 1,000 Sobol samples of the plant around the controller's and filter's model, flown by each law
# through a 20 s move (1 m lateral, then 1.5 m back and 0.5 m up), with the default sensor noise.
scenarios:
  - number: 1
    name: lateral_and_climb
    description: 1 m to the right, then at 10 s 1.5 m back and 0.5 m up
    duration_s: 20.0
    initial_state: [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    setpoints:
      - {t: 0.0, y: 1.0, z: 2.0}
      - {t: 10.0, y: -0.5, z: 2.5}
samples: 1000
seed: 2026
sampler: sobol
batch_size: 200
# step references: the paper's law as published (reference_mode: shaped would fly swing-free moves)
variants:
  hinf: {controller_type: hinf, reference_mode: step}
  hinf+integral: {controller_type: hinf, integral_action: true, reference_mode: step}
  # uav_payload_campaign tune ... --trials 60 --samples 120 (2026-12-18), started from `hinf+integral tuned
  # 8-state` below with the wind in the filter's state (estimator wind_force_noise_n2_s: 0.01, its
  # process_noise_diag times 0.03) and position_error_clamp_m: 0.6: trial 45, README
  hinf+integral tuned:
    controller_type: hinf
    integral_action: true
    reference_mode: step
    Q_diag: [0.8511309611953187, 0.9852420054220781, 0.8511309611953187, 0.9852420054220781, 1.4675609642810081, 0.2814643182378694, 0.003234807220566471, 0.27946135125673893]
    r: 0.04199321635339564
    rho: 28.075873314351266
    integral_weight_diag: [1.2146929180205626, 1.2146929180205626]
    position_error_clamp_m: 0.4713157222186192
    estimator: {wind_force_noise_n2_s: 0.016808102765415178, process_noise_diag: [6.0725359492569934e-09, 6.072535949256994e-06, 6.0725359492569934e-09, 6.072535949256994e-06, 6.73293095983578e-10, 6.732930959835781e-07, 6.73293095983578e-10, 6.732930959835781e-07]}
  # the first study, on the paper's 8-state filter: tune ... --law hinf+integral --trials 130 --samples 120
  # (2026-12-17): trial 128, README
  hinf+integral tuned 8-state:
    controller_type: hinf
    integral_action: true
    reference_mode: step
    Q_diag: [1.2910947723250448, 4.303396675728453, 1.2910947723250448, 4.303396675728453, 4.554888305184181, 1.5991156763540981, 0.05677740614713293, 1.9300612693482826]
    r: 0.3976924652307186
    rho: 25.659356458050183
    integral_weight_diag: [4.0503749015300645, 4.0503749015300645]
    position_error_clamp_m: 0.7312230372350473
    estimator: {process_noise_diag: [1.8398376988777684e-07, 0.00018398376988777685, 1.8398376988777684e-07, 0.00018398376988777685, 1.8398376988777684e-07, 0.00018398376988777685, 1.8398376988777684e-07, 0.00018398376988777685]}
  # the adaptive option: the law's model on the payload the filter learns (its rates' process noise a tenth
  # of the default's, docs/estimation.md)
  hinf adaptive:
    controller_type: hinf
    reference_mode: step
    adaptive_payload: true
    estimator: {payload_estimation: true, process_noise_diag: [1.0e-6, 1.0e-4, 1.0e-6, 1.0e-4, 1.0e-6, 1.0e-4, 1.0e-6, 1.0e-4]}
  hinf+integral adaptive:
    controller_type: hinf
    integral_action: true
    reference_mode: step
    adaptive_payload: true
    estimator: {payload_estimation: true, process_noise_diag: [1.0e-6, 1.0e-4, 1.0e-6, 1.0e-4, 1.0e-6, 1.0e-4, 1.0e-6, 1.0e-4]}
  lqr: {controller_type: lqr, reference_mode: step}
  nmpc: {controller_type: nmpc, reference_mode: step, samples: 40}   # 9 CPU seconds a run: the first 40
  geometric: {controller_type: geometric, reference_mode: step}
  swing_damper: {controller_type: swing_damper, reference_mode: step}
uncertain:
  payload_mass_ratio: {uniform: [0.5, 1.5]}
  link_length_ratio: {uniform: [0.8, 1.2]}
  wind_y_n: {uniform: [0.0, 1.0]}
success:
  max_steady_error_m: 0.05      # the mean distance over the last second of each setpoint
  max_final_swing_rad: 0.05
limits:
  y_range_m: [-50.0, 50.0]
  z_range_m: [-50.0, 50.0]
  max_theta_rad: 1.5708
  solver_failure_storm: 25
