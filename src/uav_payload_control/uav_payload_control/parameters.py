"""Declarations of the controller's parameters (see uav_payload_sim.parameters)."""

from __future__ import annotations

from typing import Any

import numpy as np

from uav_payload_sim.config import physical_params
from uav_payload_sim.parameters import ParamSpec

from .controller import ActuatorLimits, HinfController, LqrController
from .nmpc import NmpcController

CONTROLLER_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec('controller_type', 'hinf', '',
              "hinf: the paper's nonlinear H-infinity law, re-linearised every step; lqr: one LQR gain at hover "
              '(baseline); nmpc: nonlinear MPC with CasADi and IPOPT (baseline)', kind='str',
              choices=('hinf', 'lqr', 'nmpc')),
    ParamSpec('nmpc_horizon_steps', 20, '', 'NMPC horizon in intervals', kind='int', low=1, high=500),
    ParamSpec('nmpc_step_s', 0.05, 's', 'NMPC interval length', low=0.001, high=1.0),
    ParamSpec('nmpc_max_iterations', 50, '', 'IPOPT iterations per NMPC solve', kind='int', low=1, high=10000),
    ParamSpec('Q_diag', [10.0, 1.0, 10.0, 1.0, 1.0, 1.0, 1.0, 1.0], '',
              'diagonal of the state weight Q of the Riccati equation', kind='float_array', length=8,
              low=0.0, high=1e8),
    ParamSpec('r', 0.1, '', 'input weight r of the Riccati equation', low=0.0, high=1e8, exclusive_low=True),
    ParamSpec('rho', 10.0, '', 'H-infinity attenuation level rho (must exceed rho*)', low=0.0, high=1e8,
              exclusive_low=True),
    ParamSpec('lift_force_min_n', 3.0, 'N', 'smallest lift force (magnitude of the world force if virtual)',
              low=0.0, high=1e4),
    ParamSpec('lift_force_max_n', 30.0, 'N', 'largest lift force (magnitude of the world force if virtual)',
              low=0.0, high=1e4, exclusive_low=True),
    ParamSpec('roll_torque_max_nm', 2.0, 'N m', 'bound on the roll torque', low=0.0, high=1e4,
              exclusive_low=True),
    ParamSpec('position_error_clamp_m', 1.0, 'm',
              'the y and z errors fed to the law are clamped to +-this; 0 turns the clamp off',
              low=0.0, high=1e4),
    ParamSpec('initial_setpoint', [0.0, 1.0], 'm', 'setpoint (y, z) until one arrives on the topic',
              kind='float_array', length=2, low=-1e4, high=1e4),
    ParamSpec('setpoint_y_range_m', [-100.0, 100.0], 'm', 'accepted setpoints: [y_min, y_max]',
              kind='float_array', length=2, low=-1e4, high=1e4),
    ParamSpec('setpoint_z_range_m', [-100.0, 100.0], 'm', 'accepted setpoints: [z_min, z_max]',
              kind='float_array', length=2, low=-1e4, high=1e4),
    ParamSpec('integral_action', False, '',
              "add integral states on the y and z errors (10-state Riccati equation); false: the paper's law",
              kind='bool'),
    ParamSpec('integral_weight_diag', [5.0, 5.0], '', 'weights of the y and z integral states in Q',
              kind='float_array', length=2, low=0.0, high=1e8, exclusive_low=True),
    ParamSpec('integral_limit_m_s', 2.0, 'm s', 'bound on each integral state (anti-windup)', low=0.0, high=1e4,
              exclusive_low=True),
    ParamSpec('estimate_timeout_s', 0.05, 's',
              'with no estimate for this long the controller commands a safe hover and reports ERROR',
              low=0.001, high=60.0),
)


def controller_from_parameters(values: dict[str, Any]) -> HinfController:
    """The configured controller (HinfController or the LqrController baseline) from validated shared +
    controller values; ValueError if they do not fit."""
    clamp = values['position_error_clamp_m']
    limits = ActuatorLimits(values['lift_force_min_n'], values['lift_force_max_n'], values['roll_torque_max_nm'])
    if values['controller_type'] == 'nmpc':
        return NmpcController(physical_params(values), np.diag(values['Q_diag']), values['r'], inputs=values['inputs'],
                              limits=limits, position_error_clamp_m=clamp if clamp > 0.0 else None, Ts=values['Ts'],
                              horizon_steps=values['nmpc_horizon_steps'], step_s=values['nmpc_step_s'],
                              max_iterations=values['nmpc_max_iterations'])
    kind = LqrController if values['controller_type'] == 'lqr' else HinfController
    return kind(
        physical_params(values),
        np.diag(values['Q_diag']),
        values['r'],
        values['rho'],
        inputs=values['inputs'],
        limits=ActuatorLimits(values['lift_force_min_n'], values['lift_force_max_n'], values['roll_torque_max_nm']),
        position_error_clamp_m=clamp if clamp > 0.0 else None,
        integral_weights=values['integral_weight_diag'] if values['integral_action'] else None,
        integral_limit_m_s=values['integral_limit_m_s'],
        Ts=values['Ts'],
    )


def setpoint_in_envelope(values: dict[str, Any], setpoint_yz) -> bool:
    """True if (y, z) is finite and inside the configured envelope."""
    (y_lo, y_hi), (z_lo, z_hi) = values['setpoint_y_range_m'], values['setpoint_z_range_m']
    y, z = float(setpoint_yz[0]), float(setpoint_yz[1])
    return bool(np.isfinite(y) and np.isfinite(z) and y_lo <= y <= y_hi and z_lo <= z <= z_hi)
