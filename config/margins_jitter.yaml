# The margin study of the README (jitter under compensation): uav_payload_campaign config/margins_jitter.yaml --out out/margins_jitter
# A law that compensates its command link's known delay (50 ms here) still meets the part it cannot know:
# the link's jitter (uniform in [0, command_delay_jitter_s], the order kept), swept 0-50 ms, 40 samples a
# value and law, over the plant's payload mass and a side wind.
scenarios:
  - number: 1
    name: lateral
    description: 1 m to the right, then hold
    duration_s: 10.0
    initial_state: [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    setpoints:
      - {t: 0.0, y: 1.0, z: 2.0}
samples: 440
seed: 2027
sampler: sobol
batch_size: 50
variants:
  hinf compensated: {controller_type: hinf, reference_mode: step, compensate_delay: true}
  hinf+integral compensated: {controller_type: hinf, integral_action: true, reference_mode: step, compensate_delay: true}
  lqr compensated: {controller_type: lqr, reference_mode: step, compensate_delay: true}
uncertain:
  command_delay_s: 0.05
  command_delay_jitter_s: {grid: [0.0, 0.002, 0.004, 0.006, 0.008, 0.01, 0.012, 0.016, 0.02, 0.03, 0.05]}
  payload_mass_ratio: {uniform: [0.75, 1.25]}
  wind_y_n: {uniform: [0.0, 0.5]}
# as the other margin studies: a run fails if more than 5 % of its last second saturates an input, or if
# it ends more than 0.5 m off or swinging more than 0.05 rad
success:
  max_steady_error_m: 0.5
  max_final_swing_rad: 0.05
  max_final_saturated_fraction: 0.05
  require_settled: false
