"""The H-infinity Kalman filter: Kalman filter at theta = 0, the existence condition, tracking."""

import numpy as np
import pytest

from uav_payload_estimation.hinf_filter import FilterConditionError, HinfKalmanFilter, discretise, measurement_matrix
from uav_payload_core.layout import MEASURED_INDEX, PHYSICAL, VIRTUAL
from uav_payload_core.model import equilibrium_input, jacobians, step

NOISE_STD = np.array([0.01, 0.01, 0.005, 0.005])
Q_PROCESS = np.diag([1e-6, 1e-3] * 4)


def make(params, theta, inputs=PHYSICAL, W=None, x0=None, strict=False):
    x0 = np.zeros(8) if x0 is None else x0
    return HinfKalmanFilter(params, Q=Q_PROCESS, R=np.diag(NOISE_STD**2), theta=theta, Ts=0.01, x0=x0,
                            P0=np.eye(8) * 0.1, W=W, inputs=inputs, strict=strict)


def textbook_kf_step(x_prior, P_prior, y, C, R):
    S = C @ P_prior @ C.T + R
    K = P_prior @ C.T @ np.linalg.inv(S)
    x = x_prior + K @ (y - C @ x_prior)
    IKC = np.eye(len(x)) - K @ C
    P = IKC @ P_prior @ IKC.T + K @ R @ K.T  # Joseph form
    return x, P


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_theta_zero_is_the_kalman_filter(params, rng, inputs):
    flt = make(params, 0.0, inputs)
    C, R = measurement_matrix(), np.diag(NOISE_STD**2)
    x_ref, P_ref = flt.x_prior.copy(), flt.P_prior.copy()
    u = equilibrium_input(params, inputs) + rng.normal(scale=0.1, size=len(equilibrium_input(params, inputs)))
    for k in range(20):
        y = rng.normal(scale=0.1, size=4)
        status = flt.update(y)
        x_ref, P_ref = textbook_kf_step(x_ref, P_ref, y, C, R)
        np.testing.assert_allclose(flt.x, x_ref, rtol=0, atol=1e-9)
        np.testing.assert_allclose(flt.P, P_ref, rtol=0, atol=1e-9)
        assert status.condition_ok
        # time update, computed independently
        A, _ = jacobians(x_ref, u, params, inputs)
        Ad = discretise(A, 0.01)
        x_next = step(x_ref, u, params, 0.01, inputs)
        P_next = Ad @ P_ref @ Ad.T + Q_PROCESS
        flt.predict(u)
        x_ref, P_ref = x_next, P_next
        np.testing.assert_allclose(flt.x_prior, x_ref, atol=1e-12)
        np.testing.assert_allclose(flt.P_prior, P_ref, atol=1e-12)


def test_discretisation_is_close_to_the_matrix_exponential(params):
    import scipy.linalg
    A, _ = jacobians(np.zeros(8), equilibrium_input(params), params)
    np.testing.assert_allclose(discretise(A, 0.01), scipy.linalg.expm(A * 0.01), atol=1e-5)


def test_positive_theta_is_more_cautious_than_the_kalman_filter(params):
    # P-D = (P-^-1 - theta W + C'R^-1C)^-1 >= the Kalman posterior for theta > 0
    kf, hf = make(params, 0.0), make(params, 5.0)
    y = np.array([0.1, -0.1, 0.02, 0.0])
    kf.update(y)
    status = hf.update(y)
    assert status.condition_ok
    assert np.linalg.eigvalsh(hf.P - kf.P).min() > -1e-15
    assert np.trace(hf.P) > np.trace(kf.P)


def test_violated_condition_is_reported_not_passed_on(params):
    # W = I and a large theta break the condition through the unmeasured velocities
    flt = make(params, 50.0, W=np.eye(8))
    status = flt.update(np.zeros(4))
    assert not status.condition_ok and status.violations == 1
    assert np.all(np.isfinite(flt.x)) and np.linalg.eigvalsh(flt.P).min() > 0
    strict = make(params, 50.0, W=np.eye(8), strict=True)
    with pytest.raises(FilterConditionError, match='theta = 50'):
        strict.update(np.zeros(4))


@pytest.mark.parametrize('theta', [0.0, 1e-3])
def test_estimates_unmeasured_velocities_of_a_swinging_payload(params, rng, theta):
    x = np.array([0.0, 0.3, 1.0, -0.2, 0.4, 0.0, 0.0, 0.0])
    u = equilibrium_input(params)
    flt = make(params, theta, x0=np.r_[x[:1], 0, x[2:3], 0, x[4:5], 0, 0, 0] * [1, 0, 1, 0, 1, 0, 1, 0])
    errors = []
    for k in range(600):
        y = x[list(MEASURED_INDEX)] + NOISE_STD * rng.standard_normal(4)
        flt.update(y)
        if k >= 300:
            errors.append(flt.x - x)
        flt.predict(u)
        x = step(x, u, params, 0.01)
    rms = np.sqrt(np.mean(np.square(errors), axis=0))
    assert rms[[0, 2]].max() < 0.01  # positions better than the 1 cm sensors
    assert rms[[1, 3, 5]].max() < 0.05  # unmeasured rates


def test_bad_input_gives_a_clear_error(params):
    flt = make(params, 0.0)
    with pytest.raises(ValueError, match='measurement must be finite'):
        flt.update([0.0, np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match=r'measurement must have shape \(4,\)'):
        flt.update([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match='u must be finite'):
        flt.predict([np.inf, 0.0])
    with pytest.raises(ValueError, match='theta must be finite and >= 0'):
        flt.set_theta(-1.0)
    with pytest.raises(ValueError, match='R must be positive definite'):
        flt.set_noise(Q_PROCESS, np.zeros((4, 4)))
