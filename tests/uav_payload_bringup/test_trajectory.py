"""Trajectories through the live node suite: one sent by topic is tracked (read back from the bag),
a bad one is refused, counted in /diagnostics, and the running reference is kept."""

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from uav_payload_core.bag import TYPESTORE
from uav_payload_core.bagread import iter_messages, read_suite_topics
from uav_payload_core.contract import ACCEPTED_TRAJECTORY, SETPOINT, TRAJECTORY
from uav_payload_core.scenarios import lemniscate

from .test_suite import current_stamp, publish_setpoint, sim_time_reaches, wait_for_commands


def trajectory(times, points, names=('y', 'z')):
    msg = JointTrajectory()
    msg.joint_names = list(names)
    for t, (y, z) in zip(times, points):
        point = JointTrajectoryPoint()
        point.positions = [y, z] if names[0] == 'y' else [z, y]
        point.time_from_start = Duration(sec=int(t), nanosec=int(round((t % 1) * 1e9)))
        msg.points.append(point)
    return msg


def test_a_trajectory_by_topic_is_tracked_and_a_bad_one_refused(ros_node, start_suite):
    suite = start_suite(lockstep=True, name='trajectory',
                        extra={'controller_node': {'reference_target': 'payload',
                                                   'reference_max_acceleration_m_s2': 1.0}})
    wait_for_commands(ros_node)
    publish_setpoint(ros_node, 0.0, 1.0)  # the payload 1 m up: the UAV at 1.8 m
    assert sim_time_reaches(ros_node, 3.0, 60.0)
    diagnostics = {}
    ros_node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: diagnostics.update(
        {s.name: {kv.key: kv.value for kv in s.values} for s in m.status}), 50)
    pub = ros_node.create_publisher(JointTrajectory, TRAJECTORY.name, 10)
    assert ros_node.spin_until(lambda: pub.get_subscription_count() >= 1, 30.0)  # the controller
    # refused: a point 30 m away in 1 s (over the limits); the joint names z, y in any order are fine
    pub.publish(trajectory([1.0], [(30.0, 1.0)], names=('z', 'y')))
    times, points = lemniscate(2.0, 1.0, 10.0, 1, (0.0, 1.0), 3.0)  # 0.84 m/s^2 at most
    ros_node.spin_for(0.5)
    pub.publish(trajectory(times, points))
    # lockstep runs as fast as the loop: wait in sim time from when the figure was sent, not from 3.5 s
    sent_s = current_stamp(ros_node)
    assert sim_time_reaches(ros_node, sent_s + times[-1] + 4.0, 120.0)

    def controller():
        return next((v for k, v in diagnostics.items() if k.endswith('controller_node')), {})

    assert ros_node.spin_until(lambda: controller().get('trajectories_accepted') == '1', 10.0)
    assert int(controller()['rejected uav_payload/trajectory']) == 1
    codes = suite.stop()
    assert all(c == 0 for c in codes.values()), codes
    topics = read_suite_topics(suite.bag_path)
    ref, state = topics['reference'], topics['state']
    common, i_s, i_r = np.intersect1d(np.round(state.stamp_s, 6), np.round(ref.stamp_s, 6), return_indices=True)
    x, xr = state.states()[i_s], ref.states()[i_r]
    payload = np.column_stack([x[:, 0] + 0.8 * np.sin(x[:, 4]), x[:, 2] - 0.8 * np.cos(x[:, 4])])
    payload_ref = np.column_stack([xr[:, 0] + 0.8 * np.sin(xr[:, 4]), xr[:, 2] - 0.8 * np.cos(xr[:, 4])])
    moving = np.hypot(xr[:, 1], xr[:, 3]) > 1e-3
    assert moving.sum() * 0.01 > times[-1] - 1.0  # the figure was flown, not refused
    rms = np.sqrt(np.mean(np.sum((payload[moving] - payload_ref[moving]) ** 2, axis=1)))
    assert rms < 0.02
    # the reference passed through the points: y spans the figure's width
    assert payload_ref[moving, 0].max() > 0.95 and payload_ref[moving, 0].min() < -0.95


ONE_SHOT = r'''
import sys, rclpy
from geometry_msgs.msg import PointStamped
rclpy.init()
node = rclpy.create_node('one_shot')
pub = node.create_publisher(PointStamped, 'uav_payload/setpoint', 10)
# as `ros2 topic pub --once -w N` waits: for N matches
while pub.get_subscription_count() < int(sys.argv[3]):
    rclpy.spin_once(node, timeout_sec=0.01)
msg = PointStamped()
msg.point.y, msg.point.z = float(sys.argv[1]), float(sys.argv[2])
pub.publish(msg)
'''


@pytest.mark.slow
def test_a_dense_trajectory_flies_live_without_a_gap_and_a_one_shot_setpoint_is_in_the_bag(ros_node, start_suite):
    """Real time: 1,150 points 0.02 s apart (fitted off the loop's thread: no gap in the commands
    while it arrives), flown within 2 cm RMS of the points; then a setpoint from a publisher that
    exits at once, which the bag has (accepted_setpoint) whether or not the recorder heard it."""
    import subprocess
    import sys

    from uav_payload_analysis.analysis import analyse_bag

    suite = start_suite(name='dense', extra={'controller_node': {'reference_target': 'payload',
                                                                'reference_max_acceleration_m_s2': 1.0}})
    wait_for_commands(ros_node)
    publish_setpoint(ros_node, 0.0, 1.0)
    ros_node.spin_for(3.0)
    pub = ros_node.create_publisher(JointTrajectory, TRAJECTORY.name, 10)
    assert ros_node.spin_until(lambda: pub.get_subscription_count() >= 1, 30.0)
    times, points = lemniscate(2.0, 1.0, 10.0, 2, (0.0, 1.0), 3.0, spacing_s=0.02)
    sent_s = current_stamp(ros_node)
    pub.publish(trajectory(times, points))
    ros_node.spin_for(times[-1] + 3.0)
    # a one-shot publisher that waits for one match (`ros2 topic pub --once -w 1`) and exits at once:
    # the controller is the setpoint's only subscriber, so that match is the controller, which acts on it
    acting = {}
    ros_node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: acting.update(
        {s.name: {kv.key: kv.value for kv in s.values} for s in m.status if s.name.endswith('controller_node')}), 50)
    assert {i.node_name for i in ros_node.get_subscriptions_info_by_topic(SETPOINT.name)} == {'controller_node'}
    for waits, (y, z) in ((1, (0.5, 1.2)), (2, (0.4, 1.2)), (1, (0.5, 1.2))):  # -w 2 too: the controller's twin
        subprocess.run([sys.executable, '-c', ONE_SHOT, str(y), str(z), str(waits)], check=True, timeout=60)
        assert ros_node.spin_until(lambda: any(v.get('setpoint_y_m') == str(y) for v in acting.values()), 5.0), \
            f'the controller never acted on the one-shot setpoint ({y}, {z}) with -w {waits}'
    ros_node.spin_for(1.0)
    codes = suite.stop()
    assert all(c == 0 for c in codes.values()), codes
    topics = read_suite_topics(suite.bag_path)
    cmd, state = topics['command'], topics['state']
    # while the trajectory arrived and was fitted, each step's command reached the recorder within 25 ms
    # of that step's state: measured against the state, a stall of the recorder itself (every topic
    # late together, seen once) is not taken for the controller's
    window = (cmd.stamp_s > sent_s - 0.5) & (cmd.stamp_s < sent_s + 1.5)
    state_log_s = dict(zip(np.round(state.stamp_s / 0.01).astype(int), state.log_s))
    late_s = np.array([log_s - state_log_s[k] for k, log_s in
                       zip(np.round(cmd.stamp_s[window] / 0.01).astype(int), cmd.log_s[window]) if k in state_log_s])
    print(f'the latest command after its state while the trajectory arrived: {1e3 * late_s.max():.1f} ms, '
          f'largest gap between commands: {1e3 * np.diff(cmd.log_s[window]).max():.1f} ms')
    # the spline through every point took 1 s at 260 points, minutes at 1,300 (the issue)
    assert len(late_s) > 150 and late_s.max() < 0.025
    assert np.all(np.diff(np.round(cmd.stamp_s[window] / 0.01)) == 1)  # and no step went without one
    # flown: the payload within 2 cm RMS of the points, at their times from the trajectory's start
    accepted = topics['accepted_setpoint']
    x = state.states()
    # from the step the controller started it at (accepted_trajectory), not from when the test sent it:
    # a 64 kB message may take a few steps to arrive
    (accepted_trajectory,) = [TYPESTORE.deserialize_cdr(raw.data, raw.msgtype) for raw in iter_messages(suite.bag_path)[1]
                              if raw.topic.endswith(ACCEPTED_TRAJECTORY.name)]
    start = accepted_trajectory.header.stamp.sec + 1e-9 * accepted_trajectory.header.stamp.nanosec
    assert len(accepted_trajectory.points) == len(times) and start >= sent_s - 1e-6
    k = np.searchsorted(state.stamp_s, start + np.array(times) - 1e-6)
    payload = np.column_stack([x[k, 0] + 0.8 * np.sin(x[k, 4]), x[k, 2] - 0.8 * np.cos(x[k, 4])])
    rms = float(np.sqrt(np.mean(np.sum((payload - np.array(points)) ** 2, axis=1))))
    assert rms <= 0.02, rms
    # every setpoint the controller acted on is in the bag, the one-shot's too, at the step it took effect
    np.testing.assert_allclose(accepted.yz[-1], (0.5, 1.2))
    assert accepted.stamp_s[-1] > start + times[-1]
    segments = analyse_bag(suite.bag_path)['segments']
    assert [round(s['setpoint_y_m'], 3) for s in segments][-1] == 0.5
