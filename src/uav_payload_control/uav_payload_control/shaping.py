"""What every controller does around its law: the position error clamp, the motors and the integral
states its design model appends to the plant's, and the actuator saturation."""

from __future__ import annotations

from typing import Any

import numpy as np

from uav_payload_core.checks import positive_scalar, symmetric_psd
from uav_payload_core.feedback import ActuatorLimits, saturate, saturate_runs
from uav_payload_core.layout import N_STATES, Y, Z, n_inputs
from uav_payload_core.model import Params, check_inputs
from uav_payload_core.motors import per_input
from uav_payload_core.ops import ARRAY, SCALAR, Ops


class ErrorShaping:
    """The error a law acts on, and the input it may apply.

    position_error_clamp_m: the y and z errors are clamped to +-this (None: off); without it a large
    lateral step in the physical convention drives the loop out of the region where the
    linearisation holds. integral_weights: None, or the Q weights (2,) of two integral states
    xi = integral of the (clamped) y and z errors (m s) appended to the error, so that a law on
    [e; xi] removes the steady error a constant force or a wrong mass leaves. Anti-windup: xi
    integrates only while no input saturates and the error is not clamped, and stays within
    +-integral_limit_m_s. Ts: the step (s) over which apply() integrates. The integral states themselves
    are each law's, a row per run (integral_start), which apply() advances.

    motor_time_constants_s: None (the paper's: the input acts at once), or the design model's motors,
    a first-order lag per input (m,) (s, > 0): their outputs a' = (u - a) / T are states of the design
    model, after the 8 and before the integral states, so that the law's gain also acts on the motors'
    outputs (their estimates: the filter's, apply()'s actuators), towards u_d. Their weight in Q is 0:
    they are stable, and the law weighs what they do to the motion.
    """

    def __init__(self, params: Params, inputs: str, limits: ActuatorLimits | None = None, *,
                 position_error_clamp_m: float | None = 1.0, integral_weights=None,
                 integral_limit_m_s: float = 2.0, Ts: float = 0.01, motor_time_constants_s=None) -> None:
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
        m = n_inputs(inputs)
        if motor_time_constants_s is not None:
            motor_time_constants_s = np.array(motor_time_constants_s, dtype=float)
            if motor_time_constants_s.shape != (m,) or not np.isfinite(motor_time_constants_s).all() or \
                    (motor_time_constants_s <= 0).any():
                msg = (f'the design motors need {m} finite time constants > 0 (s), one per input, got '
                       f'{motor_time_constants_s}')
                raise ValueError(msg)
        self.motor_time_constants_s = motor_time_constants_s
        self.n_motors = 0 if motor_time_constants_s is None else m
        self.n = N_STATES + self.n_motors + (2 if integral_weights is not None else 0)
        self._integral_index = N_STATES + self.n_motors
        self._tau_index = m - 1

    @classmethod
    def from_parameters(cls, values: dict[str, Any], params: Params, *, augmented: bool = True) -> ErrorShaping:
        """The shaping of validated controller values; augmented False: the 8 states only, never integral
        or motor states (NMPC, the cascades)."""
        clamp = values['position_error_clamp_m']
        T = per_input(values['inputs'], values['design_lift_time_constant_s'], values['design_torque_time_constant_s'])
        return cls(params, values['inputs'], ActuatorLimits.from_parameters(values),
                   position_error_clamp_m=clamp if clamp > 0.0 else None,
                   integral_weights=values['integral_weight_diag'] if augmented and values['integral_action'] else None,
                   integral_limit_m_s=values['integral_limit_m_s'], Ts=values['Ts'],
                   motor_time_constants_s=T if augmented and any(T) else None)

    @staticmethod
    def integral_start(runs: int) -> np.ndarray:
        """The integral states of R runs at the start (and after a reset): zero, (R, 2) (m s)."""
        return np.zeros((runs, 2))

    def integral_kept(self, integral: np.ndarray, old: ErrorShaping) -> np.ndarray:
        """The integral states (R, 2) of a law whose shaping was old and is now this one: kept within this
        one's limit where both have them, zero where the integral action is new or gone."""
        if (old.integral_weights is None) != (self.integral_weights is None):
            return np.zeros_like(integral)
        return np.clip(integral, -self.integral_limit_m_s, self.integral_limit_m_s)

    def state_weights(self, Q) -> np.ndarray:
        """Q (8x8, checked), with 0 on the design motors and the integral weights (n x n)."""
        Q = symmetric_psd('Q', Q, N_STATES, definite=False)
        if self.n == N_STATES:
            return Q
        full = np.zeros((self.n, self.n))
        full[:N_STATES, :N_STATES] = Q
        if self.integral_weights is not None:
            i = self._integral_index
            full[i:i + 2, i:i + 2] = np.diag(self.integral_weights)
        return full

    def augment(self, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The linearised model with the design motors (the input drives their outputs, which drive the
        plant) and the integral states xi' = (y - y_d, z - z_d) appended: A (..., n, n), B (..., n, m) of
        A (..., 8, 8), B (..., 8, m), for one run or R runs (a leading axis)."""
        if self.n == N_STATES:
            return A, B
        m, k = B.shape[-1], self.n_motors
        A_aug = np.zeros(A.shape[:-2] + (self.n, self.n))
        A_aug[..., :N_STATES, :N_STATES] = A
        B_aug = np.zeros(B.shape[:-2] + (self.n, m))
        if k:
            rate = 1.0 / self.motor_time_constants_s
            motors = range(N_STATES, N_STATES + k)
            A_aug[..., :N_STATES, N_STATES:N_STATES + k] = B
            A_aug[..., motors, motors] = -rate
            B_aug[..., motors, range(m)] = rate
        else:
            B_aug[..., :N_STATES, :] = B
        if self.integral_weights is not None:
            i = self._integral_index
            A_aug[..., i, Y] = A_aug[..., i + 1, Z] = 1.0
        return A_aug, B_aug

    def clamp(self, e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(e with its y and z entries within +-position_error_clamp_m, which rows were clamped (...,) bool)
        of errors e (..., 8) (clamp_columns); e is changed in place."""
        e[..., Y], e[..., Z], clamped = self.clamp_columns(e[..., Y], e[..., Z], ARRAY)
        return e, np.asarray(clamped) | np.zeros(e.shape[:-1], dtype=bool)

    def clamp_columns(self, e_y, e_z, ops: Ops):
        """The clamp, once for one run (floats, SCALAR) and for many ((R,) arrays, ARRAY): (e_y, e_z) within
        +-position_error_clamp_m, and whether either was beyond it."""
        c = self.position_error_clamp_m
        if c is None:
            return e_y, e_z, False
        clamped = (ops.abs(e_y) > c) | (ops.abs(e_z) > c)
        return ops.minimum(c, ops.maximum(-c, e_y)), ops.minimum(c, ops.maximum(-c, e_z)), clamped

    def _integral_step(self, integral: np.ndarray, e_yz: np.ndarray) -> np.ndarray:
        lim = self.integral_limit_m_s
        return np.clip(integral + self.Ts * e_yz, -lim, lim)

    def apply(self, gain: np.ndarray, xhat: np.ndarray, x_d: np.ndarray, u_d: np.ndarray,
              integral: np.ndarray, actuators: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """u = u_d - gain e of R runs: gain (R, m, n) or (m, n) shared, xhat (R, 8), x_d (R, 8), u_d (R, m),
        integral (R, 2), actuators (R, m) the design motors' outputs (with them; their error is from u_d).
        Returns (u saturated (R, m), saturated (R,) bool, the integral states advanced).
        One run computes on floats where it is element-wise (the controller node's 100 Hz path), tested
        equal to the R-run arithmetic."""
        if len(xhat) == 1:
            return self._apply_one(gain[0] if gain.ndim == 3 else gain, xhat[0], x_d[0], u_d[0], integral,
                                   None if actuators is None else actuators[0])
        e, clamped = self.clamp(xhat - x_d)
        if self.n_motors:
            e = np.concatenate([e, actuators - u_d], axis=1)
        if self.integral_weights is not None:
            e = np.concatenate([e, integral], axis=1)
        feedback = (gain @ e[:, :, None])[:, :, 0] if gain.ndim == 3 else e @ gain.T
        u, saturated = self.saturate_runs(u_d - feedback)
        if self.integral_weights is not None:
            integral = np.where((saturated | clamped)[:, None], integral, self._integral_step(integral, e[:, [Y, Z]]))
        return u, saturated, integral

    def _apply_one(self, gain: np.ndarray, xhat: np.ndarray, x_d: np.ndarray, u_d: np.ndarray,
                   integral: np.ndarray, actuators: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """apply() of one run: gain (m, n), xhat, x_d (8,), u_d (m,), integral (1, 2), actuators (m,)."""
        e = xhat - x_d
        e[Y], e[Z], clamped = self.clamp_columns(e[Y], e[Z], SCALAR)
        if self.n_motors:
            e = np.concatenate([e, actuators - u_d])
        if self.integral_weights is not None:
            e = np.concatenate([e, integral[0]])
        u, saturated = self.saturate(u_d - gain @ e)
        if self.integral_weights is not None and not (saturated or clamped):
            integral = self._integral_step(integral, e[[Y, Z]][None, :])
        return u[None, :], np.array([saturated]), integral

    def saturate(self, u) -> tuple[np.ndarray, bool]:
        """u (m,) clipped to the actuator limits, and whether anything was clipped (feedback.saturate)."""
        return saturate(u, self.limits, self.inputs, self.params.hover_force_n)

    def saturate_runs(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every row of u (R, m) clipped to the actuator limits (feedback.saturate_runs)."""
        return saturate_runs(u, self.limits, self.inputs, self.params.hover_force_n)

    def reconfigured(self, values: dict[str, Any], *, augmented: bool = True) -> ErrorShaping:
        """This shaping with changed limits, clamp or integral settings (validated): self if nothing
        changed, else a new one (a law keeps its integral states through integral_kept)."""
        new = ErrorShaping.from_parameters(values, self.params, augmented=augmented)
        same_integral = (new.integral_weights is None) == (self.integral_weights is None) and (
            new.integral_weights is None or np.array_equal(new.integral_weights, self.integral_weights))
        same_motors = (new.motor_time_constants_s is None) == (self.motor_time_constants_s is None) and (
            new.motor_time_constants_s is None or np.array_equal(new.motor_time_constants_s, self.motor_time_constants_s))
        if (new.limits == self.limits and new.position_error_clamp_m == self.position_error_clamp_m
                and same_integral and same_motors and new.integral_limit_m_s == self.integral_limit_m_s):
            return self
        return new
