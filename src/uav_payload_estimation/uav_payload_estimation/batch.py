"""The H-infinity Kalman filter for many runs side by side (campaign batches): each run's estimate
is the one its own HinfKalmanFilter gives (tested), at a fraction of the cost per run.

The runs share the filter's model, noise levels and theta; they differ in their measurements and
inputs. The sequencing is the offline loop's (EstimatorLoop in order): the first measurement starts
the filter, every later one follows one prediction with the input of the step before.
"""

from __future__ import annotations

import numpy as np

from uav_payload_core.layout import MEASURED_INDEX
from uav_payload_core.model import jacobians_batch, rk4_batch

from .hinf_filter import HinfKalmanFilter, discretise


def _spd_inverse_batch(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(inverses, positive definite (R,) bool) of symmetric matrices (R, n, n); where a matrix is not
    positive definite its inverse is not to be used."""
    try:
        np.linalg.cholesky(M)
        ok = np.ones(len(M), dtype=bool)
    except np.linalg.LinAlgError:
        ok = np.array([np.all(np.linalg.eigvalsh(m) > 0.0) for m in M])
    inverse = np.linalg.inv(np.where(ok[:, None, None], M, np.eye(M.shape[-1])))
    return 0.5 * (inverse + np.swapaxes(inverse, 1, 2)), ok


class BatchHinfFilter:
    """R filters like template (its model, Q, R, theta, W, Ts, substeps; strict is not supported),
    started from the first measurements y0 (R, 4) with template's prior covariance and velocities."""

    def __init__(self, template: HinfKalmanFilter, y0: np.ndarray) -> None:
        if template.strict:
            msg = 'the batch filter falls back to theta = 0 on a violated condition; strict is not supported'
            raise ValueError(msg)
        self.template = template
        runs = len(y0)
        self.x_prior = np.tile(template.x_prior, (runs, 1))
        self.x_prior[:, list(MEASURED_INDEX)] = y0
        self.P_prior = np.tile(template.P_prior, (runs, 1, 1))
        self.x, self.P = self.x_prior.copy(), self.P_prior.copy()
        self.violations = np.zeros(runs, dtype=int)
        self._measured = np.array(MEASURED_INDEX)

    def keep(self, index: np.ndarray) -> None:
        """Go on with these runs only."""
        for name in ('x_prior', 'P_prior', 'x', 'P', 'violations'):
            setattr(self, name, getattr(self, name)[index])

    def predict(self, u: np.ndarray) -> None:
        """Time update of every run with its input u (R, m), over Ts."""
        f = self.template
        A, _ = jacobians_batch(self.x.T, u.T, f.params, f.inputs)
        Ad = discretise(A, f.Ts)
        self.x_prior = rk4_batch(self.x.T, u.T, f.params, f.Ts, f.inputs, f.substeps, 0.0, 0.0, 0.0).T
        P = Ad @ self.P @ np.swapaxes(Ad, 1, 2) + f.Q
        self.P_prior = 0.5 * (P + np.swapaxes(P, 1, 2))
        self.x, self.P = self.x_prior, self.P_prior

    def update(self, y: np.ndarray) -> None:
        """Measurement update of every run with its y (R, 4); a run whose H-infinity condition fails
        falls back to theta = 0 for this step and counts a violation, as HinfKalmanFilter does."""
        f = self.template
        prior_inverse, ok = _spd_inverse_batch(self.P_prior)
        if not ok.all():
            msg = 'prior covariance P- is not positive definite'
            raise ArithmeticError(msg)
        info = prior_inverse + f._Ct_Rinv_C
        PD, ok = _spd_inverse_batch(info - f._theta_W)
        if not ok.all():
            self.violations += ~ok
            PD[~ok] = _spd_inverse_batch(info[~ok])[0]
        K = PD @ f._Ct_Rinv
        innovation = y - self.x_prior[:, self._measured]
        self.x = self.x_prior + (K @ innovation[:, :, None])[:, :, 0]
        self.P = PD
