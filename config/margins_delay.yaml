# The margin study of the README (delay): uav_payload_campaign config/margins_delay.yaml --out out/margins_delay
# The command link's delay swept 0-200 ms (2 ms steps to 20 ms, 10 ms beyond), 40 samples a value and law,
# over the plant's payload mass and a side wind; the report's margin table gives each law's largest delay
# at which 95 % of the runs succeed, beside the hover linearisation's; each law with and without delay
# compensation over the run's delay.
scenarios:
  - number: 1
    name: lateral
    description: 1 m to the right, then hold
    duration_s: 10.0
    initial_state: [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    setpoints:
      - {t: 0.0, y: 1.0, z: 2.0}
samples: 1160
seed: 2027
sampler: sobol
batch_size: 50
# step references, the paper's law as published; NMPC (a few CPU seconds a run) on the first samples
variants:
  hinf: {controller_type: hinf, reference_mode: step}
  hinf+integral: {controller_type: hinf, integral_action: true, reference_mode: step}
  lqr: {controller_type: lqr, reference_mode: step}
  nmpc: {controller_type: nmpc, reference_mode: step, samples: 58}
# the same laws with delay compensation over each run's delay (the link's delay is known, as a vehicle's is)
  hinf compensated: {controller_type: hinf, reference_mode: step, compensate_delay: true}
  hinf+integral compensated: {controller_type: hinf, integral_action: true, reference_mode: step, compensate_delay: true}
  lqr compensated: {controller_type: lqr, reference_mode: step, compensate_delay: true}
  nmpc compensated: {controller_type: nmpc, reference_mode: step, samples: 58, compensate_delay: true}
uncertain:
  command_delay_s: {grid: [0.0, 0.002, 0.004, 0.006, 0.008, 0.01, 0.012, 0.014, 0.016, 0.018, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.1, 0.11, 0.12, 0.13, 0.14, 0.15, 0.16, 0.17, 0.18, 0.19, 0.2]}
  payload_mass_ratio: {uniform: [0.75, 1.25]}
  wind_y_n: {uniform: [0.0, 0.5]}
# a margin is about stability: a run fails if more than 5 % of its last second
# saturates an input (a loop past its margin limit-cycles on the torque limit, which the position hardly
# shows), or if it ends off by more than 0.5 m (the laws without integral action end 20-40 cm off in the
# wind: an accuracy matter, the study of config/campaign.yaml)
success:
  max_steady_error_m: 0.5
  max_final_swing_rad: 0.05
  max_final_saturated_fraction: 0.05
  require_settled: false
