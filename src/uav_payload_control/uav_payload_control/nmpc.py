"""Nonlinear MPC baseline (CasADi, IPOPT): the same model, limits and interface as the other laws.

Multiple shooting over horizon_steps intervals of step_s, RK4 on the model's own equations
(uav_payload_core.model.symbolic_derivative); cost dt * sum((x-x_d)'Q(x-x_d) + r |u-u_d|^2) plus
the hover LQR cost-to-go as terminal cost; input bounds as actuator limits (in the virtual
convention the world force's magnitude is bounded). Q, r, the terminal cost, the reference and
the limits are parameters of the compiled problem, so retuning them does not recompile it; the
horizon does. Warm-started from the last solution. A failed solve is reported and the step falls
back to the hover LQR law, saturated: a safe command. No integral action.
"""

from __future__ import annotations

import math
import time
from typing import Any

import casadi as ca
import numpy as np

from uav_payload_core.checks import positive_scalar
from uav_payload_core.config import physical_params
from uav_payload_core.layout import N_STATES, PHYSICAL, Y, Z, n_inputs
from uav_payload_core.model import Params, check_inputs, equilibrium_input, symbolic_derivative

from .base import EachRun, Law
from .lqr import hover_lqr
from .shaping import ErrorShaping


class NmpcController(EachRun):
    """NMPC with the hover LQR's cost-to-go as terminal cost and its gain as fallback, for R runs (one
    optimisation each, one after another; each run keeps its own warm start).

    params: the controller's model. Q (8x8), r. shaping: clamp and saturation (its integral is not
    used). horizon_steps intervals of step_s (s); max_iterations of IPOPT per solve.
    """

    kind = 'nmpc'

    def __init__(self, params: Params, Q, r: float, *, inputs: str = PHYSICAL, shaping: ErrorShaping | None = None,
                 horizon_steps: int = 20, step_s: float = 0.05, max_iterations: int = 50, runs: int = 1) -> None:
        self._start_counts(runs)
        self.params = params
        self.inputs = check_inputs(inputs)
        self.shaping = shaping if shaping is not None else ErrorShaping(params, inputs)
        if self.shaping.integral_weights is not None:
            msg = 'the NMPC baseline has no integral action'
            raise ValueError(msg)
        self.u_ref = equilibrium_input(params, inputs)
        self._set_costs(Q, r)
        self._build(horizon_steps, step_s, max_iterations)
        self.reset()

    @classmethod
    def from_parameters(cls, values: dict[str, Any], runs: int = 1, *, newton: bool = True) -> NmpcController:
        """The controller of validated shared + controller parameter values."""
        params = physical_params(values)
        return cls(params, np.diag(values['Q_diag']), values['r'], inputs=values['inputs'],
                   shaping=ErrorShaping.from_parameters(values, params, augmented=False),
                   horizon_steps=values['nmpc_horizon_steps'], step_s=values['nmpc_step_s'],
                   max_iterations=values['nmpc_max_iterations'], runs=runs)

    #: what compiles the problem anew (0.1-0.2 s): the controller node builds a new law off its loop for it
    REBUILT_BY = ('nmpc_horizon_steps', 'nmpc_step_s', 'nmpc_max_iterations')

    def configure(self, values: dict[str, Any]) -> None:
        shaping = self.shaping.reconfigured(values, augmented=False)
        Q = np.diag(values['Q_diag'])
        if values['r'] != self.r or not np.array_equal(Q, self.Q):
            self._set_costs(Q, values['r'])  # ValueError: unchanged
        self.shaping = shaping
        self._set_bounds()
        structure = (values['nmpc_horizon_steps'], values['nmpc_step_s'], values['nmpc_max_iterations'])
        if structure != (self.horizon_steps, self.step_s, self.max_iterations):
            self._build(*structure)
            self.reset()

    def _set_costs(self, Q, r: float) -> None:
        Q, P_f, gain = hover_lqr(self.params, self.inputs, Q, r, self.shaping)
        self.Q, self.r, self._P_f, self.hover_gain = Q, float(r), P_f, gain

    def _build(self, horizon_steps: int, step_s: float, max_iterations: int) -> None:
        if int(horizon_steps) != horizon_steps or horizon_steps < 1:
            msg = f'horizon_steps must be a whole number >= 1, got {horizon_steps}'
            raise ValueError(msg)
        self.horizon_steps, self.step_s = int(horizon_steps), positive_scalar('step_s', step_s)
        self.max_iterations = int(max_iterations)
        n, m, N, h = N_STATES, n_inputs(self.inputs), self.horizon_steps, self.step_s
        x = ca.SX.sym('x', n)
        u = ca.SX.sym('u', m)

        def f(xs, us):
            return ca.vertcat(*symbolic_derivative([xs[i] for i in range(n)], [us[i] for i in range(m)],
                                                   self.params, self.inputs, ca.sin, ca.cos))

        k1 = f(x, u)
        k2 = f(x + 0.5 * h * k1, u)
        k3 = f(x + 0.5 * h * k2, u)
        k4 = f(x + h * k3, u)
        step = ca.Function('step', [x, u], [x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)])
        X = ca.SX.sym('X', n, N + 1)
        U = ca.SX.sym('U', m, N)
        x0 = ca.SX.sym('x0', n)
        xd = ca.SX.sym('xd', n, N + 1)  # the reference along the horizon
        ud = ca.SX.sym('ud', m, N)
        Q = ca.SX.sym('Q', n, n)
        r = ca.SX.sym('r')
        P_f = ca.SX.sym('P_f', n, n)
        cost = 0
        g = [X[:, 0] - x0]
        for k in range(N):
            e = X[:, k] - xd[:, k]
            du = U[:, k] - ud[:, k]
            cost += h * (ca.mtimes([e.T, Q, e]) + r * ca.dot(du, du))
            g.append(step(X[:, k], U[:, k]) - X[:, k + 1])
            if self.inputs != PHYSICAL:
                g.append(U[0, k] ** 2 + (U[1, k] + self.params.hover_force_n) ** 2)
        eN = X[:, N] - xd[:, N]
        cost += ca.mtimes([eN.T, P_f, eN])
        variables = ca.vertcat(ca.reshape(X, -1, 1), ca.reshape(U, -1, 1))
        params = ca.vertcat(x0, ca.reshape(xd, -1, 1), ca.reshape(ud, -1, 1), ca.reshape(Q, -1, 1), r,
                            ca.reshape(P_f, -1, 1))
        nlp = {'x': variables, 'f': cost, 'g': ca.vertcat(*g), 'p': params}
        options = {'ipopt.print_level': 0, 'print_time': False, 'ipopt.sb': 'yes',
                   'ipopt.max_iter': self.max_iterations, 'ipopt.tol': 1e-6, 'ipopt.warm_start_init_point': 'yes'}
        self._solver = ca.nlpsol('nmpc', 'ipopt', nlp, options)
        self._n_x = n * (N + 1)
        self._set_bounds()

    def _set_bounds(self) -> None:
        n, N, lim, inf = N_STATES, self.horizon_steps, self.shaping.limits, math.inf
        if self.inputs == PHYSICAL:
            u_lo = [lim.lift_force_min_n, -lim.roll_torque_max_nm]
            u_hi = [lim.lift_force_max_n, lim.roll_torque_max_nm]
            per_interval_lo, per_interval_hi = [0.0] * n, [0.0] * n
        else:
            big = lim.lift_force_max_n + self.params.hover_force_n
            u_lo, u_hi = [-big, -big, -lim.roll_torque_max_nm], [big, big, lim.roll_torque_max_nm]
            per_interval_lo = [0.0] * n + [lim.lift_force_min_n ** 2]
            per_interval_hi = [0.0] * n + [lim.lift_force_max_n ** 2]
        self._lbx = [-inf] * (n * (N + 1)) + u_lo * N
        self._ubx = [inf] * (n * (N + 1)) + u_hi * N
        self._lbg = [0.0] * n + per_interval_lo * N
        self._ubg = [0.0] * n + per_interval_hi * N

    def describe(self) -> str:
        """How the log names this law, with its horizon."""
        return f'NMPC controller (CasADi, IPOPT), {self.horizon_steps} intervals of {self.step_s:g} s'

    def reset(self) -> None:
        """Forget every run's warm start."""
        self._warm: list[np.ndarray | None] = [None] * self.runs

    def _keep_runs(self, index: np.ndarray) -> None:
        self._warm = [self._warm[i] for i in index]

    def _step(self, run: int, xv: np.ndarray, xd: np.ndarray, ud: np.ndarray, preview):
        """Run run's NMPC problem from xv (8,) towards xd (8,) with feedforward ud, or along the reference
        ahead when preview gives it: (the first input, solved, why not, seconds, saturated)."""
        m, N = n_inputs(self.inputs), self.horizon_steps
        if preview is not None:
            xs, us = preview(np.arange(N + 1) * self.step_s)
            xs, us = np.array(xs, dtype=float), np.array(us[:N], dtype=float)
        else:
            xs, us = np.tile(xd, (N + 1, 1)), np.tile(ud, (N, 1))
        # the reference within the H-infinity law's error clamp of the estimate: its own clamp
        e, _ = self.shaping.clamp(xv - xs)
        xs[:, [Y, Z]] = xv[[Y, Z]] - e[:, [Y, Z]]
        guess = np.concatenate([np.tile(xv, N + 1), np.tile(ud, N)]) if self._warm[run] is None else self._warm[run]
        t0 = time.perf_counter()
        error = ''
        p = np.concatenate([xv, xs.T.ravel(order='F'), us.T.ravel(order='F'), self.Q.ravel(order='F'), [self.r],
                            self._P_f.ravel(order='F')])
        try:
            sol = self._solver(x0=guess, p=p, lbx=self._lbx, ubx=self._ubx, lbg=self._lbg, ubg=self._ubg)
            stats = self._solver.stats()
            ok = bool(stats.get('success', False))
            if not ok:
                error = f"NMPC solver: {stats.get('return_status', 'failed')}"
        except RuntimeError as exc:
            ok, error = False, f'NMPC solver error: {exc}'
        solve_time = time.perf_counter() - t0
        if ok:
            z = np.array(sol['x']).ravel()
            u = z[self._n_x:self._n_x + m].copy()
            # shift the solution one interval for the next warm start
            xs = z[:self._n_x].reshape(N + 1, N_STATES)
            us = z[self._n_x:].reshape(N, m)
            self._warm[run] = np.concatenate([np.vstack([xs[1:], xs[-1:]]).ravel(),
                                              np.vstack([us[1:], us[-1:]]).ravel()])
            u, saturated = self.shaping.saturate(u)
        else:
            self._warm[run] = None
            u, saturated = self.shaping.saturate(ud - self.hover_gain @ (xv - xs[0]))
        return u, ok, error, solve_time, saturated


LAW = Law(NmpcController.kind, NmpcController, {'nmpc': {'controller_type': 'nmpc'}})
