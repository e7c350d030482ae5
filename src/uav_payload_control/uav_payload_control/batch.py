"""The control laws for many runs side by side (campaign batches): each run's input is the one its
own controller gives (tested), at a fraction of the cost per run.

The runs share the law, its model and its gains; they differ in their estimates. The H-infinity
law solves each run's Riccati equation by Newton's method from that run's solution of the step
before (riccati.newton_kleinman_batch), falling back to the Schur solve where Newton does not
converge: the same P as the Schur solve to 1e-9 (tested).
"""

from __future__ import annotations

import time

import numpy as np

from uav_payload_core.layout import N_STATES, PHYSICAL, Y, Z
from uav_payload_core.model import jacobians_batch

from .hinf import HinfController
from .lqr import LqrController
from .riccati import LyapunovOperator, RiccatiError, newton_kleinman_batch, schur_solve
from .shaping import ErrorShaping


class BatchShaping:
    """ErrorShaping (clamp, integral states with anti-windup, saturation) for R runs at once."""

    def __init__(self, shaping: ErrorShaping, runs: int) -> None:
        self.shaping = shaping
        self.integral = np.tile(shaping.integral, (runs, 1))
        self._tau = shaping._tau_index

    def keep(self, index: np.ndarray) -> None:
        self.integral = self.integral[index]

    def augment(self, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """ErrorShaping.augment of (R, 8, 8), (R, 8, m)."""
        sh = self.shaping
        if sh.integral_weights is None:
            return A, B
        A_aug = np.zeros((len(A), sh.n, sh.n))
        A_aug[:, :N_STATES, :N_STATES] = A
        A_aug[:, N_STATES, Y] = A_aug[:, N_STATES + 1, Z] = 1.0
        B_aug = np.zeros((len(B), sh.n, B.shape[2]))
        B_aug[:, :N_STATES] = B
        return A_aug, B_aug

    def apply(self, gain: np.ndarray, xhat: np.ndarray, x_d: np.ndarray, u_d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """ErrorShaping.apply for every run: gain (R, m, n) or (m, n), xhat (R, 8), x_d and u_d (R, .) or
        shared; returns (u (R, m), saturated (R,))."""
        sh = self.shaping
        e = xhat - x_d
        clamped = np.zeros(len(e), dtype=bool)
        c = sh.position_error_clamp_m
        if c is not None:
            clamped = (np.abs(e[:, Y]) > c) | (np.abs(e[:, Z]) > c)
            e[:, Y] = np.minimum(c, np.maximum(-c, e[:, Y]))
            e[:, Z] = np.minimum(c, np.maximum(-c, e[:, Z]))
        if sh.integral_weights is not None:
            e = np.concatenate([e, self.integral], axis=1)
        feedback = (gain @ e[:, :, None])[:, :, 0] if gain.ndim == 3 else e @ gain.T
        u, saturated = self.saturate(u_d - feedback)
        if sh.integral_weights is not None:
            grow = ~(saturated | clamped)
            lim = sh.integral_limit_m_s
            stepped = np.clip(self.integral + sh.Ts * e[:, [Y, Z]], -lim, lim)
            self.integral = np.where(grow[:, None], stepped, self.integral)
        return u, saturated

    def saturate(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """ErrorShaping.saturate of every row of u (R, m)."""
        lim = self.shaping.limits
        u = np.array(u, dtype=float)
        tau = u[:, self._tau]
        saturated = np.abs(tau) > lim.roll_torque_max_nm
        u[:, self._tau] = np.minimum(lim.roll_torque_max_nm, np.maximum(-lim.roll_torque_max_nm, tau))
        if self.shaping.inputs == PHYSICAL:
            f = u[:, 0]
            clipped = np.minimum(lim.lift_force_max_n, np.maximum(lim.lift_force_min_n, f))
            saturated |= clipped != f
            u[:, 0] = clipped
        else:
            hover = self.shaping.params.hover_force_n
            fy, fz = u[:, 0], u[:, 1] + hover
            norm = np.hypot(fy, fz)
            clipped = np.minimum(lim.lift_force_max_n, np.maximum(lim.lift_force_min_n, norm))
            scaled = clipped != norm
            saturated |= scaled
            if scaled.any():
                ratio = np.where(norm > 0.0, clipped / np.where(norm > 0.0, norm, 1.0), 0.0)
                new_fy = np.where(norm > 0.0, fy * ratio, 0.0)
                new_fz = np.where(norm > 0.0, fz * ratio, clipped)
                u[:, 0] = np.where(scaled, new_fy, fy)
                u[:, 1] = np.where(scaled, new_fz - hover, u[:, 1])
        return u, saturated


class BatchLqr:
    """LqrController for R runs: the one hover gain, shaped per run."""

    def __init__(self, controller: LqrController, runs: int) -> None:
        self.controller = controller
        self.shaping = BatchShaping(controller.shaping, runs)
        self.failures = np.zeros(runs, dtype=int)
        self.consecutive_failures = np.zeros(runs, dtype=int)

    def keep(self, index: np.ndarray) -> None:
        self.shaping.keep(index)
        self.failures, self.consecutive_failures = self.failures[index], self.consecutive_failures[index]

    def compute(self, xhat: np.ndarray, x_d: np.ndarray, u_d: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """(u (R, m), saturated (R,), seconds this step took for all runs)."""
        t0 = time.perf_counter()
        u, saturated = self.shaping.apply(self.controller.gain, xhat, x_d, u_d)
        return u, saturated, time.perf_counter() - t0


class BatchHinf:
    """HinfController (Schur solver) for R runs: re-linearised at each run's (xhat, u_prev), each run's
    Riccati equation solved by Newton's method from its last solution, Schur where Newton fails.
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
        self.failures = np.zeros(runs, dtype=int)
        self.consecutive_failures = np.zeros(runs, dtype=int)
        self.newton_iterations = 0
        self.schur_solves = 0

    def keep(self, index: np.ndarray) -> None:
        self.shaping.keep(index)
        for name in ('u_prev', 'gain', 'P', 'failures', 'consecutive_failures'):
            setattr(self, name, getattr(self, name)[index])

    def compute(self, xhat: np.ndarray, x_d: np.ndarray, u_d: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """(u (R, m), saturated (R,), seconds this step took for all runs)."""
        c = self.controller
        t0 = time.perf_counter()
        A, B = self.shaping.augment(*jacobians_batch(xhat.T, self.u_prev.T, c.params, c.inputs))
        S = (2.0 / c.r) * (B @ np.swapaxes(B, 1, 2)) - c._LLt
        if self.newton:
            P, solved, iterations = newton_kleinman_batch(A, S, c.Q, self.P, self.operator)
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
        solved &= _stabilising(P, A, B, c.r, solved, c._check_hurwitz)
        self.P[solved] = P[solved]
        self.gain[solved] = np.swapaxes(B[solved], 1, 2) @ P[solved] / c.r
        self.failures += ~solved
        self.consecutive_failures = np.where(solved, 0, self.consecutive_failures + 1)
        u, saturated = self.shaping.apply(self.gain, xhat, x_d, u_d)
        self.u_prev = u
        return u, saturated, time.perf_counter() - t0


def _stabilising(P: np.ndarray, A: np.ndarray, B: np.ndarray, r: float, solved: np.ndarray,
                 hurwitz: bool) -> np.ndarray:
    """riccati.check_solution for every solved run: finite, positive definite (and A - (1/r) B B'P
    Hurwitz where the equation does not imply it)."""
    ok = solved.copy()
    index = np.flatnonzero(ok)
    if len(index) == 0:
        return ok
    Ps = P[index]
    finite = np.isfinite(Ps).all(axis=(1, 2))
    try:
        np.linalg.cholesky(np.where(finite[:, None, None], Ps, np.eye(Ps.shape[-1])))
        definite = finite
    except np.linalg.LinAlgError:
        definite = np.array([f and np.all(np.linalg.eigvalsh(p) > 0.0) for f, p in zip(finite, Ps)])
    ok[index] = definite
    if hurwitz and ok.any():
        index = np.flatnonzero(ok)
        closed = A[index] - B[index] @ (np.swapaxes(B[index], 1, 2) @ P[index]) / r
        ok[index] = np.linalg.eigvals(closed).real.max(axis=1) < 0.0
    return ok
