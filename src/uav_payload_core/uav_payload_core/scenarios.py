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
class Scenario:
    """A numbered scenario: initial true state (8,), setpoint schedule, duration (s)."""

    number: int
    name: str
    description: str
    duration_s: float
    initial_state: tuple[float, ...]
    setpoints: tuple[SetpointChange, ...]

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
    return Scenario(number, name, str(entry.get('description', '')), duration, tuple(x0), tuple(changes))


def scenario_document(scenario: Scenario) -> dict:
    """The mapping parse_scenario reads back as this scenario (for a scenarios file)."""
    return {'number': scenario.number, 'name': scenario.name, 'description': scenario.description,
            'duration_s': scenario.duration_s, 'initial_state': [float(v) for v in scenario.initial_state],
            'setpoints': [{'t': c.t_s, 'y': c.y_m, 'z': c.z_m} for c in scenario.setpoints]}
