"""Fast decoders of the CDR (XCDR1) messages the analysis reads: JointState, WrenchStamped and
PointStamped of any origin (any names, frames and lengths). rosbags' generic deserialiser costs
about 15 us a message here, too much for a one-hour bag of two million messages; these take a few.
Big-endian data, rare in practice, goes to rosbags. Malformed data raises ValueError."""

from __future__ import annotations

import struct

_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')


def _string(data: bytes, offset: int) -> tuple[str, int]:
    offset += (-(offset - 4)) % 4
    (length,) = _U32.unpack_from(data, offset)
    start = offset + 4
    end = start + length
    if length == 0 or end > len(data):
        raise ValueError('bad CDR string')
    return data[start:end - 1].decode(), end


def _doubles(data: bytes, offset: int) -> tuple[tuple[float, ...], int]:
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


def _header(data: bytes) -> tuple[int, str, int]:
    if len(data) < 13 or data[1] != 1:
        raise ValueError('not little-endian CDR')
    sec, nanosec = _STAMP.unpack_from(data, 4)
    frame, offset = _string(data, 12)
    return sec * 1_000_000_000 + nanosec, frame, offset


def _names_end(data: bytes) -> tuple[int, list[str], int]:
    """(stamp_ns, names, offset of the position count) of a JointState."""
    stamp, _, offset = _header(data)
    offset += (-(offset - 4)) % 4
    (count,) = _U32.unpack_from(data, offset)
    offset += 4
    if count > 1000:
        raise ValueError('implausible joint count')
    names = []
    for _ in range(count):
        name, offset = _string(data, offset)
        names.append(name)
    return stamp, names, offset + (-(offset - 4)) % 4


def _canonical() -> tuple[bytes, int]:
    """The bytes between the stamp and the position count of a JointState with an empty frame_id
    and the suite's joint names (what the suite publishes), and where they end."""
    from uav_payload_sim.cdr import joint_state as encode

    data = encode(0, [0.0] * 4, [0.0] * 4)
    end = _names_end(data)[2]
    return data[12:end], end


_PREFIX, _PREFIX_END = _canonical()
_PAD = (-_PREFIX_END) % 8  # to 8-align (relative to the data after the 4-byte header) the first double
_FOUR = struct.Struct(f'<I{_PAD}x4d')
_SUITE_NAMES = ['y', 'z', 'theta', 'phi']


def joint_state(data: bytes) -> tuple[int, list[str], tuple[float, ...], tuple[float, ...]]:
    """(stamp_ns, names, position, velocity) of a sensor_msgs/msg/JointState."""
    if data[12:_PREFIX_END] == _PREFIX and data[1] == 1:
        # the suite's own layout: fixed offsets
        sec, nanosec = _STAMP.unpack_from(data, 4)
        offset = _PREFIX_END
        count = _U32.unpack_from(data, offset)[0]
        if count == 4 and len(data) >= offset + _FOUR.size + 4:
            position = _FOUR.unpack_from(data, offset)[1:]
            velocity, _ = _doubles(data, offset + _FOUR.size)
            return sec * 1_000_000_000 + nanosec, _SUITE_NAMES, position, velocity
    stamp, names, offset = _names_end(data)
    position, offset = _doubles(data, offset)
    velocity, offset = _doubles(data, offset)
    return stamp, names, position, velocity


def wrench_stamped(data: bytes) -> tuple[int, str, tuple[float, ...]]:
    """(stamp_ns, frame_id, (fx, fy, fz, tx, ty, tz)) of a geometry_msgs/msg/WrenchStamped."""
    stamp, frame, offset = _header(data)
    offset += (-(offset - 4)) % 8
    if offset + 48 > len(data):
        raise ValueError('short WrenchStamped')
    return stamp, frame, struct.unpack_from('<6d', data, offset)


def point_stamped(data: bytes) -> tuple[int, str, tuple[float, ...]]:
    """(stamp_ns, frame_id, (x, y, z)) of a geometry_msgs/msg/PointStamped."""
    stamp, frame, offset = _header(data)
    offset += (-(offset - 4)) % 8
    if offset + 24 > len(data):
        raise ValueError('short PointStamped')
    return stamp, frame, struct.unpack_from('<3d', data, offset)
