"""Offline closed loop: plant, H-infinity Kalman filter and H-infinity controller without ROS.

The same core classes as the nodes, the same parameters file, the same command
conversion (input vector -> WrenchStamped fields -> plant input) and the same bag
topics, stamped with simulated time.

    python -m uav_payload_sim.offline --params-file config/uav_payload.yaml --scenario 5 \
        --inputs physical --bag bags/scenario5
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from uav_payload_control.parameters import CONTROLLER_PARAMETERS, controller_from_parameters
from uav_payload_estimation.parameters import ESTIMATOR_PARAMETERS, filter_from_parameters

from .bag import BagWriteError, SuiteBagWriter
from .commands import input_from_wrench, wrench_from_input
from .config import ConfigError, load_yaml, merge_node_overrides, node_parameters, physical_params
from .layout import INPUT_CONVENTIONS, N_STATES, Y, Z, n_inputs
from .parameters import SIM_PARAMETERS
from .plant import plant_from_parameters
from .scenarios import Scenario, load_scenarios

NODE_NAMES = ('sim_node', 'estimator_node', 'controller_node')


@dataclass(frozen=True)
class SuiteParameters:
    """Validated parameter values of each node, as the nodes would see them."""

    sim: dict[str, Any]
    estimator: dict[str, Any]
    controller: dict[str, Any]


def suite_params_text(path: str | Path, inputs: str | None = None) -> str:
    """The params file to keep with a bag: the file itself, or with inputs set for every node when
    the run overrode the convention (so that the bag says what was flown)."""
    path = Path(path)
    if inputs is None:
        return path.read_text()
    document = merge_node_overrides(load_yaml(path), {name: {'inputs': inputs} for name in NODE_NAMES})
    return f'# {path.name} with inputs: {inputs} for every node\n' + yaml.safe_dump(document, sort_keys=False)


def load_suite_parameters(path: str | Path, inputs: str | None = None) -> SuiteParameters:
    """Every node's values from a params file; inputs overrides the convention for all nodes."""
    document = load_yaml(path)
    specs = (SIM_PARAMETERS, ESTIMATOR_PARAMETERS, CONTROLLER_PARAMETERS)
    values = [node_parameters(path, name, spec, document) for name, spec in zip(NODE_NAMES, specs)]
    if inputs is not None:
        if inputs not in INPUT_CONVENTIONS:
            msg = f'inputs must be one of {INPUT_CONVENTIONS}, got {inputs!r}'
            raise ConfigError(msg)
        for v in values:
            v['inputs'] = inputs
    if len({v['Ts'] for v in values}) != 1 or len({v['inputs'] for v in values}) != 1:
        msg = f'{path}: Ts and inputs must be the same for every node'
        raise ConfigError(msg)
    return SuiteParameters(*values)


@dataclass
class RunResult:
    """A closed-loop run sampled every Ts: arrays have one row per step k (t = k Ts)."""

    scenario: Scenario
    inputs: str
    Ts: float
    t: np.ndarray  # (N,) s
    state: np.ndarray  # (N, 8) true state
    measurement: np.ndarray  # (N, 4)
    estimate: np.ndarray  # (N, 8)
    command: np.ndarray  # (N, n_inputs) in the controller's convention
    wrench: list[tuple[str, float, float, float]]  # (frame, force_y, force_z, torque_x) per step
    setpoint: np.ndarray  # (N, 2)
    riccati_failures: int
    filter_violations: int
    saturated_steps: int
    seconds: dict[str, float] = field(default_factory=dict)  # wall time per component
    solve_time_s: np.ndarray | None = None  # (N,) the controller's own step time (linearise + solve + gain)


def run_closed_loop(suite: SuiteParameters, scenario: Scenario) -> RunResult:
    """Fly one scenario; the plant starts at the scenario's initial state."""
    inputs = suite.sim['inputs']
    Ts = suite.sim['Ts']
    n_steps = int(round(scenario.duration_s / Ts)) + 1
    plant = plant_from_parameters(suite.sim, physical_params(suite.sim), x0=scenario.initial_state)
    controller = controller_from_parameters(suite.controller)
    est_params = physical_params(suite.estimator)
    nu = n_inputs(inputs)
    arrays = {
        'state': np.empty((n_steps, N_STATES)), 'measurement': np.empty((n_steps, 4)),
        'estimate': np.empty((n_steps, N_STATES)), 'command': np.empty((n_steps, nu)),
        'setpoint': np.empty((n_steps, 2)),
    }
    wrenches = []
    solve_times = np.empty(n_steps)
    seconds = dict.fromkeys(('plant', 'filter', 'controller'), 0.0)
    estimator = None
    u_for_filter = None
    saturated = 0
    clock = time.perf_counter
    for k in range(n_steps):
        t = k * Ts
        t0 = clock()
        arrays['state'][k] = plant.x
        y = plant.measure()
        t1 = clock()
        if estimator is None:
            estimator = filter_from_parameters(suite.estimator, y)
            estimator.update(y)
        else:
            estimator.step(y, u_for_filter)
        t2 = clock()
        sp = scenario.setpoint_at(t)
        u, status = controller.compute(estimator.x, sp)
        saturated += status.saturated
        solve_times[k] = status.solve_time_s
        wrench = wrench_from_input(u, inputs, controller.params)
        u_for_filter = input_from_wrench(*wrench, inputs, est_params)
        t3 = clock()
        plant.advance(input_from_wrench(*wrench, inputs, plant.params))
        t4 = clock()
        seconds['plant'] += (t1 - t0) + (t4 - t3)
        seconds['filter'] += t2 - t1
        seconds['controller'] += t3 - t2
        arrays['measurement'][k] = y
        arrays['estimate'][k] = estimator.x
        arrays['command'][k] = u
        arrays['setpoint'][k] = sp
        wrenches.append(wrench)
    return RunResult(scenario, inputs, Ts, np.arange(n_steps) * Ts, wrench=wrenches,
                     riccati_failures=controller.failures, filter_violations=estimator.violations,
                     saturated_steps=saturated, seconds=seconds, solve_time_s=solve_times, **arrays)


def write_run_bag(result: RunResult, path: str | Path, params_file_text: str | None = None) -> float:
    """Write a run as a bag (log time = stamp = simulated time); returns the seconds it took."""
    t0 = time.perf_counter()
    with SuiteBagWriter(path, params_file_text=params_file_text) as bag:
        last_sp = None
        for k, t in enumerate(result.t):
            ns = int(round(t * 1e9))
            x = result.state[k]
            sp = tuple(result.setpoint[k])
            if sp != last_sp:
                bag.write_setpoint(ns, ns, *sp)
                last_sp = sp
            bag.write_joint_state('uav_payload/state', ns, ns, x[[0, 2, 4, 6]], x[[1, 3, 5, 7]])
            bag.write_joint_state('uav_payload/measurement', ns, ns, result.measurement[k])
            xh = result.estimate[k]
            bag.write_joint_state('uav_payload/state_estimate', ns, ns, xh[[0, 2, 4, 6]], xh[[1, 3, 5, 7]])
            bag.write_command(ns, ns, *result.wrench[k])
    return time.perf_counter() - t0


def segment_table(result: RunResult) -> list[dict[str, float]]:
    """Per setpoint segment: final position error (m), peak |theta| over the segment and over its
    last second (rad), and the time to enter and stay within 2 cm (s, nan if never)."""
    rows = []
    changes = result.scenario.setpoints
    for i, change in enumerate(changes):
        end = changes[i + 1].t_s if i + 1 < len(changes) else result.scenario.duration_s
        mask = (result.t >= change.t_s - 1e-9) & (result.t < end - 1e-9)
        t = result.t[mask]
        x = result.state[mask]
        err = np.hypot(x[:, Y] - change.y_m, x[:, Z] - change.z_m)
        outside = np.nonzero(err > 0.02)[0]
        if len(outside) == 0:
            settle = 0.0
        elif outside[-1] + 1 < len(t):
            settle = float(t[outside[-1] + 1] - change.t_s)
        else:
            settle = float('nan')
        last_second = t >= end - 1.0
        rows.append({
            'setpoint_y_m': change.y_m, 'setpoint_z_m': change.z_m, 'start_s': change.t_s,
            'final_error_m': float(err[-1]), 'settling_time_s': settle,
            'peak_theta_rad': float(np.abs(x[:, 4]).max()),
            'final_theta_rad': float(np.abs(x[last_second, 4]).max()),
        })
    return rows


def _print_result(result: RunResult) -> None:
    sc = result.scenario
    print(f'scenario {sc.number} ({sc.name}), {result.inputs}: {sc.description}')
    print(f"  {'setpoint (y, z) m':>20} {'settle s':>9} {'final err cm':>13} {'peak |theta|':>13}")
    for row in segment_table(result):
        sp = f"({row['setpoint_y_m']:g}, {row['setpoint_z_m']:g})"
        print(f"  {sp:>20} {row['settling_time_s']:9.2f} {100 * row['final_error_m']:13.2f} "
              f"{row['peak_theta_rad']:13.3f}")
    print(f'  riccati failures {result.riccati_failures}, filter condition violations '
          f'{result.filter_violations}, saturated steps {result.saturated_steps}')


def main(argv: list[str] | None = None) -> int:
    """Command line entry point."""
    parser = argparse.ArgumentParser(prog='python -m uav_payload_sim.offline', description=__doc__.split('\n\n')[0])
    parser.add_argument('--params-file', default='config/uav_payload.yaml', help='ROS 2 parameters file')
    parser.add_argument('--scenarios-file', default=None,
                        help='scenario file (default: scenarios.yaml beside the params file)')
    parser.add_argument('--scenario', default='1', help="scenario number, or 'all'")
    parser.add_argument('--inputs', choices=INPUT_CONVENTIONS, default=None,
                        help='input convention (default: the params file)')
    parser.add_argument('--bag', default=None,
                        help="bag directory to write (with --scenario all: a folder of bags, one a scenario)")
    args = parser.parse_args(argv)
    params_path = Path(args.params_file)
    scen_path = Path(args.scenarios_file) if args.scenarios_file else params_path.with_name('scenarios.yaml')
    try:
        suite = load_suite_parameters(params_path, args.inputs)
        scenarios = load_scenarios(scen_path)
        if args.scenario == 'all':
            chosen = list(scenarios.values())
        else:
            try:
                chosen = [scenarios[int(args.scenario)]]
            except (KeyError, ValueError):
                msg = f"no scenario {args.scenario!r} in {scen_path}; have {sorted(scenarios)} or 'all'"
                raise ConfigError(msg) from None
        params_text = suite_params_text(params_path, args.inputs)
        for scenario in chosen:
            result = run_closed_loop(suite, scenario)
            _print_result(result)
            if args.bag:
                bag = Path(args.bag)
                if args.scenario == 'all':
                    bag = bag / f'scenario{scenario.number}_{scenario.name}_{result.inputs}'
                    bag.parent.mkdir(parents=True, exist_ok=True)
                write_run_bag(result, bag, params_text)
                print(f'  bag: {bag}')
    except (ConfigError, BagWriteError, ValueError, OSError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
