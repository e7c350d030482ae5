"""Writing the suite's topics to a rosbag2 bag (MCAP storage) with the rosbags library (reading: bagread)."""

from __future__ import annotations

import time
from pathlib import Path

from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.typesys import Stores, get_typestore

from . import cdr
from .contract import COMMAND, DIAGNOSTICS, JOINT_STATE, PAYLOAD_ESTIMATE, POINT_STAMPED, SETPOINT, SUITE_TOPICS, \
    WORLD_FRAME, WRENCH_STAMPED, Topic

#: The parameters file used for a run is copied into its bag directory under this name.
PARAMS_FILE_NAME = 'params.yaml'

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
#: diagnostic_msgs/DiagnosticStatus levels
DIAGNOSTIC_OK, DIAGNOSTIC_WARN, DIAGNOSTIC_ERROR = 0, 1, 2


class BagWriteError(RuntimeError):
    """The bag cannot be created or written."""


class _FlushingMcapWriter(McapWriter):
    """rosbags' MCAP storage, but a chunk is closed and flushed to disk at least every
    FLUSH_INTERVAL_S, so that a killed recorder loses no more than that (rosbags closes
    chunks at 1 MiB only, which loses everything of a short run)."""

    FLUSH_INTERVAL_S = 0.5

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._last_flush = time.monotonic()

    def write(self, connection, timestamp: int, data) -> None:
        super().write(connection, timestamp, data)
        now = time.monotonic()
        if now - self._last_flush >= self.FLUSH_INTERVAL_S:
            self.flush()
            self._last_flush = now

    def flush(self) -> None:
        """Close the pending chunk and push the file to the OS."""
        if self.chunk.msgs:
            self.close_chunk()
        self.bio.flush()


class _FlushingWriter(Writer):
    STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: _FlushingMcapWriter}


class SuiteBagWriter:
    """A rosbag2 MCAP bag with the suite's topics. Use as a context manager."""

    def __init__(self, path: str | Path, *, topics: dict[str, str] | None = None,
                 params_file_text: str | None = None, flush: bool = False) -> None:
        """path: the bag directory (must not exist). topics: absolute topic -> message type (default:
        contract.SUITE_TOPICS without namespace). flush: write to disk every half second (recorder)."""
        self.path = Path(path)
        if self.path.exists():
            msg = f'{self.path} exists already; a bag is never overwritten'
            raise BagWriteError(msg)
        self._writer = (_FlushingWriter if flush else Writer)(self.path, version=9,
                                                              storage_plugin=StoragePlugin.MCAP)
        try:
            self._writer.open()
        except (WriterError, OSError) as exc:
            msg = f'cannot create bag {self.path}: {exc}'
            raise BagWriteError(msg) from None
        if topics is None:
            topics = {t.resolved(): t.msgtype for t in SUITE_TOPICS + (DIAGNOSTICS,)}
        self.connections = {
            topic: self._writer.add_connection(topic, typ, typestore=TYPESTORE) for topic, typ in topics.items()
        }
        self._suite = {t: self.connections[t.resolved()] for t in SUITE_TOPICS if t.resolved() in self.connections}
        if params_file_text is not None:
            (self.path / PARAMS_FILE_NAME).write_text(params_file_text)

    def write_joint_state(self, topic: Topic, log_ns: int, stamp_ns: int, position, velocity=(),
                          names=None, effort=()) -> None:
        """A JointState on one of the suite's JointState topics (contract.STATE, MEASUREMENT, ESTIMATE)
        with the suite's joint names (or names: a measurement's channels); velocity may be empty
        (measurement)."""
        if topic.msgtype != JOINT_STATE:
            msg = f'{topic.name} is not a JointState topic'
            raise BagWriteError(msg)
        data = cdr.joint_state(stamp_ns, [float(v) for v in position], [float(v) for v in velocity], names,
                               [float(v) for v in effort])
        self._writer.write(self._suite[topic], int(log_ns), data)

    def write_command(self, log_ns: int, stamp_ns: int, frame_id: str, force_y: float, force_z: float,
                      torque_x: float, topic: Topic = COMMAND) -> None:
        """A WrenchStamped on COMMAND (or APPLIED_COMMAND, FORCE_ESTIMATE)."""
        if topic.msgtype != WRENCH_STAMPED:
            msg = f'{topic.name} is not a WrenchStamped topic'
            raise BagWriteError(msg)
        data = cdr.wrench_stamped(stamp_ns, frame_id, force_y, force_z, torque_x)
        self._writer.write(self._suite[topic], int(log_ns), data)

    def write_payload_estimate(self, log_ns: int, stamp_ns: int, mass_kg: float, length_m: float) -> None:
        """An InertiaStamped on PAYLOAD_ESTIMATE, as the estimator publishes it (cdr.payload_inertia)."""
        data = cdr.payload_inertia(stamp_ns, '', float(mass_kg), float(length_m))
        self._writer.write(self._suite[PAYLOAD_ESTIMATE], int(log_ns), data)

    def write_setpoint(self, log_ns: int, stamp_ns: int, y: float, z: float, topic: Topic = SETPOINT) -> None:
        """A PointStamped setpoint in the world frame (point.x unused) on SETPOINT (or ACCEPTED_SETPOINT)."""
        if topic.msgtype != POINT_STAMPED:
            msg = f'{topic.name} is not a PointStamped topic'
            raise BagWriteError(msg)
        data = cdr.point_stamped(stamp_ns, WORLD_FRAME, 0.0, float(y), float(z))
        self._writer.write(self._suite[topic], int(log_ns), data)

    def write_diagnostics(self, log_ns: int, stamp_ns: int, name: str, level: int, message: str,
                          values: dict) -> None:
        """One DiagnosticStatus on /diagnostics, as the nodes publish it (values formatted alike)."""
        types = TYPESTORE.types
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        header = types['std_msgs/msg/Header'](stamp=types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec),
                                               frame_id='')
        pairs = [types['diagnostic_msgs/msg/KeyValue'](key=k, value=f'{v:.6g}' if isinstance(v, float) else str(v))
                 for k, v in values.items()]
        status = types['diagnostic_msgs/msg/DiagnosticStatus'](level=level, name=name, message=message,
                                                               hardware_id='', values=pairs)
        msg = types['diagnostic_msgs/msg/DiagnosticArray'](header=header, status=[status])
        data = bytes(TYPESTORE.serialize_cdr(msg, DIAGNOSTICS.msgtype))
        self._writer.write(self.connections[DIAGNOSTICS.name], int(log_ns), data)

    def write_raw(self, topic: str, log_ns: int, data: bytes) -> None:
        """Already serialised CDR data on one of the bag's topics (absolute name)."""
        self._writer.write(self.connections[topic], int(log_ns), data)

    def close(self) -> None:
        """Finish the bag: MCAP summary and metadata.yaml."""
        self._writer.close()

    def __enter__(self) -> SuiteBagWriter:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()
