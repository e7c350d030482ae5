"""The controllers as the controller's parameters (uav_payload_core.parameters.CONTROLLER_PARAMETERS)
configure them, and run-time reconfiguration."""

from __future__ import annotations

from typing import Any

import numpy as np

from uav_payload_core.config import physical_params

from .base import Controller
from .hinf import HinfController
from .lqr import LqrController
from .nmpc import NmpcController
from .reference import MoveLimits, ReferenceGenerator

#: controller_type -> the law.
CONTROLLER_TYPES: dict[str, type] = {
    HinfController.kind: HinfController,
    LqrController.kind: LqrController,
    NmpcController.kind: NmpcController,
}


def controller_from_parameters(values: dict[str, Any]) -> Controller:
    """The configured controller from validated shared + controller values; ValueError if they do not fit."""
    return CONTROLLER_TYPES[values['controller_type']].from_parameters(values)


def reconfigure(controller: Controller, values: dict[str, Any]) -> Controller:
    """The controller for changed values: the same object updated where only its settings changed, a new
    one where controller_type did. ValueError (nothing changed) if the values do not fit."""
    if values['controller_type'] != controller.kind:
        return controller_from_parameters(values)
    controller.configure(values)
    return controller


def setpoint_in_envelope(values: dict[str, Any], setpoint_yz) -> bool:
    """True if (y, z) is finite and inside the configured envelope."""
    (y_lo, y_hi), (z_lo, z_hi) = values['setpoint_y_range_m'], values['setpoint_z_range_m']
    y, z = float(setpoint_yz[0]), float(setpoint_yz[1])
    return bool(np.isfinite(y) and np.isfinite(z) and y_lo <= y <= y_hi and z_lo <= z <= z_hi)


def move_limits(values: dict[str, Any]) -> MoveLimits:
    """The reference's limits of validated controller values."""
    return MoveLimits(values['reference_max_speed_m_s'], values['reference_max_acceleration_m_s2'],
                      values['reference_smoothing_rad_s'])


def reference_from_parameters(values: dict[str, Any]) -> ReferenceGenerator:
    """The reference generator of validated shared + controller values (the controller's model)."""
    return ReferenceGenerator(physical_params(values), values['inputs'], values['Ts'], move_limits(values),
                              mode=values['reference_mode'], target=values['reference_target'])
