# The margin study of the README (motor lag): uav_payload_campaign config/margins_lag.yaml --out out/margins_lag
# The motors' time constant (lift and torque alike) swept 0-150 ms (5 ms steps to 50 ms, 10 ms beyond),
# 48 samples a value and law, over the plant's payload mass and a side wind.
scenarios:
  - number: 1
    name: lateral
    description: 1 m to the right, then hold
    duration_s: 10.0
    initial_state: [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    setpoints:
      - {t: 0.0, y: 1.0, z: 2.0}
samples: 1008
seed: 2027
sampler: sobol
batch_size: 50
# step references, the paper's law as published; NMPC (a few CPU seconds a run) on the first samples
variants:
  hinf: {controller_type: hinf, reference_mode: step}
  hinf+integral: {controller_type: hinf, integral_action: true, reference_mode: step}
  lqr: {controller_type: lqr, reference_mode: step}
  nmpc: {controller_type: nmpc, reference_mode: step, samples: 42}
# the paper's law with the gains chosen for the lag (README: real vehicles): an input weight ten times the
# default. Delay compensation is no remedy for a lag: it predicts over a transport delay, and a lead of the
# motors' time constant limit-cycles where the law alone holds (README).
  hinf r=1: {controller_type: hinf, reference_mode: step, r: 1.0}
# the same laws with a filter that models the motors (model_motors: the estimator's filter_*_time_constant_s
# are the run's): the loop the theory describes, state feedback on the plant with its motors
  hinf, filter models motors: {controller_type: hinf, reference_mode: step, model_motors: true}
  hinf+integral, filter models motors: {controller_type: hinf, integral_action: true, reference_mode: step, model_motors: true}
  lqr, filter models motors: {controller_type: lqr, reference_mode: step, model_motors: true}
  nmpc, filter models motors: {controller_type: nmpc, reference_mode: step, samples: 42, model_motors: true}
# the law designed for the motors (its design model has them, and the filter estimates them): for each run's
# lag (the theory column: the matched-lag margin), and one design of 50 ms for every lag
  hinf designed for the motors: {controller_type: hinf, reference_mode: step, design_motors: true}
  hinf designed for 50 ms: {controller_type: hinf, reference_mode: step, design_lift_time_constant_s: 0.05, design_torque_time_constant_s: 0.05, estimator: {filter_lift_time_constant_s: 0.05, filter_torque_time_constant_s: 0.05}}
uncertain:
  motor_time_constant_s: {grid: [0.0, 0.005, 0.01, 0.015, 0.02, 0.025, 0.03, 0.035, 0.04, 0.045, 0.05, 0.06, 0.07, 0.08, 0.09, 0.1, 0.11, 0.12, 0.13, 0.14, 0.15]}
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
