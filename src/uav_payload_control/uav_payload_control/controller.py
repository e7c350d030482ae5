"""The nonlinear H-infinity controller: re-linearise, solve the Riccati equation, apply the gain.

At each call: linearise the model at (xhat, u_prev), solve the H-infinity Riccati
equation, K = (1/r) B'P, u = u_ref - K (xhat - x_d), saturate. u_ref is the equilibrium
input (hover thrust in the physical convention, zero in the virtual one).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from uav_payload_sim.checks import as_vector, positive_scalar, symmetric_psd
from uav_payload_sim.layout import N_STATES, PHYSICAL, Y, Z, n_inputs
from uav_payload_sim.model import Params, check_inputs, equilibrium_input, jacobians_unchecked

from .riccati import RiccatiError, _schur_solve, _scipy_solve, check_solution, coupling_matrix, lyapunov_certified, min_attenuation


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


@dataclass(frozen=True)
class ControlStatus:
    """What one controller step did.

    riccati_ok: the solve at this step gave a stabilising SPD solution.
    using_fallback_gain: the gain applied is the last good one, not this step's.
    failures: solves that failed since construction. solve_time_s: linearise + solve + gain.
    saturated: an input hit a limit. error: why the last failed solve failed ('' if none).
    """

    riccati_ok: bool
    using_fallback_gain: bool
    failures: int
    solve_time_s: float
    saturated: bool
    error: str


class HinfController:
    """Nonlinear H-infinity state feedback for one input convention.

    params: the controller's model (may differ from the plant's). Q (8x8), r, rho, L (8xp or None).
    position_error_clamp_m: the y and z errors fed to the law are clamped to +-this (None: off);
    without it a large lateral step in the physical convention drives the loop out of the
    region where the linearisation holds.
    solver: 'schur' (ordered Schur of the Hamiltonian) or 'scipy' (solve_continuous_are, for comparison).
    integral_weights: None for the paper's law; else the weights (2,) of two integral states
    xi = integral of the (clamped) y and z errors (m s), added to the linearised model (10 states):
    u = u_ref - K [e; xi]. This removes the steady error a constant force or a wrong mass leaves.
    Anti-windup: xi integrates only while no input saturates and the error is not clamped, and stays
    within +-integral_limit_m_s. Ts: the step (s) over which compute() integrates.
    """

    def __init__(
        self,
        params: Params,
        Q,
        r: float,
        rho: float,
        *,
        inputs: str = PHYSICAL,
        L=None,
        limits: ActuatorLimits | None = None,
        position_error_clamp_m: float | None = 1.0,
        solver: str = 'schur',
        integral_weights=None,
        integral_limit_m_s: float = 2.0,
        Ts: float = 0.01,
    ) -> None:
        if solver not in ('schur', 'scipy'):
            msg = f"solver must be 'schur' or 'scipy', got {solver!r}"
            raise ValueError(msg)
        self.solver = solver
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
        self.params = params
        self.inputs = check_inputs(inputs)
        self.limits = limits if limits is not None else ActuatorLimits()
        if position_error_clamp_m is not None:
            position_error_clamp_m = positive_scalar('position_error_clamp_m', position_error_clamp_m)
        self.position_error_clamp_m = position_error_clamp_m
        self.u_ref = equilibrium_input(params, inputs)
        self.failures = 0
        self.set_gains(Q, r, rho, L)
        self.reset()

    def set_gains(self, Q, r: float, rho: float, L=None) -> None:
        """Change Q, r, rho, L; raises ValueError (and keeps the old ones) if rho < rho* at hover."""
        Q = self._state_weights(Q)
        r = positive_scalar('r', r)
        rho = positive_scalar('rho', rho)
        L = np.eye(self.n) if L is None else np.asarray(L, dtype=float)
        if L.ndim != 2 or L.shape[0] != self.n or not np.isfinite(L).all():
            msg = f'L must be a finite matrix with {self.n} rows, got shape {L.shape}'
            raise ValueError(msg)
        A, B = self._augment(*self._hover_jacobians())
        try:
            P = _schur_solve(A, coupling_matrix(B, r, rho, L), Q)
            check_solution(P, A, B, r)
        except RiccatiError as exc:
            try:
                rho_star = f'{min_attenuation(A, B, Q, r, L):.4g}'
            except RiccatiError:
                rho_star = 'unbounded (not stabilisable)'
            msg = f'rho = {rho} admits no stabilising solution at hover ({exc}); rho* = {rho_star}'
            raise ValueError(msg) from None
        self.Q, self.r, self.rho, self.L = Q, r, rho, L
        self._LLt = (L @ L.T) / (rho * rho)
        self._check_hurwitz = not lyapunov_certified(Q, L)
        self.hover_gain = (B.T @ P) / r

    def _hover_jacobians(self):
        return jacobians_unchecked([0.0] * N_STATES, equilibrium_input(self.params, self.inputs).tolist(),
                                   self.params, self.inputs)

    def _state_weights(self, Q) -> np.ndarray:
        """Q (8x8, checked), with the integral weights appended when integral action is on."""
        Q = symmetric_psd('Q', Q, N_STATES, definite=False)
        if self.integral_weights is None:
            return Q
        return np.block([[Q, np.zeros((N_STATES, 2))], [np.zeros((2, N_STATES)), np.diag(self.integral_weights)]])

    def _augment(self, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """With integral action: the model with xi' = (y - y_d, z - z_d) appended."""
        if self.integral_weights is None:
            return A, B
        A_aug = np.zeros((self.n, self.n))
        A_aug[:N_STATES, :N_STATES] = A
        A_aug[N_STATES, Y] = A_aug[N_STATES + 1, Z] = 1.0
        B_aug = np.zeros((self.n, B.shape[1]))
        B_aug[:N_STATES] = B
        return A_aug, B_aug

    def reset(self) -> None:
        """Forget the last input, gain and integral: the next step linearises at the equilibrium input."""
        self.u_prev = self.u_ref.copy()
        self.gain = self.hover_gain.copy()
        self.integral = np.zeros(2)

    def target_state(self, setpoint_yz) -> np.ndarray:
        """x_d for a UAV position setpoint (y, z) in m: at rest there, payload hanging."""
        x_d = np.zeros(N_STATES)
        x_d[Y], x_d[Z] = setpoint_yz[0], setpoint_yz[1]
        return x_d

    def compute(self, xhat, setpoint_yz) -> tuple[np.ndarray, ControlStatus]:
        """The input u for estimate xhat (8,) and setpoint (y, z) (m), with this step's status."""
        xv = as_vector('xhat', xhat, N_STATES)
        sp = as_vector('setpoint_yz', setpoint_yz, 2)
        t0 = time.perf_counter()
        ok, error = self._update_gain(xv)
        solve_time = time.perf_counter() - t0
        e = xv - self.target_state(sp)
        c = self.position_error_clamp_m
        clamped = False
        if c is not None:
            clamped = abs(e[Y]) > c or abs(e[Z]) > c
            e[Y] = min(c, max(-c, e[Y]))
            e[Z] = min(c, max(-c, e[Z]))
        if self.integral_weights is None:
            u, saturated = self.saturate(self.u_ref - self.gain @ e)
        else:
            u, saturated = self.saturate(self.u_ref - self.gain @ np.concatenate([e, self.integral]))
            if not (saturated or clamped):
                lim = self.integral_limit_m_s
                self.integral = np.clip(self.integral + self.Ts * e[[Y, Z]], -lim, lim)
        self.u_prev = u
        status = ControlStatus(ok, not ok, self.failures, solve_time, saturated, error)
        return u.copy(), status

    def _update_gain(self, xv: np.ndarray) -> tuple[bool, str]:
        """Re-linearise at (xhat, u_prev) and solve; keeps the last good gain on failure.
        Returns (solved, why not)."""
        A, B = self._augment(*jacobians_unchecked(xv.tolist(), self.u_prev.tolist(), self.params, self.inputs))
        try:
            if self.solver == 'schur':
                P = _schur_solve(A, (2.0 / self.r) * (B @ B.T) - self._LLt, self.Q)
            else:
                P = _scipy_solve(A, B, self.Q, self.r, self.rho, self.L)
            check_solution(P, A, B, self.r, hurwitz=self._check_hurwitz)
        except RiccatiError as exc:
            self.failures += 1
            return False, str(exc)
        self.gain = (B.T @ P) / self.r
        return True, ''

    def saturate(self, u: np.ndarray) -> tuple[np.ndarray, bool]:
        """Clip u to the actuator limits; returns (u, whether anything was clipped)."""
        lim = self.limits
        u = np.array(u, dtype=float)
        tau_index = n_inputs(self.inputs) - 1
        tau = u[tau_index]
        saturated = abs(tau) > lim.roll_torque_max_nm
        u[tau_index] = min(lim.roll_torque_max_nm, max(-lim.roll_torque_max_nm, tau))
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


class LqrController(HinfController):
    """The baseline most people try first: one LQR gain computed at hover, never re-linearised.

    Minimises the integral of e'Qe + r u'u for the hover linearisation: K = (1/r) B'P with
    A'P + PA - (1/r) P B B' P + Q = 0. Same error clamp, saturation and integral option as
    HinfController (rho is not used)."""

    def set_gains(self, Q, r: float, rho: float = math.inf, L=None) -> None:
        Q = self._state_weights(Q)
        r = positive_scalar('r', r)
        A, B = self._augment(*self._hover_jacobians())
        try:
            P = scipy.linalg.solve_continuous_are(A, B, Q, r * np.eye(B.shape[1]))
            check_solution(P, A, B, r)
        except (np.linalg.LinAlgError, ValueError, RiccatiError) as exc:
            msg = f'no stabilising LQR gain at hover: {exc}'
            raise ValueError(msg) from None
        self.Q, self.r, self.rho, self.L = Q, r, rho, None
        self.hover_gain = (B.T @ P) / r

    def _update_gain(self, xv: np.ndarray) -> tuple[bool, str]:
        return True, ''
