"""The recorder node: every topic of contract.RECORDED_TOPICS (the suite's topics, /diagnostics,
/parameter_events, /clock) to a rosbag2 MCAP bag (rosbags), receive time as log time, flushed every
half second so a killed recorder loses at most that.

It subscribes to the measurements only once it hears the sim, the estimator and the controller (or
after READY_TIMEOUT_S): the sim's first step waits for the recorder's measurement subscription
(start_subscribers 2), so the bag has the run from its first step however the suite was started.

    ros2 run uav_payload_bringup recorder_node --ros-args --params-file config/uav_payload.yaml \
        -p bag_directory:=bags -p params_file:=config/uav_payload.yaml
"""

from __future__ import annotations

import datetime
import time
from pathlib import Path

from uav_payload_core.bag import BagWriteError, SuiteBagWriter
from uav_payload_core.contract import COMMAND, ESTIMATE, LATCHED_TOPICS, MEASUREMENT, RECORDED_TOPICS, RECORDER_NODE, \
    STATE, Topic
from uav_payload_core.parameters import RECORDER_PARAMETERS
from uav_payload_ros.node_support import LATCHED_QOS, OK, WARN, ParameterError, SuiteNode, message_available, \
    message_class, run, steady_clock

#: Deep queues: in lockstep the suite may outrun the recorder for a moment, and a full queue drops.
RECORDER_QUEUE_DEPTH = 2000
#: After a stop request: the recorder takes what its readers still queue until DRAIN_IDLE_S pass without
#: a message, for at most DRAIN_MAX_S (s). In lockstep the suite can run ahead of the recorder, and a
#: stop that closed the bag at once lost that tail (1.6 s of simulated time, once, on a loaded machine).
DRAIN_IDLE_S = 0.2
DRAIN_MAX_S = 5.0
#: The publishers heard before the measurements are recorded, and how long to wait for them (s).
READY_PUBLISHERS = (STATE, ESTIMATE, COMMAND)
READY_TIMEOUT_S = 30.0


class RecorderNode(SuiteNode):
    """Writes what it receives, serialised as received (raw CDR), to the bag."""

    #: not in the loop: its threads run at half the loop's realtime_priority (node_support)
    OFF_LOOP = True

    def __init__(self) -> None:
        super().__init__(RECORDER_NODE, RECORDER_PARAMETERS)
        v = self.values
        name = v['bag_name'] or datetime.datetime.now().strftime('uav_payload_%Y%m%d_%H%M%S')
        self.path = Path(v['bag_directory']) / name
        params_text = None
        if v['params_file']:
            try:
                params_text = Path(v['params_file']).read_text()
            except OSError as exc:
                raise ParameterError(f"{RECORDER_NODE}: parameter 'params_file': {exc}") from None
        # what this install can subscribe to (tf2_msgs is built in the workspace: src/tf2_msgs)
        self.topics = [t for t in RECORDED_TOPICS if message_available(t)]
        for missing in sorted(set(RECORDED_TOPICS) - set(self.topics), key=lambda t: t.name):
            self.get_logger().info(f'{missing.msgtype} is not installed: {missing.name} is not recorded')
        # names as remapped and namespaced for this node, so the bag shows what was on the wire
        self.resolved = {topic: self.resolve_topic_name(topic.name) for topic in self.topics}
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.bag = SuiteBagWriter(self.path, topics={self.resolved[t]: t.msgtype for t in self.topics},
                                      params_file_text=params_text, flush=True)
        except (BagWriteError, OSError) as exc:
            raise ParameterError(f'{RECORDER_NODE}: {exc}') from None
        self.counts: dict[str, int] = {}
        self.subscriptions_by_topic = {}
        for topic in self.topics:
            if topic != MEASUREMENT:
                self._subscribe(topic)
        self.closed = False
        self.started_s = time.monotonic()
        self.ready_timer = self.create_timer(0.05, self._wait_for_publishers, clock=steady_clock())
        self.get_logger().info(f'recording to {self.path}')

    def _subscribe(self, topic: Topic) -> None:
        qos = LATCHED_QOS if topic in LATCHED_TOPICS else RECORDER_QUEUE_DEPTH
        self.subscriptions_by_topic[self.resolved[topic]] = self.create_subscription(
            message_class(topic), topic.name, self._writer_for(self.resolved[topic]), qos, raw=True)

    def _wait_for_publishers(self) -> None:
        heard = all(self.subscriptions_by_topic[self.resolved[t]].get_publisher_count() > 0 for t in READY_PUBLISHERS)
        if heard or time.monotonic() - self.started_s > READY_TIMEOUT_S:
            self.ready_timer.cancel()
            self._subscribe(MEASUREMENT)
            if not heard:
                self.get_logger().warn(f'not every publisher of {[t.name for t in READY_PUBLISHERS]} heard within '
                                       f'{READY_TIMEOUT_S:g} s; recording the measurements anyway')

    def _writer_for(self, topic: str):
        def write(data: bytes) -> None:
            if self.closed:
                return
            self.bag.write_raw(topic, self.get_clock().now().nanoseconds, data)
            self.counts[topic] = self.counts.get(topic, 0) + 1
        return write

    def drain(self, executor) -> None:
        """Asked to stop: write what the readers still hold, then return (node_support.run_nodes)."""
        start = last = time.monotonic()
        before = seen = sum(self.counts.values())
        while time.monotonic() - last < DRAIN_IDLE_S and time.monotonic() - start < DRAIN_MAX_S:
            executor.spin_once(timeout_sec=0.05)
            count = sum(self.counts.values())
            if count != seen:
                seen, last = count, time.monotonic()
        if seen > before:
            self.log_info(f'stopping: wrote the {seen - before} messages still queued '
                          f'({time.monotonic() - start:.2f} s)')

    def shutdown(self) -> None:
        """Close the bag (MCAP summary, metadata.yaml)."""
        if not self.closed:
            self.closed = True
            self.bag.close()
            self.log_info(f'bag closed: {self.path} ({sum(self.counts.values())} messages)')

    def diagnostic_status(self):
        values = {f'messages {k}': v for k, v in sorted(self.counts.items())}
        values.update({f'publishers {k}': sub.get_publisher_count()
                       for k, sub in sorted(self.subscriptions_by_topic.items())})
        if self.resolved[MEASUREMENT] not in self.subscriptions_by_topic:
            return WARN, f'waiting for the suite before recording to {self.path}', values
        return OK, f'recording to {self.path}', values


def main(args=None) -> int:
    """Entry point of `ros2 run uav_payload_bringup recorder_node`."""
    return run(RecorderNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
