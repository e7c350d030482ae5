"""What every control law and the plant's onboard failsafe share: the actuator limits and the
saturation to them, the test that a Riccati solution stabilises, and the LQR gain built on it.

Written for R runs at once (a leading axis); one run is R = 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from .checks import positive_scalar
from .layout import PHYSICAL
from .ops import ARRAY, SCALAR, Ops

_dpotrf = scipy.linalg.lapack.dpotrf


class RiccatiError(ArithmeticError):
    """No symmetric positive definite stabilising solution exists (or was found)."""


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


def saturate_runs(u: np.ndarray, limits: ActuatorLimits, inputs: str, hover_force_n) -> tuple[np.ndarray, np.ndarray]:
    """Every row of u (R, m) clipped to the limits, and which rows were (R,) bool: saturate_columns
    over the runs."""
    columns, saturated = saturate_columns(list(np.array(u, dtype=float).T), limits, inputs, hover_force_n, ARRAY)
    return np.column_stack(columns), np.asarray(saturated, dtype=bool) | np.zeros(len(columns[0]), dtype=bool)


def saturate(u, limits: ActuatorLimits, inputs: str, hover_force_n: float) -> tuple[np.ndarray, bool]:
    """One input vector u (m,) clipped to the limits, and whether anything was: saturate_columns on floats."""
    columns, saturated = saturate_columns(u.tolist() if isinstance(u, np.ndarray) else [float(v) for v in u],
                                          limits, inputs, hover_force_n, SCALAR)
    return np.array(columns), bool(saturated)


def saturate_columns(u: list, limits: ActuatorLimits, inputs: str, hover_force_n, ops: Ops) -> tuple[list, Any]:
    """The saturation, once for one run and for many: u the input's m entries (floats, or (R,) arrays
    with ops ARRAY). The torque within +-roll_torque_max_nm; the lift force (physical) or, in the virtual
    convention, the magnitude of the world force (v1, v2 + hover_force_n) within [lift_force_min_n,
    lift_force_max_n], scaled along its direction. Returns (the clipped entries, clipped (bool or (R,)))."""
    u = list(u)
    tau_index = len(u) - 1
    tau_max = limits.roll_torque_max_nm
    tau = u[tau_index]
    saturated = ops.abs(tau) > tau_max
    u[tau_index] = ops.minimum(tau_max, ops.maximum(-tau_max, tau))
    if inputs == PHYSICAL:
        f = u[0]
        u[0] = ops.minimum(limits.lift_force_max_n, ops.maximum(limits.lift_force_min_n, f))
        return u, saturated | (u[0] != f)
    fy, fz = u[0], u[1] + hover_force_n
    norm = ops.hypot(fy, fz)
    clipped = ops.minimum(limits.lift_force_max_n, ops.maximum(limits.lift_force_min_n, norm))
    scaled = clipped != norm
    if ops.any(scaled):
        positive = norm > 0.0
        safe_norm = ops.where(positive, norm, 1.0)
        u[0] = ops.where(scaled, ops.where(positive, fy * clipped / safe_norm, 0.0), fy)
        u[1] = ops.where(scaled, ops.where(positive, fz * clipped / safe_norm, clipped) - hover_force_n, u[1])
    return u, saturated | scaled


NOT_FINITE = 'Riccati solution is not finite'
NOT_DEFINITE = 'Riccati solution is not positive definite (rho below the attenuation level rho*?)'


def not_hurwitz(max_real: float) -> str:
    return f'closed loop A - BK is not Hurwitz (max real part {max_real:.3g})'


def check_solution(P: np.ndarray, A: np.ndarray, B: np.ndarray, r: float, *, hurwitz: bool = True) -> None:
    """Raise RiccatiError unless P is finite, positive definite and A - (1/r) B B' P is Hurwitz:
    solution_failures for one run.

    hurwitz=False skips the eigenvalue test where it is implied: the equation gives
    Acl'P + P Acl = -(Q + rho^-2 P L L' P) with Acl = A - (1/r) B B' P, so P > 0 with
    L L' > 0 (or Q > 0) makes P a Lyapunov function of Acl.
    """
    # solution_failures' tests for one run, on the controller's 100 Hz path: a fifth of its cost
    if not np.isfinite(P).all():
        raise RiccatiError(NOT_FINITE)
    if _dpotrf(P)[1] != 0:
        raise RiccatiError(NOT_DEFINITE)
    if hurwitz:
        max_real = float(np.linalg.eigvals(A - (B @ (B.T @ P)) / r).real.max())
        if not max_real < 0.0:
            raise RiccatiError(not_hurwitz(max_real))


def solution_failures(P: np.ndarray, A: np.ndarray, B: np.ndarray, r: float, *, hurwitz: bool = True,
                      solved: np.ndarray | None = None) -> np.ndarray:
    """What is wrong with each of R solutions P (R, n, n) of the runs' equations (A (R, n, n), B (R, n, m)):
    '' where P is finite, positive definite and A - (1/r) B B' P is Hurwitz (hurwitz False: implied,
    see check_solution), else the reason (R,) object. solved (R,) bool: the runs that have a P to judge
    (the others: 'not solved')."""
    runs = len(P)
    why = np.full(runs, '', dtype=object)
    index = np.arange(runs) if solved is None else np.flatnonzero(solved)
    if solved is not None:
        why[~solved] = 'not solved'
    if len(index) == 0:
        return why
    Ps = P[index]
    finite = np.isfinite(Ps).all(axis=(1, 2))
    why[index[~finite]] = NOT_FINITE
    definite = finite & _positive_definite(np.where(finite[:, None, None], Ps, np.eye(Ps.shape[-1])))
    why[index[finite & ~definite]] = NOT_DEFINITE
    index = index[definite]
    if hurwitz and len(index):
        closed_loop = A[index] - B[index] @ (np.swapaxes(B[index], 1, 2) @ P[index]) / r
        max_real = np.linalg.eigvals(closed_loop).real.max(axis=1)
        for i, value in zip(index, max_real):
            if not value < 0.0:
                why[i] = not_hurwitz(value)
    return why


def _positive_definite(P: np.ndarray) -> np.ndarray:
    """(R,) bool of symmetric matrices P (R, n, n)."""
    try:
        np.linalg.cholesky(P)
        return np.ones(len(P), dtype=bool)
    except np.linalg.LinAlgError:
        return np.array([np.all(np.linalg.eigvalsh(p) > 0.0) for p in P])


def lqr_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray, r: float, *, where: str = '') -> tuple[np.ndarray, np.ndarray]:
    """(P, K = (1/r) B'P) of the LQR of A (n x n), B (n x m) with weights Q (n x n) and r I:
    A'P + PA - (1/r) P B B'P + Q = 0, checked to stabilise; ValueError if there is none (where: the
    linearisation's name for the message, such as 'at hover')."""
    r = positive_scalar('r', r)
    try:
        P = scipy.linalg.solve_continuous_are(A, B, Q, r * np.eye(B.shape[1]))
        check_solution(P, A, B, r)
    except (np.linalg.LinAlgError, ValueError, RiccatiError) as exc:
        msg = f"no stabilising LQR gain{' ' + where if where else ''}: {exc}"
        raise ValueError(msg) from None
    return P, (B.T @ P) / r
