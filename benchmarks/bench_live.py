"""Live real-time loop figures (make bench): the suite as separate processes in real time for
60 s (BENCH_LIVE_SECONDS), setpoints changed by topic, figures read back from the recorded bag."""

from __future__ import annotations

import os
import signal
import sys
import tempfile
import time
from pathlib import Path


import bare_chain
import observers

from uav_payload_analysis.analysis import analyse_bag
from uav_payload_bringup.demo import User
from uav_payload_bringup.launcher import Suite, SuiteConfig
from uav_payload_core.config import DEFAULT_PARAMS_FILE as PARAMS
from uav_payload_core.config import load_suite_parameters
from uav_payload_core.contract import COMMAND, CONTROLLER_NODE, ESTIMATOR_NODE, MARKERS, SIM_NODE


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process (s), from /proc."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def failsafe_reaction_ms(suite: Suite, user: User) -> tuple[float | None, float | None]:
    """SIGKILL the estimator: wall times (ms) from the kill to the controller's last command and to the
    plant's entry into its own failsafe (the sim's diagnostics, published at each change of mode)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped

    commands, failsafe = [], []

    def on_diagnostics(msg):
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name.endswith(SIM_NODE) and values.get('mode') not in (None, 'external', 'handover'):
                failsafe.append(time.monotonic())

    user.node.create_subscription(WrenchStamped, COMMAND.name, lambda m: commands.append(time.monotonic()), 10)
    user.node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
    user.spin_for(0.3)
    failsafe.clear()
    suite.processes[ESTIMATOR_NODE].send_signal(signal.SIGKILL)
    killed = time.monotonic()
    end = killed + 5.0
    while time.monotonic() < end and not failsafe:
        user.spin_for(0.01)
    user.spin_for(0.2)
    last = max((t for t in commands if t > killed), default=None)
    return (None if last is None else 1e3 * (last - killed),
            1e3 * (failsafe[0] - killed) if failsafe else None)


def marker_rates(bag: Path) -> dict[str, float]:
    """Markers per second of each source in a bag (the sim's vehicle, the estimator's ghost, the controller's)."""
    from rosbags.typesys import Stores, get_typestore

    from uav_payload_core.bagread import iter_messages

    store = get_typestore(Stores.ROS2_JAZZY)
    times: dict[str, list[float]] = {}
    _, messages = iter_messages(bag)
    for raw in messages:
        if raw.topic.endswith(MARKERS.name):
            namespaces = {m.ns for m in store.deserialize_cdr(raw.data, raw.msgtype).markers}
            source = 'sim' if 'uav' in namespaces else 'estimator' if 'estimate/uav' in namespaces else 'controller'
            times.setdefault(source, []).append(raw.log_ns * 1e-9)
    return {k: (len(v) - 1) / (v[-1] - v[0]) for k, v in times.items() if len(v) > 1}


def live_run(tmp: Path, name: str, seconds: float, overrides: dict, *, composed: bool = False):
    """The suite in real time for `seconds`, setpoints changed by topic: (analysis, CPU share per process,
    wall seconds, bag)."""
    suite = Suite(SuiteConfig(PARAMS, bag_directory=tmp, bag_name=name, overrides=overrides, composed=composed),
                  log_dir=tmp / f'logs_{name}')
    suite.start()
    user = User('')
    try:
        if not user.wait_ready(60.0, lambda: not suite.dead()):
            raise SystemExit(f'error: the suite did not come up: {suite.dead()}')
        cpu0 = {n: cpu_seconds(p.pid) for n, p in suite.processes.items()}
        t0 = time.monotonic()
        targets = [(1.0, 2.0), (-1.0, 2.5), (0.0, 1.5)]
        k = 0
        while time.monotonic() - t0 < seconds:
            user.publish(*targets[k % len(targets)])
            k += 1
            user.spin_for(min(10.0, seconds - (time.monotonic() - t0)))
        wall = time.monotonic() - t0
        cpu = {n: (cpu_seconds(p.pid) - cpu0[n]) / wall for n, p in suite.processes.items()}
    finally:
        user.close()
        suite.stop()
    return analyse_bag(suite.bag_path), cpu, wall, suite.bag_path


def print_loop(title: str, result: dict, cpu: dict) -> None:
    loop = result['loop']
    print(title)
    sim = next(d for name, d in loop['diagnostics_last'].items() if name.endswith(SIM_NODE))
    print(f"  measurement-to-command latency at the plant (the sim's receive time - the step's stamp): "
          f"p50 {float(sim['command_latency_p50_ms']):.2f} ms, p99 {float(sim['command_latency_p99_ms']):.2f} ms, "
          f"max {float(sim['command_latency_max_ms']):.1f} ms ({sim['command_latency_count']} commands; goals p50 <= 1.5 ms, "
          f"p99 <= 3 ms)")
    steps = loop['topics']['command']['count']
    misses = {name.split(': ')[-1]: int(d['deadline_misses']) for name, d in loop['diagnostics_last'].items()
              if 'deadline_misses' in d}
    worst = max(misses.values()) if misses else 0
    print('  deadline misses per node: ' + ', '.join(f'{k} {v}' for k, v in sorted(misses.items()))
          + f' in {steps} steps (worst {100 * worst / max(steps, 1):.2f} % of steps)')
    for name, m in loop['topics'].items():
        print(f"  {name:15s} rate {m['rate_hz']:6.2f} Hz  period p50 {m['period_ms']['p50']:5.2f} ms  "
              f"jitter p99 {m['jitter_ms']['p99']:5.2f} ms  max period {m['period_ms']['max']:6.1f} ms  "
              f"gaps {m['gaps']}  missed steps {m['missed_steps']}")
    lat = loop['measurement_to_command_latency_ms']
    print(f"  at the recorder (its callback's time - stamp): p50 {lat['p50']:.2f} ms, p99 {lat['p99']:.2f} ms, "
          f"max {lat['max']:.1f} ms")
    for name, d in sorted(loop['diagnostics_last'].items()):
        if 'deadline_misses' in d:
            print(f"  {name}: deadline misses {d['deadline_misses']}, max period {d.get('max_period_ms', 'n/a')} ms")
    print('  CPU per process: ' + ', '.join(f'{n} {100 * c:.1f} %' for n, c in cpu.items()))


def main() -> int:
    seconds = float(os.environ.get('BENCH_LIVE_SECONDS', '60'))
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        chain = bare_chain.measure(min(seconds, 30.0))
        on, cpu_on, wall, bag_on = live_run(tmp, 'markers_on', seconds, {})
        rates = marker_rates(bag_on)
        off, cpu_off, _, _ = live_run(tmp, 'markers_off', seconds, {
            name: {'marker_rate_hz': 0.0} for name in (SIM_NODE, ESTIMATOR_NODE, CONTROLLER_NODE)})
        composed, cpu_composed, _, _ = live_run(tmp, 'composed', seconds, {}, composed=True)
        count = int(os.environ.get('BENCH_OBSERVERS', '20'))
        # 0: none (the smoke test of make test; tests/.../test_observers.py flies them there)
        observed = observers.fly_observed(tmp / 'observed', count) if count > 0 else None
        # the failsafe in a suite of its own, so that its hover tail stays out of the loop figures
        failsafe_suite = Suite(SuiteConfig(PARAMS, record=False), log_dir=tmp / 'logs_failsafe')
        failsafe_suite.start()
        user = User('')
        try:
            ready = user.wait_ready(60.0, lambda: not failsafe_suite.dead())
            last_command_ms, failsafe_ms = failsafe_reaction_ms(failsafe_suite, user) if ready else (None, None)
        finally:
            user.close()
            failsafe_suite.stop()
    print_loop(f'== live suite, real time, {wall:.0f} s, 4 processes (sim, estimator, controller, recorder), '
               f'markers at 30 Hz ==', on, cpu_on)
    print('  markers per second: ' + ', '.join(f'{k} {v:.1f}' for k, v in sorted(rates.items())))
    print_loop('== the same without markers (marker_rate_hz 0) ==', off, cpu_off)
    print_loop('== composed: sim, estimator and controller in one process on one executor (recorder apart), '
               'markers at 30 Hz ==', composed, cpu_composed)
    if observed is not None:
        observers.print_observed(observed)
    else:
        print('== observers: none joined (BENCH_OBSERVERS=0) ==')
    print(f'== the floor: the same three hops with no work (benchmarks/bare_chain.py, {chain[0]} messages) ==\n'
          f'  p50 {chain[1]:.2f} ms, p99 {chain[2]:.2f} ms, max {chain[3]:.1f} ms')
    timeouts = load_suite_parameters(PARAMS)
    print(f"== failsafe: the estimator SIGKILLed (estimate_timeout_s {timeouts.controller['estimate_timeout_s']} s, "
          f"estimate_loss_action {timeouts.controller['estimate_loss_action']}, "
          f"command_timeout_s {timeouts.sim['command_timeout_s']} s) ==")
    print('  controller: last command ' + (f'{last_command_ms:.1f} ms after the kill' if last_command_ms is not None
                                           else 'before the kill'))
    print(f'  plant: its own failsafe {failsafe_ms:.1f} ms after the kill' if failsafe_ms is not None
          else '  plant: no failsafe within 5 s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
