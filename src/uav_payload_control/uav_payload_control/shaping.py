"""What every controller does around its law: the position error clamp, the integral states with
anti-windup, and the actuator saturation."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from uav_payload_core.checks import positive_scalar, symmetric_psd
from uav_payload_core.layout import N_STATES, PHYSICAL, Y, Z, n_inputs
from uav_payload_core.model import Params, check_inputs


@dataclass(frozen=True)
class ActuatorLimits:
    """Actuator limits: lift force range (N) and roll torque bound (N m).

    In the virtual convention the force range bounds the magnitude of the world force.
    """

    lift_force_min_n: float = 3.0
    lift_force_max_n: float = 30.0
    roll_torque_max_nm: float = 2.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lift_force_min_n) and self.lift_force_min_n >= 0.0):
            msg = f'lift_force_min_n must be finite and >= 0, got {self.lift_force_min_n}'
            raise ValueError(msg)
        if not (math.isfinite(self.lift_force_max_n) and self.lift_force_max_n > self.lift_force_min_n):
            msg = f'lift_force_max_n must be finite and > lift_force_min_n, got {self.lift_force_max_n}'
            raise ValueError(msg)
        positive_scalar('roll_torque_max_nm', self.roll_torque_max_nm)

    @classmethod
    def from_parameters(cls, values: dict[str, Any]) -> ActuatorLimits:
        """The limits of validated controller parameter values."""
        return cls(values['lift_force_min_n'], values['lift_force_max_n'], values['roll_torque_max_nm'])


class ErrorShaping:
    """The error a law acts on, and the input it may apply.

    position_error_clamp_m: the y and z errors are clamped to +-this (None: off); without it a large
    lateral step in the physical convention drives the loop out of the region where the
    linearisation holds. integral_weights: None, or the Q weights (2,) of two integral states
    xi = integral of the (clamped) y and z errors (m s) appended to the error, so that a law on
    [e; xi] removes the steady error a constant force or a wrong mass leaves. Anti-windup: xi
    integrates only while no input saturates and the error is not clamped, and stays within
    +-integral_limit_m_s. Ts: the step (s) over which advance() integrates.
    """

    def __init__(self, params: Params, inputs: str, limits: ActuatorLimits | None = None, *,
                 position_error_clamp_m: float | None = 1.0, integral_weights=None,
                 integral_limit_m_s: float = 2.0, Ts: float = 0.01) -> None:
        self.params = params
        self.inputs = check_inputs(inputs)
        self.limits = limits if limits is not None else ActuatorLimits()
        if position_error_clamp_m is not None:
            position_error_clamp_m = positive_scalar('position_error_clamp_m', position_error_clamp_m)
        self.position_error_clamp_m = position_error_clamp_m
        if integral_weights is not None:
            integral_weights = np.asarray(integral_weights, dtype=float)
            if integral_weights.shape != (2,) or not np.isfinite(integral_weights).all() or \
                    (integral_weights <= 0).any():
                msg = f'integral_weights must be two finite weights > 0, got {integral_weights}'
                raise ValueError(msg)
        self.integral_weights = integral_weights
        self.integral_limit_m_s = positive_scalar('integral_limit_m_s', integral_limit_m_s)
        self.Ts = positive_scalar('Ts', Ts)
        self.n = N_STATES + (2 if integral_weights is not None else 0)
        self._tau_index = n_inputs(inputs) - 1
        self.integral = np.zeros(2)

    @classmethod
    def from_parameters(cls, values: dict[str, Any], params: Params, *, integral: bool = True) -> ErrorShaping:
        """The shaping of validated controller values; integral False: never integral states (NMPC)."""
        clamp = values['position_error_clamp_m']
        return cls(params, values['inputs'], ActuatorLimits.from_parameters(values),
                   position_error_clamp_m=clamp if clamp > 0.0 else None,
                   integral_weights=values['integral_weight_diag'] if integral and values['integral_action'] else None,
                   integral_limit_m_s=values['integral_limit_m_s'], Ts=values['Ts'])

    def reset(self) -> None:
        """Zero the integral states."""
        self.integral = np.zeros(2)

    def state_weights(self, Q) -> np.ndarray:
        """Q (8x8, checked), with the integral weights appended when integral action is on (n x n)."""
        Q = symmetric_psd('Q', Q, N_STATES, definite=False)
        if self.integral_weights is None:
            return Q
        return np.block([[Q, np.zeros((N_STATES, 2))], [np.zeros((2, N_STATES)), np.diag(self.integral_weights)]])

    def augment(self, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The linearised model with the integral states xi' = (y - y_d, z - z_d) appended (n x n, n x m)."""
        if self.integral_weights is None:
            return A, B
        A_aug = np.zeros((self.n, self.n))
        A_aug[:N_STATES, :N_STATES] = A
        A_aug[N_STATES, Y] = A_aug[N_STATES + 1, Z] = 1.0
        B_aug = np.zeros((self.n, B.shape[1]))
        B_aug[:N_STATES] = B
        return A_aug, B_aug

    def error(self, xhat: np.ndarray, x_d: np.ndarray) -> tuple[np.ndarray, bool]:
        """(e (n,), clamped): xhat - x_d with the y, z entries clamped, then the integral states."""
        e = xhat - x_d
        c = self.position_error_clamp_m
        clamped = False
        if c is not None:
            clamped = abs(e[Y]) > c or abs(e[Z]) > c
            e[Y] = min(c, max(-c, e[Y]))
            e[Z] = min(c, max(-c, e[Z]))
        if self.integral_weights is not None:
            e = np.concatenate([e, self.integral])
        return e, clamped

    def apply(self, gain: np.ndarray, xhat: np.ndarray, x_d: np.ndarray, u_d: np.ndarray) -> tuple[np.ndarray, bool]:
        """u = u_d - gain e, saturated, and the integral advanced: (u, saturated)."""
        e, clamped = self.error(xhat, x_d)
        u, saturated = self.saturate(u_d - gain @ e)
        if self.integral_weights is not None and not (saturated or clamped):
            lim = self.integral_limit_m_s
            self.integral = np.clip(self.integral + self.Ts * e[[Y, Z]], -lim, lim)
        return u, saturated

    def saturate(self, u) -> tuple[np.ndarray, bool]:
        """u clipped to the actuator limits, and whether anything was clipped."""
        lim = self.limits
        u = np.array(u, dtype=float)
        tau = u[self._tau_index]
        saturated = abs(tau) > lim.roll_torque_max_nm
        u[self._tau_index] = min(lim.roll_torque_max_nm, max(-lim.roll_torque_max_nm, tau))
        if self.inputs == PHYSICAL:
            f = u[0]
            clipped = min(lim.lift_force_max_n, max(lim.lift_force_min_n, f))
            saturated |= clipped != f
            u[0] = clipped
        else:
            fy, fz = u[0], u[1] + self.params.hover_force_n
            norm = math.hypot(fy, fz)
            clipped = min(lim.lift_force_max_n, max(lim.lift_force_min_n, norm))
            if clipped != norm:
                saturated = True
                if norm > 0.0:
                    fy, fz = fy * clipped / norm, fz * clipped / norm
                else:
                    fy, fz = 0.0, clipped
                u[0], u[1] = fy, fz - self.params.hover_force_n
        return u, bool(saturated)

    def reconfigured(self, values: dict[str, Any], *, integral: bool = True) -> ErrorShaping:
        """This shaping with changed limits, clamp or integral settings (validated): self if nothing
        changed; a new object, keeping the integral where its size stays, if something did."""
        new = ErrorShaping.from_parameters(values, self.params, integral=integral)
        same_integral = (new.integral_weights is None) == (self.integral_weights is None) and (
            new.integral_weights is None or np.array_equal(new.integral_weights, self.integral_weights))
        if (new.limits == self.limits and new.position_error_clamp_m == self.position_error_clamp_m
                and same_integral and new.integral_limit_m_s == self.integral_limit_m_s):
            return self
        if new.n == self.n:
            new.integral = np.clip(self.integral, -new.integral_limit_m_s, new.integral_limit_m_s)
        return new
