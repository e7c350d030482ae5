"""The fast CDR serialisers and decoders against rosbags' generic ones, byte for byte."""

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from uav_payload_core import cdr
from uav_payload_core.layout import JOINT_NAMES

STORE = get_typestore(Stores.ROS2_JAZZY)
T = STORE.types


def header(stamp_ns, frame):
    sec, nsec = divmod(stamp_ns, 10**9)
    return T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=sec, nanosec=nsec), frame_id=frame)


@pytest.mark.parametrize('stamp_ns', [0, 1, 10**9 + 5, 1234 * 10**9 + 999_999_999])
@pytest.mark.parametrize('with_velocity', [True, False])
def test_joint_state_bytes(rng, stamp_ns, with_velocity):
    pos = rng.normal(size=4)
    vel = rng.normal(size=4) if with_velocity else np.zeros(0)
    msg = T['sensor_msgs/msg/JointState'](header=header(stamp_ns, ''), name=list(JOINT_NAMES), position=pos,
                                          velocity=vel, effort=np.zeros(0))
    assert cdr.joint_state(stamp_ns, pos.tolist(), vel.tolist()) == bytes(
        STORE.serialize_cdr(msg, 'sensor_msgs/msg/JointState'))


@pytest.mark.parametrize('frame', ['uav_body', 'world', '', 'abc'])
def test_wrench_and_point_bytes(rng, frame):
    fy, fz, tx = rng.normal(size=3)
    vec = T['geometry_msgs/msg/Vector3']
    wrench = T['geometry_msgs/msg/WrenchStamped'](
        header=header(77 * 10**7, frame),
        wrench=T['geometry_msgs/msg/Wrench'](force=vec(x=0.0, y=fy, z=fz), torque=vec(x=tx, y=0.0, z=0.0)))
    assert cdr.wrench_stamped(77 * 10**7, frame, fy, fz, tx) == bytes(
        STORE.serialize_cdr(wrench, 'geometry_msgs/msg/WrenchStamped'))
    point = T['geometry_msgs/msg/PointStamped'](header=header(5, frame), point=T['geometry_msgs/msg/Point'](
        x=0.0, y=fy, z=fz))
    assert cdr.point_stamped(5, frame, 0.0, fy, fz) == bytes(
        STORE.serialize_cdr(point, 'geometry_msgs/msg/PointStamped'))


def test_fast_cdr_decoders_agree_with_rosbags(rng):
    store = STORE
    for names, frame, vel in ((['y', 'z', 'theta', 'phi'], '', 4), (['phi', 'y', 'z', 'theta'], 'base', 4),
                              (['y', 'z', 'theta', 'phi'], '', 0), (['a', 'bb', 'ccc'], 'xyz', 3)):
        pos, v = rng.normal(size=len(names)), rng.normal(size=vel)
        header = T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=12, nanosec=345), frame_id=frame)
        msg = T['sensor_msgs/msg/JointState'](header=header, name=names, position=pos, velocity=v, effort=np.zeros(0))
        data = bytes(store.serialize_cdr(msg, 'sensor_msgs/msg/JointState'))
        stamp, got_names, got_pos, got_vel = cdr.read_joint_state(data)
        assert stamp == 12 * 10**9 + 345 and got_names == names
        np.testing.assert_array_equal(got_pos, pos)
        np.testing.assert_array_equal(got_vel, v)
    assert cdr.read_wrench_stamped(cdr.wrench_stamped(7, 'world', 1.0, 2.0, 3.0)) == (
        7, 'world', (0.0, 1.0, 2.0, 3.0, 0.0, 0.0))
    with pytest.raises(ValueError):
        cdr.read_joint_state(b'\x00\x01\x00\x00' + b'\xff' * 20)


def test_the_marker_array_writer_agrees_with_rosbags_byte_for_byte(params):
    from uav_payload_analysis.view import ROSBAGS_TYPES
    from uav_payload_core import visual

    x = [0.3, 0.1, 1.2, 0.0, -0.2, 0.4, 0.1, 0.0]
    for shapes in (visual.vehicle(x, params) + [visual.trail([(0.1 * k, 1.0) for k in range(7)]),
                                                visual.label(x, 3.25, 'commands ok')],
                   visual.vehicle(x, params, ns='estimate/', alpha=0.3),
                   [visual.setpoint((1.0, 2.0))] + visual.reference(x, params), []):
        for stamp in (0, 1797238319091234567):
            expected = STORE.serialize_cdr(visual.marker_array(shapes, stamp, ROSBAGS_TYPES),
                                           'visualization_msgs/msg/MarkerArray')
            assert cdr.marker_array(shapes, stamp, 'world') == bytes(expected)


def test_a_joint_trajectory_reads_as_rclpy_wrote_it():
    from builtin_interfaces.msg import Duration
    from rclpy.serialization import serialize_message
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from uav_payload_core.cdr import read_joint_trajectory

    msg = JointTrajectory()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345
    msg.header.frame_id = 'world'
    msg.joint_names = ['z', 'y']
    for k in range(5):
        point = JointTrajectoryPoint()
        point.positions = [1.0 + k, -0.5 * k]
        if k % 2:
            point.velocities = [0.1, 0.2]
            point.accelerations = [0.3, -0.4]
        point.effort = [9.0] * (k % 3)
        point.time_from_start = Duration(sec=k, nanosec=250_000_000)
        msg.points.append(point)
    stamp, names, points = read_joint_trajectory(bytes(serialize_message(msg)))
    assert stamp == 12 * 10**9 + 345 and names == ['z', 'y']
    assert [p[0] for p in points] == [k * 10**9 + 250_000_000 for k in range(5)]
    assert [p[1] for p in points] == [(1.0 + k, -0.5 * k) for k in range(5)]
    assert points[1][2:] == ((0.1, 0.2), (0.3, -0.4)) and points[2][2:] == ((), ())


@pytest.mark.parametrize('n_points', [0, 1, 7])
def test_the_joint_trajectory_writer_agrees_with_rosbags_byte_for_byte(rng, n_points):
    times_ns = np.cumsum(rng.integers(1, 3 * 10**9, n_points))
    positions = rng.normal(size=(n_points, 2))
    msg = T['trajectory_msgs/msg/JointTrajectory'](
        header=header(1234 * 10**9 + 5, 'world'), joint_names=['y', 'z'],
        points=[T['trajectory_msgs/msg/JointTrajectoryPoint'](
            positions=p, velocities=np.zeros(0), accelerations=np.zeros(0), effort=np.zeros(0),
            time_from_start=T['builtin_interfaces/msg/Duration'](sec=int(t // 10**9), nanosec=int(t % 10**9)))
            for t, p in zip(times_ns, positions)])
    data = cdr.joint_trajectory(1234 * 10**9 + 5, 'world', ['y', 'z'], list(zip(times_ns, positions.tolist())))
    assert data == bytes(STORE.serialize_cdr(msg, 'trajectory_msgs/msg/JointTrajectory'))
    _, names, points = cdr.read_joint_trajectory(data)
    assert names == ['y', 'z'] and [p[0] for p in points] == list(times_ns)


def test_a_truncated_joint_trajectory_is_a_value_error():
    from builtin_interfaces.msg import Duration
    from rclpy.serialization import serialize_message
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from uav_payload_core.cdr import read_joint_trajectory

    msg = JointTrajectory()
    msg.joint_names = ['y', 'z']
    msg.points = [JointTrajectoryPoint(positions=[1.0, 2.0], time_from_start=Duration(sec=1))] * 3
    data = bytes(serialize_message(msg))
    for cut in (len(data) // 2, 100, 60, 30):
        with pytest.raises(ValueError):
            read_joint_trajectory(data[:cut])
