"""The command contract (interfaces.md): input vectors <-> WrenchStamped fields, without ROS.

physical: frame 'uav_body', force.z = f, torque.x = tau.
virtual:  frame 'world', force.y = v1, force.z = v2 + (M+m) g (the world force on the UAV), torque.x = tau.
"""

from __future__ import annotations

import math

import numpy as np

from .contract import BODY_FRAME, WORLD_FRAME
from .layout import PHYSICAL, VIRTUAL
from .model import Params, check_inputs, world_force

COMMAND_FRAME: dict[str, str] = {PHYSICAL: BODY_FRAME, VIRTUAL: WORLD_FRAME}


class CommandError(ValueError):
    """A command does not fit the plant: wrong frame or non-finite values."""


def wrench_columns(u, inputs: str, hover_force_n, zero=0.0) -> tuple:
    """(force_y, force_z, torque_x) of an input's m entries u, for a model with hover force hover_force_n
    (N): floats, or (R,) arrays for R runs (zero: np.zeros(R)). The one definition of the command's fields."""
    if check_inputs(inputs) == PHYSICAL:
        return zero, u[0], u[1]
    return u[0], u[1] + hover_force_n, u[2]


def input_columns(force_y, force_z, torque_x, inputs: str, hover_force_n) -> tuple:
    """The input's m entries, for a model with hover force hover_force_n (N), of a command's fields
    (floats or (R,) arrays): wrench_columns' inverse."""
    if check_inputs(inputs) == PHYSICAL:
        return force_z, torque_x
    return force_y, force_z - hover_force_n, torque_x


def wrench_from_input(u, inputs: str, params: Params) -> tuple[str, float, float, float]:
    """(frame_id, force_y, force_z, torque_x) of a command for input vector u (wrench_columns on floats)."""
    force_y, force_z, torque_x = wrench_columns([float(v) for v in u], inputs, params.hover_force_n)
    return COMMAND_FRAME[inputs], force_y, force_z, torque_x


def input_from_wrench(
    frame_id: str, force_y: float, force_z: float, torque_x: float, inputs: str, params: Params
) -> np.ndarray:
    """The plant's input vector for a received command (input_columns); CommandError if it does not fit."""
    check_inputs(inputs)
    if frame_id != COMMAND_FRAME[inputs]:
        msg = (f"command frame '{frame_id}' does not match the {inputs} input convention "
               f"(expects '{COMMAND_FRAME[inputs]}')")
        raise CommandError(msg)
    values = (force_y, force_z, torque_x)
    if not all(math.isfinite(v) for v in values):
        msg = f'command has non-finite values {values}'
        raise CommandError(msg)
    return np.array(input_columns(force_y, force_z, torque_x, inputs, params.hover_force_n))


def actuator_efforts(u, phi: float, inputs: str, params: Params) -> tuple[float, float, float, float]:
    """The motors' outputs u (m,) as the generalised forces they put on the joints y, z, theta, phi (N, N,
    N m, N m: the world force on the UAV, none on the link, the roll torque) at roll phi (rad): the
    estimate's effort."""
    fy, fz, tau = world_force([float(v) for v in u], float(phi), params, check_inputs(inputs))
    return fy, fz, 0.0, tau


def input_from_efforts(effort, phi: float, inputs: str, params: Params) -> np.ndarray:
    """actuator_efforts' inverse: the input (m,) of an estimate's effort (4, joint order) at roll phi;
    CommandError if it is not four finite values."""
    values = [float(v) for v in effort]
    if len(values) != 4 or not all(math.isfinite(v) for v in values):
        msg = f'an effort of the motors needs four finite values (y, z, theta, phi), got {values}'
        raise CommandError(msg)
    fy, fz, _, tau = values
    if check_inputs(inputs) == PHYSICAL:
        # the force along the body axis: (fy, fz) = f (-sin phi, cos phi)
        return np.array([-fy * math.sin(phi) + fz * math.cos(phi), tau])
    return np.array([fy, fz - params.hover_force_n, tau])
