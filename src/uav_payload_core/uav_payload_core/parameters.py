"""Parameter declarations: every tunable of every node declared once, with unit, range and mutability.

The nodes declare ROS parameters from these specs, and the offline runner, the analysis and the
tests read config/uav_payload.yaml through the same specs, so a value is validated the same way
wherever it is used. The specs are data: what a value does is up to the package that builds
from it (uav_payload_sim.plant, uav_payload_estimation.factory, uav_payload_control.factory).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any

from .contract import CONTROLLER_NODE, ESTIMATOR_NODE, RECORDER_NODE, SIM_NODE
from .sensor_suites import SUITES


class ParameterError(ValueError):
    """A parameter has a wrong type, length or value."""


@dataclass(frozen=True)
class ParamSpec:
    """One parameter.

    kind: 'float', 'int', 'bool', 'str' or 'float_array'. length: required length of a
    float_array. low/high: inclusive bounds on each number. choices: allowed strings.
    read_only: fixed after start-up (physical parameters, Ts).
    """

    name: str
    default: Any
    unit: str
    description: str
    kind: str = 'float'
    low: float | None = None
    high: float | None = None
    length: int | None = None
    choices: tuple[str, ...] | None = None
    read_only: bool = False
    exclusive_low: bool = False

    def full_description(self) -> str:
        """Description with unit and range, as shown by `ros2 param describe`."""
        unit, *limits = self.limits()
        return ' '.join([self.description] + ([f'[{unit}]'] if unit else []) + limits)

    def limits(self) -> list[str]:
        """[the unit ('' if none), then the range, the length and the choices, those that apply]."""
        parts = [self.unit]
        if self.low is not None or self.high is not None:
            lo = '-inf' if self.low is None else f'{self.low:g}'
            hi = 'inf' if self.high is None else f'{self.high:g}'
            parts.append(f'range {"(" if self.exclusive_low else "["}{lo}, {hi}]')
        if self.length is not None:
            parts.append(f'length {self.length}')
        if self.choices:
            parts.append('one of ' + ', '.join(self.choices))
        return parts

    def _number(self, value: Any) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            msg = f"parameter '{self.name}' must be a number, got {value!r}"
            raise ParameterError(msg)
        v = float(value)
        if not math.isfinite(v):
            msg = f"parameter '{self.name}' must be finite, got {value!r}"
            raise ParameterError(msg)
        if self.low is not None and (v < self.low or (self.exclusive_low and v == self.low)):
            msg = f"parameter '{self.name}' = {v:g} is out of range: {self.full_description()}"
            raise ParameterError(msg)
        if self.high is not None and v > self.high:
            msg = f"parameter '{self.name}' = {v:g} is out of range: {self.full_description()}"
            raise ParameterError(msg)
        return v

    def validate(self, value: Any) -> Any:
        """The value coerced to the spec's kind, or ParameterError saying which parameter and why."""
        if self.kind == 'float':
            return self._number(value)
        if self.kind == 'int':
            if isinstance(value, bool) or not isinstance(value, int):
                msg = f"parameter '{self.name}' must be an integer, got {value!r}"
                raise ParameterError(msg)
            return int(self._number(value))
        if self.kind == 'bool':
            if not isinstance(value, bool):
                msg = f"parameter '{self.name}' must be true or false, got {value!r}"
                raise ParameterError(msg)
            return value
        if self.kind == 'str':
            if not isinstance(value, str):
                msg = f"parameter '{self.name}' must be a string, got {value!r}"
                raise ParameterError(msg)
            if self.choices is not None and value not in self.choices:
                msg = f"parameter '{self.name}' = {value!r} must be one of {', '.join(self.choices)}"
                raise ParameterError(msg)
            return value
        if self.kind == 'float_array':
            if isinstance(value, (str, bytes)) or not hasattr(value, '__len__'):
                msg = f"parameter '{self.name}' must be a list of numbers, got {value!r}"
                raise ParameterError(msg)
            if self.length is not None and len(value) != self.length:
                msg = f"parameter '{self.name}' must have {self.length} entries, got {len(value)}"
                raise ParameterError(msg)
            return [self._number(v) for v in value]
        msg = f'unknown parameter kind {self.kind!r}'
        raise ValueError(msg)


#: The entry-point group a package registers its control laws in (uav_payload_control's setup.py).
LAWS_GROUP = 'uav_payload.laws'


def registered_laws() -> tuple[str, ...]:
    """The names of the registered laws (controller_type's choices), from the installed packages'
    metadata: nothing is imported."""
    return tuple(sorted({entry.name for entry in entry_points(group=LAWS_GROUP)}))


def spec_table(specs: tuple[ParamSpec, ...]) -> dict[str, ParamSpec]:
    """Specs by name."""
    return {s.name: s for s in specs}


def validate_all(specs: tuple[ParamSpec, ...], values: dict[str, Any]) -> dict[str, Any]:
    """Every spec's value: from values if given (validated), else its default."""
    return {s.name: s.validate(values[s.name]) if s.name in values else s.default for s in specs}


def _frozen(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value


class NodeValues(Mapping):
    """One node's parameter values, as the node holds them: every parameter its specs declare (a value
    given, validated by its spec: type, range, length, choices; else the default), read-only, the arrays
    as tuples. ParameterError for an unknown name or a bad value. replace(**changes) is a new one,
    validated the same way; as_dict() the plain values (lists), for YAML, JSON and ROS."""

    __slots__ = ('_specs', '_values')

    def __init__(self, specs: tuple[ParamSpec, ...], values: Mapping[str, Any] | None = None) -> None:
        values = {} if values is None else values
        known = {s.name for s in specs}
        unknown = sorted(set(values) - known)
        if unknown:
            msg = f"unknown parameter(s): {', '.join(unknown)}"
            raise ParameterError(msg)
        self._specs = tuple(specs)
        self._values = {name: _frozen(v) for name, v in validate_all(self._specs, values).items()}

    def __getitem__(self, name: str) -> Any:
        return self._values[name]

    def __iter__(self):
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __repr__(self) -> str:
        return f'NodeValues({self._values!r})'

    def __reduce__(self):
        return NodeValues, (self._specs, self._values)

    def replace(self, **changes: Any) -> NodeValues:
        """These values with changes (validated): a new NodeValues."""
        return NodeValues(self._specs, {**self._values, **changes})

    def as_dict(self) -> dict[str, Any]:
        """The values as a plain dict, arrays as lists."""
        return {name: list(v) if isinstance(v, tuple) else v for name, v in self._values.items()}


#: Shared by all nodes (the params file's `/**` section); a node may override them.
SHARED_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec('M', 1.0, 'kg', 'UAV mass', low=0.0, high=1e3, exclusive_low=True, read_only=True),
    ParamSpec('m', 0.3, 'kg', 'payload mass', low=0.0, high=1e3, exclusive_low=True, read_only=True),
    ParamSpec('l', 0.8, 'm', 'payload link length', low=0.0, high=100.0, exclusive_low=True, read_only=True),
    ParamSpec('J', 0.02, 'kg m^2', 'UAV roll inertia', low=0.0, high=1e3, exclusive_low=True, read_only=True),
    ParamSpec('g', 9.81, 'm/s^2', 'gravity', low=0.0, high=100.0, exclusive_low=True, read_only=True),
    ParamSpec('Ts', 0.01, 's', 'sampling period', low=1e-4, high=1.0, read_only=True),
    ParamSpec('inputs', 'physical', '', 'input convention: physical (lift force, roll torque) or '
              "virtual (the paper's world-frame force)", kind='str', choices=('physical', 'virtual'),
              read_only=True),
    ParamSpec('sensor_suite', 'paper', '',
              "what the vehicle senses (docs/model.md, Sensor channels): paper (y, z, theta, phi at 100 Hz), "
              'encoder, payload_gnss, camera or vehicle_imu; the sim samples it, the estimator fuses it',
              kind='str', choices=tuple(SUITES), read_only=True),
    ParamSpec('executor', 'events', '',
              "the node's executor: events, rclpy's EventsExecutor (less CPU a callback), or single, the "
              'SingleThreadedExecutor', kind='str', choices=('events', 'single'), read_only=True),
    ParamSpec('realtime_priority', 20, '',
              "SCHED_FIFO priority of the node process's threads (1-99), so that CPU load beside the suite "
              '(ros2cli calls, other programs) does not delay its steps (the recorder, off the loop, at half of it); '
              '0: the default scheduler. Needs root or '
              'an rtprio limit; refused, the node warns and runs on', kind='int', low=0, high=99, read_only=True),
    ParamSpec('marker_rate_hz', 30.0, 'Hz',
              'rate of the markers on uav_payload/markers (and /tf from the sim), published just after a step '
              'has gone out; 0: none', low=0.0, high=100.0),
)

#: The plant simulator.
SIM_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec('initial_state', [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0], 'SI',
              'initial state [y, ydot, z, zdot, theta, thetadot, phi, phidot] (m, m/s, rad, rad/s)',
              kind='float_array', length=8, low=-1e4, high=1e4, read_only=True),
    ParamSpec('integration_substeps', 2, '', 'RK4 substeps per sampling period', kind='int', low=1, high=1000,
              read_only=True),
    ParamSpec('seed', 1, '', 'seed of the noise generator', kind='int', low=0, high=2**31 - 1, read_only=True),
    ParamSpec('sensor_noise_std', [0.01, 0.01, 0.005, 0.005], 'm, m, rad, rad',
              'standard deviation of the measurement noise on y, z, theta, phi', kind='float_array', length=4,
              low=0.0, high=10.0),
    ParamSpec('wind_force_n', [0.0, 0.0], 'N', 'constant wind force on the UAV, world (y, z)',
              kind='float_array', length=2, low=-1e3, high=1e3),
    ParamSpec('gust_amplitude_n', [0.0, 0.0], 'N', 'amplitude of a sinusoidal gust force on the UAV, world (y, z)',
              kind='float_array', length=2, low=0.0, high=1e3),
    ParamSpec('gust_period_s', 4.0, 's', 'period of the gust', low=0.0, high=1e4, exclusive_low=True),
    ParamSpec('force_noise_std_n', [0.0, 0.0], 'N', 'white-noise force on the UAV per sampling period, (y, z)',
              kind='float_array', length=2, low=0.0, high=1e3),
    ParamSpec('payload_drag_n_s2_m2', 0.0, 'N s^2/m^2',
              'quadratic air drag on the payload, F = -k |v| v (still air; 0: none). '
              'A 0.3 kg box of 0.15 m side: about 0.014', low=0.0, high=100.0),
    ParamSpec('sensor_bias', [0.0, 0.0, 0.0, 0.0], 'm, m, rad, rad', 'constant bias on the measured y, z, theta, phi',
              kind='float_array', length=4, low=-10.0, high=10.0),
    ParamSpec('payload_mass_step_kg', 0.0, 'kg',
              'picking up a load: from payload_mass_step_time_s on, the payload mass is this (0: no step); set '
              'at run time, it steps at that time, or at once if the sim is past it', low=0.0, high=1e3),
    ParamSpec('payload_mass_step_time_s', 10.0, 's', "when the payload mass steps (the sim's time since its start)",
              low=0.0, high=1e6),
    ParamSpec('lift_time_constant_s', 0.0, 's',
              'the motors: first-order lag of the lift force behind its command (virtual inputs: of the '
              'world force); 0: at once (the paper)', low=0.0, high=1.0, read_only=True),
    ParamSpec('torque_time_constant_s', 0.0, 's', 'first-order lag of the roll torque behind its command; 0: at once',
              low=0.0, high=1.0, read_only=True),
    ParamSpec('lift_rate_limit_n_s', 0.0, 'N/s', 'the fastest the lift force (virtual: each force) can change; 0: '
              'no limit', low=0.0, high=1e6, read_only=True),
    ParamSpec('torque_rate_limit_nm_s', 0.0, 'N m/s', 'the fastest the roll torque can change; 0: no limit',
              low=0.0, high=1e6, read_only=True),
    ParamSpec('command_delay_s', 0.0, 's',
              'transport delay of the command link: a command stamped t acts from t + delay, within a step if '
              'it falls there (the onboard failsafe is not delayed); 0: from the step its stamp names',
              low=0.0, high=1.0,
              read_only=True),
    ParamSpec('command_delay_jitter_s', 0.0, 's',
              'a further delay drawn per command, uniform in [0, this], seeded; the link keeps the order',
              low=0.0, high=1.0, read_only=True),
    ParamSpec('time_mode', 'realtime', '',
              'realtime: step every Ts of wall-clock time; lockstep: publish /clock and step only when the '
              'command for the last step has arrived (deterministic, as fast as the nodes go)',
              kind='str', choices=('realtime', 'lockstep'), read_only=True),
    ParamSpec('lockstep_timeout_s', 2.0, 's',
              'lockstep: how long to wait for a command before stepping with the last one (step 0 waits '
              'for its first)', low=0.01, high=600.0),
    ParamSpec('start_subscribers', 1, '',
              'the first step waits until this many subscribers (estimator, recorder, ...) take the '
              'measurements and a controller publishes commands', kind='int', low=0, high=100, read_only=True),
    ParamSpec('start_delay_s', 0.0, 's',
              'then waits this long more, for the rest of discovery (the launcher sets 1 s in lockstep)',
              low=0.0, high=60.0, read_only=True),
    ParamSpec('link', 'rigid', '',
              "the payload's link: rigid (the paper's) or cable, which goes slack where the rigid link would "
              'push and re-tightens with an impulse (docs/model.md, The cable)', kind='str', choices=('rigid', 'cable'),
              read_only=True),
    ParamSpec('cable_restitution', 0.0, '',
              'the speed a re-tightening cable sends the payload back at, as a share of the speed it reached '
              'its length at (0: inelastic)', low=0.0, high=1.0),
    ParamSpec('ground_height_m', 0.0, 'm',
              "height of the ground: the vehicle's lowest point (the payload) touches down there and the "
              'plant stops (very low: no ground)', low=-1e6, high=1e4, read_only=True),
    ParamSpec('crash_speed_m_s', 1.0, 'm/s', 'a touch-down faster than this is a crash, slower a landing',
              low=0.0, high=100.0, exclusive_low=True, read_only=True),
    ParamSpec('command_timeout_s', 0.1, 's',
              "the vehicle's failsafe: with no valid command for this long it flies the loss action",
              low=0.005, high=60.0),
    ParamSpec('command_loss_action', 'hold', '',
              "hold: an onboard LQR from the model holds the position; land: it descends at land_speed_m_s "
              'to the ground; cut: motors off', kind='str', choices=('hold', 'land', 'cut')),
    ParamSpec('handover_s', 0.5, 's',
              'when commands return, the applied input blends from the onboard law to them over this long '
              '(0: at once)', low=0.0, high=10.0),
    ParamSpec('land_speed_m_s', 0.5, 'm/s', 'descent speed of the land action', low=0.0, high=10.0,
              exclusive_low=True),
    ParamSpec('onboard_lift_force_max_n', 30.0, 'N', "the onboard law's largest lift force", low=0.0, high=1e5,
              exclusive_low=True),
    ParamSpec('onboard_roll_torque_max_nm', 2.0, 'N m', "the onboard law's bound on the roll torque", low=0.0,
              high=1e4, exclusive_low=True),
)

#: The H-infinity Kalman filter.
ESTIMATOR_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec('theta', 1e-3, '', 'H-infinity level of the filter (0: Kalman filter)', low=0.0, high=1e6),
    ParamSpec('weight_diag', [1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0], '',
              'diagonal of W, the weight of the estimation error the filter bounds', kind='float_array',
              length=8, low=0.0, high=1e6),
    ParamSpec('process_noise_diag', [1e-6, 1e-3, 1e-6, 1e-3, 1e-6, 1e-3, 1e-6, 1e-3], 'SI^2',
              'diagonal of the process noise covariance Q per sampling period', kind='float_array', length=8,
              low=0.0, high=1e6, exclusive_low=True),
    ParamSpec('measurement_noise_std', [0.01, 0.01, 0.005, 0.005], 'm, m, rad, rad',
              'standard deviation assumed for the measurements of y, z, theta, phi', kind='float_array',
              length=4, low=0.0, high=1e3, exclusive_low=True),
    ParamSpec('initial_velocity_std', 1.0, 'm/s, rad/s',
              'prior standard deviation of the velocities at the first measurement', low=0.0, high=1e3,
              exclusive_low=True),
    ParamSpec('unsensed_initial_std', [1.0, 1.0, 0.5, 0.5], 'm, m, rad, rad',
              'prior standard deviation of y, z, theta, phi where the first sample does not read them (a '
              "sensor suite with no sensor of it, as vehicle_imu's theta): they start at 0 with it",
              kind='float_array', length=4, low=0.0, high=1e3, exclusive_low=True),
    ParamSpec('max_prediction_steps', 10, 'steps',
              'steps the estimator predicts through missing measurements before it withholds the estimate '
              '(the controller then goes to its failsafe) and restarts from the next measurement',
              kind='int', low=1, high=100000),
    ParamSpec('warmup_steps', 20, 'steps',
              'real time: measurements a fresh or restarted filter takes in before its estimates go out '
              '(its velocities start from their prior)', kind='int', low=0, high=10000),
    ParamSpec('filter_lift_time_constant_s', 0.0, 's',
              "the filter's model of the motors: the lift force's first-order lag behind the input it is told "
              "(the sim's lift_time_constant_s on the plant); with this or the torque's > 0 the motors' outputs "
              "are states of the filter, estimated and published (the estimate's effort); 0: at once, the paper's",
              low=0.0, high=10.0, read_only=True),
    ParamSpec('filter_torque_time_constant_s', 0.0, 's',
              "the filter's model of the motors: the roll torque's first-order lag behind the input it is told; "
              '0: at once', low=0.0, high=10.0, read_only=True),
    ParamSpec('payload_estimation', False, '',
              "learn the payload's mass and the link's length in flight: two more states of the filter, published "
              "on uav_payload/payload_estimate; false: the filter trusts the model's m and l, the paper's",
              kind='bool', read_only=True),
    ParamSpec('payload_noise_std', [0.001, 0.0005], 'kg, m',
              "with payload_estimation: the standard deviation per step of the payload's mass and the link's length "
              'beyond the model (random walks: how fast a change is followed)', kind='float_array', length=2,
              low=0.0, high=1e3, exclusive_low=True, read_only=True),
    ParamSpec('payload_initial_std', [0.1, 0.2], 'kg, m',
              "with payload_estimation: the prior standard deviation of the mass and the length (at the model's m, l)",
              kind='float_array', length=2, low=0.0, high=1e3, exclusive_low=True, read_only=True),
    ParamSpec('payload_observable_fraction', 0.5, '',
              "with payload_estimation: the mass or the length counts as observed while its standard deviation is "
              'below this share of its prior one (payload_initial_std): the measurements have told of it '
              '(diagnostics, the report)', low=0.0, high=1.0, exclusive_low=True),
    ParamSpec('motor_noise_std', [0.05, 0.002], 'N, N m',
              "with the motors modelled: the standard deviation per step of the motors' outputs beyond their "
              'model (lift force, roll torque: a random walk that lets the measurements correct them)',
              kind='float_array', length=2, low=0.0, high=1e3, exclusive_low=True, read_only=True),
    ParamSpec('motor_initial_std', [0.5, 0.02], 'N, N m',
              "with the motors modelled: the prior standard deviation of their outputs at the first measurement "
              '(lift force, roll torque)', kind='float_array', length=2, low=0.0, high=1e4, exclusive_low=True,
              read_only=True),
    ParamSpec('wind_force_noise_n2_s', 0.0, 'N^2/s',
              "the filter's model of a force on the UAV it is not told of (a wind, a wrong payload mass's "
              'weight): two more states, the world force along y and z, a random walk of this spectral density; '
              "0: no such states, the paper's 8", low=0.0, high=1e6, read_only=True),
    ParamSpec('wind_force_initial_std_n', 1.0, 'N',
              'prior standard deviation of that force at the first measurement', low=0.0, high=1e4,
              exclusive_low=True, read_only=True),
    ParamSpec('input_source', 'applied', '',
              "the input the filter predicts with: applied, what the plant applied (uav_payload/applied_command: "
              "the command, or the vehicle's failsafe); command, the controller's commands (a plant that does "
              'not publish what it applied)', kind='str', choices=('applied', 'command'), read_only=True),
)

#: The controller.
CONTROLLER_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec('controller_type', 'hinf', '',
              "the law, by its registered name (entry points uav_payload.laws): hinf, the paper's nonlinear "
              'H-infinity law, re-linearised every step; lqr, one LQR gain at hover (baseline); nmpc, nonlinear '
              'MPC with CasADi and IPOPT (baseline); geometric, the cascaded geometric payload controller '
              "(baseline); swing_damper, a position loop with the practitioner's swing damping (baseline)",
              kind='str', choices=registered_laws()),
    ParamSpec('position_bandwidth_rad_s', 1.5, 'rad/s',
              "the cascaded baselines' position loop (geometric: the payload's; swing_damper: the UAV's)",
              low=0.0, high=100.0, exclusive_low=True),
    ParamSpec('position_damping', 1.0, '', "the damping ratio of the cascaded baselines' position loop", low=0.0,
              high=10.0, exclusive_low=True),
    ParamSpec('link_bandwidth_rad_s', 6.0, 'rad/s', "the geometric controller's loop on the link's direction",
              low=0.0, high=1000.0, exclusive_low=True),
    ParamSpec('link_damping', 1.0, '', "the damping ratio of the geometric controller's link loop", low=0.0,
              high=10.0, exclusive_low=True),
    ParamSpec('attitude_bandwidth_rad_s', 25.0, 'rad/s', "the cascaded baselines' roll loop", low=0.0,
              high=1000.0, exclusive_low=True),
    ParamSpec('attitude_damping', 0.9, '', "the damping ratio of the cascaded baselines' roll loop", low=0.0,
              high=10.0, exclusive_low=True),
    ParamSpec('swing_damping_gain', 0.6, '',
              "swing_damper: the share of the payload's horizontal velocity relative to the vehicle added to the "
              "vehicle's velocity target (0: a plain position loop)", low=0.0, high=10.0),
    ParamSpec('nmpc_horizon_steps', 20, '', 'NMPC horizon in intervals', kind='int', low=1, high=500),
    ParamSpec('nmpc_step_s', 0.05, 's', 'NMPC interval length', low=0.001, high=1.0),
    ParamSpec('nmpc_max_iterations', 50, '', 'IPOPT iterations per NMPC solve', kind='int', low=1, high=10000),
    ParamSpec('Q_diag', [10.0, 1.0, 10.0, 1.0, 1.0, 1.0, 1.0, 1.0], '',
              'diagonal of the state weight Q of the Riccati equation', kind='float_array', length=8,
              low=0.0, high=1e8),
    ParamSpec('r', 0.1, '', 'input weight r of the Riccati equation', low=0.0, high=1e8, exclusive_low=True),
    ParamSpec('rho', 10.0, '', 'H-infinity attenuation level rho (must exceed rho*)', low=0.0, high=1e8,
              exclusive_low=True),
    ParamSpec('lift_force_min_n', 3.0, 'N', 'smallest lift force (magnitude of the world force if virtual)',
              low=0.0, high=1e4),
    ParamSpec('lift_force_max_n', 30.0, 'N', 'largest lift force (magnitude of the world force if virtual)',
              low=0.0, high=1e4, exclusive_low=True),
    ParamSpec('roll_torque_max_nm', 2.0, 'N m', 'bound on the roll torque', low=0.0, high=1e4,
              exclusive_low=True),
    ParamSpec('position_error_clamp_m', 1.0, 'm',
              'the y and z errors fed to the law are clamped to +-this; 0 turns the clamp off',
              low=0.0, high=1e4),
    ParamSpec('initial_setpoint', [0.0, 1.0], 'm', 'setpoint (y, z) until one arrives on the topic',
              kind='float_array', length=2, low=-1e4, high=1e4),
    ParamSpec('setpoint_y_range_m', [-100.0, 100.0], 'm', 'accepted setpoints: [y_min, y_max]',
              kind='float_array', length=2, low=-1e4, high=1e4),
    ParamSpec('setpoint_z_range_m', [-100.0, 100.0], 'm', 'accepted setpoints: [z_min, z_max]',
              kind='float_array', length=2, low=-1e4, high=1e4),
    ParamSpec('delay_compensation_s', 0.0, 's',
              'the command delay the law compensates (with jitter, the mean delay): it acts on the estimate '
              'predicted this far ahead through its model with the commands already sent, and on the reference '
              'there; 0: off',
              low=0.0, high=1.0, read_only=True),
    ParamSpec('design_lift_time_constant_s', 0.0, 's',
              "the law's design model of the motors (hinf, lqr): the lift force's first-order lag behind the command; "
              'with this and the torque\'s > 0 the motors\' outputs are states of the design model (the Riccati '
              "equation's, 2 more) and the law acts on their estimates, the estimate's effort (give the estimator's "
              "filter_*_time_constant_s too); 0: the paper's law, the input acts at once", low=0.0, high=10.0,
              read_only=True),
    ParamSpec('design_torque_time_constant_s', 0.0, 's',
              "the law's design model of the motors: the roll torque's first-order lag behind the command; 0: at once",
              low=0.0, high=10.0, read_only=True),
    ParamSpec('adaptive_payload', False, '',
              "the law's model takes the payload mass and link length the estimator learns (uav_payload/"
              "payload_estimate; give the estimator payload_estimation), and its feedforward the hover input "
              "they make (hinf, lqr); false: the params file's model, the paper's", kind='bool', read_only=True),
    ParamSpec('force_compensation', False, '',
              "the law's reference takes the world force on the UAV the estimator finds beyond its model "
              "(uav_payload/force_estimate; give the estimator wind_force_noise_n2_s > 0): the UAV's force in "
              "the reference less it, its lift and roll remade (hinf, lqr); false: the paper's law",
              kind='bool', read_only=True),
    ParamSpec('force_lead_s', 0.0, 's',
              'with force_compensation: the force taken is the estimate predicted this far ahead through its '
              'rate (the roll that answers it comes the link delay and the motor lag later, and the estimate '
              'lags a changing force); 0: the latest estimate', low=0.0, high=2.0, read_only=True),
    ParamSpec('force_rate_time_constant_s', 0.2, 's',
              "with force_lead_s: the low-pass of the force estimate's rate", low=0.0, high=10.0,
              exclusive_low=True, read_only=True),
    ParamSpec('integral_action', False, '',
              "add integral states on the y and z errors (10-state Riccati equation); false: the paper's law",
              kind='bool'),
    ParamSpec('integral_weight_diag', [5.0, 5.0], '', 'weights of the y and z integral states in Q',
              kind='float_array', length=2, low=0.0, high=1e8, exclusive_low=True),
    ParamSpec('integral_limit_m_s', 2.0, 'm s', 'bound on each integral state (anti-windup)', low=0.0, high=1e4,
              exclusive_low=True),
    ParamSpec('estimate_timeout_s', 0.05, 's',
              'with no estimate for this long the controller goes to its failsafe (estimate_loss_action) and '
              'reports ERROR', low=0.001, high=60.0),
    ParamSpec('estimate_loss_action', 'release', '',
              "release: stop commanding, so the vehicle's own failsafe (command_timeout_s) flies it with its "
              'state; hover: command a hover (lift (M+m) g, no torque) every Ts, blind, for a plant with no '
              'failsafe of its own', kind='str', choices=('release', 'hover')),
    ParamSpec('reference_mode', 'shaped', '',
              "shaped: a new setpoint becomes a smooth move within the limits, with the flat feedforward "
              "(swing-free transport); step: the setpoint itself at once (the paper's law)", kind='str',
              choices=('shaped', 'step')),
    ParamSpec('reference_target', 'uav', '',
              'what a setpoint or trajectory places: the uav, or the payload (l below the UAV at rest)', kind='str',
              choices=('uav', 'payload')),
    ParamSpec('reference_max_speed_m_s', 1.0, 'm/s', 'speed limit of the payload reference', low=0.0, high=20.0,
              exclusive_low=True),
    ParamSpec('reference_max_acceleration_m_s2', 0.5, 'm/s^2',
              'acceleration limit of the payload reference: the swing follows it, about atan(a/g)', low=0.0,
              high=20.0, exclusive_low=True),
    ParamSpec('reference_smoothing_rad_s', 12.0, 'rad/s',
              'corner frequency of the reference filter: higher is quicker, with more roll feedforward', low=0.1,
              high=100.0),
)

#: The recorder.
RECORDER_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec('bag_directory', 'bags', '', 'folder that receives one bag folder per run', kind='str',
              read_only=True),
    ParamSpec('bag_name', '', '', "this run's bag folder (default: uav_payload_<date>_<time>)", kind='str',
              read_only=True),
    ParamSpec('params_file', '', '', 'parameters file to keep with the bag (params.yaml in the bag folder)',
              kind='str', read_only=True),
)

#: Node name -> its own specs (besides SHARED_PARAMETERS).
NODE_PARAMETERS: dict[str, tuple[ParamSpec, ...]] = {
    SIM_NODE: SIM_PARAMETERS,
    ESTIMATOR_NODE: ESTIMATOR_PARAMETERS,
    CONTROLLER_NODE: CONTROLLER_PARAMETERS,
    RECORDER_NODE: RECORDER_PARAMETERS,
}
