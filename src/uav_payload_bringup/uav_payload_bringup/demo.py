"""The demo: the live suite as separate processes, driven through the six setpoint scenarios by
publishing on the setpoint topic (as a user would), recorded to a bag, then analysed.

    python -m uav_payload_bringup.demo [--hold 8] [--duration 60] [--lockstep]
    python -m uav_payload_bringup.demo --attach   # drive a suite that runs already (e.g. across hosts)
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from pathlib import Path

from uav_payload_analysis.cli import main as analyze_main
from uav_payload_core.config import DEFAULT_PARAMS_FILE, DEFAULT_SCENARIOS_FILE, ConfigError, load_suite_parameters
from uav_payload_core.contract import COMMAND, CONTROLLER_NODE, SETPOINT, STATE, WORLD_FRAME
from uav_payload_core.layout import Y, Z
from uav_payload_core.scenarios import load_scenarios
from uav_payload_ros.stalls import Stalls, StallWatch

from .launcher import LaunchError, SideNode, Suite, SuiteConfig, add_settings_argument
from .overrides import parse_settings

READY_TIMEOUT_S = 60.0


def setpoint_schedule(scenarios_file: Path) -> list[tuple[float, float]]:
    """Every scenario in order: to its initial position, then its setpoints; without immediate repeats.
    (The live suite flies them one after the other from wherever the last one ended: going to each
    scenario's start first keeps every move the one its scenario describes, e.g. not a 4 m lateral
    step from the descent's end at 1 m, 0.2 m above the ground with the payload.)"""
    schedule: list[tuple[float, float]] = []
    for number in sorted(scenarios := load_scenarios(scenarios_file)):
        scenario = scenarios[number]
        start = (scenario.initial_state[Y], scenario.initial_state[Z])
        for target in [start] + [(change.y_m, change.z_m) for change in scenario.setpoints]:
            if not schedule or schedule[-1] != target:
                schedule.append(target)
    return schedule


class User(SideNode):
    """Publishes setpoints and watches the state's stamps (simulated or wall time), as a user would."""

    def __init__(self, namespace: str) -> None:
        from geometry_msgs.msg import PointStamped, WrenchStamped
        from sensor_msgs.msg import JointState

        super().__init__('demo_user', namespace)
        self.PointStamped = PointStamped
        self.pub = self.node.create_publisher(PointStamped, SETPOINT.name, 10)
        self.stamp_s = None
        self.commands = 0
        self.last_state = None
        self.node.create_subscription(JointState, STATE.name, self._on_state, 10)
        self.node.create_subscription(WrenchStamped, COMMAND.name, self._on_command, 10)

    def _on_state(self, msg) -> None:
        self.stamp_s = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        self.last_state = dict(zip(msg.name, msg.position))

    def _on_command(self, msg) -> None:
        self.commands += 1

    def wait_ready(self, timeout_s: float, alive) -> bool:
        """Until commands flow and the controller (the setpoint topic's only subscriber) listens to setpoints."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and alive():
            self.spin_for(0.1)
            if (self.commands > 5 and self.pub.get_subscription_count() >= 1
                    and self.stamp_s is not None):
                return True
        return False

    def publish(self, y: float, z: float) -> None:
        msg = self.PointStamped()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.header.frame_id = WORLD_FRAME
        msg.point.y, msg.point.z = float(y), float(z)
        self.pub.publish(msg)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='demo', description=__doc__.split('\n\n')[0])
    parser.add_argument('--params-file', type=Path, default=DEFAULT_PARAMS_FILE)
    parser.add_argument('--scenarios-file', type=Path, default=DEFAULT_SCENARIOS_FILE,
                        help="setpoint scenarios (default: the project's)")
    parser.add_argument('--hold', type=float, default=8.0, help='seconds (of the suite clock) per setpoint')
    parser.add_argument('--duration', type=float, default=0.0, help='cut the demo short after this many seconds')
    parser.add_argument('--lockstep', action='store_true', help='simulated time, lockstep (deterministic)')
    parser.add_argument('--step', action='store_true',
                        help="step setpoints (the paper's law) instead of the shaped, swing-free references")
    parser.add_argument('--bag-directory', type=Path, default=Path('bags'))
    parser.add_argument('--out', type=Path, default=Path('out/demo'), help='folder for the analysis')
    parser.add_argument('--namespace', default='')
    parser.add_argument('--attach', action='store_true',
                        help='drive a suite that is running already (split across hosts, say): publish the '
                             'setpoints only; the bag and its analysis are on the recorder\'s host')
    add_settings_argument(parser)
    return parser


class _Interrupt:
    """Ctrl-C asks the demo to stop between two spins: the suite is stopped and its bag closed."""

    def __init__(self) -> None:
        self.asked = False
        signal.signal(signal.SIGINT, self._on_signal)

    def _on_signal(self, signum, frame) -> None:
        self.asked = True


def _fly(args, schedule, suite: Suite, interrupt: _Interrupt) -> dict[str, int]:
    """Publish each setpoint and hold it for args.hold s of the suite clock; returns the nodes that died
    ({name: exit code}, {'suite': -1} if it never came up), empty if none."""
    user = User(args.namespace)
    failed: dict[str, int] = {}
    t0 = time.monotonic()
    try:
        if not user.wait_ready(READY_TIMEOUT_S, lambda: not suite.dead() and not interrupt.asked):
            failed = suite.dead() or {'suite': -1}
            print(f'error: the suite did not come up ({failed})', file=sys.stderr)
        for i, (y, z) in enumerate(schedule):
            if interrupt.asked or failed:
                break
            user.publish(y, z)
            start_stamp = user.stamp_s
            print(f'[{time.monotonic() - t0:6.1f} s] setpoint {i + 1}/{len(schedule)}: y = {y:g} m, z = {z:g} m',
                  flush=True)
            while not interrupt.asked and user.stamp_s - start_stamp < args.hold:
                user.spin_for(0.2)
                if suite.dead():
                    failed = suite.dead()
                    break
                if args.duration and time.monotonic() - t0 >= args.duration:
                    interrupt.asked = True
            s = user.last_state or {}
            print(f"          reached y = {s.get('y', float('nan')):+.3f} m, z = {s.get('z', float('nan')):+.3f} m, "
                  f"theta = {s.get('theta', float('nan')):+.3f} rad", flush=True)
    finally:
        user.close()
    return failed


def main(argv: list[str] | None = None) -> int:
    """Command line entry point: 0 flown (and analysed), 1 a node died, 2 bad arguments or no suite."""
    args = _parser().parse_args(argv)
    try:
        schedule = setpoint_schedule(args.scenarios_file)
        flown = 'step' if args.step else load_suite_parameters(args.params_file).controller['reference_mode']
    except ConfigError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    if not args.params_file.is_file():
        print(f'error: no parameters file {args.params_file}', file=sys.stderr)
        return 2
    interrupt = _Interrupt()
    try:
        overrides = parse_settings(args.set)
    except ValueError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    if args.step:
        overrides.setdefault(CONTROLLER_NODE, {})['reference_mode'] = 'step'
    suite = Suite(SuiteConfig(args.params_file.resolve(), args.namespace, args.lockstep, True, args.bag_directory,
                              overrides=overrides), log_dir=args.out / 'logs')
    mode = ("step setpoints (the paper's law)" if flown == 'step' else
            "shaped references: swing-free moves with feedforward (--step: the paper's step setpoints)")
    print(f"demo: {len(schedule)} setpoints, {args.hold:g} s each ({'lockstep' if args.lockstep else 'real time'}), "
          f'{mode}; node logs in {args.out / "logs"}')
    machine = StallWatch().start()  # whether a failure was the machine's own (a VM's stall), not the suite's
    try:
        if not args.attach:
            suite.start()
    except LaunchError as exc:
        machine.stop()
        print(f'error: {exc}', file=sys.stderr)
        return 2
    try:
        failed = _fly(args, schedule, suite, interrupt)
    finally:
        codes = suite.stop()
        stalls = machine.stop()
    if args.attach:
        return 1 if failed else 0
    if failed:
        print(f'error: node(s) died: {failed}; exit codes {codes}', file=sys.stderr)
        return 1
    print(f'bag: {suite.bag_path}')
    print('analysing the bag (metrics, figures, animation, report) ...', flush=True)
    code = analyze_main([str(suite.bag_path), '--out', str(args.out)])
    if code:
        return code
    result = json.loads((args.out / 'metrics.json').read_text())
    return 0 if _loop_held(result, schedule, interrupt.asked, stalls) else 1


#: m: a setpoint counts as reached when its segment ends this close to it
REACHED_M = 0.05


def _loop_held(result: dict, schedule: list[tuple[float, float]], cut_short: bool, stalls: Stalls | None = None) -> bool:
    """Print whether the loop held: no failsafe entry, no filter restart (but where the whole machine
    stalled: stalls, from uav_payload_ros.stalls), every setpoint of the schedule acted on by the controller
    (a segment of the bag, from what it accepted) and reached within REACHED_M (cut short: those flown,
    the last one left out); False if not."""
    failures = result['loop']['failures']
    windows = result['loop'].get('failure_windows', [])
    machines = [w for w in windows if stalls is not None
                and stalls.explains(w['after_log_s'], w['by_log_s'])]
    segments = [((round(s['setpoint_y_m'], 6), round(s['setpoint_z_m'], 6)), s['final_error_m'])
                for s in result['segments']]
    acted = iter(yz for yz, _ in segments)
    unheard = [] if cut_short else [yz for yz in ((round(y, 6), round(z, 6)) for y, z in schedule)
                                    if yz not in acted]  # in order: each one after the one before
    missed = [yz for yz, error in segments[:-1 if cut_short else None] if not error < REACHED_M]
    print(f"loop: failsafe entries vehicle {failures['plant_failsafe_entries']}, controller "
          f"{failures['controller_failsafe_entries']}; filter restarts {failures['filter_restarts']}; "
          f"{len(segments)} setpoints acted on, {len(segments) - len(missed)} reached within {100 * REACHED_M:g} cm")
    if stalls is not None:
        print(f'{stalls.describe()}; of the loop\'s {len(windows)} failures, {len(machines)} in a stall of the '
              'machine itself (not the suite\'s: no scheduling inside a VM helps when the hypervisor stops it)')
    if len(windows) > len(machines) or (not windows and any(failures.values())) or unheard or missed:
        print(f'error: the loop did not hold: {failures}, setpoints never acted on {unheard}, not reached {missed}',
              file=sys.stderr)
        return False
    return True


if __name__ == '__main__':
    sys.exit(main())
