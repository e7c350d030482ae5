"""The recorder node: every suite topic, /diagnostics, /parameter_events and /clock to a rosbag2
MCAP bag (rosbags), receive time as log time, flushed every half second so a killed recorder loses
at most that.

    ros2 run uav_payload_bringup recorder_node --ros-args --params-file config/uav_payload.yaml \
        -p bag_directory:=bags -p params_file:=config/uav_payload.yaml
"""

from __future__ import annotations

import datetime
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, WrenchStamped
from rcl_interfaces.msg import ParameterEvent
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from uav_payload_sim.bag import BagWriteError, SuiteBagWriter
from uav_payload_sim.node_support import (
    OK, TOPIC_COMMAND, TOPIC_DIAGNOSTICS, TOPIC_ESTIMATE, TOPIC_MEASUREMENT, TOPIC_SETPOINT, TOPIC_STATE,
    ParameterError, SuiteNode, run,
)
from uav_payload_sim.parameters import ParamSpec

RECORDER_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec('bag_directory', 'bags', '', 'folder that receives one bag folder per run', kind='str',
              read_only=True),
    ParamSpec('bag_name', '', '', "this run's bag folder (default: uav_payload_<date>_<time>)", kind='str',
              read_only=True),
    ParamSpec('params_file', '', '', 'parameters file to keep with the bag (params.yaml in the bag folder)',
              kind='str', read_only=True),
)

#: Deep queues: in lockstep the suite may outrun the recorder for a moment, and a full queue drops.
RECORDER_QUEUE_DEPTH = 2000

TOPICS = {
    TOPIC_STATE: JointState, TOPIC_MEASUREMENT: JointState, TOPIC_ESTIMATE: JointState,
    TOPIC_COMMAND: WrenchStamped, TOPIC_SETPOINT: PointStamped,
    TOPIC_DIAGNOSTICS: DiagnosticArray, '/clock': Clock,
    # every node announces its parameter changes here: the bag shows what was retuned, and when
    '/parameter_events': ParameterEvent,
}


class RecorderNode(SuiteNode):
    """Writes what it receives, serialised as received (raw CDR), to the bag."""

    def __init__(self) -> None:
        super().__init__('recorder_node', RECORDER_PARAMETERS)
        v = self.values
        name = v['bag_name'] or datetime.datetime.now().strftime('uav_payload_%Y%m%d_%H%M%S')
        self.path = Path(v['bag_directory']) / name
        params_text = None
        if v['params_file']:
            try:
                params_text = Path(v['params_file']).read_text()
            except OSError as exc:
                raise ParameterError(f"recorder_node: parameter 'params_file': {exc}") from None
        # names as remapped and namespaced for this node, so the bag shows what was on the wire
        resolved = {topic: self.resolve_topic_name(topic) for topic in TOPICS}
        types = {resolved[t]: f'{m.__module__.split(".")[0]}/msg/{m.__name__}' for t, m in TOPICS.items()}
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.bag = SuiteBagWriter(self.path, topics=types, params_file_text=params_text, flush=True)
        except (BagWriteError, OSError) as exc:
            raise ParameterError(f'recorder_node: {exc}') from None
        self.counts: dict[str, int] = {}
        self.subscriptions_by_topic = {}
        for topic, msg_type in TOPICS.items():
            self.subscriptions_by_topic[resolved[topic]] = self.create_subscription(msg_type, topic, self._writer_for(resolved[topic]), RECORDER_QUEUE_DEPTH,
                                     raw=True)
        self.closed = False
        self.get_logger().info(f'recording to {self.path}')

    def _writer_for(self, topic: str):
        def write(data: bytes) -> None:
            if self.closed:
                return
            self.bag.write_raw(topic, self.get_clock().now().nanoseconds, data)
            self.counts[topic] = self.counts.get(topic, 0) + 1
        return write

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
        return OK, f'recording to {self.path}', values


def main(args=None) -> int:
    """Entry point of `ros2 run uav_payload_bringup recorder_node`."""
    return run(RecorderNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
