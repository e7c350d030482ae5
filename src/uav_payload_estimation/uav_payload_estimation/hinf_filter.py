"""The H-infinity Kalman filter of the seed paper (eqs. 45-46, as corrected in model.md).

Measurement update at step k, with the prior xhat-(k), P-(k):

    D(k)    = [I - theta W P-(k) + C' R^-1 C P-(k)]^-1
    K(k)    = P-(k) D(k) C' R^-1
    xhat(k) = xhat-(k) + K(k) (y(k) - C xhat-(k))

Time update: xhat-(k+1) integrates the nonlinear model from xhat(k) with u(k);
P-(k+1) = A(k) P-(k) D(k) A(k)' + Q with A(k) the discrete-time Jacobian at xhat(k).

P-(k) D(k) = (P-(k)^-1 - theta W + C' R^-1 C)^-1, which must be positive definite at
every step. theta = 0 is the ordinary (extended) Kalman filter; this is the
game-theory H-infinity filter of D. Simon, Optimal State Estimation (2006), ch. 11.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.linalg

from uav_payload_core.checks import as_vector, nonnegative_scalar, positive_scalar, symmetric_psd
from uav_payload_core.layout import MEASURED_INDEX, N_MEASUREMENTS, N_STATES, PHYSICAL, n_inputs
from uav_payload_core.model import Params, check_inputs, jacobians_unchecked, rk4_unchecked


class FilterConditionError(ArithmeticError):
    """P-^-1 - theta W + C' R^-1 C is not positive definite: theta is too large."""


def measurement_matrix() -> np.ndarray:
    """C (4x8): picks y, z, theta, phi out of the state."""
    C = np.zeros((N_MEASUREMENTS, N_STATES))
    for row, index in enumerate(MEASURED_INDEX):
        C[row, index] = 1.0
    return C


def discretise(A: np.ndarray, Ts: float) -> np.ndarray:
    """Third-order Taylor approximation of expm(A Ts): within 1e-5 of it for this model at Ts = 0.01 s,
    at a tenth of the cost of scipy.linalg.expm. A: (n, n), or (R, n, n) for many at once."""
    ATs = A * Ts
    ATs2 = ATs @ ATs
    Ad = ATs + 0.5 * ATs2 + (ATs2 @ ATs) / 6.0
    diagonal = np.arange(A.shape[-1])
    Ad[..., diagonal, diagonal] += 1.0
    return Ad


class FilterStatus(NamedTuple):
    """condition_ok: the H-infinity condition held at this update; if not, the update fell back to
    theta = 0 (strict=False) for this step. violations: updates where it did not hold, in all."""

    condition_ok: bool
    violations: int
    innovation: np.ndarray


class HinfKalmanFilter:
    """Estimates the 8 states from measurements of y, z, theta, phi.

    params: the filter's model. Q (8x8 process noise, SPD), R (4x4 measurement noise, SPD),
    theta >= 0 (0: Kalman filter), W (8x8 weight, symmetric PSD; default C'C, the measured states),
    Ts (s) the sampling period, x0 (8,) and P0 (8x8, SPD) the prior of the first measurement.
    strict: raise FilterConditionError on a violated condition instead of falling back to theta = 0.
    """

    def __init__(
        self,
        params: Params,
        *,
        Q,
        R,
        theta: float,
        Ts: float,
        x0,
        P0,
        W=None,
        inputs: str = PHYSICAL,
        substeps: int = 1,
        strict: bool = False,
    ) -> None:
        self.params = params
        self.inputs = check_inputs(inputs)
        self.Ts = positive_scalar('Ts', Ts)
        self.substeps = int(substeps)
        self.strict = strict
        self.C = measurement_matrix()
        self.set_noise(Q, R)
        self.set_theta(theta, W)
        self.reset(x0, P0)
        self.violations = 0

    def set_noise(self, Q, R) -> None:
        """Process (8x8) and measurement (4x4) noise covariances, both SPD."""
        self.Q = symmetric_psd('Q', Q, N_STATES, definite=True)
        self.R = symmetric_psd('R', R, N_MEASUREMENTS, definite=True)
        self._Ct_Rinv_C = self.C.T @ np.linalg.solve(self.R, self.C)
        self._Ct_Rinv = self.C.T @ np.linalg.inv(self.R)

    def set_theta(self, theta: float, W=None) -> None:
        """The H-infinity level theta >= 0 and the weight W (default C'C)."""
        theta = nonnegative_scalar('theta', theta)
        W = self.C.T @ self.C if W is None else symmetric_psd('W', W, N_STATES, definite=False)
        self.theta, self.W = theta, W
        self._theta_W = theta * W

    def reset(self, x0, P0) -> None:
        """Restart from the prior x0 (8,), P0 (8x8) for the next measurement."""
        self.x_prior = as_vector('x0', x0, N_STATES).copy()
        self.P_prior = symmetric_psd('P0', P0, N_STATES, definite=True)
        self.x = self.x_prior.copy()
        self.P = self.P_prior.copy()

    def update(self, y) -> FilterStatus:
        """Measurement update with y = [y, z, theta, phi] (m, m, rad, rad); sets x, P (posterior)."""
        yv = as_vector('measurement', y, N_MEASUREMENTS)
        try:
            info = _spd_inverse(self.P_prior) + self._Ct_Rinv_C
        except FilterConditionError:
            # Cannot happen with Q > 0 unless the numbers are broken: say which matrix.
            msg = 'prior covariance P- is not positive definite'
            raise FilterConditionError(msg) from None
        ok = True
        try:
            PD = _spd_inverse(info - self._theta_W)
        except FilterConditionError:
            self.violations += 1
            ok = False
            if self.strict:
                msg = (f'H-infinity filter condition violated at theta = {self.theta}: '
                       "P-^-1 - theta W + C' R^-1 C is not positive definite")
                raise FilterConditionError(msg) from None
            PD = _spd_inverse(info)
        K = PD @ self._Ct_Rinv
        innovation = yv - self.x_prior[_MEASURED]
        self.x = self.x_prior + K @ innovation
        self.P = PD
        return FilterStatus(ok, self.violations, innovation)

    def predict(self, u, dt: float | None = None) -> None:
        """Time update over dt (default Ts) with input u held: sets x_prior, P_prior from x, P."""
        uv = as_vector('u', u, n_inputs(self.inputs))
        self.predict_unchecked(uv.tolist(), self.Ts if dt is None else positive_scalar('dt', dt))

    def predict_unchecked(self, u: list[float], dt: float) -> None:
        """predict() for a checked input (a float list) and step: the estimator loop's entry."""
        x_list = self.x.tolist()
        A, _ = jacobians_unchecked(x_list, u, self.params, self.inputs)
        Ad = discretise(A, dt)
        self.x_prior = np.array(rk4_unchecked(x_list, u, self.params, dt, self.inputs, self.substeps, 0.0, 0.0))
        P = Ad @ self.P @ Ad.T + self.Q
        self.P_prior = 0.5 * (P + P.T)
        # With no measurement the prior is the best estimate. (Every step assigns new arrays and
        # none is changed in place, so x and x_prior may be the same array.)
        self.x, self.P = self.x_prior, self.P_prior

    def step(self, y, u_prev) -> FilterStatus:
        """predict(u_prev) then update(y): one sampling period of the filter."""
        self.predict(u_prev)
        return self.update(y)


_dposv = scipy.linalg.lapack.dposv
_MEASURED = np.array(MEASURED_INDEX)
_IDENTITY = np.eye(N_STATES)
_IDENTITY.setflags(write=False)


def _spd_inverse(M: np.ndarray) -> np.ndarray:
    """Inverse of a symmetric positive definite matrix (8x8); FilterConditionError if it is not one."""
    # LAPACK's Cholesky solve directly: numpy.linalg's wrappers cost more than the 8x8 work.
    _, X, info = _dposv(M, _IDENTITY)
    if info != 0:
        raise FilterConditionError('matrix is not positive definite')
    return 0.5 * (X + X.T)
