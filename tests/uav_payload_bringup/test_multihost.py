"""The suite split across two hosts (network namespaces joined by a veth pair, made here): the sim and
the recorder on the ground, the estimator and the controller on the vehicle, discovery as the README
tells a user to set it up. It flies at 100 Hz, rides out link outages on the vehicle's failsafe and
recovers by itself, and picks up a node that was killed and started again on either side.

Needs root for the namespaces; without it these tests skip and say why."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from uav_payload_analysis.analysis import analyse_bag
from uav_payload_bringup.launcher import Suite, SuiteConfig
from uav_payload_core.bagread import read_suite_topics
from uav_payload_core.config import load_suite_parameters
from uav_payload_core.contract import CONTROLLER_NODE, ESTIMATOR_NODE, RECORDER_NODE, SIM_NODE

from .hosts import GROUND, VEHICLE, HostsUnavailable, TwoHosts

REPO = Path(__file__).resolve().parents[2]
PARAMS_FILE = REPO / 'config' / 'uav_payload.yaml'
PARAMS = load_suite_parameters(PARAMS_FILE)
TS = PARAMS.sim['Ts']
COMMAND_TIMEOUT_S = PARAMS.sim['command_timeout_s']
ESTIMATE_TIMEOUT_S = PARAMS.controller['estimate_timeout_s']
PREDICTION_S = PARAMS.estimator['max_prediction_steps'] * TS
#: How far the vehicle may move from where it was when the link went down, until it is back under
#: the external controller and settled (m), stated in the README: the last command is held for
#: command_timeout_s, and at hover its roll torque chatters up to 0.7 N m, which costs 13 cm (plant model)
HOLD_DISTANCE_M = 0.15
#: How soon after the link comes back the plant is handed back to the external controller (s).
RECOVERY_S = 2.0
#: Slack on the timeouts for the time a process takes to notice (its next step or timer tick, s).
NOTICE_S = 0.03
LOG_TIME = re.compile(r'^\[(\w+)\] \[(\d+\.\d+)\] \[(\w+)\]: (.*)$')
_tag = [0]


@pytest.fixture
def hosts():
    _tag[0] += 1
    pair = TwoHosts(_tag[0] + 17)
    try:
        pair.create()
    except HostsUnavailable as exc:
        print(f'SKIPPED multi-host test: {exc}', file=sys.stderr)
        pytest.skip(f'cannot make network namespaces: {exc}')
    yield pair
    pair.destroy()


def split_suite(hosts: TwoHosts, tmp: Path, overrides: dict | None = None) -> tuple[Suite, Suite]:
    """The vehicle's share (estimator, controller) and the ground's (sim, recorder), started in that order."""
    suites = []
    for host, nodes in ((VEHICLE, (ESTIMATOR_NODE, CONTROLLER_NODE)), (GROUND, (SIM_NODE, RECORDER_NODE))):
        config = SuiteConfig(PARAMS_FILE, bag_directory=tmp, bag_name='split', overrides=overrides or {},
                             nodes=nodes, prefix=hosts.prefix(host))
        suite = Suite(config, log_dir=tmp / f'logs_{host}')
        suite.env = hosts.env(host)
        suite.start()
        suites.append(suite)
    return suites[0], suites[1]


def stop(*suites: Suite) -> None:
    for suite in reversed(suites):  # the ground first: the sim stops stepping, the recorder closes the bag
        suite.stop()


def log_lines(path: Path, node: str) -> list[tuple[float, str, str]]:
    """(wall time s, level, text) of a node's log."""
    out = []
    for line in path.read_text().splitlines():
        m = LOG_TIME.match(line)
        if m and m.group(3) == node:
            out.append((float(m.group(2)), m.group(1), m.group(4)))
    return out


def wait_for_line(path: Path, node: str, text: str, timeout_s: float, after: float = 0.0) -> float:
    """The wall time of the first log line of node containing text after `after`; fails after timeout_s."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if path.exists():
            for t, _, line in log_lines(path, node):
                if t > after and text in line:
                    return t
        time.sleep(0.1)
    pytest.fail(f'{node} never logged {text!r} within {timeout_s} s:\n{path.read_text() if path.exists() else ""}')


def sim_modes(bag: Path) -> list[tuple[float, str, int]]:
    """(log time s, mode, level) of every sim diagnostics record (one at each change of mode)."""
    records = read_suite_topics(bag)['diagnostics']
    return [(r.log_s, r.values.get('mode', ''), r.level) for r in records if r.name.endswith(SIM_NODE)]


@pytest.mark.slow
def test_the_split_suite_flies_the_scenarios_at_100_hz(hosts, tmp_path):
    vehicle, ground = split_suite(hosts, tmp_path)
    try:
        # the user on the ground station drives it through the scenarios' setpoints
        player = subprocess.run([*hosts.prefix(GROUND), sys.executable, '-m', 'uav_payload_bringup.demo', '--attach',
                                 '--hold', '2'], env=hosts.env(GROUND), capture_output=True, text=True, timeout=180)
        assert player.returncode == 0, player.stdout + player.stderr
        assert not vehicle.dead() and not ground.dead()
    finally:
        stop(vehicle, ground)
    result = analyse_bag(ground.bag_path)
    topics = result['loop']['topics']
    for key in ('state', 'measurement', 'state_estimate', 'command'):
        # split across the namespaces, the ground side stalled once for 130-170 ms in 2 of 4 runs of
        # 50 s (never seen on one host): the estimator restarts and warms up (0.37 s without estimates);
        # allow 1 % of the steps, no more
        assert topics[key]['missed_steps'] <= 0.01 * topics[key]['count'], (key, topics[key])
        assert topics[key]['rate_hz'] == pytest.approx(100.0, abs=1.0), (key, topics[key])
    # every setpoint reached the controller across the link; a stall may cost a failsafe episode
    # (hold, handover), which must stay short, and nothing may land or crash
    assert player.stdout.count('setpoint ') >= 10
    modes = result['flight_modes']
    assert set(modes['time_in_mode_s']) <= {'hold', 'handover', 'external'}
    first_external_s = next(c['t_s'] for c in modes['changes'] if c['mode'] == 'external')
    away_s = sum(v for m, v in modes['time_in_mode_s'].items() if m != 'external') \
        - (first_external_s - modes['changes'][0]['t_s'])  # less the hold before the first command
    assert away_s < 1.0, modes


@pytest.mark.slow
def test_link_outages_fly_on_the_vehicles_failsafe_and_recover_by_themselves(hosts, tmp_path):
    vehicle, ground = split_suite(hosts, tmp_path, {CONTROLLER_NODE: {'initial_setpoint': [0.3, 1.5]}})
    sim_log = tmp_path / f'logs_{GROUND}' / f'{SIM_NODE}.log'
    controller_log = tmp_path / f'logs_{VEHICLE}' / f'{CONTROLLER_NODE}.log'
    outages = []
    try:
        wait_for_line(sim_log, SIM_NODE, 'first command', 60.0)
        time.sleep(6.0)  # the move to the setpoint, settled
        for length_s in (0.3, 3.0):
            down = hosts.link(False)
            time.sleep(length_s)
            up = hosts.link(True)
            outages.append((down, up))
            time.sleep(7.0)
        assert not vehicle.dead() and not ground.dead()
    finally:
        stop(vehicle, ground)
    topics = read_suite_topics(ground.bag_path)
    state, command, applied = topics['state'], topics['command'], topics['applied_command']
    modes = sim_modes(ground.bag_path)
    controller_lines = log_lines(controller_log, CONTROLLER_NODE)
    for down, up in outages:
        # the plant's failsafe: within command_timeout_s of the last command (which came before `down`)
        hold = [t for t, mode, level in modes if down < t < up and mode == 'hold']
        # (the plant looks once a step: up to Ts after the timeout)
        assert hold and hold[0] - down <= COMMAND_TIMEOUT_S + TS + NOTICE_S, (down, modes)
        assert [level for t, mode, level in modes if t == hold[0]] == [2]  # ERROR while the vehicle flies itself
        # the controller's: its estimates stop after the estimator's prediction window, then estimate_timeout_s
        failsafe = [t for t, level, text in controller_lines if down < t < up + 1.0 and 'no state estimate for' in text]
        assert failsafe and failsafe[0] - down <= PREDICTION_S + TS + ESTIMATE_TIMEOUT_S + NOTICE_S, controller_lines
        # back by itself: the handover starts when commands come again, and ends handover_s later
        handover = [t for t, mode, _ in modes if t > up and mode == 'handover']
        external = [t for t, mode, level in modes if t > up and mode == 'external']
        # usually 0.28 s (the filter's warm-up); once 1.1 s, when the first measurement took 1.0 s to cross
        # the link that had just come up (most likely the neighbour entry, failed in the 3 s outage, resolved again)
        assert handover and handover[0] - up < RECOVERY_S, modes
        assert external and external[0] - handover[0] == pytest.approx(PARAMS.sim['handover_s'], abs=0.1)
        # the vehicle stays near where it was: from the outage to 3 s after it, UAV position (y, z)
        at = np.searchsorted(state.log_s, down)
        where = state.position[at, :2]
        window = (state.log_s > down) & (state.log_s < up + 3.0)
        drift = np.linalg.norm(state.position[window, :2] - where, axis=1).max()
        print(f'outage {up - down:.2f} s: plant failsafe after {1e3 * (hold[0] - down):.0f} ms, controller failsafe '
              f'after {1e3 * (failsafe[0] - down):.0f} ms, handover {1e3 * (handover[0] - up):.0f} ms after the link '
              f'came back, largest distance from where it was {100 * drift:.1f} cm')
        assert drift < HOLD_DISTANCE_M, drift
        # the bag shows the outage: no command received in it (the reliable writer's repairs come after),
        # and the applied input every step all along (the onboard law's during it)
        gaps = np.flatnonzero(np.diff(command.log_s) > 0.05)
        starts, ends = command.log_s[gaps], command.log_s[gaps + 1]
        gap = np.flatnonzero((starts < up) & (ends > down))
        assert len(gap) == 1, (down, up, starts, ends)
        assert starts[gap[0]] <= down + NOTICE_S and ends[gap[0]] >= up - NOTICE_S
        inside = (applied.stamp_s > down) & (applied.stamp_s < up)
        assert np.count_nonzero(inside) == pytest.approx((up - down) / TS, abs=3)
    # nothing else lost: the ground's own topics have every step, and the payload settled again
    assert np.all(np.round(np.diff(state.stamp_s) / TS) == 1)
    assert np.all(np.round(np.diff(applied.stamp_s) / TS) == 1)
    last = state.log_s > state.log_s[-1] - 2.0
    assert np.abs(state.position[last, 2]).max() < 0.02  # theta
    np.testing.assert_allclose(state.position[last, :2].mean(axis=0), [0.3, 1.5], atol=0.03)


def kill_and_restart(suite: Suite, node: str, log: Path, ready_text: str, timeout_s: float) -> float:
    """SIGKILL a node of the suite and start it again; the wall time of the kill, once the new one
    has logged ready_text."""
    suite.processes[node].send_signal(signal.SIGKILL)
    killed = time.time()
    suite.processes[node].wait(timeout=10)
    suite.restart(node)
    wait_for_line(log, node, ready_text, timeout_s, after=killed)
    return killed


def test_a_node_killed_and_restarted_on_either_side_is_picked_up_again(hosts, tmp_path):
    vehicle, ground = split_suite(hosts, tmp_path)
    sim_log = tmp_path / f'logs_{GROUND}' / f'{SIM_NODE}.log'
    estimator_log = tmp_path / f'logs_{VEHICLE}' / f'{ESTIMATOR_NODE}.log'
    try:
        wait_for_line(sim_log, SIM_NODE, 'first command', 60.0)
        time.sleep(3.0)
        # the vehicle's estimator dies and comes back: it starts again from its first measurement
        killed = kill_and_restart(vehicle, ESTIMATOR_NODE, estimator_log, 'H-infinity Kalman filter', 30.0)
        time.sleep(6.0)
        # the sim dies and comes back: a new plant at its initial state; the vehicle side picks it up
        sim_killed = kill_and_restart(ground, SIM_NODE, sim_log, 'first command', 60.0)
        time.sleep(6.0)
        assert not vehicle.dead() and not ground.dead()
    finally:
        stop(vehicle, ground)
    topics = read_suite_topics(ground.bag_path)
    state, estimate = topics['state'], topics['state_estimate']
    # while the estimator was away the controller fell silent, the vehicle's hold flew it where it was
    away = (state.log_s > killed) & (state.log_s < killed + 4.0)
    before = state.position[np.searchsorted(state.log_s, killed), :2]
    assert np.linalg.norm(state.position[away, :2] - before, axis=1).max() < 0.1
    # estimates again after each restart, and the estimate follows the true state at the end
    assert np.any((estimate.log_s > killed + 1.0) & (estimate.log_s < sim_killed))
    assert np.any(estimate.log_s > sim_killed + 1.0)
    common, i, j = np.intersect1d(state.stamp_s, estimate.stamp_s, return_indices=True)
    tail = common > common[-1] - 2.0
    assert np.abs(state.position[i[tail], :2] - estimate.position[j[tail], :2]).max() < 0.03
    # the restarted sim starts from its initial state and is flown to the setpoint again
    last = state.log_s > state.log_s[-1] - 1.0
    np.testing.assert_allclose(state.position[last, :2].mean(axis=0), PARAMS.controller['initial_setpoint'], atol=0.03)
