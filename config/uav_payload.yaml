# Parameters of the uav-payload suite: a standard ROS 2 parameters file.
#   ros2 run uav_payload_sim sim_node --ros-args --params-file config/uav_payload.yaml
# Every parameter at its default, with its unit and range (SI units; `ros2 param describe <node> <name>`
# says the same). Written from the declarations (uav_payload_core/parameters.py) by
#   python -m uav_payload_core.params_file config/uav_payload.yaml
# Copy it to change values. A node's own section wins over `-p name:=value`: to override a value of this
# file, pass a second params file after it (the launcher does that).
/**:
  ros__parameters:
    # kg; range (0, 1000]; read-only: UAV mass
    M: 1.0
    # kg; range (0, 1000]; read-only: payload mass
    m: 0.3
    # m; range (0, 100]; read-only: payload link length
    l: 0.8
    # kg m^2; range (0, 1000]; read-only: UAV roll inertia
    J: 0.02
    # m/s^2; range (0, 100]; read-only: gravity
    g: 9.81
    # s; range [0.0001, 1]; read-only: sampling period
    Ts: 0.01
    # one of physical, virtual; read-only: input convention: physical (lift force, roll torque) or
    #   virtual (the paper's world-frame force)
    inputs: physical
    # one of paper, encoder, payload_gnss, camera, vehicle_imu; read-only: what the vehicle senses
    #   (docs/model.md, Sensor channels): paper (y, z, theta, phi at 100 Hz), encoder, payload_gnss,
    #   camera or vehicle_imu; the sim samples it, the estimator fuses it
    sensor_suite: paper
    # one of events, single; read-only: the node's executor: events, rclpy's EventsExecutor (less CPU a
    #   callback), or single, the SingleThreadedExecutor
    executor: events
    # range [0, 99]; read-only: SCHED_FIFO priority of the node process's threads (1-99), so that CPU
    #   load beside the suite (ros2cli calls, other programs) does not delay its steps (the recorder,
    #   off the loop, at half of it); 0: the default scheduler. Needs root or an rtprio limit; refused,
    #   the node warns and runs on
    realtime_priority: 20
    # Hz; range [0, 100]: rate of the markers on uav_payload/markers (and /tf from the sim), published
    #   just after a step has gone out; 0: none
    marker_rate_hz: 30.0

/**/sim_node:
  ros__parameters:
    # SI; range [-10000, 10000]; length 8; read-only: initial state [y, ydot, z, zdot, theta, thetadot,
    #   phi, phidot] (m, m/s, rad, rad/s)
    initial_state: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    # range [1, 1000]; read-only: RK4 substeps per sampling period
    integration_substeps: 2
    # range [0, 2.14748e+09]; read-only: seed of the noise generator
    seed: 1
    # m, m, rad, rad; range [0, 10]; length 4: standard deviation of the measurement noise on y, z,
    #   theta, phi
    sensor_noise_std: [0.01, 0.01, 0.005, 0.005]
    # N; range [-1000, 1000]; length 2: constant wind force on the UAV, world (y, z)
    wind_force_n: [0.0, 0.0]
    # N; range [0, 1000]; length 2: amplitude of a sinusoidal gust force on the UAV, world (y, z)
    gust_amplitude_n: [0.0, 0.0]
    # s; range (0, 10000]: period of the gust
    gust_period_s: 4.0
    # N; range [0, 1000]; length 2: white-noise force on the UAV per sampling period, (y, z)
    force_noise_std_n: [0.0, 0.0]
    # N s^2/m^2; range [0, 100]: quadratic air drag on the payload, F = -k |v| v (still air; 0: none). A
    #   0.3 kg box of 0.15 m side: about 0.014
    payload_drag_n_s2_m2: 0.0
    # m, m, rad, rad; range [-10, 10]; length 4: constant bias on the measured y, z, theta, phi
    sensor_bias: [0.0, 0.0, 0.0, 0.0]
    # kg; range [0, 1000]: picking up a load: from payload_mass_step_time_s on, the payload mass is this
    #   (0: no step); set at run time, it steps at that time, or at once if the sim is past it
    payload_mass_step_kg: 0.0
    # s; range [0, 1e+06]: when the payload mass steps (the sim's time since its start)
    payload_mass_step_time_s: 10.0
    # s; range [0, 1]; read-only: the motors: first-order lag of the lift force behind its command
    #   (virtual inputs: of the world force); 0: at once (the paper)
    lift_time_constant_s: 0.0
    # s; range [0, 1]; read-only: first-order lag of the roll torque behind its command; 0: at once
    torque_time_constant_s: 0.0
    # N/s; range [0, 1e+06]; read-only: the fastest the lift force (virtual: each force) can change; 0:
    #   no limit
    lift_rate_limit_n_s: 0.0
    # N m/s; range [0, 1e+06]; read-only: the fastest the roll torque can change; 0: no limit
    torque_rate_limit_nm_s: 0.0
    # s; range [0, 1]; read-only: transport delay of the command link: a command stamped t acts from t +
    #   delay, within a step if it falls there (the onboard failsafe is not delayed); 0: from the step
    #   its stamp names
    command_delay_s: 0.0
    # s; range [0, 1]; read-only: a further delay drawn per command, uniform in [0, this], seeded; the
    #   link keeps the order
    command_delay_jitter_s: 0.0
    # one of realtime, lockstep; read-only: realtime: step every Ts of wall-clock time; lockstep:
    #   publish /clock and step only when the command for the last step has arrived (deterministic, as
    #   fast as the nodes go)
    time_mode: realtime
    # s; range [0.01, 600]: lockstep: how long to wait for a command before stepping with the last one
    #   (step 0 waits for its first)
    lockstep_timeout_s: 2.0
    # range [0, 100]; read-only: the first step waits until this many subscribers (estimator, recorder,
    #   ...) take the measurements and a controller publishes commands
    start_subscribers: 1
    # s; range [0, 60]; read-only: then waits this long more, for the rest of discovery (the launcher
    #   sets 1 s in lockstep)
    start_delay_s: 0.0
    # one of rigid, cable; read-only: the payload's link: rigid (the paper's) or cable, which goes slack
    #   where the rigid link would push and re-tightens with an impulse (docs/model.md, The cable)
    link: rigid
    # range [0, 1]: the speed a re-tightening cable sends the payload back at, as a share of the speed
    #   it reached its length at (0: inelastic)
    cable_restitution: 0.0
    # m; range [-1e+06, 10000]; read-only: height of the ground: the vehicle's lowest point (the
    #   payload) touches down there and the plant stops (very low: no ground)
    ground_height_m: 0.0
    # m/s; range (0, 100]; read-only: a touch-down faster than this is a crash, slower a landing
    crash_speed_m_s: 1.0
    # s; range [0.005, 60]: the vehicle's failsafe: with no valid command for this long it flies the
    #   loss action
    command_timeout_s: 0.1
    # one of hold, land, cut: hold: an onboard LQR from the model holds the position; land: it descends
    #   at land_speed_m_s to the ground; cut: motors off
    command_loss_action: hold
    # s; range [0, 10]: when commands return, the applied input blends from the onboard law to them over
    #   this long (0: at once)
    handover_s: 0.5
    # m/s; range (0, 10]: descent speed of the land action
    land_speed_m_s: 0.5
    # N; range (0, 100000]: the onboard law's largest lift force
    onboard_lift_force_max_n: 30.0
    # N m; range (0, 10000]: the onboard law's bound on the roll torque
    onboard_roll_torque_max_nm: 2.0

/**/estimator_node:
  ros__parameters:
    # range [0, 1e+06]: H-infinity level of the filter (0: Kalman filter)
    theta: 0.001
    # range [0, 1e+06]; length 8: diagonal of W, the weight of the estimation error the filter bounds
    weight_diag: [1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0]
    # SI^2; range (0, 1e+06]; length 8: diagonal of the process noise covariance Q per sampling period
    process_noise_diag: [1.0e-06, 0.001, 1.0e-06, 0.001, 1.0e-06, 0.001, 1.0e-06, 0.001]
    # m, m, rad, rad; range (0, 1000]; length 4: standard deviation assumed for the measurements of y,
    #   z, theta, phi
    measurement_noise_std: [0.01, 0.01, 0.005, 0.005]
    # m/s, rad/s; range (0, 1000]: prior standard deviation of the velocities at the first measurement
    initial_velocity_std: 1.0
    # m, m, rad, rad; range (0, 1000]; length 4: prior standard deviation of y, z, theta, phi where the
    #   first sample does not read them (a sensor suite with no sensor of it, as vehicle_imu's theta):
    #   they start at 0 with it
    unsensed_initial_std: [1.0, 1.0, 0.5, 0.5]
    # steps; range [1, 100000]: steps the estimator predicts through missing measurements before it
    #   withholds the estimate (the controller then goes to its failsafe) and restarts from the next
    #   measurement
    max_prediction_steps: 10
    # steps; range [0, 10000]: real time: measurements a fresh or restarted filter takes in before its
    #   estimates go out (its velocities start from their prior)
    warmup_steps: 20
    # s; range [0, 10]; read-only: the filter's model of the motors: the lift force's first-order lag
    #   behind the input it is told (the sim's lift_time_constant_s on the plant); with this or the
    #   torque's > 0 the motors' outputs are states of the filter, estimated and published (the
    #   estimate's effort); 0: at once, the paper's
    filter_lift_time_constant_s: 0.0
    # s; range [0, 10]; read-only: the filter's model of the motors: the roll torque's first-order lag
    #   behind the input it is told; 0: at once
    filter_torque_time_constant_s: 0.0
    # read-only: learn the payload's mass and the link's length in flight: two more states of the
    #   filter, published on uav_payload/payload_estimate; false: the filter trusts the model's m and l,
    #   the paper's
    payload_estimation: false
    # kg, m; range (0, 1000]; length 2; read-only: with payload_estimation: the standard deviation per
    #   step of the payload's mass and the link's length beyond the model (random walks: how fast a
    #   change is followed)
    payload_noise_std: [0.001, 0.0005]
    # kg, m; range (0, 1000]; length 2; read-only: with payload_estimation: the prior standard deviation
    #   of the mass and the length (at the model's m, l)
    payload_initial_std: [0.1, 0.2]
    # range (0, 1]: with payload_estimation: the mass or the length counts as observed while its
    #   standard deviation is below this share of its prior one (payload_initial_std): the measurements
    #   have told of it (diagnostics, the report)
    payload_observable_fraction: 0.5
    # N, N m; range (0, 1000]; length 2; read-only: with the motors modelled: the standard deviation per
    #   step of the motors' outputs beyond their model (lift force, roll torque: a random walk that lets
    #   the measurements correct them)
    motor_noise_std: [0.05, 0.002]
    # N, N m; range (0, 10000]; length 2; read-only: with the motors modelled: the prior standard
    #   deviation of their outputs at the first measurement (lift force, roll torque)
    motor_initial_std: [0.5, 0.02]
    # N^2/s; range [0, 1e+06]; read-only: the filter's model of a force on the UAV it is not told of (a
    #   wind, a wrong payload mass's weight): two more states, the world force along y and z, a random
    #   walk of this spectral density; 0: no such states, the paper's 8
    wind_force_noise_n2_s: 0.0
    # N; range (0, 10000]; read-only: prior standard deviation of that force at the first measurement
    wind_force_initial_std_n: 1.0
    # one of applied, command; read-only: the input the filter predicts with: applied, what the plant
    #   applied (uav_payload/applied_command: the command, or the vehicle's failsafe); command, the
    #   controller's commands (a plant that does not publish what it applied)
    input_source: applied

/**/controller_node:
  ros__parameters:
    # one of geometric, hinf, lqr, nmpc, swing_damper: the law, by its registered name (entry points
    #   uav_payload.laws): hinf, the paper's nonlinear H-infinity law, re-linearised every step; lqr,
    #   one LQR gain at hover (baseline); nmpc, nonlinear MPC with CasADi and IPOPT (baseline);
    #   geometric, the cascaded geometric payload controller (baseline); swing_damper, a position loop
    #   with the practitioner's swing damping (baseline)
    controller_type: hinf
    # rad/s; range (0, 100]: the cascaded baselines' position loop (geometric: the payload's;
    #   swing_damper: the UAV's)
    position_bandwidth_rad_s: 1.5
    # range (0, 10]: the damping ratio of the cascaded baselines' position loop
    position_damping: 1.0
    # rad/s; range (0, 1000]: the geometric controller's loop on the link's direction
    link_bandwidth_rad_s: 6.0
    # range (0, 10]: the damping ratio of the geometric controller's link loop
    link_damping: 1.0
    # rad/s; range (0, 1000]: the cascaded baselines' roll loop
    attitude_bandwidth_rad_s: 25.0
    # range (0, 10]: the damping ratio of the cascaded baselines' roll loop
    attitude_damping: 0.9
    # range [0, 10]: swing_damper: the share of the payload's horizontal velocity relative to the
    #   vehicle added to the vehicle's velocity target (0: a plain position loop)
    swing_damping_gain: 0.6
    # range [1, 500]: NMPC horizon in intervals
    nmpc_horizon_steps: 20
    # s; range [0.001, 1]: NMPC interval length
    nmpc_step_s: 0.05
    # range [1, 10000]: IPOPT iterations per NMPC solve
    nmpc_max_iterations: 50
    # range [0, 1e+08]; length 8: diagonal of the state weight Q of the Riccati equation
    Q_diag: [10.0, 1.0, 10.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    # range (0, 1e+08]: input weight r of the Riccati equation
    r: 0.1
    # range (0, 1e+08]: H-infinity attenuation level rho (must exceed rho*)
    rho: 10.0
    # N; range [0, 10000]: smallest lift force (magnitude of the world force if virtual)
    lift_force_min_n: 3.0
    # N; range (0, 10000]: largest lift force (magnitude of the world force if virtual)
    lift_force_max_n: 30.0
    # N m; range (0, 10000]: bound on the roll torque
    roll_torque_max_nm: 2.0
    # m; range [0, 10000]: the y and z errors fed to the law are clamped to +-this; 0 turns the clamp
    #   off
    position_error_clamp_m: 1.0
    # m; range [-10000, 10000]; length 2: setpoint (y, z) until one arrives on the topic
    initial_setpoint: [0.0, 1.0]
    # m; range [-10000, 10000]; length 2: accepted setpoints: [y_min, y_max]
    setpoint_y_range_m: [-100.0, 100.0]
    # m; range [-10000, 10000]; length 2: accepted setpoints: [z_min, z_max]
    setpoint_z_range_m: [-100.0, 100.0]
    # s; range [0, 1]; read-only: the command delay the law compensates (with jitter, the mean delay):
    #   it acts on the estimate predicted this far ahead through its model with the commands already
    #   sent, and on the reference there; 0: off
    delay_compensation_s: 0.0
    # s; range [0, 10]; read-only: the law's design model of the motors (hinf, lqr): the lift force's
    #   first-order lag behind the command; with this and the torque's > 0 the motors' outputs are
    #   states of the design model (the Riccati equation's, 2 more) and the law acts on their estimates,
    #   the estimate's effort (give the estimator's filter_*_time_constant_s too); 0: the paper's law,
    #   the input acts at once
    design_lift_time_constant_s: 0.0
    # s; range [0, 10]; read-only: the law's design model of the motors: the roll torque's first-order
    #   lag behind the command; 0: at once
    design_torque_time_constant_s: 0.0
    # read-only: the law's model takes the payload mass and link length the estimator learns
    #   (uav_payload/payload_estimate; give the estimator payload_estimation), and its feedforward the
    #   hover input they make (hinf, lqr); false: the params file's model, the paper's
    adaptive_payload: false
    # read-only: the law's reference takes the world force on the UAV the estimator finds beyond its
    #   model (uav_payload/force_estimate; give the estimator wind_force_noise_n2_s > 0): the UAV's
    #   force in the reference less it, its lift and roll remade (hinf, lqr); false: the paper's law
    force_compensation: false
    # s; range [0, 2]; read-only: with force_compensation: the force taken is the estimate predicted
    #   this far ahead through its rate (the roll that answers it comes the link delay and the motor lag
    #   later, and the estimate lags a changing force); 0: the latest estimate
    force_lead_s: 0.0
    # s; range (0, 10]; read-only: with force_lead_s: the low-pass of the force estimate's rate
    force_rate_time_constant_s: 0.2
    # add integral states on the y and z errors (10-state Riccati equation); false: the paper's law
    integral_action: false
    # range (0, 1e+08]; length 2: weights of the y and z integral states in Q
    integral_weight_diag: [5.0, 5.0]
    # m s; range (0, 10000]: bound on each integral state (anti-windup)
    integral_limit_m_s: 2.0
    # s; range [0.001, 60]: with no estimate for this long the controller goes to its failsafe
    #   (estimate_loss_action) and reports ERROR
    estimate_timeout_s: 0.05
    # one of release, hover: release: stop commanding, so the vehicle's own failsafe (command_timeout_s)
    #   flies it with its state; hover: command a hover (lift (M+m) g, no torque) every Ts, blind, for a
    #   plant with no failsafe of its own
    estimate_loss_action: release
    # one of shaped, step: shaped: a new setpoint becomes a smooth move within the limits, with the flat
    #   feedforward (swing-free transport); step: the setpoint itself at once (the paper's law)
    reference_mode: shaped
    # one of uav, payload: what a setpoint or trajectory places: the uav, or the payload (l below the
    #   UAV at rest)
    reference_target: uav
    # m/s; range (0, 20]: speed limit of the payload reference
    reference_max_speed_m_s: 1.0
    # m/s^2; range (0, 20]: acceleration limit of the payload reference: the swing follows it, about
    #   atan(a/g)
    reference_max_acceleration_m_s2: 0.5
    # rad/s; range [0.1, 100]: corner frequency of the reference filter: higher is quicker, with more
    #   roll feedforward
    reference_smoothing_rad_s: 12.0

# recorder_node: set per run on its command line (-p bag_directory:=bags -p params_file:=...). A section
# here would win over those -p values, so its parameters are listed, not set:
    # read-only: folder that receives one bag folder per run
    # bag_directory: bags
    # read-only: this run's bag folder (default: uav_payload_<date>_<time>)
    # bag_name: ''
    # read-only: parameters file to keep with the bag (params.yaml in the bag folder)
    # params_file: ''
