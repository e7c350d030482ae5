"""Fast CDR (little-endian, XCDR1 as rosbag2 stores it) serialisers of the suite's message types.

rosbags' generic serialiser costs about 13 us a message here; these pack the fixed
layouts with struct and are checked byte for byte against rosbags in the tests.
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


def _names_block(offset: int) -> tuple[bytes, int]:
    pad = (-offset) % 4
    out = b'\x00' * pad + struct.pack('<I', len(JOINT_NAMES))
    offset += len(out)
    for name in JOINT_NAMES:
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


def joint_state(stamp_ns: int, position, velocity=()) -> bytes:
    """sensor_msgs/msg/JointState with the suite's joint names, empty frame_id and effort."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    pos, offset = _doubles(position, _JS_POSITION_OFFSET)
    vel, offset = _doubles(velocity, offset)
    eff, _ = _doubles((), offset)
    return b''.join((_HEADER, struct.pack('<iI', sec, nanosec), _JS_MIDDLE, pos, vel, eff))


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
