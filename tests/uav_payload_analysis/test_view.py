"""The view bag: read back with the mcap library, every schema ros2msg with its full definition,
decoded with the rosbags typestore; markers at 30 Hz where the states put them, transforms that
agree with them; for a suite bag and for a bag of another recorder without markers."""

import math

import numpy as np
from mcap.reader import make_reader
from rosbags.typesys import Stores, get_typestore

from uav_payload_analysis.cli import main
from uav_payload_core.bagread import read_suite_topics
from uav_payload_core.config import load_suite_parameters
from uav_payload_core.scenarios import load_scenarios
from uav_payload_offline.closed_loop import run_closed_loop, write_run_bag

from ..conftest import PARAMS_FILE, decode_every_channel
from .synthetic import first_order_step, write_ros2_bag_record_style

STORE = get_typestore(Stores.ROS2_JAZZY)


def read_view(path):
    with path.open('rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        messages = [(channel.topic, schema.name, message.log_time, STORE.deserialize_cdr(message.data, schema.name))
                    for schema, channel, message in reader.iter_messages()]
    return schemas, messages


def test_a_view_bag_of_an_offline_run_draws_the_flight(tmp_path, capsys):
    suite = load_suite_parameters(PARAMS_FILE)
    scenario = load_scenarios()[2]
    bag = tmp_path / 'run'
    write_run_bag(run_closed_loop(suite, scenario), bag, PARAMS_FILE.read_text())
    view = tmp_path / 'view.mcap'
    assert main([str(bag), '--view', str(view)]) == 0
    assert 'view:' in capsys.readouterr().out
    schemas, messages = read_view(view)
    for name, schema in schemas.items():
        assert schema.encoding == 'ros2msg'
        text = schema.data.decode()
        assert text.startswith(STORE.generate_msgdef(name, ros_version=2)[0][:40])
        assert not any(line.split()[:1] == ['time'] for line in text.splitlines())
    assert 'MSG: visualization_msgs/Marker' in schemas['visualization_msgs/msg/MarkerArray'].data.decode()
    markers = [m for topic, _, _, m in messages if topic == '/uav_payload/markers']
    tfs = [m for topic, _, _, m in messages if topic == '/tf']
    assert len(markers) == len(tfs) == int(scenario.duration_s * 30) + 1
    states = read_suite_topics(bag)['state']
    for array, tf in zip(markers[::100], tfs[::100]):
        stamp = array.markers[0].header.stamp.sec + 1e-9 * array.markers[0].header.stamp.nanosec
        k = int(np.argmin(np.abs(states.stamp_s - stamp)))
        y, z, theta = states.position[k, :3]
        shapes = {(m.ns, m.id): m for m in array.markers}
        payload = shapes['payload', 0].pose.position
        assert (payload.y, payload.z) == (y + 0.8 * math.sin(theta), z - 0.8 * math.cos(theta))
        assert {'estimate/payload', 'setpoint', 'reference', 'trail', 'text'} <= {m.ns for m in array.markers}
        world_body, body_payload = tf.transforms
        assert (world_body.child_frame_id, body_payload.header.frame_id) == ('uav_body', 'uav_body')
        # the payload frame's origin, composed through the body, is the payload marker
        q = world_body.transform.rotation
        v = np.array([body_payload.transform.translation.x, body_payload.transform.translation.y,
                      body_payload.transform.translation.z])
        u = np.array([q.x, q.y, q.z])
        rotated = v + 2.0 * np.cross(u, np.cross(u, v) + q.w * v)
        t = world_body.transform.translation
        np.testing.assert_allclose(np.array([t.x, t.y, t.z]) + rotated, [payload.x, payload.y, payload.z], atol=1e-12)
    # the recorded topics are in it too, as recorded
    assert sum(1 for topic, *_ in messages if topic == '/uav_payload/state') == len(states.stamp_s)
    # every channel of the view and of the offline bag decodes with the strict ROS 2 decoder too
    decoded = decode_every_channel(view)
    assert decoded['/uav_payload/markers'] == len(markers) and decoded['/tf'] == len(tfs)
    assert decode_every_channel(bag)['/uav_payload/state'] == len(states.stamp_s)


def test_a_bag_of_another_recorder_without_markers_gets_them(tmp_path):
    t, pos = first_order_step(0.4)
    bag = write_ros2_bag_record_style(tmp_path / 'rec', '/drone1', t, pos)
    view = tmp_path / 'v.mcap'
    assert main([str(bag), '--view', str(view)]) == 0
    _, messages = read_view(view)
    topics = {topic for topic, *_ in messages}
    assert {'/drone1/uav_payload/markers', '/tf', '/drone1/uav_payload/state'} <= topics
    assert set(decode_every_channel(view)) == topics


def test_view_needs_one_bag_and_a_bad_path_is_one_line(tmp_path, capsys):
    assert main([str(tmp_path / 'nothing'), '--view', str(tmp_path / 'v.mcap')]) == 2
    assert 'does not exist' in capsys.readouterr().err
