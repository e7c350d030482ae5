"""uav_payload_offline: fly setpoint scenarios through the offline closed loop (no middleware),
print the per-setpoint metrics and write each run as a bag.

    uav_payload_offline --scenario 5 --inputs physical --bag bags/scenario5
    uav_payload_offline --params-file my.yaml --scenario all --inputs virtual --bag bags/offline
    ros2 run uav_payload_offline offline --scenario 3

Exit code 0; 1 if a run crashed (touched the ground faster than crash_speed_m_s); 2 on bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uav_payload_core.bag import BagWriteError
from uav_payload_core.config import DEFAULT_PARAMS_FILE, DEFAULT_SCENARIOS_FILE, ConfigError, load_suite_parameters, \
    suite_params_text
from uav_payload_core.layout import INPUT_CONVENTIONS
from uav_payload_core.scenarios import load_scenarios

from .closed_loop import RunResult, run_closed_loop, segment_table, write_run_bag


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
    if result.touchdown is not None:
        print(f'  TOUCH-DOWN, {result.touchdown.describe()}; the plant stopped there')


def main(argv: list[str] | None = None) -> int:
    """Command line entry point."""
    parser = argparse.ArgumentParser(prog='uav_payload_offline', description=__doc__.split('\n\n')[0],
                                     epilog='settling: from which the distance to the setpoint stays within '
                                            'max(2 %% of the step, 1 cm), as in the analysis report')
    parser.add_argument('--params-file', type=Path, default=DEFAULT_PARAMS_FILE,
                        help="ROS 2 parameters file (default: the project's)")
    parser.add_argument('--scenarios-file', type=Path, default=DEFAULT_SCENARIOS_FILE,
                        help="scenario file (default: the project's, wherever the params file is)")
    parser.add_argument('--scenario', default='1', help="scenario number, or 'all'")
    parser.add_argument('--inputs', choices=INPUT_CONVENTIONS, default=None,
                        help='input convention (default: the params file)')
    parser.add_argument('--bag', default=None,
                        help="bag directory to write (with --scenario all: a folder of bags, one a scenario)")
    args = parser.parse_args(argv)
    try:
        suite = load_suite_parameters(args.params_file, args.inputs)
        scenarios = load_scenarios(args.scenarios_file)
        if args.scenario == 'all':
            chosen = list(scenarios.values())
        else:
            try:
                chosen = [scenarios[int(args.scenario)]]
            except (KeyError, ValueError):
                msg = f"no scenario {args.scenario!r} in {args.scenarios_file}; have {sorted(scenarios)} or 'all'"
                raise ConfigError(msg) from None
        params_text = suite_params_text(args.params_file, args.inputs)
        crashed = []
        for scenario in chosen:
            result = run_closed_loop(suite, scenario)
            _print_result(result)
            if result.touchdown is not None and result.touchdown.crashed:
                crashed.append(scenario.number)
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
    if crashed:
        print(f'crashed in scenario(s) {crashed}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
