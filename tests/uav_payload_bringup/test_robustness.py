"""Bad input on every subscribed topic, parameter validation at start-up and at run time, and a
recorder killed with SIGKILL."""

import math
import signal
import subprocess
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, WrenchStamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from sensor_msgs.msg import JointState

from uav_payload_bringup.launcher import executable_path
from uav_payload_analysis.analysis import analyse_bag, loop_failure_windows
from uav_payload_core.bagread import iter_messages, read_suite_topics
from uav_payload_core.contract import APPLIED_COMMAND, COMMAND, ESTIMATE, MEASUREMENT, SETPOINT, STATE

from ..conftest import PARAMS_FILE
from .conftest import unexplained_failures
from .test_suite import publish_setpoint, wait_for_commands

NAN, INF = float('nan'), float('inf')


def joint(names, position, velocity=(), stamp_s=None):
    msg = JointState()
    if stamp_s is not None:
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp_s), int((stamp_s % 1) * 1e9)
    msg.name, msg.position, msg.velocity = list(names), list(position), list(velocity)
    return msg


def wrench(frame, fy=0.0, fz=12.0, tx=0.0):
    msg = WrenchStamped()
    msg.header.frame_id = frame
    msg.wrench.force.y, msg.wrench.force.z, msg.wrench.torque.x = fy, fz, tx
    return msg


def point(y, z):
    msg = PointStamped()
    msg.point.y, msg.point.z = y, z
    return msg


NAMES = ['y', 'z', 'theta', 'phi']
BAD_JOINT_STATES = [
    joint(NAMES, [NAN, 1.0, 0.0, 0.0], [0.0] * 4),
    joint(NAMES, [0.0, INF, 0.0, 0.0], [0.0] * 4),
    joint(NAMES, [0.0, 1.0, 0.0], [0.0] * 4),  # wrong length
    joint(NAMES, [0.0, 1.0, 0.0, 0.0], [0.0] * 3),  # wrong velocity length (estimate)
    joint(['y', 'z', 'psi', 'phi'], [0.0, 1.0, 0.0, 0.0], [0.0] * 4),  # unknown joint
    joint(['y', 'z', 'theta'], [0.0, 1.0, 0.0], [0.0] * 3),  # missing joint
    joint(NAMES, [0.0, 1.0, 0.0, 0.0], [0.0, NAN, 0.0, 0.0]),
    joint(NAMES, [0.0, 1.0, 0.0, 0.0], [0.0] * 4, stamp_s=1.0),  # stamp far in the past
]
BAD_COMMANDS = [wrench('world'), wrench('uav_body', fz=NAN), wrench('uav_body', tx=INF), wrench('base_link')]
BAD_SETPOINTS = [point(NAN, 1.0), point(0.0, INF), point(1e6, 1.0)]


def test_bad_messages_on_every_topic_are_dropped_and_counted(ros_node, start_suite):
    suite = start_suite(record=True, name='bad')
    wait_for_commands(ros_node)
    publish_setpoint(ros_node, 0.4, 1.4)
    commands, diagnostics = [], {}
    ros_node.create_subscription(WrenchStamped, COMMAND.name, commands.append, 100)
    ros_node.create_subscription(
        DiagnosticArray, '/diagnostics',
        lambda m: diagnostics.update({s.name: {kv.key: kv.value for kv in s.values} for s in m.status}), 100)
    pubs = {
        MEASUREMENT.name: ros_node.create_publisher(JointState, MEASUREMENT.name, 10),
        ESTIMATE.name: ros_node.create_publisher(JointState, ESTIMATE.name, 10),
        COMMAND.name: ros_node.create_publisher(WrenchStamped, COMMAND.name, 10),
        APPLIED_COMMAND.name: ros_node.create_publisher(WrenchStamped, APPLIED_COMMAND.name, 10),
        SETPOINT.name: ros_node.create_publisher(PointStamped, SETPOINT.name, 10),
    }
    # every node that must count the bad messages has to be matched first: a topic with two
    # subscribers reports count > 0 as soon as the first one is discovered
    expected = {MEASUREMENT.name: {'estimator_node'}, ESTIMATE.name: {'controller_node'},
                COMMAND.name: {'sim_node'}, APPLIED_COMMAND.name: {'estimator_node'}, SETPOINT.name: {'controller_node'}}

    def all_matched():
        for topic, pub in pubs.items():
            infos = ros_node.get_subscriptions_info_by_topic(topic)
            if not expected[topic] <= {i.node_name for i in infos} or pub.get_subscription_count() < len(infos):
                return False
        return True

    assert ros_node.spin_until(all_matched, 20.0)
    # per round, what each node must reject: the estimator every bad measurement and applied input, and
    # at most the bad commands as well (it also reads the command topic, whose match is not awaited);
    # the controller every bad estimate and setpoint; the sim every bad command
    per_round = {'estimator_node': 8 + 4, 'controller_node': 8 + 3, 'sim_node': 4}
    most_per_round = dict(per_round, estimator_node=8 + 4 + 4)

    def rejected_counts():
        return {name.split(': ')[-1]: int(v.get('rejected_messages', 0)) for name, v in diagnostics.items()}

    def all_counted():
        r = rejected_counts()
        return all(r.get(node, 0) >= 3 * n for node, n in per_round.items())

    # estimates and measurements are best effort, so a sample can be lost on the way (1 in 33 was, once
    # in 16 runs): a round is sent again until three rounds' worth have arrived, and no node may count
    # more than it was sent, so none of the suite's own traffic is rejected
    rounds = 0
    while rounds < 3 or (rounds < 6 and not ros_node.spin_until(all_counted, 2.5)):
        for msg in BAD_JOINT_STATES:  # paced: the suite's own 100 Hz traffic shares the readers' queues
            pubs[MEASUREMENT.name].publish(msg)
            pubs[ESTIMATE.name].publish(msg)
            ros_node.spin_for(0.01)
        for msg in BAD_COMMANDS:  # the sim reads the command, the estimator the input the sim applied
            pubs[COMMAND.name].publish(msg)
            pubs[APPLIED_COMMAND.name].publish(msg)
            ros_node.spin_for(0.01)
        for msg in BAD_SETPOINTS:
            pubs[SETPOINT.name].publish(msg)
            ros_node.spin_for(0.01)
        ros_node.spin_for(0.3)
        rounds += 1
    ros_node.spin_until(all_counted, 10.0)  # diagnostics come at 1 Hz
    assert not suite.dead(), suite.dead()
    # our own bad commands come back on the topic: judge the controller's only (frame uav_body, finite f)
    ours = [c for c in commands if c.header.frame_id == 'uav_body' and math.isfinite(c.wrench.force.z)
            and math.isfinite(c.wrench.torque.x) and c.wrench.force.z != 12.0]
    assert len(ours) > 100
    for c in ours:
        assert 3.0 <= c.wrench.force.z <= 30.0 and abs(c.wrench.torque.x) <= 2.0
    rejected = rejected_counts()
    for node, n in per_round.items():
        assert 3 * n <= rejected[node] <= rounds * most_per_round[node], (node, rejected[node], rounds)
    # the controller still holds the last valid setpoint, and the loop gets there
    assert diagnostics['uav_payload: controller_node']['setpoint_y_m'] == '0.4'
    latest = {}
    ros_node.create_subscription(JointState, STATE.name, lambda m: latest.update(p=list(m.position)), 10)
    assert ros_node.spin_until(lambda: 'p' in latest and abs(latest['p'][0] - 0.4) < 0.02
                               and abs(latest['p'][1] - 1.4) < 0.02, 20.0), latest
    codes = suite.stop()
    assert all(c == 0 for c in codes.values()), codes
    state = read_suite_topics(suite.bag_path)['state']
    assert np.all(np.isfinite(state.position)) and abs(state.position[-1, 0] - 0.4) < 0.05


def run_node(executable, package, *ros_args, timeout=30.0):
    path = executable_path(package, executable)
    return subprocess.run([str(path), '--ros-args', *ros_args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize('node, package, args, message', [
    ('controller_node', 'uav_payload_control', ['-p', 'rho:=1.0'], 'rho* = 2.5'),
    ('controller_node', 'uav_payload_control', ['-p', 'r:=-0.1'], "parameter 'r'"),
    ('controller_node', 'uav_payload_control', ['-p', 'Q_diag:=[1.0, 2.0]'], "parameter 'Q_diag' must have 8"),
    ('estimator_node', 'uav_payload_estimation', ['-p', 'theta:=-1.0'], "parameter 'theta'"),
    ('sim_node', 'uav_payload_sim', ['-p', 'M:=0.0'], "parameter 'M'"),
    ('sim_node', 'uav_payload_sim', ['-p', 'inputs:=magic'], "parameter 'inputs' = 'magic'"),
    ('sim_node', 'uav_payload_sim', ['-p', 'Ts:=fast'], "parameter 'Ts' must be a number"),
])
def test_a_bad_parameter_stops_the_node_with_one_clear_line(ros_domain, node, package, args, message):
    result = run_node(node, package, *args)
    assert result.returncode == 2, result.stderr
    errors = [line for line in result.stderr.splitlines() if line.startswith('error:')]
    assert len(errors) == 1 and message in errors[0], result.stderr
    assert 'Traceback' not in result.stderr


def set_parameter(node, client, name, value):
    if isinstance(value, float):
        pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    elif isinstance(value, list):
        pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=value)
    else:
        pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    future = client.call_async(SetParameters.Request(parameters=[Parameter(name=name, value=pv)]))
    assert node.spin_until(future.done, 10.0)
    return future.result().results[0]


def test_parameters_change_at_run_time_only_when_valid(ros_node, start_suite):
    suite = start_suite(record=True, name='params')
    wait_for_commands(ros_node)
    ctl = ros_node.create_client(SetParameters, 'controller_node/set_parameters')
    est = ros_node.create_client(SetParameters, 'estimator_node/set_parameters')
    sim = ros_node.create_client(SetParameters, 'sim_node/set_parameters')
    for client in (ctl, est, sim):
        assert client.wait_for_service(timeout_sec=10.0)
    below = set_parameter(ros_node, ctl, 'rho', 1.0)
    assert not below.successful and 'rho* = 2.5' in below.reason
    assert set_parameter(ros_node, ctl, 'rho', 20.0).successful
    assert not set_parameter(ros_node, ctl, 'Q_diag', [1.0, -1.0] * 4).successful
    assert not set_parameter(ros_node, ctl, 'm', 0.5).successful  # physical parameters are read-only
    assert set_parameter(ros_node, est, 'theta', 0.002).successful
    assert not set_parameter(ros_node, est, 'measurement_noise_std', [0.0, 0.0, 0.0, 0.0]).successful
    assert set_parameter(ros_node, sim, 'wind_force_n', [0.2, 0.0]).successful
    assert not set_parameter(ros_node, sim, 'Ts', 0.02).successful
    diagnostics = {}
    ros_node.create_subscription(
        DiagnosticArray, '/diagnostics',
        lambda m: diagnostics.update({s.name: {kv.key: kv.value for kv in s.values} for s in m.status}), 10)
    assert ros_node.spin_until(lambda: 'uav_payload: controller_node' in diagnostics, 5.0)
    assert diagnostics['uav_payload: controller_node']['rho'] == '20'
    assert not suite.dead()
    # the bag has the accepted changes, from /parameter_events, and none of the refused ones
    assert all(c == 0 for c in suite.stop().values())
    changes = analyse_bag(suite.bag_path)['parameter_changes']
    got = {(c['node'].rsplit('/', 1)[-1], c['name']): c['value'] for c in changes}
    assert got == {('controller_node', 'rho'): 20.0, ('estimator_node', 'theta'): 0.002,
                   ('sim_node', 'wind_force_n'): [0.2, 0.0]}
    assert all(c['t_s'] > 0.0 for c in changes)


def test_a_recorder_killed_with_sigkill_leaves_a_readable_bag(ros_node, tmp_path):
    recorder = subprocess.Popen([str(executable_path('uav_payload_bringup', 'recorder_node')), '--ros-args',
                                 '--params-file', str(PARAMS_FILE), '-p', f'bag_directory:={tmp_path}',
                                 '-p', 'bag_name:=killed'])
    pub = ros_node.create_publisher(JointState, STATE.name, 10)
    try:
        assert ros_node.spin_until(lambda: pub.get_subscription_count() > 0, 30.0)
        sent = 0
        t_end = time.monotonic() + 3.0
        while time.monotonic() < t_end:
            pub.publish(joint(NAMES, [sent * 0.01, 1.0, 0.0, 0.0], [0.0] * 4, stamp_s=100 + sent * 0.01))
            sent += 1
            ros_node.spin_for(0.01)
    finally:
        recorder.send_signal(signal.SIGKILL)
        recorder.wait()
    killed_at_stamp = 100 + (sent - 1) * 0.01
    truncated, messages = iter_messages(tmp_path / 'killed')
    assert truncated
    states = [m for m in messages if m.topic == '/uav_payload/state']
    topics = read_suite_topics(tmp_path / 'killed')
    stamps = topics['state'].stamp_s
    assert len(states) == len(stamps) > 100
    # everything up to at most the last second before the kill is there, in order and complete
    assert stamps[-1] > killed_at_stamp - 1.0
    np.testing.assert_allclose(np.diff(stamps), 0.01, atol=1e-6)


def set_parameters(node, client, values: dict):
    """Several parameters in one call (strings and floats): the results."""
    params = [Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=v)
                        if isinstance(v, str) else ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v))
              for name, v in values.items()]
    future = client.call_async(SetParameters.Request(parameters=params))
    assert node.spin_until(future.done, 10.0)
    return future.result().results


def test_another_law_is_built_off_the_loop_and_one_that_cannot_be_built_is_set_back(ros_node, start_suite,
                                                                                     machine):
    """controller_type nmpc at run time compiles its problem (0.1-0.2 s): built off the loop's thread, so
    the commands keep their 10 ms and nothing fails safe; a law that cannot be built (hinf with rho below
    rho*, asked together with the switch) is refused after the fact, and the parameters go back."""
    from uav_payload_core.contract import CONTROLLER_NODE

    # switched once the vehicle is up and settled: a law that takes over in the start's transient 0.2 m
    # above the ground (the payload's height at the initial state) may set the payload down
    suite = start_suite(record=True, name='law', extra={'controller_node': {'controller_type': 'lqr',
                                                                           'initial_setpoint': [0.0, 2.0]}})
    wait_for_commands(ros_node)
    ctl = ros_node.create_client(SetParameters, 'controller_node/set_parameters')
    assert ctl.wait_for_service(timeout_sec=10.0)
    ros_node.spin_for(6.0)
    diagnostics = {}
    ros_node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: diagnostics.update(
        {s.name: {kv.key: kv.value for kv in s.values} for s in m.status if s.name.endswith(CONTROLLER_NODE)}), 10)
    assert all(r.successful for r in set_parameters(ros_node, ctl, {'controller_type': 'nmpc'}))
    assert ros_node.spin_until(lambda: any(d.get('controller_type') == 'nmpc' for d in diagnostics.values()), 10.0)
    ros_node.spin_for(1.5)
    assert all(r.successful for r in set_parameters(ros_node, ctl, {'controller_type': 'hinf', 'rho': 1.0}))
    assert ros_node.spin_until(lambda: any(d.get('law_build_failures') == '1' for d in diagnostics.values()), 10.0)
    ros_node.spin_for(1.5)
    (status,) = diagnostics.values()
    assert status['controller_type'] == 'nmpc' and status['rho'] == '10'
    get = ros_node.create_client(GetParameters, 'controller_node/get_parameters')
    assert get.wait_for_service(timeout_sec=10.0)
    future = get.call_async(GetParameters.Request(names=['controller_type', 'rho']))
    assert ros_node.spin_until(future.done, 10.0)
    assert [future.result().values[0].string_value, future.result().values[1].double_value] == ['nmpc', 10.0]
    codes = suite.stop()
    stalls = machine.stop()
    assert all(c == 0 for c in codes.values()), codes
    topics = read_suite_topics(suite.bag_path)
    cmd = topics['command']
    # a command for every step throughout, and nothing failed safe, but where the whole machine stalled
    steps = np.round(cmd.stamp_s / 0.01)
    skipped = [(float(t), int(n) - 1) for t, n in zip(cmd.log_s[1:], np.diff(steps)) if n != 1]
    assert not [s for s in skipped if not stalls.explains(s[0], s[0])], (skipped, stalls.describe())
    failures = loop_failure_windows(topics['diagnostics'], topics['state'])
    assert not unexplained_failures(failures, stalls), (failures, stalls.describe())
