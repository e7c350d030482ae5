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

from .base import ControlStatus, Law, RunCounts, actuator_rows, step_arguments
from .riccati import LyapunovOperator, coupling_matrix, lyapunov_certified, min_attenuation, newton_kleinman_batch, \
    schur_solve, scipy_solve
from .shaping import ErrorShaping

SOLVERS = ('schur', 'scipy')


#: One run solves by chord and Newton steps up to this many design states, by Schur above: a Newton step
#: inverts the Lyapunov system of n(n+1)/2 unknowns, whose cost grows as n^6 against the n^3 of the Schur
#: solve of the 2n Hamiltonian. Measured per step, one run: 8 states 70 -> 48 us (the paper's law), 10 (integral
#: action) 104 -> 76 us; 12 (design motors and integral action: the hard case) 139 -> 325 us on average.
ONE_RUN_NEWTON_MAX_STATES = 10


class HinfController(RunCounts):
    """Nonlinear H-infinity state feedback for one input convention, for R runs side by side.

    params: the controller's model (may differ from the plant's). Q (8x8), r, rho, L (n x p, or None
    for the identity). shaping: clamp, integral states and saturation (default: ErrorShaping's).
    solver: 'schur' (ordered Schur of the Hamiltonian) or 'scipy' (solve_continuous_are, for
    comparison; one run only). Each run solves each step's equation from its last solution by chord steps
    (the inverted Lyapunov system of its last Newton step) and Newton's steps where they do not converge,
    Schur where Newton fails; one run (the node's) with more than ONE_RUN_NEWTON_MAX_STATES design states
    by Schur (newton False: Schur every step, for comparison). The two agree to 1e-9 (tested).
    """

    kind = 'hinf'

    def __init__(self, params: Params, Q, r: float, rho: float, *, inputs: str = PHYSICAL, L=None,
                 shaping: ErrorShaping | None = None, solver: str = 'schur', runs: int = 1,
                 newton: bool = True) -> None:
        if solver not in SOLVERS:
            msg = f"solver must be one of {SOLVERS}, got {solver!r}"
            raise ValueError(msg)
        self._start_counts(runs)
        if self.runs > 1 and solver != 'schur':
            msg = "R runs solve as the 'schur' solver does"
            raise ValueError(msg)
        self.solver = solver
        self.params = params
        self.inputs = check_inputs(inputs)
        self.shaping = shaping if shaping is not None else ErrorShaping(params, inputs)
        self.u_ref = equilibrium_input(params, inputs)
        self.newton = newton
        self._L_given = L
        self.set_gains(Q, r, rho, L)
        self.operator = LyapunovOperator(self.shaping.n)
        self.newton_iterations = 0
        self.schur_solves = 0
        self.reset()

    @classmethod
    def from_parameters(cls, values: dict[str, Any], runs: int = 1, *, newton: bool = True) -> HinfController:
        """The controller of validated shared + controller parameter values."""
        params = physical_params(values)
        return cls(params, np.diag(values['Q_diag']), values['r'], values['rho'], inputs=values['inputs'],
                   shaping=ErrorShaping.from_parameters(values, params), runs=runs, newton=newton)

    def configure(self, values: dict[str, Any]) -> None:
        shaping = self.shaping.reconfigured(values)
        Q = np.diag(values['Q_diag'])
        if shaping is self.shaping and values['r'] == self.r and values['rho'] == self.rho and \
                np.array_equal(shaping.state_weights(Q), self.Q):
            return
        gains = self._solve_at_hover(Q, values['r'], values['rho'], self._L_given, shaping)  # ValueError: unchanged
        self.integral = shaping.integral_kept(self.integral, self.shaping)
        self.shaping = shaping
        self._commit(gains)
        if self.gain.shape[1:] != self.hover_gain.shape:
            self.gain = np.tile(self.hover_gain, (self.runs, 1, 1))
            self.P = np.tile(self.hover_P, (self.runs, 1, 1))
            self.operator = LyapunovOperator(shaping.n)
            self.inverse = np.full((self.runs, self.operator.size, self.operator.size), np.nan)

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

    def set_model(self, params: Params) -> None:
        """A new model of the plant (the adaptive option's learnt payload): the next steps linearise it;
        the hover gain, the law's fallback, stays the configured model's."""
        self.params = params
        self.shaping.params = params
        self.u_ref = equilibrium_input(params, self.inputs)

    def describe(self) -> str:
        """How the log names this law, with its attenuation level."""
        return f'H-infinity controller, rho = {self.rho:g}'

    def reset(self) -> None:
        """Forget every run's last input, gain and integral: the next step linearises at the equilibrium
        input and solves afresh."""
        self.u_prev = np.tile(self.u_ref, (self.runs, 1))
        self.gain = np.tile(self.hover_gain, (self.runs, 1, 1))
        self.P = np.tile(self.hover_P, (self.runs, 1, 1))
        # each run's inverted Lyapunov system of its last Newton step, for the chord steps (NaN: none yet)
        self.inverse = np.full((self.runs, self.operator.size, self.operator.size), np.nan)
        self.integral = self.shaping.integral_start(self.runs)

    def keep(self, index: np.ndarray) -> None:
        self._keep_counts(index)
        for name in ('u_prev', 'gain', 'P', 'inverse', 'integral'):
            setattr(self, name, getattr(self, name)[index])

    def compute(self, xhat, x_d, u_d=None, previews=None, actuators=None) -> tuple[np.ndarray, ControlStatus]:
        """Each run's input (R, m) for its estimate xhat (R, 8) towards x_d (R, 8) with feedforward u_d,
        and this step's status. With the design motors, the model is linearised at the motors' outputs
        (actuators, the protocol's), otherwise at the last input."""
        xv, xd, ud = step_arguments(xhat, x_d, u_d, self.u_ref, self.runs)
        motors = actuator_rows(actuators, self.shaping, self.u_prev)
        felt = self.u_prev if motors is None else motors
        t0 = time.perf_counter()
        solved, errors = self._update_gain_one(xv[0], felt[0]) if self.runs == 1 else self._update_gains(xv, felt)
        seconds = np.full(self.runs, (time.perf_counter() - t0) / self.runs)
        u, saturated, self.integral = self.shaping.apply(self.gain, xv, xd, ud, self.integral, motors)
        self.u_prev = u
        return u.copy(), self._status(solved, seconds, saturated, errors)

    def _update_gain_one(self, xv: np.ndarray, felt: np.ndarray) -> tuple[np.ndarray, tuple[str]]:
        """The one run: re-linearise at (xhat, the input the plant feels) on floats and solve as a run of
        R does; keeps the last good gain on failure. Returns (solved (1,), why not)."""
        A, B = self.shaping.augment(*jacobians_unchecked(xv.tolist(), felt.tolist(), self.params, self.inputs))
        try:
            if self.solver == 'scipy':
                P = scipy_solve(A, B, self.Q, self.r, self.rho, self.L)
            else:
                P = self._solve_one(A, (2.0 / self.r) * (B @ B.T) - self._LLt)
            check_solution(P, A, B, self.r, hurwitz=self._check_hurwitz)
        except RiccatiError as exc:
            return np.zeros(1, dtype=bool), (str(exc),)
        self.P[0] = P
        self.gain = ((B.T @ P) / self.r)[None, :, :]
        return np.ones(1, dtype=bool), ('',)

    def _solve_one(self, A: np.ndarray, S: np.ndarray) -> np.ndarray:
        """The one run's equation: chord and Newton steps from its last solution, Schur where they do not
        converge (newton False, or a design model of more than ONE_RUN_NEWTON_MAX_STATES: Schur).
        RiccatiError where Schur fails."""
        if self.newton and self.shaping.n <= ONE_RUN_NEWTON_MAX_STATES:
            P, converged, iterations = newton_kleinman_batch(A[None], S[None], self.Q, self.P, self.operator,
                                                             inverse=self.inverse)
            self.newton_iterations += int(iterations[0])
            if converged[0]:
                return P[0]
        self.schur_solves += 1
        return schur_solve(A, S, self.Q)

    def _update_gains(self, xv: np.ndarray, felt: np.ndarray) -> tuple[np.ndarray, tuple[str, ...]]:
        """R runs: re-linearised at each run's (xhat, the input its plant feels), chord and Newton steps
        from its last solution, Schur where they fail; each run keeps its last good gain on failure."""
        A, B = self.shaping.augment(*jacobians_batch(xv.T, felt.T, self.params, self.inputs))
        S = (2.0 / self.r) * (B @ np.swapaxes(B, 1, 2)) - self._LLt
        if self.newton:
            P, solved, iterations = newton_kleinman_batch(A, S, self.Q, self.P, self.operator, inverse=self.inverse)
            self.newton_iterations += int(iterations.sum())
        else:
            P, solved = np.empty_like(self.P), np.zeros(len(A), dtype=bool)
        for r in np.flatnonzero(~solved):
            self.schur_solves += 1
            try:
                P[r] = schur_solve(A[r], S[r], self.Q)
                solved[r] = True
            except RiccatiError:
                pass
        why = solution_failures(P, A, B, self.r, hurwitz=self._check_hurwitz, solved=solved)
        solved = why == ''
        self.P[solved] = P[solved]
        self.gain[solved] = np.swapaxes(B[solved], 1, 2) @ P[solved] / self.r
        return solved, tuple(str(w) for w in why)


#: the estimator's settings of a law that learns the payload: its states, and the rates' process noise a tenth
#: of the default's (the model's error is then the filter's own; docs/estimation.md)
LEARNING_ESTIMATOR = {'payload_estimation': True, 'process_noise_diag': [1e-6, 1e-4] * 4}

LAW = Law(HinfController.kind, HinfController,
          {'hinf': {'controller_type': 'hinf'}, 'hinf+integral': {'controller_type': 'hinf', 'integral_action': True},
           'hinf adaptive': {'controller_type': 'hinf', 'adaptive_payload': True, 'estimator': LEARNING_ESTIMATOR}})
