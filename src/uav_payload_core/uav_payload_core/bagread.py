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

from . import cdr
from .bag import TYPESTORE
from .contract import DIAGNOSTICS, INERTIA_STAMPED, JOINT_STATE, PARAMETER_EVENTS, POINT_STAMPED, SUITE_TOPICS, \
    WRENCH_STAMPED
from .layout import JOINT_NAMES, N_STATES, POSITION_INDEX, VELOCITY_INDEX
from .sensing import CHANNELS


class BagReadError(ValueError):
    """The path is not a readable bag."""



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
    (velocity is (N, 0) where the topic carries none); the state's tension (N,) (N, the effort of theta:
    the link's tension at the step's start; None where the bag has none)."""

    stamp_s: np.ndarray
    log_s: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    tension_n: np.ndarray | None = None

    def states(self) -> np.ndarray:
        """(N, 8) in the state layout (zero rates where the topic carries no velocity)."""
        x = np.zeros((len(self.stamp_s), N_STATES))
        x[:, list(POSITION_INDEX)] = self.position
        if self.velocity.shape[1]:
            x[:, list(VELOCITY_INDEX)] = self.velocity
        return x


@dataclass(frozen=True)
class Sample:
    """A measurement of a sensor suite other than the paper's: stamp (when taken) and log time (when it
    arrived) in s, its channels and their values."""

    stamp_s: float
    log_s: float
    channels: tuple[str, ...]
    values: tuple[float, ...]


@dataclass
class CommandSeries:
    """The command topic: stamps, log times (s), frames, and (force_y, force_z, torque_x) (N, 3)."""

    stamp_s: np.ndarray
    log_s: np.ndarray
    frame_id: list[str]
    wrench: np.ndarray


@dataclass
class PayloadSeries:
    """The payload estimate topic (contract.PAYLOAD_ESTIMATE): stamps, log times (s), the mass (kg) and
    the link's length (m) learnt."""

    stamp_s: np.ndarray
    log_s: np.ndarray
    mass_kg: np.ndarray
    length_m: np.ndarray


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


@dataclass
class ParameterChange:
    """One parameter set on a node while it ran, from /parameter_events: log time (s), node, name, value."""

    log_s: float
    node: str
    name: str
    value: object


def _parameter_value(value) -> object:
    """The Python value of an rcl_interfaces/ParameterValue (None when not set)."""
    field = {1: 'bool_value', 2: 'integer_value', 3: 'double_value', 4: 'string_value', 5: 'byte_array_value',
             6: 'bool_array_value', 7: 'integer_array_value', 8: 'double_array_value',
             9: 'string_array_value'}.get(int(value.type))
    if field is None:
        return None
    v = getattr(value, field)
    return v.tolist() if hasattr(v, 'tolist') else (list(v) if isinstance(v, (list, tuple)) else v)


def _joint_order(names: list[str]) -> list[int]:
    try:
        return [names.index(n) for n in JOINT_NAMES]
    except ValueError:
        msg = f'JointState names {names} lack one of {JOINT_NAMES}'
        raise BagReadError(msg) from None


_DECODERS = {
    JOINT_STATE: cdr.read_joint_state,
    WRENCH_STAMPED: cdr.read_wrench_stamped,
    POINT_STAMPED: cdr.read_point_stamped,
    INERTIA_STAMPED: cdr.read_inertia_stamped,
}
#: Topic key ('state', 'command', ..., 'reference') -> the contract's topic, for those read into arrays.
_WANTED = {t.key: t for t in SUITE_TOPICS if t.msgtype in _DECODERS}


def _decode(msgtype: str, data: bytes):
    """The fast decoder's tuple, or the same tuple built from rosbags' deserialiser (big-endian CDR)."""
    try:
        return _DECODERS[msgtype](data)
    except (ValueError, struct.error, UnicodeDecodeError):
        pass
    try:
        m = TYPESTORE.deserialize_cdr(data, msgtype)
    except Exception:  # noqa: BLE001 - rosbags raises assorted errors on bad CDR
        return None
    stamp = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
    if msgtype == JOINT_STATE:
        return stamp, list(m.name), tuple(m.position), tuple(m.velocity)
    if msgtype == WRENCH_STAMPED:
        f, t = m.wrench.force, m.wrench.torque
        return stamp, m.header.frame_id, (f.x, f.y, f.z, t.x, t.y, t.z)
    if msgtype == INERTIA_STAMPED:
        i = m.inertia
        return stamp, m.header.frame_id, (i.m, i.com.x, i.com.y, i.com.z, i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz)
    return stamp, m.header.frame_id, (m.point.x, m.point.y, m.point.z)


def _topic_key(topic: str, msgtype: str) -> str | None:
    key = topic.rsplit('/', 1)[-1]
    wanted = _WANTED.get(key)
    if wanted is not None and topic.endswith(wanted.name) and msgtype == wanted.msgtype:
        return key
    return None


def read_suite_topics(path: str | Path) -> dict[str, object]:
    """{'state', 'measurement', 'state_estimate', 'command', 'applied_command', 'setpoint', 'accepted_setpoint',
    'reference', 'payload_estimate', 'force_estimate' (a CommandSeries: force y, z and torque x)} -> series,
    for those present,
    plus 'truncated' -> bool, 'topic_names' -> {key: the topic's name in the bag}, 'diagnostics' -> records, 'parameter_changes' -> values set on running
    nodes (/parameter_events, changed_parameters only), 'measurement_samples' -> [Sample] (a sensor suite
    other than the paper's: measurements of any channels) and 'malformed' -> {topic key: messages skipped
    for bad CDR, wrong joint names or lengths}. Topics are found by name suffix and type, so any
    namespace works. Non-finite values are kept (the analysis counts them)."""
    got = _Collected()
    diagnostics: list[DiagnosticRecord] = []
    parameter_changes: list[ParameterChange] = []
    keys: dict[tuple[str, str], str | None] = {}
    topic_names: dict[str, str] = {}
    truncated, messages = iter_messages(path)
    for raw in messages:
        if raw.msgtype == DIAGNOSTICS.msgtype:
            diagnostics.extend(_diagnostics(raw))
            continue
        if raw.msgtype == PARAMETER_EVENTS.msgtype:
            parameter_changes.extend(_parameter_changes(raw))
            continue
        tk = (raw.topic, raw.msgtype)
        if tk not in keys:
            keys[tk] = _topic_key(raw.topic, raw.msgtype)
            if keys[tk] is not None:
                topic_names.setdefault(keys[tk], raw.topic)
        if keys[tk] is not None:
            got.add(keys[tk], raw)
    out: dict[str, object] = {'truncated': truncated, 'diagnostics': diagnostics, 'malformed': got.malformed,
                              'parameter_changes': parameter_changes, 'topic_names': topic_names}
    out.update(_series(got.joints, got.commands, got.setpoints, got.malformed))
    if got.payload[0]:
        values = np.array(got.payload[2])
        out['payload_estimate'] = PayloadSeries(np.array(got.payload[0]) * 1e-9, np.array(got.payload[1]) * 1e-9,
                                                values[:, 0], values[:, 1])
    state = out.get('state')
    if state is not None and len(got.tensions) == len(state.stamp_s) and not np.isnan(got.tensions).all():
        state.tension_n = np.array(got.tensions)
    if got.samples:
        out['measurement_samples'] = got.samples
    return out


class _Collected:
    """read_suite_topics' columns as the messages come, by topic key."""

    def __init__(self) -> None:
        self.joints: dict[str, tuple[list, list, list, list]] = {}
        self.commands: dict[str, tuple[list, list, list, list]] = {}  # command, applied_command
        self.setpoints: dict[str, tuple[list, list, list]] = {}  # setpoint, accepted_setpoint
        self.payload: tuple[list, list, list] = ([], [], [])  # stamps, log times, (mass, length)
        self.samples: list[Sample] = []  # measurements of channels other than the paper's four
        self.tensions: list[float] = []  # the state's, where it carries effort
        self.malformed: dict[str, int] = {}

    def add(self, key: str, raw) -> None:
        decoded = _decode(raw.msgtype, raw.data)
        if decoded is None:
            self.malformed[key] = self.malformed.get(key, 0) + 1
            return
        if raw.msgtype == WRENCH_STAMPED:
            for column, value in zip(self.commands.setdefault(key, ([], [], [], [])),
                                     (decoded[0], raw.log_ns, decoded[1], decoded[2][1:4])):
                column.append(value)
            return
        if raw.msgtype == INERTIA_STAMPED:
            for column, value in zip(self.payload, (decoded[0], raw.log_ns, (decoded[2][0], -decoded[2][3]))):
                column.append(value)
            return
        if raw.msgtype == POINT_STAMPED:
            for column, value in zip(self.setpoints.setdefault(key, ([], [], [])),
                                     (decoded[0], raw.log_ns, decoded[2][1:3])):
                column.append(value)
            return
        row = _joint_row(*decoded)
        if row is None and key == 'measurement' and _is_sample(decoded[1], decoded[2]):
            self.samples.append(Sample(decoded[0] * 1e-9, raw.log_ns * 1e-9, tuple(decoded[1]), tuple(decoded[2])))
            return
        if row is None:
            self.malformed[key] = self.malformed.get(key, 0) + 1
            return
        for column, value in zip(self.joints.setdefault(key, ([], [], [], [])),
                                 (row[0], raw.log_ns, row[1], row[2])):
            column.append(value)
        if key == 'state':
            self.tensions.append(_tension(decoded[1], raw.data))


def _tension(names: list, data: bytes) -> float:
    """The effort of theta in a state message (the link's tension), NaN if it carries none."""
    try:
        effort = cdr.read_joint_effort(data)
    except (ValueError, struct.error, UnicodeDecodeError, IndexError):
        return np.nan
    return float(effort[names.index('theta')]) if len(effort) == len(names) and 'theta' in names else np.nan


def _is_sample(names: list, position) -> bool:
    """A sensor suite's measurement: distinct channels of sensing.CHANNELS (none: a step's tick), one value each."""
    return len(names) == len(position) and len(set(names)) == len(names) and set(names) <= set(CHANNELS)


def _joint_row(stamp: int, names: list, position, velocity) -> tuple | None:
    """(stamp, position, velocity) of a JointState in the project's joint order, or None if its joints
    or lengths do not fit."""
    if len(position) != len(JOINT_NAMES) or len(velocity) not in (0, len(JOINT_NAMES)) or len(names) != len(JOINT_NAMES):
        return None
    if names != list(JOINT_NAMES):
        try:
            order = _joint_order(names)
        except BagReadError:
            return None
        position = tuple(position[i] for i in order)
        velocity = tuple(velocity[i] for i in order) if velocity else ()
    return stamp, position, velocity


def _series(joints: dict, commands: dict, setpoints: dict, malformed: dict[str, int]) -> dict[str, object]:
    """The columns read, as series (times in s); JointStates without the topic's usual velocities are
    counted as malformed."""
    out: dict[str, object] = {}
    for key, (stamps, logs, positions, velocities) in joints.items():
        # a topic carries velocities (state, estimate) or not (measurement): the majority decides
        width = 4 if 2 * sum(1 for v in velocities if v) > len(velocities) else 0
        keep = [i for i, v in enumerate(velocities) if len(v) == width]
        if len(keep) != len(velocities):
            malformed[key] = malformed.get(key, 0) + len(velocities) - len(keep)
        if not keep:
            continue
        out[key] = JointSeries(np.array(stamps)[keep] * 1e-9, np.array(logs)[keep] * 1e-9,
                               np.array(positions)[keep],
                               np.array([velocities[i] for i in keep]).reshape(len(keep), width))
    for key, (stamps, logs, frames, values) in commands.items():
        out[key] = CommandSeries(np.array(stamps) * 1e-9, np.array(logs) * 1e-9, frames, np.array(values))
    for key, (stamps, logs, yz) in setpoints.items():
        out[key] = SetpointSeries(np.array(stamps) * 1e-9, np.array(logs) * 1e-9, np.array(yz))
    return out


def _diagnostics(raw: RawMessage) -> list[DiagnosticRecord]:
    try:
        msg = TYPESTORE.deserialize_cdr(raw.data, raw.msgtype)
    except Exception:  # noqa: BLE001 - a bad diagnostics message is skipped, not fatal
        return []
    records = []
    for st in msg.status:
        level = st.level if isinstance(st.level, int) else int.from_bytes(bytes(st.level), 'little')
        records.append(DiagnosticRecord(raw.log_ns * 1e-9, st.name, level, st.message,
                                        {kv.key: kv.value for kv in st.values}))
    return records


def _parameter_changes(raw: RawMessage) -> list[ParameterChange]:
    try:
        msg = TYPESTORE.deserialize_cdr(raw.data, raw.msgtype)
    except Exception:  # noqa: BLE001 - a bad event is skipped, not fatal
        return []
    # new_parameters are the declarations at start-up, already in the params file: keep the changes
    return [ParameterChange(raw.log_ns * 1e-9, msg.node, p.name, _parameter_value(p.value))
            for p in msg.changed_parameters]
