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
from uav_payload_core.feedback import RiccatiError, check_solution, solution_failures
from uav_payload_core.layout import PHYSICAL
from uav_payload_core.model import Params, check_inputs, equilibrium_input, hover_jacobians, jacobians_batch, \
    jacobians_unchecked

from .base import ControlStatus, Law, step_arguments
from .riccati import LyapunovOperator, coupling_matrix, lyapunov_certified, min_attenuation, newton_kleinman_batch, \
    schur_solve, scipy_solve
from .shaping import BatchShaping, ErrorShaping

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

    def describe(self) -> str:
        """How the log names this law, with its attenuation level."""
        return f'H-infinity controller, rho = {self.rho:g}'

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


class BatchHinf:
    """HinfController (Schur solver) for R runs: re-linearised at each run's (xhat, u_prev), each run's
    Riccati equation solved from its last solution by chord steps (the inverted Lyapunov system of its
    last Newton step) and Newton's steps where they do not converge, Schur where Newton fails.
    newton False: the Schur solve for every run (for comparison)."""

    def __init__(self, controller: HinfController, runs: int, *, newton: bool = True) -> None:
        if controller.solver != 'schur':
            msg = "the batch law solves as the 'schur' solver does"
            raise ValueError(msg)
        c = controller
        self.controller = c
        self.shaping = BatchShaping(c.shaping, runs)
        self.newton = newton
        self.operator = LyapunovOperator(c.shaping.n)
        self.u_prev = np.tile(c.u_ref, (runs, 1))
        self.gain = np.tile(c.hover_gain, (runs, 1, 1))
        self.P = np.tile(c.hover_P, (runs, 1, 1))
        # each run's inverted Lyapunov system of its last Newton step, for the chord steps (NaN: none yet)
        self.inverse = np.full((runs, self.operator.size, self.operator.size), np.nan)
        self.failures = np.zeros(runs, dtype=int)
        self.consecutive_failures = np.zeros(runs, dtype=int)
        self.newton_iterations = 0
        self.schur_solves = 0

    def keep(self, index: np.ndarray) -> None:
        self.shaping.keep(index)
        for name in ('u_prev', 'gain', 'P', 'inverse', 'failures', 'consecutive_failures'):
            setattr(self, name, getattr(self, name)[index])

    def compute(self, xhat: np.ndarray, x_d: np.ndarray, u_d: np.ndarray,
                previews=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u (R, m), saturated (R,), seconds (R,): this step's time shared out over the runs)."""
        c = self.controller
        t0 = time.perf_counter()
        A, B = c.shaping.augment(*jacobians_batch(xhat.T, self.u_prev.T, c.params, c.inputs))
        S = (2.0 / c.r) * (B @ np.swapaxes(B, 1, 2)) - c._LLt
        if self.newton:
            P, solved, iterations = newton_kleinman_batch(A, S, c.Q, self.P, self.operator, inverse=self.inverse)
            self.newton_iterations += int(iterations.sum())
        else:
            P, solved = np.empty_like(self.P), np.zeros(len(A), dtype=bool)
        for r in np.flatnonzero(~solved):
            self.schur_solves += 1
            try:
                P[r] = schur_solve(A[r], S[r], c.Q)
                solved[r] = True
            except RiccatiError:
                pass
        solved = solution_failures(P, A, B, c.r, hurwitz=c._check_hurwitz, solved=solved) == ''
        self.P[solved] = P[solved]
        self.gain[solved] = np.swapaxes(B[solved], 1, 2) @ P[solved] / c.r
        self.failures += ~solved
        self.consecutive_failures = np.where(solved, 0, self.consecutive_failures + 1)
        u, saturated = self.shaping.apply(self.gain, xhat, x_d, u_d)
        self.u_prev = u
        return u, saturated, np.full(len(u), (time.perf_counter() - t0) / len(u))


LAW = Law(HinfController.kind, HinfController, BatchHinf,
          {'hinf': {'controller_type': 'hinf'}, 'hinf+integral': {'controller_type': 'hinf', 'integral_action': True}})
