"""The suite's middleware settings: UDP without shared memory for every discovery range, a
user's own profile kept, and a Fast DDS participant that really runs with the profile (its process
maps no shared memory) and still finds an observer with the defaults, and a reliable reader that lost
datagrams repaired within the profiles' heartbeat."""

import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from uav_payload_ros.middleware import (
    LOCALHOST_PROFILE, NETWORK_PROFILE, PROFILES_VARIABLE, RANGE_VARIABLE, MiddlewareError, suite_environment,
)


@pytest.mark.parametrize(('env', 'expected'), [
    ({}, {RANGE_VARIABLE: 'SYSTEM_DEFAULT', PROFILES_VARIABLE: str(LOCALHOST_PROFILE)}),
    ({RANGE_VARIABLE: 'LOCALHOST'}, {RANGE_VARIABLE: 'SYSTEM_DEFAULT', PROFILES_VARIABLE: str(LOCALHOST_PROFILE)}),
    ({RANGE_VARIABLE: 'SUBNET'}, {RANGE_VARIABLE: 'SUBNET', PROFILES_VARIABLE: str(NETWORK_PROFILE)}),
    ({RANGE_VARIABLE: 'SUBNET', PROFILES_VARIABLE: '/mine.xml'}, {RANGE_VARIABLE: 'SUBNET'}),
    ({'UAV_PAYLOAD_FASTDDS_PROFILE': 'off'}, {RANGE_VARIABLE: 'LOCALHOST'}),
    ({'UAV_PAYLOAD_FASTDDS_PROFILE': '/x.xml'}, {RANGE_VARIABLE: 'LOCALHOST', PROFILES_VARIABLE: '/x.xml'}),
    ({'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}, {RANGE_VARIABLE: 'LOCALHOST'}),
    ({RANGE_VARIABLE: 'OFF'}, {RANGE_VARIABLE: 'OFF'}),
])
def test_the_suite_environment_for_each_case(env, expected):
    assert suite_environment(env) == expected


def test_an_unknown_discovery_range_is_one_clear_error():
    with pytest.raises(MiddlewareError, match="ROS_AUTOMATIC_DISCOVERY_RANGE='LAN' is none of"):
        suite_environment({RANGE_VARIABLE: 'LAN'})


@pytest.mark.parametrize('profile', [LOCALHOST_PROFILE, NETWORK_PROFILE])
def test_the_profiles_use_udp_only_with_large_buffers_and_a_fast_heartbeat(profile):
    ns = {'d': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
    root = ET.parse(profile).getroot()
    (participant,) = root.iter(f'{{{ns["d"]}}}participant')
    assert participant.get('is_default_profile') == 'true'
    assert participant.find('d:rtps/d:useBuiltinTransports', ns).text == 'false'
    (transport,) = root.iter(f'{{{ns["d"]}}}transport_descriptor')
    assert transport.find('d:type', ns).text == 'UDPv4'
    assert int(transport.find('d:receiveBufferSize', ns).text) >= 1 << 20
    (writer,) = root.iter(f'{{{ns["d"]}}}data_writer')
    assert writer.get('is_default_profile') == 'true'
    period = writer.find('d:times/d:heartbeatPeriod', ns)
    assert int(period.find('d:sec', ns).text) + int(period.find('d:nanosec', ns).text) * 1e-9 <= 0.1


PEER = r'''
import sys, time, rclpy
from rclpy.node import Node
rclpy.init()
node = Node('peer_' + sys.argv[1])
end = time.monotonic() + 20
while time.monotonic() < end and not any(n.startswith('peer_') and n != 'peer_' + sys.argv[1]
                                         for n in node.get_node_names()):
    rclpy.spin_once(node, timeout_sec=0.1)
print(sorted(n for n in node.get_node_names() if n.startswith('peer_')), flush=True)
time.sleep(1.0)
# Fast DDS's shared-memory transport maps its segments from /dev/shm
shm = [line.split()[-1] for line in open('/proc/self/maps') if '/dev/shm/fastrtps' in line]
print('shared memory:', sorted(set(shm)), flush=True)
'''


def test_a_node_with_the_suite_settings_and_one_with_the_defaults_find_each_other(ros_domain):
    """The suite (UDP on loopback) and an observer with rmw_fastrtps's LOCALHOST defaults (shared
    memory and UDP) discover each other: a `ros2 topic echo` needs nothing set."""
    import os

    suite_env = {**os.environ, **suite_environment({})}
    observer_env = {**os.environ, RANGE_VARIABLE: 'LOCALHOST'}
    observer_env.pop(PROFILES_VARIABLE, None)
    a = subprocess.Popen([sys.executable, '-c', PEER, 'suite'], env=suite_env, stdout=subprocess.PIPE, text=True)
    b = subprocess.Popen([sys.executable, '-c', PEER, 'observer'], env=observer_env, stdout=subprocess.PIPE, text=True)
    out_a, _ = a.communicate(timeout=60)
    out_b, _ = b.communicate(timeout=60)
    assert "'peer_observer'" in out_a and "'peer_suite'" in out_b
    # the suite's process maps no shared memory; the observer's does (so the check sees it)
    assert 'shared memory: []' in out_a
    assert 'shared memory: []' not in out_b and 'fastrtps' in out_b



PROBE_READER = r'''
import sys, time, rclpy
from rclpy.node import Node
from std_msgs.msg import UInt32
rclpy.init()
node = Node('repair_reader')
got = set()
node.create_subscription(UInt32, 'repair_probe', lambda m: got.add(m.data), 1000)
print('ready', flush=True)
end = time.monotonic() + 20
while len(got) < int(sys.argv[1]) and time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.01)
print(len(got), time.monotonic(), flush=True)
'''
PROBE_WRITER = r'''
import sys, time, rclpy
from rclpy.node import Node
from std_msgs.msg import UInt32
rclpy.init()
node = Node('repair_writer')
pub = node.create_publisher(UInt32, 'repair_probe', 1000)
while pub.get_subscription_count() == 0:
    rclpy.spin_once(node, timeout_sec=0.05)
time.sleep(0.5)
print('matched', flush=True)
sys.stdin.readline()
for i in range(int(sys.argv[1])):
    pub.publish(UInt32(data=i))
    time.sleep(0.001)
print(time.monotonic(), flush=True)
sys.stdin.readline()
'''


def _repair_time_s(writer_profile, reader_profile, samples=400) -> float:
    """A reliable reader stopped (SIGSTOP) while the writer sends samples at 1 kHz overflows its
    socket and loses datagrams; s from the writer's last send until the reader has every sample."""
    import os
    import signal

    env = {**os.environ, RANGE_VARIABLE: 'SYSTEM_DEFAULT'}
    reader = subprocess.Popen([sys.executable, '-c', PROBE_READER, str(samples)], stdout=subprocess.PIPE, text=True,
                              env={**env, PROFILES_VARIABLE: str(reader_profile)})
    writer = subprocess.Popen([sys.executable, '-c', PROBE_WRITER, str(samples)], stdout=subprocess.PIPE,
                              stdin=subprocess.PIPE, text=True, env={**env, PROFILES_VARIABLE: str(writer_profile)})
    try:
        assert reader.stdout.readline().strip() == 'ready'
        assert writer.stdout.readline().strip() == 'matched'
        reader.send_signal(signal.SIGSTOP)
        writer.stdin.write('\n')
        writer.stdin.flush()
        sent = float(writer.stdout.readline())
        reader.send_signal(signal.SIGCONT)
        received, done = reader.stdout.readline().split()
        assert int(received) == samples
        return float(done) - sent
    finally:
        reader.send_signal(signal.SIGCONT)
        for proc in (writer, reader):
            proc.kill()
            proc.wait()


def test_a_reader_that_lost_datagrams_is_repaired_within_the_profiles_heartbeat(tmp_path):
    # the reader's socket buffer at Fast DDS's minimum (64 KiB), so the burst overflows it for sure
    text = LOCALHOST_PROFILE.read_text()
    small = tmp_path / 'small_buffers.xml'
    small.write_text(text.replace('<receiveBufferSize>1048576<', '<receiveBufferSize>65536<'))
    # the same writer with Fast DDS's own heartbeat period (3 s): the loss is real, and it is the
    # heartbeat that repairs it
    slow = tmp_path / 'default_heartbeat.xml'
    slow.write_text(text[:text.index('    <data_writer')] + text[text.index('</data_writer>') + len('</data_writer>'):])
    assert _repair_time_s(LOCALHOST_PROFILE, small) < 0.6
    assert _repair_time_s(slow, small) > 0.6


def test_a_node_started_with_nothing_exported_sets_its_middleware_and_scheduler_itself(ros_domain, tmp_path):
    """`ros2 run` in a fresh shell: no ROS variable set. The node still runs UDP without shared memory
    (its process maps none) and its threads under SCHED_FIFO at realtime_priority."""
    import os
    import signal
    import time
    from pathlib import Path

    from uav_payload_bringup.launcher import executable_path

    from ..conftest import PARAMS_FILE

    env = {k: v for k, v in os.environ.items()
           if k not in (RANGE_VARIABLE, PROFILES_VARIABLE, 'FASTDDS_DEFAULT_PROFILES_FILE', 'UAV_PAYLOAD_FASTDDS_PROFILE')}
    log = tmp_path / 'estimator.log'
    with log.open('w') as out:
        proc = subprocess.Popen([str(executable_path('uav_payload_estimation', 'estimator_node')), '--ros-args',
                                 '--params-file', str(PARAMS_FILE)], stdout=out, stderr=subprocess.STDOUT, env=env)
    try:
        end = time.monotonic() + 30.0
        while 'SCHED_FIFO priority 20' not in log.read_text() and time.monotonic() < end and proc.poll() is None:
            time.sleep(0.1)
        assert 'SCHED_FIFO priority 20' in log.read_text(), log.read_text()
        maps = Path(f'/proc/{proc.pid}/maps').read_text()
        assert '/dev/shm/fastrtps' not in maps and 'libfastrtps' in maps
        threads = [int(t.name) for t in Path(f'/proc/{proc.pid}/task').iterdir()]
        assert len(threads) > 3
        assert all(os.sched_getscheduler(t) == os.SCHED_FIFO and os.sched_getparam(t).sched_priority == 20
                   for t in threads)
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0


def test_realtime_priority_applies_to_every_thread_and_goes_back(tmp_path):
    """set_realtime_priority: every thread of the process, a thread started later inherits it, 0 undoes
    it; out of range is a clear error."""
    import os
    import threading

    from uav_payload_ros.realtime import realtime_priority, set_realtime_priority, thread_ids

    def policies() -> set[int]:
        """The scheduling policies of this process's threads that still exist (others come and go)."""
        seen = set()
        for tid in thread_ids():
            try:
                seen.add(os.sched_getscheduler(tid))
            except ProcessLookupError:
                continue
        return seen

    started = threading.Event()
    stop = threading.Event()
    worker = threading.Thread(target=lambda: (started.set(), stop.wait()), daemon=True)
    worker.start()
    started.wait()
    try:
        assert set_realtime_priority(7) >= 2  # this thread and the worker at least
        assert policies() == {os.SCHED_FIFO}
        seen = []
        later = threading.Thread(target=lambda: seen.append(realtime_priority()))
        later.start()
        later.join()
        assert seen == [7]
    finally:
        set_realtime_priority(0)
        stop.set()
        worker.join()
    assert realtime_priority() == 0 and policies() == {os.SCHED_OTHER}
    with pytest.raises(ValueError, match='not within 0 to 99'):
        set_realtime_priority(100)


def test_the_law_builder_runs_below_the_loop_but_above_ordinary_processes():
    """The controller's law-building thread: SCHED_FIFO 1 under a loop at FIFO 20 (never descheduled by an
    ordinary process while it holds the GIL, and the loop preempts it); under the default scheduler as
    the loop is when the loop has no real-time priority."""
    import os
    from concurrent.futures import ThreadPoolExecutor

    from uav_payload_control.controller_node import _below_the_loop
    from uav_payload_ros.realtime import realtime_priority, set_realtime_priority

    def builder_priority() -> tuple[int, int]:
        with ThreadPoolExecutor(max_workers=1, initializer=_below_the_loop) as pool:
            return pool.submit(lambda: (os.sched_getscheduler(0), realtime_priority())).result()

    try:
        set_realtime_priority(20)
        assert builder_priority() == (os.SCHED_FIFO, 1)
    finally:
        set_realtime_priority(0)
    assert builder_priority() == (os.SCHED_OTHER, 0)
