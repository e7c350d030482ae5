"""The node suite as real processes: lockstep convergence read back from the bag, determinism,
executables resolved as `ros2 run` does, the stale-estimate failsafe."""

import math
import signal
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, WrenchStamped
from sensor_msgs.msg import JointState

from uav_payload_bringup.launcher import NODES, executable_path
from uav_payload_core.bagread import read_suite_topics
from uav_payload_core.bag import PARAMS_FILE_NAME
from uav_payload_core.config import load_suite_parameters, physical_params
from uav_payload_core.contract import APPLIED_COMMAND, BODY_FRAME, COMMAND, DIAGNOSTICS, MEASUREMENT, SETPOINT, STATE
from uav_payload_ros.node_support import stamp_ns
from uav_payload_ros.realtime import PriorityError, set_realtime_priority

from ..conftest import PARAMS_FILE


#: How far a loss of commands may move the vehicle (m). Until the plant's hold starts it flies the last
#: command for command_timeout_s; at hover the roll torque chatters from step to step (std 0.2-0.33 N m,
#: peaks 0.7 N m here), and holding the one that happens to be last costs up to 13 cm (plant model,
#: tests/uav_payload_sim/test_failsafe.py), from where the hold brings it back.
HELD_COMMAND_EXCURSION_M = 0.2

def wait_for_commands(node, timeout=60.0):
    seen = []
    sub = node.create_subscription(WrenchStamped, COMMAND.name, seen.append, 10)
    assert node.spin_until(lambda: len(seen) > 3, timeout), 'the suite sent no command'
    node.destroy_subscription(sub)


def publish_setpoint(node, y, z, subscribers=1):
    """Publish once the controller listens (the setpoint topic's only subscriber)."""
    pub = node.create_publisher(PointStamped, SETPOINT.name, 10)
    assert node.spin_until(lambda: pub.get_subscription_count() >= subscribers, 30.0)
    msg = PointStamped()
    msg.point.y, msg.point.z = y, z
    pub.publish(msg)
    node.spin_for(0.2)
    return pub


def sim_time_reaches(node, seconds, timeout):
    latest = {}
    sub = node.create_subscription(JointState, STATE.name,
                                   lambda m: latest.update(t=m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec), 10)
    ok = node.spin_until(lambda: latest.get('t', 0.0) >= seconds, timeout)
    node.destroy_subscription(sub)
    return ok


def test_every_executable_resolves_through_the_ament_index():
    for package, executable in NODES:
        path = executable_path(package, executable)
        assert path.parent.name == package and path.parent.parent.name == 'lib'
        first = path.read_text().splitlines()[0]
        assert first.startswith('#!') and 'python' in first


def current_stamp(node):
    latest = {}
    sub = node.create_subscription(JointState, STATE.name,
                                   lambda m: latest.update(t=m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec), 10)
    node.spin_until(lambda: 't' in latest, 10.0)
    node.destroy_subscription(sub)
    return latest['t']


def fly_lockstep_move(ros_node, start_suite, name, extra, y, z, seconds):
    """A lockstep suite with extra settings flown to the setpoint (y, z) for seconds of simulated time:
    (the suite, its bag's topics as check_lockstep_bag reads them, the setpoint's stamp (s))."""
    suite = start_suite(lockstep=True, name=name, extra=extra)
    wait_for_commands(ros_node)
    publish_setpoint(ros_node, y, z)
    t_set = current_stamp(ros_node)
    assert sim_time_reaches(ros_node, t_set + seconds, 240.0), 'lockstep simulation stalled'
    return suite, check_lockstep_bag(suite), t_set


def check_lockstep_bag(suite):
    codes = suite.stop()
    assert all(c == 0 for c in codes.values()), codes
    topics = read_suite_topics(suite.bag_path)
    state, cmd, est = topics['state'], topics['command'], topics['state_estimate']
    assert not topics['truncated']
    assert np.all(np.isfinite(cmd.wrench)) and set(cmd.frame_id) == {'uav_body'}
    # no step lost (a step re-sent while its command was late shows up twice)
    np.testing.assert_allclose(np.diff(np.unique(state.stamp_s)), 0.01, atol=1e-9)
    # each command is stamped with an estimate's stamp, which is a step's stamp (the sim's last message
    # may be lost with its process at shutdown: compare up to the sim's last recorded step)
    inner = state.stamp_s[-1] - 0.005
    assert set(np.round(cmd.stamp_s[cmd.stamp_s < inner], 6)) <= set(np.round(est.stamp_s, 6))
    assert set(np.round(est.stamp_s[est.stamp_s < inner], 6)) <= set(np.round(state.stamp_s, 6))
    sim = [d for d in topics['diagnostics'] if d.name.endswith('sim_node')]
    assert sim and sim[-1].values['lockstep_timeouts'] == '0'
    return topics


def test_lockstep_run_reaches_a_setpoint_published_on_the_topic(ros_node, start_suite):
    suite = start_suite(lockstep=True, name='topic')
    wait_for_commands(ros_node)
    publish_setpoint(ros_node, 0.5, 1.5)
    t_set = current_stamp(ros_node)
    assert sim_time_reaches(ros_node, t_set + 9.0, 240.0), 'lockstep simulation stalled'
    topics = check_lockstep_bag(suite)
    state = topics['state']
    # the bag has what the controller accepted (its initial setpoint, then the one sent); the setpoint
    # topic itself is the controller's alone, so a one-shot publisher's one match is the controller
    assert [tuple(v) for v in topics['accepted_setpoint'].yz][-1] == (0.5, 1.5)
    assert 'setpoint' not in topics
    final = state.position[state.stamp_s > t_set + 8.0]
    assert np.abs(final[:, 0] - 0.5).max() < 0.02 and np.abs(final[:, 1] - 1.5).max() < 0.02
    assert np.abs(final[:, 2]).max() < 0.02
    # the state carries the link's tension (the effort of theta): m g at rest, in the sim's diagnostics too
    params = physical_params(load_suite_parameters(PARAMS_FILE).sim)
    rest = state.tension_n[state.stamp_s > t_set + 8.0]
    assert np.median(rest) == pytest.approx(params.m * params.g, rel=0.02)
    sim = [d for d in topics['diagnostics'] if d.name.endswith('sim_node')]
    assert 0.0 < float(sim[-1].values['min_tension_n']) < params.m * params.g


def test_a_delayed_command_link_flies_each_command_five_steps_late(ros_node, start_suite):
    # command_delay_s 50 ms: the plant applies at step k the command that answered step k - 5, to the bit
    # (the onboard hold flies the first five), read back from the bag's command and applied_command
    # (tests/uav_payload_offline: the offline runner's bag says the same)
    suite = start_suite(lockstep=True, name='delay', extra={'sim_node': {'command_delay_s': 0.05},
                                                           'controller_node': {'initial_setpoint': [0.3, 2.0]}})
    assert sim_time_reaches(ros_node, 2.0, 240.0), 'lockstep simulation stalled'
    topics = check_lockstep_bag(suite)
    cmd, applied = topics['command'], topics['applied_command']
    sent = {round(t, 6): w for t, w in zip(cmd.stamp_s, cmd.wrench)}
    flown = {round(t, 6): w for t, w in zip(applied.stamp_s, applied.wrench)}
    late = [t for t in sorted(flown) if 0.05 < t < 1.5]
    assert len(late) > 100
    for t in late:
        np.testing.assert_array_equal(flown[t], sent[round(t - 0.05, 6)])
    assert not np.array_equal(flown[late[0]], sent[late[0]])  # not the step's own command


def dedupe(series):
    _, first = np.unique(series.stamp_s, return_index=True)
    return type(series)(series.stamp_s[first], series.log_s[first], series.position[first], series.velocity[first])


def test_two_lockstep_runs_with_the_same_seed_give_the_same_states(ros_node, start_suite):
    runs = []
    for name in ('b', 'c'):
        suite = start_suite(lockstep=True, name=name,
                            extra={'controller_node': {'initial_setpoint': [0.8, 2.0]}})
        assert sim_time_reaches(ros_node, 4.0, 240.0), 'lockstep simulation stalled'
        runs.append(check_lockstep_bag(suite)['state'])
        # the bag has the run up to the stop: the recorder writes what it still had queued (all but the
        # sim's last step, which may be lost with its writer when the sim stops first: seen once in 10)
        assert runs[-1].stamp_s[-1] >= 4.0 - 0.01 - 1e-9, runs[-1].stamp_s[-1]
        # the bag keeps the parameters the nodes ran with, the launcher's overrides included
        kept = load_suite_parameters(suite.bag_path / PARAMS_FILE_NAME)
        assert kept.controller['initial_setpoint'] == (0.8, 2.0) and kept.sim['time_mode'] == 'lockstep'
    a, b = (dedupe(r) for r in runs)
    # compare step by step: on a loaded machine a recorder may match the state topic a few steps late
    common, i_a, i_b = np.intersect1d(np.round(a.stamp_s * 1e9).astype(np.int64),
                                      np.round(b.stamp_s * 1e9).astype(np.int64), return_indices=True)
    assert len(common) > 350 and common[0] <= 0.5e9, (a.stamp_s[:3], b.stamp_s[:3], len(common))
    np.testing.assert_array_equal(np.diff(common), 10_000_000)  # a contiguous run of steps
    np.testing.assert_array_equal(a.position[i_a], b.position[i_b])
    np.testing.assert_array_equal(a.velocity[i_a], b.velocity[i_b])
    assert a.position[i_a[-1], 0] > 0.5  # it did move towards the setpoint


def test_lockstep_step_0_waits_for_its_first_command_however_long_it_takes(ros_node, start_suite):
    # the sim alone, this test as estimator and controller: step 0 is re-sent, never stepped without
    # a command, past lockstep_timeout_s; once commands came, the timeout steps a silent suite on
    stamps, reports = [], []
    ros_node.create_subscription(JointState, MEASUREMENT.name,
                                 lambda m: stamps.append(stamp_ns(m)), 10)
    ros_node.create_subscription(DiagnosticArray, DIAGNOSTICS.name, lambda m: reports.extend(
        {kv.key: kv.value for kv in s.values} for s in m.status if s.name.endswith('sim_node')), 10)
    commands = ros_node.create_publisher(WrenchStamped, COMMAND.name, 10)
    suite = start_suite(lockstep=True, record=False, name='first', nodes=('sim_node',),
                        extra={'sim_node': {'lockstep_timeout_s': 0.3, 'start_delay_s': 0.0}})
    assert ros_node.spin_until(lambda: stamps, 30.0), 'the sim sent no step'
    ros_node.spin_for(1.5)  # five lockstep timeouts long
    # the sim's report of three re-sends at least (its diagnostics come once a second: on a busy machine
    # the last one within the 1.5 s may predate the third), and never a timeout
    assert ros_node.spin_until(lambda: any(int(r.get('lockstep_resends', 0)) >= 3 for r in reports), 10.0), reports
    assert set(stamps) == {0} and len(stamps) >= 4  # step 0 only, re-sent every 0.25 s
    counted = [r for r in reports if 'lockstep_timeouts' in r]  # (once stepping)
    assert counted and all(r['lockstep_timeouts'] == '0' for r in counted)
    first = WrenchStamped()
    first.header.frame_id = BODY_FRAME
    first.wrench.force.z = physical_params(load_suite_parameters(PARAMS_FILE).sim).hover_force_n
    commands.publish(first)  # stamp 0: the answer to step 0
    assert ros_node.spin_until(lambda: 10_000_000 in stamps, 5.0), 'the first command did not step the sim'
    # from now on silence is a dead suite: after lockstep_timeout_s the sim steps with the last command
    assert ros_node.spin_until(lambda: max(stamps) >= 30_000_000, 5.0)
    assert suite.processes['sim_node'].poll() is None


def test_killing_the_estimator_brings_a_hover_command_and_holds_it(ros_node, start_suite, machine):
    # estimate_loss_action hover: for a plant with no failsafe of its own, a blind hover every Ts
    suite = start_suite(record=False, name='failsafe', extra={'controller_node': {'estimate_loss_action': 'hover'}})
    wait_for_commands(ros_node)
    publish_setpoint(ros_node, 0.3, 1.2, subscribers=1)
    ros_node.spin_for(1.0)
    commands = []
    ros_node.create_subscription(WrenchStamped, COMMAND.name,
                                 lambda m: commands.append((time.monotonic(), m)), 10)
    ros_node.spin_for(0.3)
    suite.processes['estimator_node'].send_signal(signal.SIGKILL)
    killed_at, killed_wall = time.monotonic(), time.time()
    hover = 1.3 * 9.81
    assert ros_node.spin_until(lambda: any(t > killed_at and m.wrench.force.z == pytest.approx(hover)
                                           and m.wrench.torque.x == 0.0 for t, m in commands), 5.0)
    first_hover = min(t for t, m in commands if t > killed_at and m.wrench.force.z == pytest.approx(hover))
    # estimate_timeout_s 0.05 plus a noisy machine (make bench measures it), or the machine stalled
    took_s = first_hover - killed_at
    assert took_s < 0.3 or machine.stop().explains(killed_wall, killed_wall + took_s), took_s
    ros_node.spin_for(0.5)
    late = [m for t, m in commands if t > first_hover + 0.05]
    assert late and all(m.wrench.force.z == pytest.approx(hover) for m in late)  # it keeps holding
    assert suite.processes['controller_node'].poll() is None and suite.processes['sim_node'].poll() is None


def settled_suite(ros_node, start_suite, name):
    """A suite (not recorded) settled at the setpoint (0.3, 1.2) m."""
    suite = start_suite(record=False, name=name)
    wait_for_commands(ros_node)
    publish_setpoint(ros_node, 0.3, 1.2, subscribers=1)
    ros_node.spin_for(6.0)
    return suite


def test_killing_the_estimator_hands_the_vehicle_to_its_own_failsafe(ros_node, start_suite, machine):
    # the default, estimate_loss_action release: the controller stops, the plant's onboard hold flies it
    suite = settled_suite(ros_node, start_suite, 'release')
    commands, applied, states, modes = [], [], [], []
    ros_node.create_subscription(WrenchStamped, COMMAND.name, lambda m: commands.append(time.monotonic()), 10)
    ros_node.create_subscription(WrenchStamped, APPLIED_COMMAND.name,
                                 lambda m: applied.append((time.monotonic(), m.wrench.force.z, m.wrench.torque.x)), 10)
    ros_node.create_subscription(JointState, STATE.name, lambda m: states.append((time.monotonic(), m.position[0],
                                                                                 m.position[1])), 10)
    ros_node.create_subscription(DiagnosticArray, DIAGNOSTICS.name, lambda m: modes.extend(
        (time.monotonic(), {kv.key: kv.value for kv in s.values}.get('mode')) for s in m.status
        if s.name.endswith('sim_node')), 10)
    ros_node.spin_for(0.3)
    suite.processes['estimator_node'].send_signal(signal.SIGKILL)
    killed_at, killed_wall = time.monotonic(), time.time()
    assert ros_node.spin_until(lambda: any(t > killed_at and mode == 'hold' for t, mode in modes), 5.0)
    entered = min(t for t, mode in modes if t > killed_at and mode == 'hold')
    # the estimator's last estimate, then estimate_timeout_s in the controller and command_timeout_s in the plant
    # plus a noisy machine, or the machine stalled
    took_s = entered - killed_at
    assert took_s < 0.05 + 0.1 + 0.2 or machine.stop().explains(killed_wall, killed_wall + took_s)
    ros_node.spin_for(2.0)
    assert not [t for t in commands if t > entered]  # the controller is silent
    flown = [(f, tau) for t, f, tau in applied if t > entered]
    assert len(flown) > 150 and np.std([f for f, _ in flown]) > 0.0  # the onboard law acts every step
    at_kill = next((y, z) for t, y, z in states if t > killed_at)
    after = [math.hypot(y - at_kill[0], z - at_kill[1]) for t, y, z in states if t > killed_at]
    assert max(after) < HELD_COMMAND_EXCURSION_M  # 0.5-12 cm seen
    assert after[-1] < 0.05
    assert suite.processes['controller_node'].poll() is None and suite.processes['sim_node'].poll() is None


def test_a_stalled_plant_process_is_simulated_through_on_the_vehicles_failsafe(ros_node, start_suite, machine):
    # SIGSTOP the sim for 0.5 s: on SIGCONT it simulates the plant through the stall; the last command
    # counts for command_timeout_s of plant time, then the onboard hold flies the rest, and the loop
    # comes back (the estimator restarts from the next measurement) with a handover. The counts are
    # taken across the stall: a hiccup of this shared machine before it (0.35 s seen) is a failsafe of its own
    suite = settled_suite(ros_node, start_suite, 'stall')
    states, reports = [], []

    def on_diagnostics(msg):
        for s in msg.status:
            if s.name.endswith('sim_node'):
                reports.append({kv.key: kv.value for kv in s.values})

    ros_node.create_subscription(JointState, STATE.name, lambda m: states.append(tuple(m.position[:2])), 10)
    ros_node.create_subscription(DiagnosticArray, DIAGNOSTICS.name, on_diagnostics, 10)
    assert ros_node.spin_until(lambda: reports and reports[-1]['mode'] == 'external', 5.0), reports
    before_report, before = reports[-1], states[-1]
    sim = suite.processes['sim_node']
    stopped_wall = time.time()
    sim.send_signal(signal.SIGSTOP)
    time.sleep(0.5)
    sim.send_signal(signal.SIGCONT)
    stalled_from = len(reports)

    def handed_back():
        modes = [r['mode'] for r in reports[stalled_from:]]
        return 'hold' in modes and modes[-1] == 'external'

    # each change of mode publishes the diagnostics at once: the one that reports 'external' again
    # closes the episode
    assert ros_node.spin_until(handed_back, 10.0), reports[stalled_from:]
    after_report = reports[-1]
    assert int(after_report['skipped_steps']) - int(before_report['skipped_steps']) >= 30
    # one entry, the stall's; another only where the whole machine stalled too
    entries = int(after_report["failsafe_entries"]) - int(before_report["failsafe_entries"])
    assert entries == 1 or (entries > 1 and machine.stop().explains(stopped_wall, time.time())), \
        reports[stalled_from:]
    # through the stall and the handover the vehicle stayed near where it was (the last command flew
    # command_timeout_s of plant time, then the hold), and the controller, back, flies it home on a
    # shaped (swing-free) move, which takes its time
    def distance(y, z):
        return math.hypot(y - before[0], z - before[1])

    assert ros_node.spin_until(lambda: distance(*states[-1]) < 0.05, 5.0), distance(*states[-1])
    assert max(distance(y, z) for y, z in states) < HELD_COMMAND_EXCURSION_M
    assert sim.poll() is None and suite.processes['controller_node'].poll() is None


#: a real vehicle's loop: a 20 ms command link and 30 ms motors; the controller predicts over the link
#: (delay_compensation_s) with an input weight r ten times the default (README: real vehicles)
REAL_VEHICLE = {'sim_node': {'command_delay_s': 0.02, 'lift_time_constant_s': 0.03, 'torque_time_constant_s': 0.03},
                'controller_node': {'delay_compensation_s': 0.02, 'r': 1.0, 'initial_setpoint': [0.5, 1.5]}}


def test_lockstep_a_late_link_and_slow_motors_fly_with_delay_compensation(ros_node, start_suite):
    suite = start_suite(lockstep=True, name='real_vehicle', extra=REAL_VEHICLE)
    assert sim_time_reaches(ros_node, 10.0, 240.0), 'lockstep simulation stalled'
    topics = check_lockstep_bag(suite)
    state, cmd = topics['state'], topics['command']
    final = state.position[state.stamp_s > 8.0]
    assert np.abs(final[:, 0] - 0.5).max() < 0.02 and np.abs(final[:, 1] - 1.5).max() < 0.02
    # no limit cycle on the torque (2 N m): without compensation the default law's torque std is 1.8 N m
    torque = cmd.wrench[cmd.stamp_s > 8.0, 2]
    assert torque.std() < 0.3 and np.abs(torque).max() < 1.5


def test_lockstep_the_cascaded_baselines_fly_in_the_controller_node(ros_node, start_suite):
    # a registered law is a controller_type in the node like the paper's: the geometric one flies a move
    suite = start_suite(lockstep=True, name='geometric',
                        extra={'controller_node': {'controller_type': 'geometric', 'initial_setpoint': [0.5, 1.5]}})
    assert sim_time_reaches(ros_node, 10.0, 240.0), 'lockstep simulation stalled'
    topics = check_lockstep_bag(suite)
    state = topics['state']
    final = state.position[state.stamp_s > 7.0]
    assert len(final) > 100
    assert np.abs(final[:, 0] - 0.5).max() < 0.02 and np.abs(final[:, 1] - 1.5).max() < 0.02
    controller = [d for d in topics['diagnostics'] if d.name.endswith('controller_node')]
    assert controller and controller[-1].values['controller_type'] == 'geometric'


def test_lockstep_the_tuned_law_flies_a_step_in_a_wind_on_its_wind_states(ros_node, start_suite):
    # the tuned law of config/campaign.yaml as node parameters: a 1 m step in a 0.6 N side wind
    from uav_payload_offline.campaign_spec import load_campaign

    tuned = next(v for v in load_campaign(PARAMS_FILE.parent / 'campaign.yaml').variants
                 if v.name == 'hinf+integral tuned')
    suite = start_suite(lockstep=True, name='tuned', extra={
        'controller_node': dict(tuned.controller, initial_setpoint=[1.0, 1.0]),
        'estimator_node': dict(tuned.estimator), 'sim_node': {'wind_force_n': [0.6, 0.0]}})
    assert sim_time_reaches(ros_node, 12.0, 240.0), 'lockstep simulation stalled'
    topics = check_lockstep_bag(suite)
    state, cmd = topics['state'], topics['command']
    final = state.position[state.stamp_s > 10.0]
    assert np.abs(final[:, 0] - 1.0).max() < 0.02 and np.abs(final[:, 1] - 1.0).max() < 0.02
    assert np.abs(state.position[:, 2]).max() < 0.25  # the swing target, on a 1 m step
    torque = cmd.wrench[cmd.stamp_s > 10.5, 2]
    assert len(torque) > 100 and torque.std() < 0.05  # the torque target at rest
    estimator = [d for d in topics['diagnostics'] if d.name.endswith('estimator_node')]
    assert abs(float(estimator[-1].values['wind_force_estimate_y_n']) - 0.6) < 0.1
    # 2026-12-18: a peak swing of 0.18 rad, a torque std of 0.039 N m, the wind found as 0.56 N


def test_real_time_the_plant_steps_when_its_steps_command_comes_and_publishes_at_the_steps_time(
        ros_node, start_suite):
    """The sim alone in real time, this test answering each measurement: the command of step k flies over
    step k (the applied command of step k is the one sent), the plant steps as it comes, so the applied
    command is out before step k + 1's time, and step k + 1's measurement is stamped at that time, not
    earlier."""
    applied, measured, sent = {}, {}, {}
    hover = physical_params(load_suite_parameters(PARAMS_FILE).sim).hover_force_n
    commands = ros_node.create_publisher(WrenchStamped, COMMAND.name, 10)

    def answer(m):
        t = stamp_ns(m)
        measured.setdefault(t, time.time_ns())
        command = WrenchStamped()
        command.header = m.header
        command.header.frame_id = BODY_FRAME
        command.wrench.force.z = sent[t] = hover + 1e-3 * (len(sent) % 7)
        commands.publish(command)

    ros_node.create_subscription(JointState, MEASUREMENT.name, answer, 10)
    ros_node.create_subscription(WrenchStamped, APPLIED_COMMAND.name,
                                 lambda m: applied.setdefault(stamp_ns(m), (time.time_ns(), m.wrench.force.z)), 10)
    start_suite(record=False, name='ahead', nodes=('sim_node',), extra={'sim_node': {'start_delay_s': 0.0}})
    # this test answers as the controller node does, under SCHED_FIFO (below the sim's): on a loaded
    # machine a test process under the default scheduler missed a fifth of its steps (72 % ahead)
    try:
        set_realtime_priority(10)
    except PriorityError:
        pass  # not root: the answers under the default scheduler
    try:
        assert ros_node.spin_until(lambda: len(applied) > 300, 30.0), 'the sim did not step on the commands'
    finally:
        set_realtime_priority(0)
    steps = sorted(t for t in applied if t in sent and t + 10_000_000 in measured)[5:]
    assert len(steps) > 250
    flown = [t for t in steps if applied[t][1] == pytest.approx(sent[t], abs=1e-12)]
    ahead = [t for t in steps if applied[t][0] < t + 10_000_000]  # received before the next step's time
    # on a busy machine an answer can miss its step: then the last one flies, and that step is at the tick
    assert len(flown) > 0.9 * len(steps) and len(ahead) > 0.8 * len(steps), (len(steps), len(flown), len(ahead))
    assert all(measured[t + 10_000_000] >= t + 10_000_000 for t in steps)  # never before its time
