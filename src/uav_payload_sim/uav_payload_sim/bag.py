"""Writing the suite's topics to a rosbag2 bag (MCAP storage) with the rosbags library."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.typesys import Stores, get_typestore

from .layout import JOINT_NAMES

#: Topic (relative name) -> message type, as in interfaces.md.
SUITE_TOPICS: dict[str, str] = {
    'uav_payload/state': 'sensor_msgs/msg/JointState',
    'uav_payload/measurement': 'sensor_msgs/msg/JointState',
    'uav_payload/state_estimate': 'sensor_msgs/msg/JointState',
    'uav_payload/command': 'geometry_msgs/msg/WrenchStamped',
    'uav_payload/setpoint': 'geometry_msgs/msg/PointStamped',
}
DIAGNOSTICS_TOPIC = ('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')
#: The parameters file used for a run is copied into its bag directory under this name.
PARAMS_FILE_NAME = 'params.yaml'

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_T = TYPESTORE.types
_EMPTY = np.zeros(0)


class BagWriteError(RuntimeError):
    """The bag cannot be created or written."""


def _stamp(stamp_ns: int):
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return _T['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec)


def topic_name(namespace: str, relative: str) -> str:
    """Absolute topic name of a relative suite topic under a namespace ('/' for none)."""
    ns = '/' + namespace.strip('/')
    return (ns.rstrip('/') + '/' + relative) if not relative.startswith('/') else relative


class SuiteBagWriter:
    """A rosbag2 MCAP bag with the suite's topics. Use as a context manager."""

    def __init__(self, path: str | Path, *, namespace: str = '/', params_file_text: str | None = None,
                 with_diagnostics: bool = False) -> None:
        self.path = Path(path)
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP) \
            if not self.path.exists() else None
        if self._writer is None:
            msg = f'{self.path} exists already; a bag is never overwritten'
            raise BagWriteError(msg)
        try:
            self._writer.open()
        except (WriterError, OSError) as exc:
            msg = f'cannot create bag {self.path}: {exc}'
            raise BagWriteError(msg) from None
        topics = {topic_name(namespace, rel): typ for rel, typ in SUITE_TOPICS.items()}
        if with_diagnostics:
            topics[DIAGNOSTICS_TOPIC[0]] = DIAGNOSTICS_TOPIC[1]
        self.connections = {
            topic: self._writer.add_connection(topic, typ, typestore=TYPESTORE) for topic, typ in topics.items()
        }
        self._by_relative = {rel: self.connections[topic_name(namespace, rel)] for rel in SUITE_TOPICS}
        if params_file_text is not None:
            (self.path / PARAMS_FILE_NAME).write_text(params_file_text)

    def write_joint_state(self, relative_topic: str, log_ns: int, stamp_ns: int, position, velocity=()) -> None:
        """A JointState with the suite's joint names; velocity may be empty (measurement)."""
        msg = _T['sensor_msgs/msg/JointState'](
            header=_T['std_msgs/msg/Header'](stamp=_stamp(stamp_ns), frame_id=''),
            name=list(JOINT_NAMES),
            position=np.asarray(position, dtype=float),
            velocity=np.asarray(velocity, dtype=float),
            effort=_EMPTY,
        )
        self._write(self._by_relative[relative_topic], log_ns, msg)

    def write_command(self, log_ns: int, stamp_ns: int, frame_id: str, force_y: float, force_z: float,
                      torque_x: float) -> None:
        """A WrenchStamped command."""
        vec = _T['geometry_msgs/msg/Vector3']
        msg = _T['geometry_msgs/msg/WrenchStamped'](
            header=_T['std_msgs/msg/Header'](stamp=_stamp(stamp_ns), frame_id=frame_id),
            wrench=_T['geometry_msgs/msg/Wrench'](force=vec(x=0.0, y=force_y, z=force_z),
                                                   torque=vec(x=torque_x, y=0.0, z=0.0)),
        )
        self._write(self._by_relative['uav_payload/command'], log_ns, msg)

    def write_setpoint(self, log_ns: int, stamp_ns: int, y: float, z: float) -> None:
        """A PointStamped setpoint (point.x unused)."""
        msg = _T['geometry_msgs/msg/PointStamped'](
            header=_T['std_msgs/msg/Header'](stamp=_stamp(stamp_ns), frame_id='world'),
            point=_T['geometry_msgs/msg/Point'](x=0.0, y=float(y), z=float(z)),
        )
        self._write(self._by_relative['uav_payload/setpoint'], log_ns, msg)

    def _write(self, connection, log_ns: int, msg) -> None:
        self._writer.write(connection, int(log_ns), TYPESTORE.serialize_cdr(msg, connection.msgtype))

    def close(self) -> None:
        """Finish the bag: MCAP summary and metadata.yaml."""
        self._writer.close()

    def __enter__(self) -> SuiteBagWriter:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()
