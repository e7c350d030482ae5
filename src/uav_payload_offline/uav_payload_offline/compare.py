"""make compare: each controller in both conventions through the six scenarios and the disturbance
cases with step setpoints (the paper's law as published), and through the swing-free transport
cases with shaped references (a 1 m and a 4 m lateral move from hover, a lemniscate of the
payload), flown by the offline runner, recorded to bags, analysed; one table.

    uav_payload_compare [--out out/compare] [--quick]     (or python -m uav_payload_offline.compare)
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
from pathlib import Path

import numpy as np
import yaml

from uav_payload_analysis.analysis import analyse_bag
from uav_payload_control.factory import law
from uav_payload_core.bag import BagWriteError
from uav_payload_core.config import DEFAULT_PARAMS_FILE, DEFAULT_SCENARIOS_FILE, ConfigError, load_suite_parameters, \
    load_yaml, merge_node_overrides, suite_params_text
from uav_payload_core.contract import CONTROLLER_NODE, ESTIMATOR_NODE, SIM_NODE
from uav_payload_core.parameters import registered_laws
from uav_payload_core.scenarios import Scenario, SetpointChange, TrajectoryChange, lemniscate, load_scenarios

from .closed_loop import run_closed_loop, write_run_bag



def compared_laws() -> dict[str, dict]:
    """The rows of the comparison: every registered law's compare rows (name -> controller overrides)."""
    rows = {}
    for kind in registered_laws():
        rows.update(law(kind).compare)
    return rows


#: The step references of the paper for the nominal and disturbance columns.
STEP = {'reference_mode': 'step'}
_HOVER_1M = (0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
#: name -> (scenario, controller overrides): the swing-free transport cases, shaped references
SHAPED = {
    # from a settled hover: the estimator's start-up transient swings the payload for its first 2 s
    '1 m move': (Scenario(101, 'move_1m', '1 m lateral move from hover at (0, 1)', 10.0, _HOVER_1M,
                          (SetpointChange(0.0, 0.0, 1.0), SetpointChange(3.0, 1.0, 1.0))), {}),
    '4 m move': (Scenario(102, 'move_4m', '4 m lateral move from hover at (0, 1)', 14.0, _HOVER_1M,
                          (SetpointChange(0.0, 0.0, 1.0), SetpointChange(3.0, 4.0, 1.0))), {}),
    'lemniscate': (Scenario(103, 'lemniscate', 'a lemniscate of the payload, 2 m x 1 m, period 10 s',
                            26.0, (0.0, 0.0, 1.8, 0.0, 0.0, 0.0, 0.0, 0.0), (SetpointChange(0.0, 0.0, 1.0),),
                            (TrajectoryChange(2.0, *lemniscate(2.0, 1.0, 10.0, 2, (0.0, 1.0), 3.0)),)),
                   {'reference_target': 'payload', 'reference_max_acceleration_m_s2': 1.0}),
}
#: name -> (scenario, sim overrides): the disturbance cases
CASES = {
    'heavier payload (+50 %)': (2, {'m': 0.45}),
    'side wind 0.5 N': (2, {'wind_force_n': [0.5, 0.0]}),
    'load picked up at 2 s': (1, {'payload_mass_step_kg': 0.45, 'payload_mass_step_time_s': 2.0}),
    # the model wrong by what a payload changes (the controller and the filter told 0.3 kg, 0.8 m)
    'told half the mass, link 25 % short': (2, {'m': 0.6, 'l': 0.8 / 0.75}),
    'told twice the mass, link 25 % long': (2, {'m': 0.15, 'l': 0.8 / 1.25}),
}
#: what --quick flies of CASES and SHAPED
QUICK_CASES = ('side wind 0.5 N',)
QUICK_SHAPED = ('1 m move',)


def params_file(base: dict, controller: dict, sim: dict, path: Path) -> Path:
    """The params file of a row (its controller overrides; an 'estimator' mapping among them: the
    estimator's) and a case (the sim's overrides)."""
    controller = dict(controller)
    estimator = controller.pop('estimator', {})
    path.write_text(yaml.safe_dump(merge_node_overrides(base, {CONTROLLER_NODE: controller, SIM_NODE: sim,
                                                               ESTIMATOR_NODE: estimator})))
    return path


def fly(params: Path, inputs: str, scenario, bag: Path) -> dict:
    result = run_closed_loop(load_suite_parameters(params, inputs), scenario)
    write_run_bag(result, bag, suite_params_text(params, inputs))
    metrics = analyse_bag(bag)
    metrics['solve_ms'] = {'p50': float(np.median(result.solve_time_s) * 1e3),
                           'p99': float(np.percentile(result.solve_time_s, 99) * 1e3)}
    metrics['failed_solves'] = result.riccati_failures
    return metrics


def shaped_metrics(result, scenario: Scenario, suite) -> dict:
    """A transport case's figures, from the move's start on (the second setpoint, or the trajectory's
    start): arrival (within 2 cm of the last setpoint and 0.02 rad, from then on), peak swing and peak
    |tau| (N m) for a move; RMS payload distance to the reference (cm) and peak swing for a trajectory."""
    from uav_payload_analysis import metrics as m

    t, x = result.t, result.state
    if scenario.trajectories:
        change = scenario.trajectories[0]
        window = (t >= change.t_s) & (t <= change.t_s + change.times_s[-1])
        error = m.payload_errors_m(x[window], result.reference[window], suite.sim['l'], suite.controller['l'])
        return {'RMS payload cm': 100 * m.signal_metrics(error)['rms'],
                'peak swing rad': float(np.abs(x[window, 4]).max())}
    start = scenario.setpoints[-1]
    after = t >= start.t_s
    arrived = m.arrival_time_s(t[after], x[after], (start.y_m, start.z_m))
    return {'arrival s': arrived - start.t_s, 'peak swing rad': float(np.abs(x[after, 4]).max()),
            'peak tau N m': float(np.abs(result.command[after, -1]).max())}


def _cell(value) -> str:
    return value if isinstance(value, str) else f'{value:.3g}'


def _max(values):
    values = [v for v in values if v is not None and not math.isnan(v)]
    return max(values) if values else math.nan


def main(argv: list[str] | None = None) -> int:
    """Command line entry point; one line and exit code 2 on a bad params file or an unwritable --out."""
    try:
        return _campaign(argv)
    except (ConfigError, BagWriteError, OSError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2


def _campaign(argv: list[str] | None) -> int:
    parser = argparse.ArgumentParser(prog='compare', description=__doc__.split('\n\n')[0])
    parser.add_argument('--params-file', type=Path, default=DEFAULT_PARAMS_FILE)
    parser.add_argument('--scenarios-file', type=Path, default=DEFAULT_SCENARIOS_FILE)
    parser.add_argument('--out', type=Path, default=Path('out/compare'))
    parser.add_argument('--quick', action='store_true',
                        help='a smoke test: scenario 1, the side wind and the 1 m shaped move only, for the laws '
                             'with a batched form only (hinf, lqr)')
    args = parser.parse_args(argv)
    base = load_yaml(args.params_file)
    scenarios = load_scenarios(args.scenarios_file)
    nominal = [1] if args.quick else sorted(scenarios)
    cases = {k: v for k, v in CASES.items() if not args.quick or k in QUICK_CASES}
    shaped_cases = {k: v for k, v in SHAPED.items() if not args.quick or k in QUICK_SHAPED}
    controllers = {k: v for k, v in compared_laws().items()
                   if not (args.quick and not law(v['controller_type']).batched)}
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name, overrides in controllers.items():
        for inputs in ('physical', 'virtual'):
            label = f'{name} {inputs}'
            folder = args.out / label.replace(' ', '_').replace('+', '_')
            if folder.exists():
                shutil.rmtree(folder)  # this campaign's own bags from an earlier run: fly them again
            folder.mkdir()
            row = _law_row(label, folder, base, overrides, inputs, scenarios, nominal, cases, shaped_cases)
            rows.append(row)
            print(f"{label:24s} " + '  '.join(f'{k} {_cell(v)}' for k, v in row.items() if k != 'controller'),
                  flush=True)
    _write_table(rows, args.out)
    crashed = [r['controller'] for r in rows if r['touch-downs']]
    if crashed:
        print(f'touched the ground: {crashed}', file=sys.stderr)
        return 1
    return 0


def _law_row(label: str, folder: Path, base: dict, overrides: dict, inputs: str, scenarios: dict,
             nominal: list[int], cases: dict, shaped_cases: dict) -> dict:
    """One law in one input convention: the nominal scenarios, the disturbance cases and the shaped moves
    flown into folder, and the table's row."""
    nominal_params = params_file(base, {**overrides, **STEP}, {}, folder / 'params.yaml')
    runs = [fly(nominal_params, inputs, scenarios[n], folder / f'scenario{n}') for n in nominal]
    # a run that touched the ground stopped there: a failure, whatever its errors in cm say
    downs = [f"scenario {n}: {r['touchdown']['message']}" for n, r in zip(nominal, runs) if r['touchdown']]
    row = _nominal_row(label, runs, touched=bool(downs))
    for case, (number, sim) in cases.items():
        case_params = params_file(base, {**overrides, **STEP}, sim, folder / f'params_{number}_{len(sim)}.yaml')
        bag = folder / ('case_' + case.split()[0] + case.split()[1])
        r = fly(case_params, inputs, scenarios[number], bag)
        row[f'{case}: steady error cm'] = 'TOUCH-DOWN' if r['touchdown'] else \
            100 * _max(s['steady_state_error_m'] for s in r['segments'])
        if r['touchdown']:
            downs.append(f"{case}: {r['touchdown']['message']}")
    for case, (scenario, shaped) in shaped_cases.items():
        case_params = params_file(base, {**overrides, **shaped}, {}, folder / f'params_{scenario.name}.yaml')
        suite = load_suite_parameters(case_params, inputs)
        result = run_closed_loop(suite, scenario)
        write_run_bag(result, folder / f'shaped_{scenario.name}', suite_params_text(case_params, inputs))
        prefix = f'shaped {case}'
        for key, value in shaped_metrics(result, scenario, suite).items():
            row[f'{prefix}: {key}'] = 'TOUCH-DOWN' if result.touchdown else value
        if result.touchdown:
            downs.append(f'shaped {case}: {result.touchdown.describe()}')
    row['touch-downs'] = '; '.join(downs)
    return row


def _nominal_row(label: str, runs: list[dict], touched: bool) -> dict:
    """The nominal scenarios' columns of a law's row (the worst over the scenarios, or their sum)."""
    segs = [s for r in runs for s in r['segments']]
    row = {
        'controller': label,
        'settling s (max)': _max(s['settling_time_s'] for s in segs),
        'overshoot % (max)': _max(s['overshoot_percent'] for s in segs),
        'steady error cm (max)': 100 * _max(s['steady_state_error_m'] for s in segs),
        'peak swing rad': _max(s['peak_theta_rad'] for s in segs),
        'control energy': sum(r['control']['control_energy'] for r in runs),
        'peak f N': _max(r['control']['lift_force_n']['peak'] for r in runs),
        'peak tau N m': _max(r['control']['roll_torque_nm']['peak'] for r in runs),
        'saturated s': sum(r['control'].get('time_saturated_s', 0.0) for r in runs),
        'compute ms p50': float(np.median([r['solve_ms']['p50'] for r in runs])),
        'compute ms p99': _max(r['solve_ms']['p99'] for r in runs),
        'failed solves': sum(r['failed_solves'] for r in runs),
    }
    if touched:
        for key in ('settling s (max)', 'overshoot % (max)', 'steady error cm (max)'):
            row[key] = 'TOUCH-DOWN'
    return row


def _write_table(rows: list[dict], out: Path) -> None:
    keys = list(rows[0])
    lines = ['| ' + ' | '.join(keys) + ' |', '|' + '---|' * len(keys)]
    lines += ['| ' + ' | '.join(_cell(r[k]) for k in keys) + ' |' for r in rows]
    (out / 'table.md').write_text('\n'.join(lines) + '\n')
    (out / 'table.json').write_text(json.dumps(rows, indent=2))
    print('\n'.join(lines))
    print(f"table: {out / 'table.md'}")

if __name__ == '__main__':
    sys.exit(main())
