"""Bags with signals of known metrics, written for the tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from uav_payload_core.bag import SuiteBagWriter
from uav_payload_core.contract import ESTIMATE, MEASUREMENT, STATE

TS = 0.01


def write_run(path: Path, t: np.ndarray, position: np.ndarray, velocity: np.ndarray | None = None,
              setpoints=((0.0, 0.0, 1.0),), command=None, latency_s=None, estimate_offset=0.0,
              topics=('state', 'measurement', 'state_estimate', 'command', 'setpoint'), params_text=None) -> Path:
    """A bag in the suite's layout. position: (N, 4) y, z, theta, phi; setpoints: (t, y, z) changes;
    command: (N, 2) f, tau (default hover); latency_s: (N,) receive delay of each command."""
    n = len(t)
    velocity = np.gradient(position, t, axis=0) if velocity is None else velocity
    command = np.column_stack([np.full(n, 12.753), np.zeros(n)]) if command is None else command
    latency_s = np.full(n, 0.002) if latency_s is None else latency_s
    with SuiteBagWriter(path, params_file_text=params_text) as bag:
        sp_iter = list(setpoints)
        for k in range(n):
            ns = int(round(t[k] * 1e9))
            while sp_iter and sp_iter[0][0] <= t[k] + 1e-9 and 'setpoint' in topics:
                _, y, z = sp_iter.pop(0)
                bag.write_setpoint(ns, ns, y, z)
            if 'state' in topics:
                bag.write_joint_state(STATE, ns, ns, position[k], velocity[k])
            if 'measurement' in topics:
                bag.write_joint_state(MEASUREMENT, ns + 500_000, ns, position[k])
            if 'state_estimate' in topics:
                bag.write_joint_state(ESTIMATE, ns + 1_000_000, ns,
                                      position[k] + estimate_offset, velocity[k])
            if 'command' in topics:
                bag.write_command(ns + int(round(latency_s[k] * 1e9)), ns, 'uav_body', 0.0, *command[k])
    return path


def first_order_step(tau: float, duration: float = 8.0, step_m: float = 1.0):
    """y stays 0, z goes from 0 to step_m as 1 - exp(-t/tau)."""
    t = np.arange(int(round(duration / TS)) + 1) * TS
    pos = np.zeros((len(t), 4))
    pos[:, 1] = step_m * (1.0 - np.exp(-t / tau))
    return t, pos


def second_order_step(zeta: float, wn: float, duration: float = 10.0):
    """z goes from 0 to 1 as an underdamped second-order step response."""
    t = np.arange(int(round(duration / TS)) + 1) * TS
    wd = wn * np.sqrt(1 - zeta**2)
    z = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
    pos = np.zeros((len(t), 4))
    pos[:, 1] = z
    return t, pos


def write_ros2_bag_record_style(path: Path, namespace: str, t: np.ndarray, position: np.ndarray) -> Path:
    """What `ros2 bag record` writes: sqlite3 storage, namespaced topics, no params file, rosbags'
    generic serialiser, names in another order."""
    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    with Writer(path, version=8, storage_plugin=StoragePlugin.SQLITE3) as writer:
        conn = writer.add_connection(f'{namespace}/uav_payload/state', 'sensor_msgs/msg/JointState', typestore=store)
        sp_conn = writer.add_connection(f'{namespace}/uav_payload/setpoint', 'geometry_msgs/msg/PointStamped',
                                        typestore=store)
        other = writer.add_connection('/rosout', 'rcl_interfaces/msg/Log', typestore=store)
        order = [3, 1, 0, 2]  # phi, z, y, theta
        names = ['phi', 'z', 'y', 'theta']
        for k, tk in enumerate(t):
            sec, nsec = divmod(int(round(tk * 1e9)), 10**9)
            header = T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=sec, nanosec=nsec),
                                              frame_id='base_link')
            if k == 0:
                pt = T['geometry_msgs/msg/PointStamped'](header=header, point=T['geometry_msgs/msg/Point'](
                    x=0.0, y=0.0, z=1.0))
                writer.write(sp_conn, int(tk * 1e9), store.serialize_cdr(pt, 'geometry_msgs/msg/PointStamped'))
            msg = T['sensor_msgs/msg/JointState'](header=header, name=names, position=position[k, order],
                                                  velocity=np.zeros(4), effort=np.zeros(0))
            writer.write(conn, int(tk * 1e9) + 300_000, store.serialize_cdr(msg, 'sensor_msgs/msg/JointState'))
        log = T['rcl_interfaces/msg/Log'](stamp=T['builtin_interfaces/msg/Time'](sec=0, nanosec=0), level=20,
                                          name='x', msg='hello', file='f', function='g', line=1)
        writer.write(other, 5, store.serialize_cdr(log, 'rcl_interfaces/msg/Log'))
    return path
