"""Nonlinear MPC baseline (CasADi, IPOPT): the same model, limits and interface as HinfController.

Multiple shooting over horizon_steps intervals of step_s, RK4 on the model's own equations
(uav_payload_sim.model.symbolic_derivative); cost dt * sum((x-x_d)'Q(x-x_d) + r |u-u_ref|^2)
plus the hover LQR cost-to-go as terminal cost; input bounds as actuator limits (in the virtual
convention the world force's magnitude is bounded). Warm-started from the last solution. A failed
solve is reported and the step falls back to the hover LQR law, saturated: a safe command.
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

from uav_payload_sim.checks import as_vector, positive_scalar
from uav_payload_sim.layout import N_STATES, PHYSICAL, Y, Z, n_inputs
from uav_payload_sim.model import Params, symbolic_derivative

from .controller import ActuatorLimits, ControlStatus, LqrController


class NmpcController(LqrController):
    """NMPC with the LqrController's hover gain as terminal cost and fallback."""

    def __init__(self, params: Params, Q, r: float, rho: float = math.inf, *, inputs: str = PHYSICAL,
                 limits: ActuatorLimits | None = None, position_error_clamp_m: float | None = 1.0,
                 Ts: float = 0.01, horizon_steps: int = 20, step_s: float = 0.05, max_iterations: int = 50,
                 **_ignored) -> None:
        super().__init__(params, Q, r, rho, inputs=inputs, limits=limits,
                         position_error_clamp_m=position_error_clamp_m, Ts=Ts)
        if int(horizon_steps) != horizon_steps or horizon_steps < 1:
            msg = f'horizon_steps must be a whole number >= 1, got {horizon_steps}'
            raise ValueError(msg)
        self.horizon_steps = int(horizon_steps)
        self.step_s = positive_scalar('step_s', step_s)
        self._build(int(max_iterations))
        self._warm = None

    def _build(self, max_iterations: int) -> None:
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
        xd = ca.SX.sym('xd', n)
        Q = ca.DM(self.Q[:n, :n])
        P_f = ca.DM(self._terminal_cost())
        u_ref = ca.DM(self.u_ref)
        cost = 0
        g = [X[:, 0] - x0]
        lbg, ubg = [0.0] * n, [0.0] * n
        lim = self.limits
        for k in range(N):
            e = X[:, k] - xd
            du = U[:, k] - u_ref
            cost += h * (ca.mtimes([e.T, Q, e]) + self.r * ca.dot(du, du))
            g.append(step(X[:, k], U[:, k]) - X[:, k + 1])
            lbg += [0.0] * n
            ubg += [0.0] * n
            if self.inputs != PHYSICAL:
                force_sq = U[0, k] ** 2 + (U[1, k] + self.params.hover_force_n) ** 2
                g.append(force_sq)
                lbg.append(lim.lift_force_min_n ** 2)
                ubg.append(lim.lift_force_max_n ** 2)
        eN = X[:, N] - xd
        cost += ca.mtimes([eN.T, P_f, eN])
        variables = ca.vertcat(ca.reshape(X, -1, 1), ca.reshape(U, -1, 1))
        nlp = {'x': variables, 'f': cost, 'g': ca.vertcat(*g), 'p': ca.vertcat(x0, xd)}
        options = {'ipopt.print_level': 0, 'print_time': False, 'ipopt.sb': 'yes',
                   'ipopt.max_iter': max_iterations, 'ipopt.tol': 1e-6, 'ipopt.warm_start_init_point': 'yes'}
        self._solver = ca.nlpsol('nmpc', 'ipopt', nlp, options)
        inf = math.inf
        if self.inputs == PHYSICAL:
            u_lo = [lim.lift_force_min_n, -lim.roll_torque_max_nm]
            u_hi = [lim.lift_force_max_n, lim.roll_torque_max_nm]
        else:
            big = lim.lift_force_max_n + self.params.hover_force_n
            u_lo, u_hi = [-big, -big, -lim.roll_torque_max_nm], [big, big, lim.roll_torque_max_nm]
        self._lbx = [-inf] * (n * (N + 1)) + u_lo * N
        self._ubx = [inf] * (n * (N + 1)) + u_hi * N
        self._lbg, self._ubg = lbg, ubg
        self._n_x = n * (N + 1)

    def _terminal_cost(self) -> np.ndarray:
        import scipy.linalg

        A, B = self._hover_jacobians()
        return scipy.linalg.solve_continuous_are(A, B, self.Q[:N_STATES, :N_STATES], self.r * np.eye(B.shape[1]))

    def reset(self) -> None:
        super().reset()
        self._warm = None

    def compute(self, xhat, setpoint_yz) -> tuple[np.ndarray, ControlStatus]:
        """Solve the NMPC problem from xhat (8,) towards setpoint (y, z); the first input."""
        xv = as_vector('xhat', xhat, N_STATES)
        sp = as_vector('setpoint_yz', setpoint_yz, 2)
        xd = self.target_state(sp)
        c = self.position_error_clamp_m
        if c is not None:  # the same reference clamp as the H-infinity law
            xd[Y] = xv[Y] + min(c, max(-c, xd[Y] - xv[Y]))
            xd[Z] = xv[Z] + min(c, max(-c, xd[Z] - xv[Z]))
        m, N = n_inputs(self.inputs), self.horizon_steps
        if self._warm is None:
            guess = np.concatenate([np.tile(xv, N + 1), np.tile(self.u_ref, N)])
        else:
            guess = self._warm
        t0 = time.perf_counter()
        error = ''
        try:
            sol = self._solver(x0=guess, p=np.concatenate([xv, xd]), lbx=self._lbx, ubx=self._ubx,
                               lbg=self._lbg, ubg=self._ubg)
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
            self._warm = np.concatenate([np.vstack([xs[1:], xs[-1:]]).ravel(), np.vstack([us[1:], us[-1:]]).ravel()])
            u, saturated = self.saturate(u)
        else:
            self.failures += 1
            self._warm = None
            e = xv - xd
            u, saturated = self.saturate(self.u_ref - self.hover_gain @ e)
        self.u_prev = u
        return u.copy(), ControlStatus(ok, not ok, self.failures, solve_time, saturated, error)
