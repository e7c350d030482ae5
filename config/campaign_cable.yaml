# The cable study of the README: uav_payload_campaign config/campaign_cable.yaml --out out/cable
# The payload on a cable that goes slack (link: cable) with air drag on it, flown by each law on step and
# shaped references through a 2 m descent and then a 4 m lateral move, over the plant's payload mass,
# link length and a side wind: which laws and references keep the cable taut, and by what tension.
scenarios:
  - number: 1
    name: descent_and_lateral
    description: from hover at 4 m down to 2 m, then at 8 s 4 m to the side
    duration_s: 16.0
    initial_state: [0.0, 0.0, 4.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    setpoints:
      - {t: 0.0, y: 0.0, z: 2.0}
      - {t: 8.0, y: 4.0, z: 2.0}
samples: 64
seed: 2029
sampler: sobol
batch_size: 32
variants:
  hinf step: {controller_type: hinf, reference_mode: step, link: cable}
  hinf step, as published: {controller_type: hinf, reference_mode: step, position_error_clamp_m: 100.0,
                            lift_force_min_n: 0.0, link: cable}
  hinf shaped: {controller_type: hinf, reference_mode: shaped, link: cable}
  hinf+integral step: {controller_type: hinf, integral_action: true, reference_mode: step, link: cable}
  lqr step: {controller_type: lqr, reference_mode: step, link: cable}
  lqr shaped: {controller_type: lqr, reference_mode: shaped, link: cable}
  nmpc step: {controller_type: nmpc, reference_mode: step, link: cable, samples: 8}
uncertain:
  payload_mass_ratio: {uniform: [0.5, 1.5]}
  link_length_ratio: {uniform: [0.8, 1.2]}
  wind_y_n: {uniform: [0.0, 1.0]}
  payload_drag_n_s2_m2: {uniform: [0.0, 0.05]}
success:
  max_steady_error_m: 0.05
  max_final_swing_rad: 0.05
