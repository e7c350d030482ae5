"""Markers of the live suite: the sim draws the vehicle, the estimator its ghost, the controller the
setpoint and the reference, each at marker_rate_hz, recorded in the bag; the analysis ignores them.
And /tf (tf2_msgs, built in the workspace) from the sim at the same rate: world -> uav_body -> payload."""

import collections

import numpy as np
from rosbags.typesys import Stores, get_typestore

from uav_payload_analysis.analysis import analyse_bag
from uav_payload_core.bagread import iter_messages

from .test_suite import publish_setpoint, wait_for_commands

STORE = get_typestore(Stores.ROS2_JAZZY)


def test_each_node_draws_its_markers_at_the_marker_rate_and_the_bag_keeps_them(ros_node, start_suite):
    suite = start_suite(record=True, name='markers')
    wait_for_commands(ros_node)
    publish_setpoint(ros_node, 0.5, 1.2)
    ros_node.spin_for(4.0)
    codes = suite.stop()
    assert all(c == 0 for c in codes.values()), codes
    by_source = collections.defaultdict(list)
    _, messages = iter_messages(suite.bag_path)
    for raw in messages:
        if raw.topic == '/tf':
            tf = STORE.deserialize_cdr(raw.data, raw.msgtype)
            assert [(t.header.frame_id, t.child_frame_id) for t in tf.transforms] == [
                ('world', 'uav_body'), ('uav_body', 'payload')]
            by_source['tf'].append(raw.log_ns * 1e-9)
        if raw.topic == '/uav_payload/markers':
            array = STORE.deserialize_cdr(raw.data, raw.msgtype)
            namespaces = {m.ns for m in array.markers}
            assert all(m.header.frame_id == 'world' and m.frame_locked for m in array.markers)
            source = 'sim' if 'uav' in namespaces else 'estimator' if 'estimate/uav' in namespaces else 'controller'
            by_source[source].append(raw.log_ns * 1e-9)
            if source == 'controller':
                assert {'setpoint', 'reference'} <= namespaces
    for source, times in by_source.items():
        rate = (len(times) - 1) / (times[-1] - times[0])
        assert 24.0 < rate < 34.0, (source, rate)  # 30 Hz, off the 100 Hz steps
    assert set(by_source) == {'sim', 'estimator', 'controller', 'tf'}
    result = analyse_bag(suite.bag_path)
    assert result['loop']['topics']['state']['rate_hz'] > 95.0
    assert np.isfinite(result['segments'][-1]['final_error_m'])
