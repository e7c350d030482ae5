"""Reading the suite's topics back from a bag (any rosbag2 storage) into arrays, by topic
name suffix and message type, so bags from `ros2 bag record` read the same as ours."""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.typesys import Stores, get_typestore

from .layout import JOINT_NAMES


class BagReadError(ValueError):
    """The path is not a readable bag."""


TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


@dataclass(frozen=True)
class RawMessage:
    """One serialised message: topic, type, log time (ns) and CDR bytes."""

    topic: str
    msgtype: str
    log_ns: int
    data: bytes


def _mcap_files(path: Path) -> list[Path]:
    if path.is_file() and path.suffix == '.mcap':
        return [path]
    return sorted(path.glob('*.mcap')) if path.is_dir() else []


def _recover_mcap(files: list[Path]) -> Iterator[RawMessage]:
    """Stream the records of MCAP files that lack their summary (a killed recorder): everything up
    to the last complete chunk."""
    for file in files:
        channels: dict[int, tuple[str, str]] = {}
        schemas: dict[int, str] = {}
        with file.open('rb') as stream:
            try:
                for record in StreamReader(stream).records:
                    if isinstance(record, Schema):
                        schemas[record.id] = record.name
                    elif isinstance(record, Channel):
                        channels[record.id] = (record.topic, schemas.get(record.schema_id, ''))
                    elif isinstance(record, Message) and record.channel_id in channels:
                        topic, msgtype = channels[record.channel_id]
                        yield RawMessage(topic, msgtype, record.log_time, bytes(record.data))
            except (McapError, EOFError, struct.error, ValueError):
                return  # the end of what was written before the kill


def iter_messages(path: str | Path) -> tuple[bool, Iterator[RawMessage]]:
    """(truncated, messages in log-time order) of a rosbag2 bag (mcap or sqlite3) or a single .mcap
    file. A bag whose recorder was killed reads as truncated, up to its last flushed chunk."""
    path = Path(path)
    if not path.exists():
        raise BagReadError(f'{path} does not exist')
    try:
        reader = AnyReader([path], default_typestore=TYPESTORE)
        reader.open()
    except (AnyReaderError, OSError, ValueError, KeyError) as exc:
        files = _mcap_files(path)
        if not files:
            raise BagReadError(f'{path} is not a readable bag: {exc}') from None
        with files[0].open('rb') as f:
            if f.read(8) != b'\x89MCAP0\r\n':
                raise BagReadError(f'{path} is not a readable bag: {exc}') from None
        return True, _recover_mcap(files)

    def messages() -> Iterator[RawMessage]:
        try:
            for conn, log_ns, raw in reader.messages():
                yield RawMessage(conn.topic, conn.msgtype, log_ns, bytes(raw))
        finally:
            reader.close()

    return False, messages()


@dataclass
class JointSeries:
    """A JointState topic: stamp and log time (s), position and velocity (N, 4) in JOINT_NAMES order
    (velocity is (N, 0) where the topic carries none)."""

    stamp_s: np.ndarray
    log_s: np.ndarray
    position: np.ndarray
    velocity: np.ndarray


@dataclass
class CommandSeries:
    """The command topic: stamps, log times (s), frames, and (force_y, force_z, torque_x) (N, 3)."""

    stamp_s: np.ndarray
    log_s: np.ndarray
    frame_id: list[str]
    wrench: np.ndarray


@dataclass
class DiagnosticRecord:
    """One DiagnosticStatus as logged: log time (s), level (0 OK, 1 WARN, 2 ERROR, 3 STALE), message, values."""

    log_s: float
    name: str
    level: int
    message: str
    values: dict[str, str]


@dataclass
class SetpointSeries:
    """The setpoint topic: stamps, log times (s) and (y, z) (N, 2)."""

    stamp_s: np.ndarray
    log_s: np.ndarray
    yz: np.ndarray


def _stamp_ns(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def _joint_order(names: list[str]) -> list[int]:
    try:
        return [names.index(n) for n in JOINT_NAMES]
    except ValueError:
        msg = f'JointState names {names} lack one of {JOINT_NAMES}'
        raise BagReadError(msg) from None


def read_suite_topics(path: str | Path) -> dict[str, object]:
    """{'state', 'measurement', 'state_estimate', 'command', 'setpoint'} -> series, for those present,
    plus 'truncated' -> bool, 'diagnostics' -> records and 'malformed' -> {topic key: messages skipped
    for wrong joint names or lengths}. Non-finite values are kept (the analysis counts them)."""
    wanted = {'state': 'sensor_msgs/msg/JointState', 'measurement': 'sensor_msgs/msg/JointState',
              'state_estimate': 'sensor_msgs/msg/JointState', 'command': 'geometry_msgs/msg/WrenchStamped',
              'setpoint': 'geometry_msgs/msg/PointStamped'}
    rows: dict[str, list] = {k: [] for k in wanted}
    diagnostics: list[DiagnosticRecord] = []
    truncated, messages = iter_messages(path)
    for raw in messages:
        if raw.msgtype == 'diagnostic_msgs/msg/DiagnosticArray':
            try:
                msg = TYPESTORE.deserialize_cdr(raw.data, raw.msgtype)
            except Exception:  # noqa: BLE001 - a bad diagnostics message is skipped, not fatal
                continue
            for st in msg.status:
                level = st.level if isinstance(st.level, int) else int.from_bytes(bytes(st.level), 'little')
                diagnostics.append(DiagnosticRecord(raw.log_ns * 1e-9, st.name, level, st.message,
                                                    {kv.key: kv.value for kv in st.values}))
            continue
        key = raw.topic.rsplit('/', 1)[-1]
        if key in wanted and raw.topic.endswith('uav_payload/' + key) and raw.msgtype == wanted[key]:
            try:
                rows[key].append((raw.log_ns, TYPESTORE.deserialize_cdr(raw.data, raw.msgtype)))
            except Exception as exc:  # noqa: BLE001 - rosbags raises assorted errors on bad CDR
                raise BagReadError(f'{path}: a {raw.msgtype} message on {raw.topic} does not deserialise: '
                                   f'{exc}') from None
    out: dict[str, object] = {'truncated': truncated, 'diagnostics': diagnostics, 'malformed': {}}
    for key, items in rows.items():
        if wanted[key].endswith('JointState'):
            kept = []
            for log_ns, m in items:
                try:
                    order = _joint_order(list(m.name))
                    pos = np.asarray(m.position, dtype=float)[order]
                    vel = np.asarray(m.velocity, dtype=float)[order] if len(m.velocity) else np.zeros(0)
                except (BagReadError, IndexError):
                    continue
                if len(m.position) != len(JOINT_NAMES) or len(m.velocity) not in (0, len(JOINT_NAMES)):
                    continue
                kept.append((log_ns, m, pos, vel))
            if len(kept) != len(items):
                out['malformed'][key] = len(items) - len(kept)
            if not kept:
                continue
            # a topic is either with velocities (state, estimate) or without (measurement)
            width = 4 if sum(len(v) for *_, v in kept) * 2 > 4 * len(kept) else 0
            odd = sum(len(k[3]) != width for k in kept)
            if odd:
                out['malformed'][key] = out['malformed'].get(key, 0) + odd
                kept = [k for k in kept if len(k[3]) == width]
            if not kept:
                continue
            log = np.array([k[0] for k in kept]) * 1e-9
            stamp = np.array([_stamp_ns(k[1].header) for k in kept]) * 1e-9
            pos = np.array([k[2] for k in kept])
            vel = np.array([k[3] for k in kept]).reshape(len(kept), width)
            out[key] = JointSeries(stamp, log, pos, vel)
            continue
        if not items:
            continue
        log = np.array([ns for ns, _ in items]) * 1e-9
        stamp = np.array([_stamp_ns(m.header) for _, m in items]) * 1e-9
        if key == 'command':
            out[key] = CommandSeries(stamp, log, [m.header.frame_id for _, m in items],
                                     np.array([[m.wrench.force.y, m.wrench.force.z, m.wrench.torque.x]
                                               for _, m in items]))
        else:
            out[key] = SetpointSeries(stamp, log, np.array([[m.point.y, m.point.z] for _, m in items]))
    return out
