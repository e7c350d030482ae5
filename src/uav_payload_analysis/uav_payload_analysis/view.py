"""A view bag of any run for Foxglove (uav_payload_analyze BAG --view OUT.mcap): the bag's topics as
recorded, plus /tf (world -> uav_body -> payload) and the markers recomputed from the recorded states
at 30 Hz: the vehicle, the payload's trail, the estimate's ghost, the setpoint and the reference, as
the live nodes draw them (uav_payload_core.visual). Works for bags recorded before markers existed
and for `ros2 bag record` bags: no tf2 install is needed, the rosbags typestore has the definitions.
"""

from __future__ import annotations

import heapq
from collections.abc import Iterator
from pathlib import Path

import numpy as np
from mcap.writer import Writer

from uav_payload_core import visual
from uav_payload_core.bag import TYPESTORE
from uav_payload_core.bagread import iter_messages, read_suite_topics
from uav_payload_core.contract import MARKERS, TF
from uav_payload_core.model import Params, payload_position

from .analysis import setpoints_in_force

VIEW_RATE_HZ = 30.0
ROSBAGS_TYPES = visual.MessageTypes(lambda name: TYPESTORE.types[name], lambda: np.zeros(0, dtype=np.uint8))
#: The model drawn when the bag has no params file.
DEFAULT_MODEL = Params(1.0, 0.3, 0.8, 0.02)


def _latest(series, t: float):
    """The row of a series at or before log time t (None before its first)."""
    if series is None:
        return None
    k = int(np.searchsorted(series.log_s, t, side='right')) - 1
    return k if k >= 0 else None


def view_messages(topics: dict, plant: Params, model: Params, rate_hz: float = VIEW_RATE_HZ) \
        -> Iterator[tuple[int, str, str, bytes]]:
    """(log_ns, topic, msgtype, cdr) of /tf and the markers at rate_hz along the recorded states; the
    markers beside the state topic (in its namespace)."""
    state = topics.get('state')
    if state is None or len(state.log_s) == 0:
        return
    x_all = state.states()
    estimate, reference, setpoint = topics.get('state_estimate'), topics.get('reference'), setpoints_in_force(topics)
    x_est = estimate.states() if estimate is not None else None
    x_ref = reference.states() if reference is not None else None
    trail = visual.TrailBuffer()
    times = np.arange(state.log_s[0], state.log_s[-1] + 1e-9, 1.0 / rate_hz)
    markers_topic = topics['topic_names']['state'][:-len('state')] + MARKERS.key
    for t in times:
        k = _latest(state, t)
        x = x_all[k]
        stamp_ns = int(round(state.stamp_s[k] * 1e9))
        log_ns = int(round(state.log_s[k] * 1e9))
        trail.add(payload_position(x, plant))
        shapes = visual.vehicle(x, plant) + [visual.trail(trail.points),
                                             visual.label(x, float(state.stamp_s[k] - state.stamp_s[0]), 'recorded')]
        j = _latest(estimate, t)
        if j is not None:
            shapes += visual.vehicle(x_est[j], model, ns='estimate/', alpha=0.3)
        j = _latest(setpoint, t)
        if j is not None:
            shapes.append(visual.setpoint(setpoint.yz[j]))
        j = _latest(reference, t)
        if j is not None:
            shapes += visual.reference(x_ref[j], model)
        yield log_ns, markers_topic, MARKERS.msgtype, bytes(TYPESTORE.serialize_cdr(
            visual.marker_array(shapes, stamp_ns, ROSBAGS_TYPES), MARKERS.msgtype))
        yield log_ns, TF.name, TF.msgtype, bytes(TYPESTORE.serialize_cdr(
            visual.tf_message(visual.transforms(x, plant), stamp_ns, ROSBAGS_TYPES), TF.msgtype))


def write_view(bag: Path, out: Path, plant: Params | None = None, model: Params | None = None) -> dict:
    """Write the view MCAP of a bag (plant: the model of the true states; model: the controller's and
    the filter's, for the ghost and the reference; default: the params file's defaults). Returns
    {'path', 'messages', 'generated', 'skipped_topics'}."""
    plant, model = plant or DEFAULT_MODEL, model or DEFAULT_MODEL
    topics = read_suite_topics(bag)
    truncated, recorded = iter_messages(bag)
    out.parent.mkdir(parents=True, exist_ok=True)
    generated = view_messages(topics, plant, model)
    kept = ((raw.log_ns, raw.topic, raw.msgtype, raw.data) for raw in recorded
            if not raw.topic.endswith(MARKERS.name) and raw.topic != TF.name)
    schemas: dict[str, int] = {}
    channels: dict[str, int] = {}
    skipped: set[str] = set()
    counts = {'messages': 0, 'generated': 0}
    with out.open('wb') as stream:
        writer = Writer(stream)
        writer.start(profile='ros2', library='uav-payload view')
        for log_ns, topic, msgtype, data in heapq.merge(kept, generated, key=lambda m: m[0]):
            if topic not in channels:
                if msgtype not in schemas:
                    try:
                        # ros_version=2: rosbags' default spells the ROS 1 `time`, which the ros2msg
                        # encoding does not have (strict ROS 2 decoders refuse the channel).
                        definition, _ = TYPESTORE.generate_msgdef(msgtype, ros_version=2)
                    except KeyError:
                        skipped.add(topic)  # a type the typestore does not know: left out
                        channels[topic] = -1
                        continue
                    schemas[msgtype] = writer.register_schema(name=msgtype, encoding='ros2msg',
                                                              data=definition.encode())
                channels[topic] = writer.register_channel(topic=topic, message_encoding='cdr',
                                                          schema_id=schemas[msgtype])
            if channels[topic] < 0:
                continue
            writer.add_message(channels[topic], log_time=log_ns, data=data, publish_time=log_ns)
            counts['messages'] += 1
            counts['generated'] += topic in (TF.name,) or topic.endswith(MARKERS.name)
        writer.finish()
    return {'path': str(out), 'truncated_source': truncated, 'skipped_topics': sorted(skipped), **counts}

