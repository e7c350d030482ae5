"""The suite as a user starts it, watched with the real ROS 2 command-line tools.

Four processes, each `ros2 run PACKAGE NODE --ros-args --params-file config/uav_payload.yaml`, with the
user's environment as it is (no ROS_* or Fast DDS variable exported: whatever this process had is
removed), then the ten ros2cli calls a user makes while the vehicle hovers, two seconds apart, each
timestamped. The figures come from the bag the recorder wrote: the nodes' own diagnostics (failsafe
entries, filter restarts, the sim's longest step period and skipped steps) and the gaps between the
states' arrival at the recorder.

    python benchmarks/ros2cli_user.py [--runs N] [--hogs K] [--daemon]       # the ten calls
    python benchmarks/ros2cli_user.py --case move|figure|oneshot [--runs N]

The other cases, each through ros2cli too: a swing-free 1 m move (`topic pub --once -w 1` of a setpoint:
peak swing, arrival, torque at its limit), a 130-point lemniscate (`topic pub --once -w 1` of a
trajectory: the UAV's RMS distance to the points at their times), and one-shot setpoints with -w 1 and
-w 2 alternating (how many the controller acted on).

It needs the real `ros2` on PATH (or in $ROS2_TOOLS_VENV/bin, or /tmp/ros2-tools/bin); without it, it
says so and exits 0 (make bench goes on).
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PARAMS = ROOT / 'config' / 'uav_payload.yaml'
SETUP = ROOT / 'ros2_ws' / 'install' / 'setup.bash'
#: What a user may have exported that the suite must not depend on: stripped from every child.
USER_EXPORTS = ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_STATIC_PEERS', 'ROS_LOCALHOST_ONLY', 'ROS_DOMAIN_ID',
                'FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE', 'RMW_IMPLEMENTATION',
                'UAV_PAYLOAD_FASTDDS_PROFILE', 'AMENT_PREFIX_PATH', 'COLCON_PREFIX_PATH', 'PYTHONPATH')
NODES = (('uav_payload_bringup', 'recorder_node'), ('uav_payload_estimation', 'estimator_node'),
         ('uav_payload_control', 'controller_node'), ('uav_payload_sim', 'sim_node'))
SETPOINT_TOPIC = '/uav_payload/setpoint'
#: The ten calls of the issue, in order: what a user types while the suite hovers.
CALLS: tuple[tuple[str, ...], ...] = (
    ('topic', 'echo', '--once', '/uav_payload/state'),
    ('param', 'get', '/controller_node', 'marker_rate_hz'),
    ('param', 'set', '/controller_node', 'marker_rate_hz', '30.0'),
    ('node', 'list'),
    ('topic', 'list'),
    ('topic', 'hz', '/uav_payload/state', '--window', '50'),
    ('topic', 'pub', '--once', '-w', '1', SETPOINT_TOPIC, 'geometry_msgs/msg/PointStamped',
     '{point: {y: 0.0, z: 1.0}}'),  # the setpoint it flies to already (initial_setpoint): the flight goes on
    ('service', 'list'),
    ('param', 'list', '/sim_node'),
    ('node', 'info', '/estimator_node'),
)
HZ_SECONDS = 3.0  # `ros2 topic hz` runs until stopped: a user watches it this long, then Ctrl-C


def ros2_command() -> str | None:
    """The real `ros2` (ros2cli), or None."""
    found = shutil.which('ros2')
    if found:
        return found
    for venv in (os.environ.get('ROS2_TOOLS_VENV', ''), '/tmp/ros2-tools'):
        candidate = Path(venv) / 'bin' / 'ros2'
        if venv and candidate.is_file():
            return str(candidate)
    return None


def user_environment(ros2: str) -> dict[str, str]:
    """A user's shell: nothing ROS exported, the ros2 tools on PATH (setup.bash is sourced per command)."""
    env = {k: v for k, v in os.environ.items() if k not in USER_EXPORTS}
    env['PATH'] = f'{Path(ros2).parent}:{env.get("PATH", "")}'
    env.pop('VIRTUAL_ENV', None)
    return env


def shell(command: str) -> list[str]:
    return ['bash', '-c', f'source {SETUP} && {command}']


def _hog() -> None:
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not main()'s: terminated, a hog just ends
    while True:
        pass


class UserSuite:
    """The four `ros2 run` processes, each in a shell of its own."""

    def __init__(self, ros2: str, tmp: Path, name: str) -> None:
        self.env = user_environment(ros2)
        self.tmp = tmp
        self.bag = tmp / 'bags' / name
        self.processes: dict[str, subprocess.Popen] = {}

    def start(self) -> None:
        for package, node in NODES:
            extra = (f' -p bag_directory:={self.bag.parent} -p bag_name:={self.bag.name} -p params_file:={PARAMS}'
                     if node == 'recorder_node' else '')
            log = (self.tmp / f'{node}.log').open('w')
            self.processes[node] = subprocess.Popen(
                shell(f'exec ros2 run {package} {node} --ros-args --params-file {PARAMS}{extra}'),
                env=self.env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True, cwd=self.tmp)

    def ros2(self, *args: str, seconds: float | None = None) -> tuple[float, float, int, str]:
        """One ros2cli call as a user makes it: (start, end wall-clock s, exit code, first output line)."""
        start = time.time()
        proc = subprocess.Popen(shell('exec ros2 ' + ' '.join(f"'{a}'" for a in args)), env=self.env,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
        try:
            out, _ = proc.communicate(timeout=seconds if seconds is not None else 30.0)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGINT)  # Ctrl-C, as a user ends `ros2 topic hz`
            try:
                out, _ = proc.communicate(timeout=10.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                out, _ = proc.communicate()
        lines = [line for line in (out or '').splitlines() if line.strip()]
        return start, time.time(), proc.returncode, lines[0][:80] if lines else ''

    def dead(self) -> dict[str, int]:
        return {n: p.returncode for n, p in self.processes.items() if p.poll() is not None}

    def stop(self) -> dict[str, int]:
        codes = {}
        for node in ('sim_node', 'controller_node', 'estimator_node', 'recorder_node'):
            proc = self.processes.get(node)
            if proc is None:
                continue
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
            try:
                codes[node] = proc.wait(timeout=15.0)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                codes[node] = proc.wait()
        return codes


def wait_hovering(suite: UserSuite, seconds: float) -> bool:
    """True once the recorder has opened its bag and the sim has said how it steps, within seconds."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if suite.dead():
            return False
        if any(suite.bag.glob('*.mcap')) and 'plant, realtime' in (suite.tmp / 'sim_node.log').read_text(errors='replace'):
            return True
        time.sleep(0.2)
    return False


def figures(bag: Path, calls: list[tuple[float, float, int, str]]) -> dict:
    """What the bag says of the loop while the calls ran."""
    import numpy as np

    from uav_payload_core.bagread import read_suite_topics

    topics = read_suite_topics(bag)
    first, final = calls[0][0] - 1.0, calls[-1][1] + 1.0
    # up to a second after the last call: after that the suite is stopped, the sim first, and the
    # controller's failsafe on the estimates that stop is not the calls'
    diagnostics = [r for r in topics['diagnostics'] if r.log_s <= final]

    def last(node: str) -> dict:
        rows = [r for r in diagnostics if r.name.endswith(node)]
        return rows[-1].values if rows else {}

    sim, estimator, controller = last('sim_node'), last('estimator_node'), last('controller_node')
    # when each count went up (the sim publishes its diagnostics at once on a change of mode)
    events = []
    for node, key in (('sim_node', 'failsafe_entries'), ('controller_node', 'failsafe_entries'),
                      ('estimator_node', 'filter_restarts'), ('sim_node', 'skipped_steps')):
        before = 0
        for row in (r for r in diagnostics if r.name.endswith(node)):
            value = int(row.values.get(key, 0))
            if value > before:
                events.append((row.log_s, f'{node} {key} {value}'))
            before = value
    log_s = topics['state'].log_s
    gaps = np.diff(log_s)
    inside = (log_s[1:] > first) & (log_s[1:] < final)
    if inside.any():
        worst = int(np.argmax(np.where(inside, gaps, 0.0)))
        events.append((float(log_s[worst + 1]), f'largest gap {1e3 * gaps[worst]:.1f} ms ends'))
    return {
        'plant_failsafe_entries': int(sim.get('failsafe_entries', -1)),
        'controller_failsafe_entries': int(controller.get('failsafe_entries', -1)),
        'filter_restarts': int(estimator.get('filter_restarts', -1)),
        'skipped_steps': int(sim.get('skipped_steps', -1)),
        'sim_max_period_ms': float(sim.get('max_period_ms', 'nan')),
        'largest_gap_ms': 1e3 * float(gaps[inside].max()) if inside.any() else float('nan'),
        'latency_p99_ms': float(sim.get('command_latency_p99_ms', 'nan')),
        'events': sorted(events),
        'calls_ok': sum(code == 0 or args_hz for (_, _, code, _), args_hz in
                        zip(calls, [c[:2] == ('topic', 'hz') for c in CALLS])),
    }


def one_run(ros2: str, tmp: Path, name: str, *, daemon: bool, pause_s: float = 2.0) -> dict:
    """The ten calls, pause_s apart, while the suite hovers; the ros2 daemon stopped first (the first call
    starts it, as on a user's fresh machine) or running."""
    subprocess.run(shell(f"ros2 daemon {'start' if daemon else 'stop'}"), env=user_environment(ros2),
                   capture_output=True, timeout=60)

    def fly(suite):
        calls = []
        for args in CALLS:
            calls.append(suite.ros2(*args, seconds=HZ_SECONDS if args[:2] == ('topic', 'hz') else None))
            time.sleep(pause_s)
        return calls

    from uav_payload_ros.stalls import StallWatch

    with StallWatch() as machine:  # the VM's own stalls, which no scheduling inside it can help
        calls, bag = user_run(ros2, tmp, name, fly)
    out = figures(bag, calls)
    out['calls'] = calls
    out['steal_ms'] = machine.stalls.steal_ms
    out['machine_stall_ms'] = machine.stalls.longest_ms()
    # each stall of the machine of 10 ms or more among the run's events, to set beside the gaps
    out['events'] = sorted(out['events'] + [(t, f'machine stalled {ms:.0f} ms') for t, ms in machine.stalls.late
                                            if ms >= 10.0])
    return out


def user_run(ros2: str, tmp: Path, name: str, fly) -> tuple[dict, Path]:
    """Start the suite as a user does, hover, call fly(suite) (the user's ros2cli calls), stop; returns
    (what fly returned, the bag)."""
    tmp.mkdir(parents=True, exist_ok=True)
    suite = UserSuite(ros2, tmp, name)
    suite.start()
    try:
        if not wait_hovering(suite, 60.0):
            msg = f'the suite did not come up: {suite.dead()}'
            raise RuntimeError(msg)
        time.sleep(4.0)
        out = fly(suite)
    finally:
        suite.stop()
    return out, suite.bag


def pub_once(suite: UserSuite, topic: str, msgtype: str, text: str, waits: int = 1) -> int:
    """`ros2 topic pub --once -w waits`: its exit code."""
    return suite.ros2('topic', 'pub', '--once', '-w', str(waits), topic, msgtype, text)[2]


def move_case(ros2: str, tmp: Path, name: str) -> dict:
    """The swing-free 1 m move set through ros2cli, from hover at (0, 1) to (1, 1)."""
    from uav_payload_analysis.analysis import analyse_bag

    def fly(suite):
        sent = time.time()
        code = pub_once(suite, SETPOINT_TOPIC, 'geometry_msgs/msg/PointStamped',
                        '{header: {frame_id: world}, point: {y: 1.0, z: 1.0}}')
        time.sleep(8.0)
        return sent, code

    (sent, code), bag = user_run(ros2, tmp, name, fly)
    result = analyse_bag(bag)
    moves = [m for m in result['moves'] if abs(m['end_yz_m'][0] - 1.0) < 1e-3]
    move = moves[0] if moves else {}
    sim = next((d for name, d in result['loop']['diagnostics_last'].items() if name.endswith('sim_node')), {})
    return {'pub_code': code, 'peak_swing_rad': move.get('peak_swing_rad', float('nan')),
            'arrival_s': move.get('arrival_s', float('nan')),
            'time_saturated_s': result['control']['time_saturated_s'],
            'torque_peak_nm': result['control']['roll_torque_nm']['peak'],
            'sim_max_period_ms': float(sim.get('max_period_ms', 'nan')),
            'latency_p99_ms': float(sim.get('command_latency_p99_ms', 'nan')), **result['loop']['failures']}


#: The payload's lemniscate of `make compare` (2 m x 1 m, 10 s period), once: 130 points 0.1 s apart
FIGURE = dict(width_m=2.0, height_m=1.0, period_s=10.0, periods=1, center=(0.0, 1.5), ramp_s=3.0, spacing_s=0.1)
LINK_M = 0.8  # config/uav_payload.yaml's l


def figure_case(ros2: str, tmp: Path, name: str) -> dict:
    """The payload's lemniscate, set up and sent through ros2cli as make compare flies it: `param set` of
    the reference's target (the payload) and acceleration limit, a setpoint to its centre, then the 130
    points by `topic pub --once -w 1`. The payload's RMS distance to the points at their times, from the
    step the controller started the trajectory at."""
    import numpy as np

    from uav_payload_analysis.analysis import analyse_bag
    from uav_payload_core.bag import TYPESTORE
    from uav_payload_core.bagread import iter_messages, read_suite_topics
    from uav_payload_core.scenarios import lemniscate

    times, points = lemniscate(**FIGURE)
    text = '{joint_names: [y, z], points: [' + ', '.join(
        f'{{positions: [{y:.6f}, {z:.6f}], time_from_start: {{sec: {int(t)}, nanosec: {int(round((t % 1) * 1e9))}}}}}'
        for t, (y, z) in zip(times, points)) + ']}'

    def fly(suite):
        codes = [suite.ros2('param', 'set', '/controller_node', 'reference_target', 'payload')[2],
                 suite.ros2('param', 'set', '/controller_node', 'reference_max_acceleration_m_s2', '1.0')[2],
                 pub_once(suite, SETPOINT_TOPIC, 'geometry_msgs/msg/PointStamped',
                          f'{{point: {{y: {FIGURE["center"][0]}, z: {FIGURE["center"][1]}}}}}')]
        time.sleep(7.0)
        codes.append(pub_once(suite, '/uav_payload/trajectory', 'trajectory_msgs/msg/JointTrajectory', text))
        time.sleep(times[-1] + 3.0)
        return codes

    codes, bag = user_run(ros2, tmp, name, fly)
    accepted = [TYPESTORE.deserialize_cdr(raw.data, raw.msgtype) for raw in iter_messages(bag)[1]
                if raw.topic.endswith('accepted_trajectory')]
    out = {'codes': codes, 'points': len(times), 'accepted': len(accepted), 'rms_m': float('nan'),
           **analyse_bag(bag)['loop']['failures']}
    if accepted:
        start = accepted[-1].header.stamp.sec + 1e-9 * accepted[-1].header.stamp.nanosec
        state = read_suite_topics(bag)['state']
        k = np.minimum(np.searchsorted(state.stamp_s, start + np.array(times) - 1e-6), len(state.stamp_s) - 1)
        y, z, theta = state.position[k, 0], state.position[k, 1], state.position[k, 2]
        payload = np.column_stack([y + LINK_M * np.sin(theta), z - LINK_M * np.cos(theta)])
        out['rms_m'] = float(np.sqrt(np.mean(np.sum((payload - np.array(points)) ** 2, axis=1))))
    return out


def oneshot_case(ros2: str, tmp: Path, name: str, shots: int) -> dict:
    """shots one-shot setpoints through ros2cli, -w 1 and -w 2 in turn, between two points: how many the
    controller acted on (accepted_setpoint in the bag)."""
    import numpy as np

    from uav_payload_core.bagread import read_suite_topics

    targets = [(0.3 * ((k % 2) * 2 - 1), 1.2) for k in range(shots)]

    def fly(suite):
        codes = []
        for k, (y, z) in enumerate(targets):
            codes.append(pub_once(suite, SETPOINT_TOPIC, 'geometry_msgs/msg/PointStamped',
                                  f'{{point: {{y: {y}, z: {z}}}}}', waits=1 + k % 2))
            time.sleep(0.5)
        return codes

    codes, bag = user_run(ros2, tmp, name, fly)
    accepted = [tuple(np.round(v, 6)) for v in read_suite_topics(bag)['accepted_setpoint'].yz][1:]
    acted = {1: 0, 2: 0}
    it = iter(accepted)
    for k, yz in enumerate(targets):
        if yz in it:
            acted[1 + k % 2] += 1
    return {'pub_codes': codes, 'acted_w1': acted[1], 'acted_w2': acted[2], 'sent_each': shots // 2}


def clean(result: dict) -> bool:
    return (result['plant_failsafe_entries'] == 0 and result['controller_failsafe_entries'] == 0
            and result['filter_restarts'] == 0 and result['skipped_steps'] == 0 and result['largest_gap_ms'] <= 30.0)


#: case -> (fly one run, its line, whether it met the goal, (what it is, the goal))
FLIGHTS = {
    'move': (move_case,
             lambda r: (f"peak swing {r['peak_swing_rad']:.3f} rad, arrival {r['arrival_s']:.2f} s, time at a limit "
                        f"{r['time_saturated_s']:.2f} s, peak torque {r['torque_peak_nm']:.2f} N m, sim max period "
                        f"{r['sim_max_period_ms']:.1f} ms, p99 latency {r['latency_p99_ms']:.2f} ms"),
             lambda r: r['peak_swing_rad'] <= 0.06 and r['arrival_s'] <= 3.5 and r['time_saturated_s'] == 0.0,
             ('the swing-free 1 m move set by `ros2 topic pub --once -w 1`',
              'with swing <= 0.06 rad, arrival <= 3.5 s and the torque never at its limit')),
    'figure': (figure_case,
               lambda r: f"{r['points']} points, accepted {r['accepted']}, RMS {100 * r['rms_m']:.2f} cm",
               lambda r: r['accepted'] == 1 and r['rms_m'] <= 0.01,
               ("the payload's 130-point lemniscate by `ros2 topic pub --once -w 1`", 'within 1 cm RMS')),
}


def calls_case(ros2: str, tmp: Path, runs: int, daemon: bool, verbose: bool) -> list[dict]:
    results = []
    for k in range(runs):
        result = one_run(ros2, tmp / f'calls{k}', f'run{k}', daemon=daemon)
        results.append(result)
        print(f"  run {k + 1}: failsafe plant {result['plant_failsafe_entries']} controller "
              f"{result['controller_failsafe_entries']}, filter restarts {result['filter_restarts']}, "
              f"skipped steps {result['skipped_steps']}, largest gap {result['largest_gap_ms']:.1f} ms, "
              f"sim max period {result['sim_max_period_ms']:.1f} ms, p99 latency "
              f"{result['latency_p99_ms']:.2f} ms, calls ok {result['calls_ok']}/10, steal {result['steal_ms']:.0f} ms, "
              f"longest machine stall {result['machine_stall_ms']:.0f} ms",
              flush=True)
        if verbose or not clean(result):
            for (start, end, code, line), call in zip(result['calls'], CALLS):
                print(f"      {start % 1000:8.2f}-{end % 1000:8.2f} rc {code} ros2 {' '.join(call[:3])}: {line}")
            for at, what in result['events']:
                print(f"      {at % 1000:8.2f} {what}")
    return results


def _interrupted(signum, frame) -> None:
    raise KeyboardInterrupt  # SIGTERM as Ctrl-C: the suite of the run under way is stopped on the way out


def main(argv: list[str] | None = None) -> int:
    signal.signal(signal.SIGTERM, _interrupted)
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--case', choices=('calls', 'move', 'figure', 'oneshot'), default='calls')
    parser.add_argument('--runs', type=int, default=20)
    parser.add_argument('--hogs', type=int, default=0, help='CPU hogs beside the suite')
    parser.add_argument('--daemon', action='store_true', help='the ros2 daemon running (started before)')
    parser.add_argument('--verbose', action='store_true')
    args = parser.parse_args(argv)
    ros2 = ros2_command()
    if ros2 is None:
        print(f'== ros2cli {args.case}: the real `ros2` is not on PATH (nor in $ROS2_TOOLS_VENV/bin): skipped ==')
        return 0
    hogs = [multiprocessing.Process(target=_hog, daemon=True) for _ in range(args.hogs)]
    for hog in hogs:
        hog.start()
    env = user_environment(ros2)
    subprocess.run(shell(f"ros2 daemon {'start' if args.daemon else 'stop'}"), env=env, capture_output=True,
                   timeout=60)
    where = f"{args.hogs} CPU hogs, daemon {'running' if args.daemon else 'stopped at the start'}"
    try:
        with tempfile.TemporaryDirectory(prefix='uav_payload_ros2cli_') as tmp:
            tmp = Path(tmp)
            if args.case == 'calls':
                results = calls_case(ros2, tmp, args.runs, args.daemon, args.verbose)
                good = sum(clean(r) for r in results)
                print(f"== ros2cli ({ros2}): the ten calls, {args.runs} runs, {where}: {good} of {len(results)} "
                      f"clean (0 failsafe entries, 0 filter restarts, 0 skipped steps, gaps <= 30 ms); largest gap "
                      f"{max(r['largest_gap_ms'] for r in results):.1f} ms, p99 latency up to "
                      f"{max(r['latency_p99_ms'] for r in results):.2f} ms ==")
            elif args.case in FLIGHTS:
                fly, line, ok, goal = FLIGHTS[args.case]
                rows = [fly(ros2, tmp / f'{args.case}{k}', f'{args.case}{k}') for k in range(args.runs)]
                for k, r in enumerate(rows):
                    print(f'  {args.case} {k + 1}: {line(r)}, failsafe entries '
                          f"{r['plant_failsafe_entries'] + r['controller_failsafe_entries']}", flush=True)
                print(f'== ros2cli: {goal[0]}, {where}: {sum(map(ok, rows))} of {len(rows)} {goal[1]} ==')
            else:
                r = oneshot_case(ros2, tmp / 'oneshot', 'oneshot', 2 * args.runs)
                print(f"== ros2cli: one-shot setpoints, {where}: `-w 1` acted on {r['acted_w1']} of {r['sent_each']}, "
                      f"`-w 2` {r['acted_w2']} of {r['sent_each']} ==")
    finally:
        for hog in hogs:
            hog.terminate()
    return 0


if __name__ == '__main__':
    sys.exit(main())
