"""Reading the suite's topics back from a bag (any rosbag2 storage) into arrays, by topic
name suffix and message type, so bags from `ros2 bag record` read the same as ours."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.typesys import Stores, get_typestore

from .layout import JOINT_NAMES


class BagReadError(ValueError):
    """The path is not a readable bag."""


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
    """{'state', 'measurement', 'state_estimate', 'command', 'setpoint'} -> series, for those present."""
    path = Path(path)
    store = get_typestore(Stores.ROS2_JAZZY)
    wanted = {'state': 'sensor_msgs/msg/JointState', 'measurement': 'sensor_msgs/msg/JointState',
              'state_estimate': 'sensor_msgs/msg/JointState', 'command': 'geometry_msgs/msg/WrenchStamped',
              'setpoint': 'geometry_msgs/msg/PointStamped'}
    rows: dict[str, list] = {k: [] for k in wanted}
    try:
        with AnyReader([path], default_typestore=store) as reader:
            chosen = {}
            for conn in reader.connections:
                key = conn.topic.rsplit('/', 1)[-1]
                if key in wanted and conn.topic.endswith('uav_payload/' + key) and conn.msgtype == wanted[key]:
                    chosen[conn.id] = key
            conns = [c for c in reader.connections if c.id in chosen]
            for conn, log_ns, raw in reader.messages(connections=conns):
                rows[chosen[conn.id]].append((log_ns, reader.deserialize(raw, conn.msgtype)))
    except (AnyReaderError, OSError) as exc:
        msg = f'{path} is not a readable bag: {exc}'
        raise BagReadError(msg) from None
    out: dict[str, object] = {}
    for key, items in rows.items():
        if not items:
            continue
        log = np.array([ns for ns, _ in items]) * 1e-9
        stamp = np.array([_stamp_ns(m.header) for _, m in items]) * 1e-9
        if wanted[key].endswith('JointState'):
            pos, vel = [], []
            for _, m in items:
                order = _joint_order(list(m.name))
                pos.append(np.asarray(m.position)[order])
                vel.append(np.asarray(m.velocity)[order] if len(m.velocity) else np.zeros(0))
            width = 4 if all(len(v) for v in vel) else 0
            out[key] = JointSeries(stamp, log, np.array(pos), np.array(vel).reshape(len(vel), width))
        elif key == 'command':
            out[key] = CommandSeries(stamp, log, [m.header.frame_id for _, m in items],
                                     np.array([[m.wrench.force.y, m.wrench.force.z, m.wrench.torque.x]
                                               for _, m in items]))
        else:
            out[key] = SetpointSeries(stamp, log, np.array([[m.point.y, m.point.z] for _, m in items]))
    return out
