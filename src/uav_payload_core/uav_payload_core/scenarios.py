"""Setpoint scenarios (config/scenarios.yaml): initial state and a schedule of setpoints."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from .config import DEFAULT_SCENARIOS_FILE, ConfigError, load_yaml
from .layout import N_STATES


@dataclass(frozen=True)
class SetpointChange:
    """From time t_s (s) on, the setpoint is (y_m, z_m)."""

    t_s: float
    y_m: float
    z_m: float


@dataclass(frozen=True)
class TrajectoryChange:
    """From time t_s (s) on, follow the points (n, 2) (m) at times (n,) after t_s."""

    t_s: float
    times_s: tuple[float, ...]
    points: tuple[tuple[float, float], ...]


def _smootherstep_integral(x: float) -> float:
    """The integral from 0 to x (in [0, 1]) of x^3 (10 - 15 x + 6 x^2)."""
    return x ** 4 * (2.5 - 3.0 * x + x * x)


def lemniscate(width_m: float, height_m: float, period_s: float, periods: int, center, ramp_s: float,
               spacing_s: float = 0.1) -> tuple[tuple[float, ...], tuple[tuple[float, float], ...]]:
    """(times, points) of a figure-eight (lemniscate of Gerono) about center: y = w/2 sin(a),
    z = h/2 sin(2a). The phase rate rises smoothly from 0 to 2 pi / period_s over ramp_s, holds, and
    falls back over ramp_s, so the figure starts and ends at rest at its centre after `periods` turns
    (periods * period_s + ramp_s seconds in all)."""
    omega = 2.0 * math.pi / period_s
    cruise = periods * period_s - ramp_s
    if cruise < 0.0:
        msg = f'lemniscate: ramp_s {ramp_s:g} is longer than periods * period_s'
        raise ConfigError(msg)
    total = periods * period_s + ramp_s

    def phase(t: float) -> float:
        if t <= ramp_s:
            return omega * ramp_s * _smootherstep_integral(t / ramp_s)
        if t <= ramp_s + cruise:
            return omega * (0.5 * ramp_s + t - ramp_s)
        x = (t - ramp_s - cruise) / ramp_s
        return omega * (0.5 * ramp_s + cruise + ramp_s * (x - _smootherstep_integral(x)))

    times = tuple(spacing_s * k for k in range(1, int(round(total / spacing_s)) + 1))
    points = tuple((center[0] + 0.5 * width_m * math.sin(phase(t)), center[1] + 0.5 * height_m * math.sin(2.0 * phase(t)))
                   for t in times)
    return times, points


@dataclass(frozen=True)
class Scenario:
    """A numbered scenario: initial true state (8,), setpoint schedule, duration (s)."""

    number: int
    name: str
    description: str
    duration_s: float
    initial_state: tuple[float, ...]
    setpoints: tuple[SetpointChange, ...]
    trajectories: tuple[TrajectoryChange, ...] = ()

    def setpoint_at(self, t: float) -> tuple[float, float]:
        """The setpoint in force at time t."""
        current = self.setpoints[0]
        for change in self.setpoints:
            if change.t_s <= t + 1e-9:
                current = change
        return current.y_m, current.z_m


def _number(where: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        msg = f'{where} must be a finite number, got {value!r}'
        raise ConfigError(msg)
    return float(value)


def load_scenarios(path: str | Path = DEFAULT_SCENARIOS_FILE) -> dict[int, Scenario]:
    """All scenarios of a file (default: the project's) by number; ConfigError naming the entry on any problem."""
    document = load_yaml(path)
    if not isinstance(document, dict) or not isinstance(document.get('scenarios'), list):
        msg = f"{path}: expected a top-level 'scenarios' list"
        raise ConfigError(msg)
    result: dict[int, Scenario] = {}
    for index, entry in enumerate(document['scenarios']):
        scenario = parse_scenario(entry, f'{path}: scenarios[{index}]')
        if scenario.number in result:
            msg = f'{path}: scenarios[{index}]: scenario number {scenario.number} is used twice'
            raise ConfigError(msg)
        result[scenario.number] = scenario
    return result


def parse_scenario(entry, where: str) -> Scenario:
    """One scenario from its mapping (number, name, duration_s, initial_state, setpoints, description);
    ConfigError naming `where` and the field on any problem."""
    if not isinstance(entry, dict):
        msg = f'{where} must be a mapping'
        raise ConfigError(msg)
    try:
        number, name = int(entry['number']), str(entry['name'])
        duration = _number(f'{where}.duration_s', entry['duration_s'])
        x0 = [_number(f'{where}.initial_state', v) for v in entry['initial_state']]
        raw_setpoints = entry['setpoints']
    except (KeyError, TypeError, ValueError) as exc:
        msg = f'{where}: missing or bad field {exc}'
        raise ConfigError(msg) from None
    if len(x0) != N_STATES:
        msg = f'{where}.initial_state must have {N_STATES} entries'
        raise ConfigError(msg)
    if not isinstance(raw_setpoints, list) or not raw_setpoints:
        msg = f'{where}.setpoints must be a non-empty list'
        raise ConfigError(msg)
    changes = []
    for k, sp in enumerate(raw_setpoints):
        if not isinstance(sp, dict) or not {'t', 'y', 'z'} <= set(sp):
            msg = f'{where}.setpoints[{k}] needs t, y and z'
            raise ConfigError(msg)
        changes.append(SetpointChange(_number(f'{where}.setpoints[{k}].t', sp['t']),
                                      _number(f'{where}.setpoints[{k}].y', sp['y']),
                                      _number(f'{where}.setpoints[{k}].z', sp['z'])))
    times = [c.t_s for c in changes]
    if times[0] != 0.0 or times != sorted(times) or times[-1] >= duration:
        msg = f'{where}.setpoints must start at t = 0 and increase within duration_s'
        raise ConfigError(msg)
    trajectories = tuple(_trajectory(f'{where}.trajectories[{k}]', t, duration)
                         for k, t in enumerate(entry.get('trajectories') or []))
    return Scenario(number, name, str(entry.get('description', '')), duration, tuple(x0), tuple(changes), trajectories)


def _trajectory(where: str, entry, duration: float) -> TrajectoryChange:
    """A trajectory of a scenario: {start_s, points: [{t, y, z}, ...]} or {start_s, lemniscate: {width_m,
    height_m, period_s, periods, center: [y, z], ramp_s}}."""
    if not isinstance(entry, dict) or ('points' in entry) == ('lemniscate' in entry):
        msg = f'{where} needs start_s and either points or lemniscate'
        raise ConfigError(msg)
    start = _number(f'{where}.start_s', entry.get('start_s', 0.0))
    if 'points' in entry:
        raw = entry['points']
        if not isinstance(raw, list) or not raw or not all(isinstance(q, dict) and {'t', 'y', 'z'} <= set(q) for q in raw):
            msg = f'{where}.points must be a non-empty list of {{t, y, z}}'
            raise ConfigError(msg)
        times = tuple(_number(f'{where}.points.t', q['t']) for q in raw)
        points = tuple((_number(f'{where}.points.y', q['y']), _number(f'{where}.points.z', q['z'])) for q in raw)
    else:
        spec = entry['lemniscate']
        try:
            times, points = lemniscate(_number(f'{where}.lemniscate.width_m', spec['width_m']),
                                       _number(f'{where}.lemniscate.height_m', spec['height_m']),
                                       _number(f'{where}.lemniscate.period_s', spec['period_s']),
                                       int(spec['periods']), [float(v) for v in spec['center']],
                                       _number(f'{where}.lemniscate.ramp_s', spec['ramp_s']))
        except (KeyError, TypeError, ValueError) as exc:
            msg = f'{where}.lemniscate: missing or bad field {exc}'
            raise ConfigError(msg) from None
    if start + times[-1] > duration:
        msg = f'{where} ends after duration_s'
        raise ConfigError(msg)
    return TrajectoryChange(start, times, points)


def scenario_document(scenario: Scenario) -> dict:
    """The mapping parse_scenario reads back as this scenario (for a scenarios file)."""
    doc = {'number': scenario.number, 'name': scenario.name, 'description': scenario.description,
           'duration_s': scenario.duration_s, 'initial_state': [float(v) for v in scenario.initial_state],
           'setpoints': [{'t': c.t_s, 'y': c.y_m, 'z': c.z_m} for c in scenario.setpoints]}
    if scenario.trajectories:
        doc['trajectories'] = [{'start_s': c.t_s, 'points': [{'t': t, 'y': y, 'z': z} for t, (y, z) in
                                                             zip(c.times_s, c.points)]} for c in scenario.trajectories]
    return doc
