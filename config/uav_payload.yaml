# Parameters of the uav-payload suite: a standard ROS 2 parameters file.
#   ros2 run uav_payload_sim sim_node --ros-args --params-file config/uav_payload.yaml
# Units are SI. Every parameter, its unit and range: `ros2 param describe <node> <name>`
# or the declarations in src/*/*/parameters.py.
/**:
  ros__parameters:
    M: 1.0          # kg, UAV mass
    m: 0.3          # kg, payload mass
    l: 0.8          # m, link length
    J: 0.02         # kg m^2, roll inertia
    g: 9.81         # m/s^2
    Ts: 0.01        # s, sampling period of every node
    inputs: physical  # physical: [lift force, roll torque]; virtual: the paper's world-frame force
    executor: events  # events: rclpy's EventsExecutor (less CPU a callback); single: the SingleThreadedExecutor
    marker_rate_hz: 30.0  # Hz, markers for RViz and Foxglove (uav_payload/markers, /tf); 0: none

/**/sim_node:
  ros__parameters:
    initial_state: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    integration_substeps: 2
    seed: 1
    sensor_noise_std: [0.01, 0.01, 0.005, 0.005]   # m, m, rad, rad
    wind_force_n: [0.0, 0.0]
    gust_amplitude_n: [0.0, 0.0]
    gust_period_s: 4.0
    force_noise_std_n: [0.0, 0.0]
    payload_drag_n_s2_m2: 0.0           # N s^2/m^2, quadratic air drag on the payload, F = -k |v| v
    sensor_bias: [0.0, 0.0, 0.0, 0.0]   # m, m, rad, rad
    payload_mass_step_kg: 0.0           # > 0: the payload mass becomes this at payload_mass_step_time_s
    payload_mass_step_time_s: 10.0
    # what real vehicles add (0: the paper's plant): motor lag and rate limits, a late command link
    lift_time_constant_s: 0.0           # s, first-order lag of the lift force
    torque_time_constant_s: 0.0         # s, first-order lag of the roll torque
    lift_rate_limit_n_s: 0.0            # N/s, 0: none
    torque_rate_limit_nm_s: 0.0         # N m/s, 0: none
    command_delay_s: 0.0                # s, a command acts from its stamp + this (within a step if it falls there)
    command_delay_jitter_s: 0.0         # s, uniform extra delay per command (seeded, order kept)
    ground_height_m: 0.0                # m: the payload (the lowest point) touches down here and the plant stops
    crash_speed_m_s: 1.0                # m/s: faster is a crash (ERROR), slower a landing
    command_timeout_s: 0.1              # s without a valid command: the vehicle flies its own failsafe
    command_loss_action: hold           # hold (onboard LQR at the position), land, or cut (motors off)
    handover_s: 0.5                     # s: blend from the onboard law back to the commands
    land_speed_m_s: 0.5

/**/estimator_node:
  ros__parameters:
    theta: 0.001
    weight_diag: [1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0]
    process_noise_diag: [1.0e-6, 1.0e-3, 1.0e-6, 1.0e-3, 1.0e-6, 1.0e-3, 1.0e-6, 1.0e-3]
    measurement_noise_std: [0.01, 0.01, 0.005, 0.005]
    initial_velocity_std: 1.0
    max_prediction_steps: 10        # steps predicted through missing measurements, then the estimate is withheld
    warmup_steps: 20                # real time: a fresh or restarted filter publishes after this many measurements
    input_source: applied           # applied: what the plant applied (its failsafe's too); command: the commands
    filter_lift_time_constant_s: 0.0    # s, the filter's model of the motors (the sim's lift_time_constant_s); 0: at once
    filter_torque_time_constant_s: 0.0  # s, likewise for the roll torque
    wind_force_noise_n2_s: 0.0          # N^2/s, > 0: the wind on the UAV in the filter's state (a random walk); 0: the paper's 8 states
    wind_force_initial_std_n: 1.0       # N, that force's prior std

/**/controller_node:
  ros__parameters:
    # m: 0.45        # uncomment to give the controller a wrong payload mass on purpose
    controller_type: hinf           # hinf: the paper's law; lqr, nmpc: baselines
    delay_compensation_s: 0.0       # s, predict the estimate over the command link's delay (0: off)
    nmpc_horizon_steps: 20
    nmpc_step_s: 0.05
    nmpc_max_iterations: 50
    Q_diag: [10.0, 1.0, 10.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    r: 0.1
    rho: 10.0
    lift_force_min_n: 3.0
    lift_force_max_n: 30.0
    roll_torque_max_nm: 2.0
    position_error_clamp_m: 1.0
    integral_action: false          # true: integral states on the y, z errors (zero steady error)
    integral_weight_diag: [5.0, 5.0]
    integral_limit_m_s: 2.0
    reference_mode: shaped          # shaped: swing-free moves with feedforward; step: the setpoint at once (the paper)
    reference_target: uav           # what a setpoint or trajectory places: uav, or payload
    reference_max_speed_m_s: 1.0
    reference_max_acceleration_m_s2: 0.5   # the swing follows it: about atan(a / g) = 0.05 rad
    reference_smoothing_rad_s: 12.0
    initial_setpoint: [0.0, 1.0]
    setpoint_y_range_m: [-100.0, 100.0]
    setpoint_z_range_m: [-100.0, 100.0]
    estimate_timeout_s: 0.05
    estimate_loss_action: release   # no estimate: stop commanding (the vehicle's failsafe flies it); hover: a blind hover
