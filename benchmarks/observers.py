"""Observers that join the domain while the suite flies and leave again, as a user's tools do: each is
a process of its own with its own participant, doing what `ros2 topic echo`, `ros2 param get/set`,
`ros2 topic pub --once`, `ros2 node list`, `ros2 topic hz` and a second recorder do: the real ros2cli
where `ros2` is found, else rclpy roles that make the same calls. Used by make bench (20 of them) and by a
test (a few).

    python benchmarks/observers.py --role echo
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: The observers in the order they join: every kind, then again.
KINDS = ('echo', 'param_get', 'param_set', 'pub', 'node_list', 'hz', 'recorder')
TIMEOUT_S = 20.0


def role(kind: str, namespace: str = '') -> int:
    """Join, do what the tool does, leave. Prints one line: the kind and what it saw."""
    import rclpy
    from rclpy.node import Node

    act = {'echo': _watch_topic, 'hz': _watch_topic, 'param_get': _get_or_set, 'param_set': _get_or_set,
           'pub': _publish_setpoint, 'node_list': _list_nodes}.get(kind)
    if act is None:
        msg = f'unknown observer {kind!r}; have {KINDS}'
        raise SystemExit(msg)
    rclpy.init()
    node = Node(f'observer_{kind}_{os.getpid()}', namespace=namespace or None)
    end = time.monotonic() + TIMEOUT_S

    def spin_until(done) -> bool:
        while time.monotonic() < end and not done():
            rclpy.spin_once(node, timeout_sec=0.02)
        return done()

    try:
        ok, what = act(kind, node, spin_until)
        print(f'{kind} {"ok" if ok else "FAILED"} {what}', flush=True)
        return 0 if ok else 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _watch_topic(kind: str, node, spin_until) -> tuple[bool, str]:
    """`ros2 topic echo` (10 states) or `ros2 topic hz` (100 measurements)."""
    from sensor_msgs.msg import JointState

    from uav_payload_core.contract import MEASUREMENT, STATE

    seen = []
    topic = STATE.name if kind == 'echo' else MEASUREMENT.name
    node.create_subscription(JointState, topic, lambda m: seen.append(time.monotonic()), 10)
    ok = spin_until(lambda: len(seen) >= (10 if kind == 'echo' else 100))
    rate = f', {(len(seen) - 1) / (seen[-1] - seen[0]):.1f} Hz' if kind == 'hz' and ok else ''
    return ok, f'{len(seen)} messages{rate}'


def _get_or_set(kind: str, node, spin_until) -> tuple[bool, str]:
    """`ros2 param get` of the controller's marker_rate_hz, or `ros2 param set` of it to the value it has."""
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    from uav_payload_core.contract import CONTROLLER_NODE

    client = AsyncParameterClient(node, CONTROLLER_NODE)
    ok = client.wait_for_services(TIMEOUT_S)
    future = client.get_parameters(['marker_rate_hz'])
    ok = ok and spin_until(future.done)
    value = future.result().values[0].double_value if ok else None
    if kind == 'param_set' and ok:
        # the value it has: a real set, validated and applied by the node, that changes nothing
        future = client.set_parameters([Parameter('marker_rate_hz', value=value)])
        ok = spin_until(future.done) and all(r.successful for r in future.result().results)
    return ok, f'marker_rate_hz {value}'


def _publish_setpoint(kind: str, node, spin_until) -> tuple[bool, str]:
    """`ros2 topic pub --once`: the setpoint the suite flies to already, so the flight does not change."""
    from geometry_msgs.msg import PointStamped

    from uav_payload_core.config import DEFAULT_PARAMS_FILE, load_suite_parameters
    from uav_payload_core.contract import SETPOINT

    setpoint = load_suite_parameters(DEFAULT_PARAMS_FILE).controller['initial_setpoint']
    pub = node.create_publisher(PointStamped, SETPOINT.name, 10)
    ok = spin_until(lambda: pub.get_subscription_count() > 0)
    msg = PointStamped()
    msg.point.y, msg.point.z = (float(v) for v in setpoint)
    pub.publish(msg)
    return ok, f'setpoint {tuple(setpoint)}'


def _list_nodes(kind: str, node, spin_until) -> tuple[bool, str]:
    """`ros2 node list`, until the controller is in it."""
    from uav_payload_core.contract import CONTROLLER_NODE

    ok = spin_until(lambda: CONTROLLER_NODE in node.get_node_names())
    return ok, ' '.join(sorted(n for n in node.get_node_names() if not n.startswith('observer_')))


def _recorder(seconds: float) -> int:
    """A second recorder: the project's recorder node with a bag of its own, for a few seconds."""
    with tempfile.TemporaryDirectory() as tmp:
        proc = subprocess.Popen([sys.executable, '-m', 'uav_payload_bringup.recorder_node', '--ros-args',
                                 '-p', f'bag_directory:={tmp}', '-p', 'bag_name:=second'],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(seconds)
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=30)
        ok = code == 0 and (Path(tmp) / 'second' / 'metadata.yaml').exists()
        print(f'recorder {"ok" if ok else "FAILED"} exit {code}', flush=True)
        return 0 if ok else 1


#: The real ros2cli's call for each kind (the second recorder is the project's own): without the daemon,
#: which would outlive the run; `topic hz` is stopped after HZ_S, as a user stops it with Ctrl-C. The echo
#: names its type: without the daemon, ros2cli looks the type up after 0.5 s of discovery (--spin-time) and
#: exits with 'Could not determine the type' where that was too short (a busy machine: a fresh clone's CI).
ROS2_CALLS = {
    'echo': ('topic', 'echo', '--once', '--no-daemon', '/uav_payload/state', 'sensor_msgs/msg/JointState'),
    'param_get': ('param', 'get', '--no-daemon', '/controller_node', 'marker_rate_hz'),
    'param_set': ('param', 'set', '--no-daemon', '/controller_node', 'marker_rate_hz', '30.0'),
    'pub': ('topic', 'pub', '--once', '-w', '1', '/uav_payload/setpoint', 'geometry_msgs/msg/PointStamped',
            '{point: {y: 0.0, z: 1.0}}'),  # the initial setpoint: the flight does not change
    'node_list': ('node', 'list', '--no-daemon'),
    'hz': ('topic', 'hz', '/uav_payload/measurement'),
}
HZ_S = 3.0


def ros2_tools() -> str | None:
    """The real `ros2` (ros2cli_user.ros2_command), or None: then the observers are this file's rclpy roles."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from ros2cli_user import ros2_command

    return ros2_command()


def _observe(kind: str, ros2: str | None) -> bool:
    """One observer joins, does its job and leaves: True if it did its job."""
    if ros2 is None or kind not in ROS2_CALLS:
        command = [sys.executable, os.path.abspath(__file__), '--role', kind]
        return subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT_S + 30).returncode == 0
    env = {**os.environ, 'PATH': f'{os.path.dirname(ros2)}:{os.environ.get("PATH", "")}'}
    proc = subprocess.Popen([ros2, *ROS2_CALLS[kind]], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env)
    try:
        out, _ = proc.communicate(timeout=HZ_S if kind == 'hz' else TIMEOUT_S)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=10.0)
        return kind == 'hz' and 'average rate' in out
    return proc.returncode == 0


def join_and_leave(count: int, pause_s: float = 1.0) -> list[tuple[str, float, float, bool]]:
    """count observers one after another (KINDS in turn), pause_s apart: (kind, start, end, ok) each,
    wall-clock times (s, the bags' log time). They run with the environment of this process (a user's
    defaults): the real ros2cli where `ros2` is found (ros2_tools), else this file's rclpy stand-ins."""
    ros2 = ros2_tools()
    print(f'observers: the real ros2cli ({ros2})' if ros2 else
          'observers: rclpy stand-ins (the real `ros2` is not on PATH)', flush=True)
    out = []
    for k in range(count):
        kind = KINDS[k % len(KINDS)]
        start = time.time()
        ok = _observe(kind, ros2)
        out.append((kind, start, time.time(), ok))
        time.sleep(pause_s)
    return out


def fly_observed(tmp: Path, count: int, pause_s: float = 1.0) -> dict:
    """The suite flying at hover in real time (the launcher's settings, recorded) while count observers
    join and leave: the figures that say whether they disturbed it, from the nodes' own diagnostics
    and the bag."""
    from uav_payload_bringup.demo import User
    from uav_payload_bringup.launcher import Suite, SuiteConfig
    from uav_payload_core.config import DEFAULT_PARAMS_FILE

    suite = Suite(SuiteConfig(DEFAULT_PARAMS_FILE, bag_directory=tmp, bag_name='observed'), log_dir=tmp / 'logs')
    suite.start()
    user = User('')
    try:
        if not user.wait_ready(60.0, lambda: not suite.dead()):
            msg = f'the suite did not come up: {suite.dead()}'
            raise RuntimeError(msg)
        user.spin_for(3.0)  # past the estimator's start-up transient
        observers = join_and_leave(count, pause_s)
        user.spin_for(1.0)
        observed_until = time.time()  # what the nodes report after this is their shutdown
    finally:
        user.close()
        codes = suite.stop()
    return _observed_figures(suite.bag_path, observers, observed_until, codes)


def _observed_figures(bag_path: Path, observers: list, observed_until: float, codes: dict) -> dict:
    """fly_observed's figures from the bag: the nodes' counts up to observed_until, the steps' gaps with
    and without an observer there."""
    import numpy as np

    from uav_payload_analysis.analysis import analyse_bag, loop_failure_windows
    from uav_payload_core.bagread import read_suite_topics

    result = analyse_bag(bag_path)
    bag = read_suite_topics(bag_path)
    last = {r.name: r.values for r in bag['diagnostics'] if r.log_s <= observed_until}

    def of(node: str) -> dict:
        return next((d for name, d in last.items() if name.endswith(node)), {})

    sim, estimator, controller = of('sim_node'), of('estimator_node'), of('controller_node')
    topics = result['loop']['topics']
    # the steps' arrival at the recorder: the longest gap while an observer was there, and elsewhere
    # (the machine's own hiccups, which have nothing to do with the observers)
    log_s = bag['state'].log_s
    gaps, at = np.diff(log_s), log_s[1:]
    during = np.zeros(len(gaps), dtype=bool)
    for _, start, end, _ in observers:
        during |= (at > start - 0.5) & (at < end + 0.5)
    settled = at > observers[0][1] - 2.0
    return {
        'observers': observers, 'exit_codes': codes,
        'sim_max_period_ms': float(sim.get('max_period_ms', 'nan')),
        'skipped_steps': int(sim.get('skipped_steps', -1)),
        'plant_failsafe_entries': int(sim.get('failsafe_entries', -1)),
        'controller_failsafe_entries': int(controller.get('failsafe_entries', -1)),
        'filter_restarts': int(estimator.get('filter_restarts', -1)),
        'missed_steps': {name: m['missed_steps'] for name, m in topics.items()},
        'latency_p50_ms': float(sim.get('command_latency_p50_ms', 'nan')),
        'latency_p99_ms': float(sim.get('command_latency_p99_ms', 'nan')),
        'modes': [c['mode'] for c in result.get('flight_modes', {}).get('changes', [])],
        'failure_windows': loop_failure_windows([r for r in bag['diagnostics'] if r.log_s <= observed_until],
                                                bag['state']),
        'observed_s': (observers[0][1] - 3.0, observed_until),
        'step_gap_with_observers_ms': 1e3 * float(gaps[during].max()) if during.any() else float('nan'),
        'step_gap_without_observers_ms': 1e3 * float(gaps[settled & ~during].max())
        if (settled & ~during).any() else float('nan'),
    }


def print_observed(observed: dict) -> None:
    """The figures of fly_observed, as `make bench` prints them."""
    joined = observed['observers']
    print(f"== {len(joined)} observers joined and left one after another while the suite hovered "
          f"({', '.join(sorted({k for k, *_ in joined}))}; each a process of its own) ==")
    print(f"  observers that did their job: {sum(ok for *_, ok in joined)} of {len(joined)}")
    print(f"  sim: longest step period {observed['sim_max_period_ms']:.1f} ms, skipped steps "
          f"{observed['skipped_steps']}; failsafe entries: plant {observed['plant_failsafe_entries']}, "
          f"controller {observed['controller_failsafe_entries']}; filter restarts {observed['filter_restarts']}")
    print(f"  missed steps in the bag: {observed['missed_steps']}")
    print(f"  longest gap between steps at the recorder: {observed['step_gap_with_observers_ms']:.1f} ms while an "
          f"observer was joining or there, {observed['step_gap_without_observers_ms']:.1f} ms in between")
    print(f"  latency at the plant: p50 {observed['latency_p50_ms']:.2f} ms, p99 {observed['latency_p99_ms']:.2f} ms")


if __name__ == '__main__':
    # python benchmarks/observers.py [N]: the observer part of `make bench` alone (N observers, default 20)
    if len(sys.argv) == 3 and sys.argv[1] == '--role':
        sys.exit(_recorder(2.0) if sys.argv[2] == 'recorder' else role(sys.argv[2]))
    if len(sys.argv) <= 2 and all(a.isdigit() for a in sys.argv[1:]):
        with tempfile.TemporaryDirectory() as tmp:
            print_observed(fly_observed(Path(tmp) / 'observed', int(sys.argv[1]) if len(sys.argv) == 2 else 20))
        sys.exit(0)
    sys.exit(__doc__)
