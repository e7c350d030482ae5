"""The nonlinear H-infinity controller (seed paper, sections 4-5): re-linearise, solve the Riccati
equation, apply the gain.

At each step: linearise the model at (xhat, u_prev), solve the H-infinity Riccati equation,
K = (1/r) B'P, u = u_d - K (xhat - x_d), shaped by ErrorShaping (clamp, integral, saturation).
u_d is the feedforward input: the equilibrium input (hover thrust in the physical convention,
zero in the virtual one) for a setpoint.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from uav_payload_core.checks import positive_scalar
from uav_payload_core.config import physical_params
from uav_payload_core.layout import PHYSICAL
from uav_payload_core.model import Params, check_inputs, equilibrium_input, hover_jacobians, jacobians_unchecked

from .base import ControlStatus, step_arguments
from .riccati import RiccatiError, check_solution, coupling_matrix, lyapunov_certified, min_attenuation, \
    schur_solve, scipy_solve
from .shaping import ErrorShaping

SOLVERS = ('schur', 'scipy')


class HinfController:
    """Nonlinear H-infinity state feedback for one input convention.

    params: the controller's model (may differ from the plant's). Q (8x8), r, rho, L (n x p, or None
    for the identity). shaping: clamp, integral states and saturation (default: ErrorShaping's).
    solver: 'schur' (ordered Schur of the Hamiltonian) or 'scipy' (solve_continuous_are, for comparison).
    """

    kind = 'hinf'

    def __init__(self, params: Params, Q, r: float, rho: float, *, inputs: str = PHYSICAL, L=None,
                 shaping: ErrorShaping | None = None, solver: str = 'schur') -> None:
        if solver not in SOLVERS:
            msg = f"solver must be one of {SOLVERS}, got {solver!r}"
            raise ValueError(msg)
        self.solver = solver
        self.params = params
        self.inputs = check_inputs(inputs)
        self.shaping = shaping if shaping is not None else ErrorShaping(params, inputs)
        self.u_ref = equilibrium_input(params, inputs)
        self.failures = 0
        self._L_given = L
        self.set_gains(Q, r, rho, L)
        self.reset()

    @classmethod
    def from_parameters(cls, values: dict[str, Any]) -> HinfController:
        """The controller of validated shared + controller parameter values."""
        params = physical_params(values)
        return cls(params, np.diag(values['Q_diag']), values['r'], values['rho'], inputs=values['inputs'],
                   shaping=ErrorShaping.from_parameters(values, params))

    def configure(self, values: dict[str, Any]) -> None:
        shaping = self.shaping.reconfigured(values)
        Q = np.diag(values['Q_diag'])
        if shaping is self.shaping and values['r'] == self.r and values['rho'] == self.rho and \
                np.array_equal(shaping.state_weights(Q), self.Q):
            return
        gains = self._solve_at_hover(Q, values['r'], values['rho'], self._L_given, shaping)  # ValueError: unchanged
        self.shaping = shaping
        self._commit(gains)
        if self.gain.shape != self.hover_gain.shape:
            self.gain = self.hover_gain.copy()

    def set_gains(self, Q, r: float, rho: float, L=None) -> None:
        """Change Q (8x8), r, rho, L; raises ValueError (and keeps the old ones) if rho < rho* at hover."""
        self._commit(self._solve_at_hover(Q, r, rho, L, self.shaping))
        self._L_given = L

    def _solve_at_hover(self, Q, r: float, rho: float, L, shaping: ErrorShaping) -> dict:
        Q = shaping.state_weights(Q)
        r = positive_scalar('r', r)
        rho = positive_scalar('rho', rho)
        L = np.eye(shaping.n) if L is None else np.asarray(L, dtype=float)
        if L.ndim != 2 or L.shape[0] != shaping.n or not np.isfinite(L).all():
            msg = f'L must be a finite matrix with {shaping.n} rows, got shape {L.shape}'
            raise ValueError(msg)
        A, B = shaping.augment(*hover_jacobians(self.params, self.inputs))
        try:
            P = schur_solve(A, coupling_matrix(B, r, rho, L), Q)
            check_solution(P, A, B, r)
        except RiccatiError as exc:
            try:
                rho_star = f'{min_attenuation(A, B, Q, r, L):.4g}'
            except RiccatiError:
                rho_star = 'unbounded (not stabilisable)'
            msg = f'rho = {rho} admits no stabilising solution at hover ({exc}); rho* = {rho_star}'
            raise ValueError(msg) from None
        return {'Q': Q, 'r': r, 'rho': rho, 'L': L, 'hover_gain': (B.T @ P) / r, 'hover_P': P}

    def _commit(self, gains: dict) -> None:
        self.Q, self.r, self.rho, self.L = gains['Q'], gains['r'], gains['rho'], gains['L']
        self.hover_gain, self.hover_P = gains['hover_gain'], gains['hover_P']
        self._LLt = (self.L @ self.L.T) / (self.rho * self.rho)
        self._check_hurwitz = not lyapunov_certified(self.Q, self.L)

    def reset(self) -> None:
        """Forget the last input, gain and integral: the next step linearises at the equilibrium input."""
        self.u_prev = self.u_ref.copy()
        self.gain = self.hover_gain.copy()
        self.shaping.reset()

    def compute(self, xhat, x_d, u_d=None, preview=None) -> tuple[np.ndarray, ControlStatus]:
        """The input u for estimate xhat (8,) towards x_d (8,) with feedforward u_d, and this step's status."""
        xv, xd, ud = step_arguments(xhat, x_d, u_d, self.u_ref)
        t0 = time.perf_counter()
        ok, error = self._update_gain(xv)
        solve_time = time.perf_counter() - t0
        u, saturated = self.shaping.apply(self.gain, xv, xd, ud)
        self.u_prev = u
        return u.copy(), ControlStatus(ok, not ok, self.failures, solve_time, saturated, error)

    def _update_gain(self, xv: np.ndarray) -> tuple[bool, str]:
        """Re-linearise at (xhat, u_prev) and solve; keeps the last good gain on failure.
        Returns (solved, why not)."""
        A, B = self.shaping.augment(*jacobians_unchecked(xv.tolist(), self.u_prev.tolist(), self.params,
                                                         self.inputs))
        try:
            if self.solver == 'schur':
                P = schur_solve(A, (2.0 / self.r) * (B @ B.T) - self._LLt, self.Q)
            else:
                P = scipy_solve(A, B, self.Q, self.r, self.rho, self.L)
            check_solution(P, A, B, self.r, hurwitz=self._check_hurwitz)
        except RiccatiError as exc:
            self.failures += 1
            return False, str(exc)
        self.gain = (B.T @ P) / self.r
        return True, ''
