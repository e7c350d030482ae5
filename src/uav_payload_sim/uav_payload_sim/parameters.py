"""Parameter declarations: every tunable declared once, with unit, range and mutability.

The nodes declare ROS parameters from these specs, and the offline runner and the
tests read config/uav_payload.yaml through the same specs, so a value is validated
the same way wherever it is used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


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
        parts = [self.description]
        if self.unit:
            parts.append(f'[{self.unit}]')
        if self.low is not None or self.high is not None:
            lo = '-inf' if self.low is None else f'{self.low:g}'
            hi = 'inf' if self.high is None else f'{self.high:g}'
            parts.append(f'range {"(" if self.exclusive_low else "["}{lo}, {hi}]')
        if self.length is not None:
            parts.append(f'length {self.length}')
        if self.choices:
            parts.append('one of ' + ', '.join(self.choices))
        return ' '.join(parts)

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


def spec_table(specs: tuple[ParamSpec, ...]) -> dict[str, ParamSpec]:
    """Specs by name."""
    return {s.name: s for s in specs}


def validate_all(specs: tuple[ParamSpec, ...], values: dict[str, Any]) -> dict[str, Any]:
    """Every spec's value: from values if given (validated), else its default."""
    return {s.name: s.validate(values[s.name]) if s.name in values else s.default for s in specs}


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
              'picking up a load: from payload_mass_step_time_s on, the payload mass is this (0: no step)',
              low=0.0, high=1e3, read_only=True),
    ParamSpec('payload_mass_step_time_s', 10.0, 's', 'when the payload mass steps', low=0.0, high=1e6,
              read_only=True),
    ParamSpec('time_mode', 'realtime', '',
              'realtime: step every Ts of wall-clock time; lockstep: publish /clock and step only when the '
              'command for the last step has arrived (deterministic, as fast as the nodes go)',
              kind='str', choices=('realtime', 'lockstep'), read_only=True),
    ParamSpec('lockstep_timeout_s', 2.0, 's',
              'lockstep: how long to wait for a command before stepping with the last one', low=0.01, high=600.0),
    ParamSpec('start_subscribers', 1, '',
              'the first step waits until this many subscribers (estimator, recorder, ...) take the '
              'measurements and a controller publishes commands', kind='int', low=0, high=100, read_only=True),
    ParamSpec('start_delay_s', 0.0, 's',
              'then waits this long more, for the rest of discovery (the launcher sets 1 s in lockstep)',
              low=0.0, high=60.0, read_only=True),
)

