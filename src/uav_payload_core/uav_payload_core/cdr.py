"""Fast CDR (little-endian, XCDR1 as rosbag2 stores it) of the suite's message types, both ways.

Writing: rosbags' generic serialiser costs about 13 us a message here; these pack the fixed
layouts with struct and are checked byte for byte against rosbags in the tests.

Reading: JointState, WrenchStamped and PointStamped of any origin (any names, frames and lengths).
rosbags' generic deserialiser costs about 15 us a message, too much for a one-hour bag of two
million messages; these take a few. Big-endian data, rare in practice, is left to rosbags (the
readers raise ValueError on it, as on malformed data).
"""

from __future__ import annotations

import struct

from .layout import JOINT_NAMES

_HEADER = b'\x00\x01\x00\x00'  # CDR_LE encapsulation


def _string(text: str, offset: int) -> tuple[bytes, int]:
    """A CDR string at offset (relative to the data start): padding, length, bytes and NUL."""
    pad = (-offset) % 4
    raw = text.encode() + b'\x00'
    out = b'\x00' * pad + struct.pack('<I', len(raw)) + raw
    return out, offset + len(out)


def _header(stamp_ns: int, frame_id: str) -> tuple[bytes, int]:
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    stamp = struct.pack('<iI', sec, nanosec)
    frame, end = _string(frame_id, 8)
    return stamp + frame, end


def _names_block(offset: int, names=JOINT_NAMES) -> tuple[bytes, int]:
    pad = (-offset) % 4
    out = b'\x00' * pad + struct.pack('<I', len(names))
    offset += len(out)
    for name in names:
        piece, offset = _string(name, offset)
        out += piece
    return out, offset


def _doubles(values, offset: int) -> tuple[bytes, int]:
    pad = (-offset) % 4
    out = b'\x00' * pad + struct.pack('<I', len(values))
    offset += len(out)
    if values is not None and len(values):
        pad8 = (-offset) % 8
        out += b'\x00' * pad8 + struct.pack(f'<{len(values)}d', *values)
        offset += pad8 + 8 * len(values)
    return out, offset


# Everything between the stamp and the position array is the same in every message.
_JS_NAMES, _JS_POSITION_OFFSET = _names_block(_header(0, '')[1])
_JS_MIDDLE = _header(0, '')[0][8:] + _JS_NAMES


def joint_state(stamp_ns: int, position, velocity=(), names=None, effort=()) -> bytes:
    """sensor_msgs/msg/JointState with the suite's joint names (or names: a measurement's channels),
    empty frame_id, and effort (the state's: the link's tension as theta's)."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    if names is None:
        middle, offset = _JS_MIDDLE, _JS_POSITION_OFFSET
    else:
        frame, offset = _header(0, '')
        block, offset = _names_block(offset, names)
        middle = frame[8:] + block
    pos, offset = _doubles(position, offset)
    vel, offset = _doubles(velocity, offset)
    eff, _ = _doubles(effort, offset)
    return b''.join((_HEADER, struct.pack('<iI', sec, nanosec), middle, pos, vel, eff))


def payload_inertia(stamp_ns: int, frame_id: str, mass_kg: float, length_m: float) -> bytes:
    """geometry_msgs/msg/InertiaStamped of a point payload of mass_kg hanging length_m below the link's
    attachment (com (0, 0, -l); its inertia about the attachment, m l^2 about x and y)."""
    head, offset = _header(stamp_ns, frame_id)
    pad = (-offset) % 8
    inertia = mass_kg * length_m * length_m
    return _HEADER + head + b'\x00' * pad + struct.pack('<10d', mass_kg, 0.0, 0.0, -length_m, inertia, 0.0, 0.0,
                                                         inertia, 0.0, 0.0)


def read_inertia_stamped(data: bytes) -> tuple[int, str, tuple[float, ...]]:
    """(stamp_ns, frame_id, (m, com x, y, z, ixx, ixy, ixz, iyy, iyz, izz)) of a geometry_msgs/msg/InertiaStamped."""
    return _read_stamped_doubles(data, 10, 'InertiaStamped')


def wrench_stamped(stamp_ns: int, frame_id: str, force_y: float, force_z: float, torque_x: float) -> bytes:
    """geometry_msgs/msg/WrenchStamped with force (0, fy, fz) and torque (tx, 0, 0)."""
    head, offset = _header(stamp_ns, frame_id)
    pad = (-offset) % 8
    return _HEADER + head + b'\x00' * pad + struct.pack('<6d', 0.0, force_y, force_z, torque_x, 0.0, 0.0)


def point_stamped(stamp_ns: int, frame_id: str, x: float, y: float, z: float) -> bytes:
    """geometry_msgs/msg/PointStamped."""
    head, offset = _header(stamp_ns, frame_id)
    pad = (-offset) % 8
    return _HEADER + head + b'\x00' * pad + struct.pack('<3d', x, y, z)


class _Buffer:
    """CDR (XCDR1, little-endian) written piece by piece, aligned relative to the data after the
    encapsulation header, as rmw and rosbag2 store it."""

    def __init__(self) -> None:
        self.parts: list[bytes] = []
        self.offset = 0

    def _put(self, data: bytes, align: int) -> None:
        pad = (-self.offset) % align
        if pad:
            self.parts.append(b'\x00' * pad)
        self.parts.append(data)
        self.offset += pad + len(data)

    def u32(self, v: int) -> None:
        self._put(struct.pack('<I', v), 4)

    def i32s(self, *v: int) -> None:
        self._put(struct.pack(f'<{len(v)}i', *v), 4)

    def f64s(self, v) -> None:
        self._put(struct.pack(f'<{len(v)}d', *v), 8)

    def f32s(self, v) -> None:
        self._put(struct.pack(f'<{len(v)}f', *v), 4)

    def boolean(self, v: bool) -> None:
        self._put(b'\x01' if v else b'\x00', 1)

    def string(self, text: str) -> None:
        raw = text.encode() + b'\x00'
        self._put(struct.pack('<I', len(raw)) + raw, 4)

    def stamp(self, stamp_ns: int, frame_id: str) -> None:
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        self._put(struct.pack('<iI', sec, nanosec), 4)
        self.string(frame_id)

    def bytes(self) -> bytes:
        return _HEADER + b''.join(self.parts)


def joint_trajectory(stamp_ns: int, frame_id: str, joint_names, points) -> bytes:
    """trajectory_msgs/msg/JointTrajectory of points (time_from_start ns, positions), no velocities,
    accelerations or effort: a trajectory of 1,000 points without building 1,000 rclpy objects."""
    out = _Buffer()
    out.stamp(stamp_ns, frame_id)
    out.u32(len(joint_names))
    for name in joint_names:
        out.string(name)
    out.u32(len(points))
    for t_ns, positions in points:
        out.u32(len(positions))
        if len(positions):
            out.f64s(positions)
        for _ in range(3):  # velocities, accelerations, effort: empty
            out.u32(0)
        out.i32s(*divmod(int(t_ns), 1_000_000_000))
    return out.bytes()


def marker_array(shapes, stamp_ns: int, frame_id: str) -> bytes:
    """visualization_msgs/msg/MarkerArray of uav_payload_core.visual.Shape's, all in frame_id (ADD, no
    texture, no mesh): a twentieth of the cost of building the message in rclpy."""
    b = _Buffer()
    b.u32(len(shapes))
    for s in shapes:
        b.stamp(stamp_ns, frame_id)
        b.string(s.ns)
        b.i32s(s.id, s.type, 0)
        b.f64s(s.position + s.orientation + s.scale)
        b.f32s(s.color)
        seconds, nanos = divmod(int(round(s.lifetime_s * 1e9)), 1_000_000_000)
        b._put(struct.pack('<iI', seconds, nanos), 4)
        b.boolean(s.frame_locked)
        b.u32(len(s.points))
        if s.points:  # contiguous Point (3 float64): one pack for all
            b.f64s([v for point in s.points for v in point])
        b.u32(len(s.colors))
        if s.colors:
            b.f32s([v for color in s.colors for v in color])
        b.string('')  # texture_resource
        b.stamp(0, '')  # texture: an empty sensor_msgs/CompressedImage
        b.string('')
        b.u32(0)
        b.u32(0)  # uv_coordinates
        b.string(s.text)
        b.string('')  # mesh_resource
        b.string('')  # mesh_file: an empty visualization_msgs/MeshFile
        b.u32(0)
        b.boolean(False)  # mesh_use_embedded_materials
    return b.bytes()


# Reading

_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')


def _read_string(data: bytes, offset: int) -> tuple[str, int]:
    offset += (-(offset - 4)) % 4
    (length,) = _U32.unpack_from(data, offset)
    start = offset + 4
    end = start + length
    if length == 0 or end > len(data):
        raise ValueError('bad CDR string')
    return data[start:end - 1].decode(), end


def _read_doubles(data: bytes, offset: int) -> tuple[tuple[float, ...], int]:
    offset += (-(offset - 4)) % 4
    (count,) = _U32.unpack_from(data, offset)
    offset += 4
    if count == 0:
        return (), offset
    offset += (-(offset - 4)) % 8
    end = offset + 8 * count
    if end > len(data):
        raise ValueError('bad CDR sequence length')
    return struct.unpack_from(f'<{count}d', data, offset), end


def _read_header(data: bytes) -> tuple[int, str, int]:
    if len(data) < 13 or data[1] != 1:
        raise ValueError('not little-endian CDR')
    sec, nanosec = _STAMP.unpack_from(data, 4)
    frame, offset = _read_string(data, 12)
    return sec * 1_000_000_000 + nanosec, frame, offset


def _names_end(data: bytes) -> tuple[int, list[str], int]:
    """(stamp_ns, names, offset of the position count) of a JointState."""
    stamp, _, offset = _read_header(data)
    offset += (-(offset - 4)) % 4
    (count,) = _U32.unpack_from(data, offset)
    offset += 4
    if count > 1000:
        raise ValueError('implausible joint count')
    names = []
    for _ in range(count):
        name, offset = _read_string(data, offset)
        names.append(name)
    return stamp, names, offset + (-(offset - 4)) % 4


def _canonical() -> tuple[bytes, int]:
    """The bytes between the stamp and the position count of a JointState with an empty frame_id
    and the suite's joint names (what the suite publishes), and where they end."""
    data = joint_state(0, [0.0] * 4, [0.0] * 4)
    end = _names_end(data)[2]
    return data[12:end], end


_PREFIX, _PREFIX_END = _canonical()
_PAD = (-_PREFIX_END) % 8  # to 8-align (relative to the data after the 4-byte header) the first double
_FOUR = struct.Struct(f'<I{_PAD}x4d')
_SUITE_NAMES = list(JOINT_NAMES)


def read_joint_state(data: bytes) -> tuple[int, list[str], tuple[float, ...], tuple[float, ...]]:
    """(stamp_ns, names, position, velocity) of a sensor_msgs/msg/JointState."""
    if data[12:_PREFIX_END] == _PREFIX and data[1] == 1:
        # the suite's own layout: fixed offsets
        sec, nanosec = _STAMP.unpack_from(data, 4)
        offset = _PREFIX_END
        count = _U32.unpack_from(data, offset)[0]
        if count == 4 and len(data) >= offset + _FOUR.size + 4:
            position = _FOUR.unpack_from(data, offset)[1:]
            velocity, _ = _read_doubles(data, offset + _FOUR.size)
            return sec * 1_000_000_000 + nanosec, _SUITE_NAMES, position, velocity
    stamp, names, offset = _names_end(data)
    position, offset = _read_doubles(data, offset)
    velocity, offset = _read_doubles(data, offset)
    return stamp, names, position, velocity


def read_joint_effort(data: bytes) -> tuple[float, ...]:
    """The effort of a sensor_msgs/msg/JointState (empty if it carries none)."""
    _, _, offset = _names_end(data)
    for _ in range(2):  # position, velocity
        _, offset = _read_doubles(data, offset)
    return _read_doubles(data, offset)[0]


def _read_stamped_doubles(data: bytes, count: int, what: str) -> tuple[int, str, tuple[float, ...]]:
    """(stamp_ns, frame_id, count doubles) of a message of a Header and then count float64 fields."""
    stamp, frame, offset = _read_header(data)
    offset += (-(offset - 4)) % 8
    if offset + 8 * count > len(data):
        raise ValueError(f'short {what}')
    return stamp, frame, struct.unpack_from(f'<{count}d', data, offset)


def read_wrench_stamped(data: bytes) -> tuple[int, str, tuple[float, ...]]:
    """(stamp_ns, frame_id, (fx, fy, fz, tx, ty, tz)) of a geometry_msgs/msg/WrenchStamped."""
    return _read_stamped_doubles(data, 6, 'WrenchStamped')


def read_point_stamped(data: bytes) -> tuple[int, str, tuple[float, ...]]:
    """(stamp_ns, frame_id, (x, y, z)) of a geometry_msgs/msg/PointStamped."""
    return _read_stamped_doubles(data, 3, 'PointStamped')


def read_joint_trajectory(data: bytes) -> tuple[int, list[str], list[tuple]]:
    """(stamp_ns, joint_names, points) of a trajectory_msgs/msg/JointTrajectory; each point is
    (time_from_start ns, positions, velocities, accelerations). Pure Python, so that a large one can
    be read on a worker thread without holding the interpreter for the whole message. ValueError if
    it does not decode."""
    try:
        return _joint_trajectory(data)
    except struct.error as exc:
        raise ValueError(f'short JointTrajectory: {exc}') from None


def _joint_trajectory(data: bytes) -> tuple[int, list[str], list[tuple]]:
    stamp, names, offset = _names_end(data)
    (count,) = _U32.unpack_from(data, offset)
    offset += 4
    if count > (len(data) - offset) // 24:  # a point is at least 4 empty sequences and a Duration
        raise ValueError('bad CDR sequence length')
    points = []
    for _ in range(count):
        positions, offset = _read_doubles(data, offset)
        velocities, offset = _read_doubles(data, offset)
        accelerations, offset = _read_doubles(data, offset)
        _, offset = _read_doubles(data, offset)  # effort
        offset += (-(offset - 4)) % 4
        if offset + 8 > len(data):
            raise ValueError('short JointTrajectory')
        sec, nanosec = _STAMP.unpack_from(data, offset)
        offset += 8
        points.append((sec * 1_000_000_000 + nanosec, positions, velocities, accelerations))
    return stamp, names, points
