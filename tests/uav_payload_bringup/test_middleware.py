"""The suite's middleware settings: UDP without shared memory for every discovery range, a
user's own profile kept, and a Fast DDS participant that really runs with the profile (its process
maps no shared memory) and still finds an observer with the defaults."""

import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from uav_payload_bringup.middleware import (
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
def test_the_profiles_use_udp_only(profile):
    ns = {'d': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
    root = ET.parse(profile).getroot()
    (participant,) = root.iter(f'{{{ns["d"]}}}participant')
    assert participant.get('is_default_profile') == 'true'
    assert participant.find('d:rtps/d:useBuiltinTransports', ns).text == 'false'
    kinds = [t.find('d:type', ns).text for t in root.iter(f'{{{ns["d"]}}}transport_descriptor')]
    assert kinds == ['UDPv4']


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
