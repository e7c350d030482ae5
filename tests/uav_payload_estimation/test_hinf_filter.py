"""The H-infinity Kalman filter: Kalman filter at theta = 0, the existence condition, tracking."""

import numpy as np
import pytest

from uav_payload_estimation.hinf_filter import FilterConditionError, HinfKalmanFilter, _spd_inverse_batch, discretise, \
    measurement_matrix
from uav_payload_core.layout import MEASURED_INDEX, PHYSICAL, VIRTUAL
from uav_payload_core.model import Loads, equilibrium_input, jacobians, state_derivative, step

NOISE_STD = np.array([0.01, 0.01, 0.005, 0.005])
Q_PROCESS = np.diag([1e-6, 1e-3] * 4)


def make(params, theta, inputs=PHYSICAL, W=None, x0=None, strict=False):
    x0 = np.zeros(8) if x0 is None else x0
    return HinfKalmanFilter(params, Q=Q_PROCESS, R=np.diag(NOISE_STD**2), theta=theta, Ts=0.01, x0=[x0],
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
    x_ref, P_ref = flt.x_prior[0].copy(), flt.P_prior[0].copy()
    u = equilibrium_input(params, inputs) + rng.normal(scale=0.1, size=len(equilibrium_input(params, inputs)))
    for k in range(20):
        y = rng.normal(scale=0.1, size=4)
        status = flt.update([y])
        x_ref, P_ref = textbook_kf_step(x_ref, P_ref, y, C, R)
        np.testing.assert_allclose(flt.x[0], x_ref, rtol=0, atol=1e-9)
        np.testing.assert_allclose(flt.P[0], P_ref, rtol=0, atol=1e-9)
        assert status.condition_ok.all()
        # time update, computed independently
        A, _ = jacobians(x_ref, u, params, inputs)
        Ad = discretise(A, 0.01)
        x_next = step(x_ref, u, params, 0.01, inputs)
        P_next = Ad @ P_ref @ Ad.T + Q_PROCESS
        flt.predict([u])
        x_ref, P_ref = x_next, P_next
        np.testing.assert_allclose(flt.x_prior[0], x_ref, atol=1e-12)
        np.testing.assert_allclose(flt.P_prior[0], P_ref, atol=1e-12)


def test_discretisation_is_close_to_the_matrix_exponential(params):
    import scipy.linalg
    A, _ = jacobians(np.zeros(8), equilibrium_input(params), params)
    np.testing.assert_allclose(discretise(A, 0.01), scipy.linalg.expm(A * 0.01), atol=1e-5)


def test_positive_theta_is_more_cautious_than_the_kalman_filter(params):
    # P-D = (P-^-1 - theta W + C'R^-1C)^-1 >= the Kalman posterior for theta > 0
    kf, hf = make(params, 0.0), make(params, 5.0)
    y = np.array([0.1, -0.1, 0.02, 0.0])
    kf.update([y])
    status = hf.update([y])
    assert status.condition_ok.all()
    assert np.linalg.eigvalsh(hf.P[0] - kf.P[0]).min() > -1e-15
    assert np.trace(hf.P[0]) > np.trace(kf.P[0])


def test_violated_condition_is_reported_not_passed_on(params):
    # W = I and a large theta break the condition through the unmeasured velocities
    flt = make(params, 50.0, W=np.eye(8))
    status = flt.update(np.zeros((1, 4)))
    assert not status.condition_ok[0] and status.violations[0] == 1
    assert np.all(np.isfinite(flt.x)) and np.linalg.eigvalsh(flt.P[0]).min() > 0
    strict = make(params, 50.0, W=np.eye(8), strict=True)
    with pytest.raises(FilterConditionError, match='theta = 50'):
        strict.update(np.zeros((1, 4)))


@pytest.mark.parametrize('theta', [0.0, 1e-3])
def test_estimates_unmeasured_velocities_of_a_swinging_payload(params, rng, theta):
    x = np.array([0.0, 0.3, 1.0, -0.2, 0.4, 0.0, 0.0, 0.0])
    u = equilibrium_input(params)
    flt = make(params, theta, x0=np.r_[x[:1], 0, x[2:3], 0, x[4:5], 0, 0, 0] * [1, 0, 1, 0, 1, 0, 1, 0])
    errors = []
    for k in range(600):
        y = x[list(MEASURED_INDEX)] + NOISE_STD * rng.standard_normal(4)
        flt.update([y])
        if k >= 300:
            errors.append(flt.x[0] - x)
        flt.predict([u])
        x = step(x, u, params, 0.01)
    rms = np.sqrt(np.mean(np.square(errors), axis=0))
    assert rms[[0, 2]].max() < 0.01  # positions better than the 1 cm sensors
    assert rms[[1, 3, 5]].max() < 0.05  # unmeasured rates


def test_bad_input_gives_a_clear_error(params):
    flt = make(params, 0.0)
    with pytest.raises(ValueError, match='measurement must be finite'):
        flt.update([[0.0, np.nan, 0.0, 0.0]])
    with pytest.raises(ValueError, match=r'measurement must be finite with shape \(1, 4\), got \(1, 3\)'):
        flt.update([[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match='u must be finite'):
        flt.predict([[np.inf, 0.0]])
    with pytest.raises(ValueError, match=r'u must be finite with shape \(1, 2\)'):
        flt.predict([0.0, 0.0])
    with pytest.raises(ValueError, match='theta must be finite and >= 0'):
        flt.set_theta(-1.0)
    with pytest.raises(ValueError, match='R must be positive definite'):
        flt.set_noise(Q_PROCESS, np.zeros((4, 4)))


def make_with_wind(params, inputs=PHYSICAL, q_force=1e-4, process=Q_PROCESS, x0=None):
    """A filter with the wind states: the 8 states' Q, then the force's random walk."""
    Q = np.diag(np.r_[np.diag(process), q_force, q_force])
    return HinfKalmanFilter(params, Q=Q, R=np.diag(NOISE_STD**2), theta=1e-3, Ts=0.01,
                            x0=[np.zeros(10) if x0 is None else x0], P0=np.diag([0.1] * 8 + [1.0, 1.0]),
                            inputs=inputs, uav_force_states=True)


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_the_wind_states_predict_the_model_under_that_force(params, rng, inputs):
    # the time update against the model flown with the force and its Jacobian by central differences
    flt = make_with_wind(params, inputs)
    u = equilibrium_input(params, inputs) + rng.normal(scale=0.2, size=len(equilibrium_input(params, inputs)))
    h = 1e-6
    for _ in range(5):
        flt.update(rng.normal(scale=0.2, size=(1, 4)) + [0.0, 1.0, 0.0, 0.0])
        x, P = flt.x[0].copy(), flt.P[0].copy()

        def f(xa):
            return np.r_[state_derivative(xa[:8], u, params, inputs, Loads(uav_y_n=xa[8], uav_z_n=xa[9])), 0.0, 0.0]

        A = np.column_stack([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(10)])
        Ad = discretise(A, 0.01)
        flt.predict([u])
        np.testing.assert_allclose(flt.x_prior[0, :8], step(x[:8], u, params, 0.01, inputs,
                                                            loads=Loads(uav_y_n=x[8], uav_z_n=x[9])), atol=1e-12)
        np.testing.assert_array_equal(flt.x_prior[0, 8:], x[8:])
        np.testing.assert_allclose(flt.P_prior[0], Ad @ P @ Ad.T + flt.Q, rtol=0, atol=1e-9)
    assert np.abs(flt.x[0, 8:]).max() > 0.0  # the updates moved the force estimate (through P's coupling)


def test_a_constant_wind_shows_in_the_force_estimate_not_in_the_velocities(params, rng):
    # a plant in a wind, told the hover input: the 8-state filter with a small process noise lags the
    # drift it cannot explain; with the wind states it finds the force and follows the velocities
    wind = np.array([0.6, -0.3])
    u = equilibrium_input(params)
    x = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    small = Q_PROCESS * 0.01
    x0 = np.r_[x, 0.0, 0.0]
    plain = HinfKalmanFilter(params, Q=small, R=np.diag(NOISE_STD**2), theta=1e-3, Ts=0.01, x0=[x],
                             P0=np.eye(8) * 0.1)
    windy = make_with_wind(params, q_force=1e-4, process=small, x0=x0)
    errors = {'plain': [], 'windy': []}
    forces = []
    for k in range(400):
        y = x[list(MEASURED_INDEX)] + NOISE_STD * rng.standard_normal(4)
        for name, flt in (('plain', plain), ('windy', windy)):
            flt.update([y])
            if k >= 200:
                errors[name].append(flt.x[0, :8] - x)
            flt.predict([u])
        if k >= 200:
            forces.append(windy.x[0, 8:])
        x = step(x, u, params, 0.01, loads=Loads(uav_y_n=wind[0], uav_z_n=wind[1]))
    rms = {name: np.sqrt(np.mean(np.square(e), axis=0)) for name, e in errors.items()}
    np.testing.assert_allclose(np.mean(forces[-100:], axis=0), wind, atol=0.05)
    assert rms['windy'][[1, 3]].max() < 0.02  # the velocities, m/s
    assert rms['plain'][[1, 3]].max() > 5 * rms['windy'][[1, 3]].max()  # 0.15 against 0.012 m/s


def make_with_motors(params, T, inputs=PHYSICAL, wind=False, runs=1, rng=None):
    """A filter with the motors' outputs as states (after the wind's, with wind), started at hover."""
    m = len(equilibrium_input(params, inputs))
    extra = 2 if wind else 0
    Q = np.diag(np.r_[np.diag(Q_PROCESS), [1e-4] * extra, [1e-3] * (m - 1), 1e-5])
    x0 = np.zeros((runs, 8 + extra + m))
    x0[:, 8 + extra:] = equilibrium_input(params, inputs)
    if rng is not None:
        x0[:, :8] += rng.normal(scale=0.05, size=(runs, 8))
    return HinfKalmanFilter(params, Q=Q, R=np.diag(NOISE_STD**2), theta=1e-3, Ts=0.01, x0=x0,
                            P0=np.diag([0.1] * 8 + [1.0] * extra + [0.5] * (m - 1) + [0.02]), inputs=inputs,
                            uav_force_states=wind, motor_time_constants_s=T)


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_the_motor_states_follow_the_lag_and_the_state_their_mean_output(params, rng, inputs):
    # the time update against the sim's own motors (core.motors, exact for the lag) and the model flown
    # with their mean output; the transition against central differences of that prediction map
    from uav_payload_core.motors import Motors, per_input

    T = per_input(inputs, 0.072, 0.03)
    flt = make_with_motors(params, T, inputs)
    m = len(T)
    u_eq = equilibrium_input(params, inputs)
    motors = Motors([T], [[0.0] * m], [u_eq])
    x = flt.x[0, :8].copy()
    for k in range(10):
        u = u_eq + rng.normal(scale=0.5, size=m) * per_input(inputs, 1.0, 0.05)
        mean = motors.substep(u[None, :], 0.01)[0]
        x = step(x, mean, params, 0.01, inputs)
        flt.predict(u[None, :])
        np.testing.assert_allclose(flt.x[0, :8], x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(flt.x[0, 8:], motors.output[0], rtol=0, atol=1e-12)
    # the transition matrix of the prediction: the filter's against differences of its own map
    z0, u = flt.x[0].copy(), u_eq + 0.3

    def moved(z):
        f = make_with_motors(params, T, inputs)
        f.x = z[None, :]
        f.predict(u[None, :])
        return f.x[0]

    h = 1e-6
    numeric = np.column_stack([(moved(z0 + h * e) - moved(z0 - h * e)) / (2 * h) for e in np.eye(len(z0))])
    from uav_payload_core.model import jacobians_unchecked

    c = [t / 0.01 * (1 - np.exp(-0.01 / t)) for t in T]
    A, B = jacobians_unchecked(z0[:8].tolist(), (u + (z0[8:] - u) * c).tolist(), params, inputs)
    Ad = flt._with_motor_block(discretise(A, 0.01), A, B, 0.01)
    # the third-order Taylor transition is within 1e-5 of the exact one at this step
    np.testing.assert_allclose(Ad, numeric, rtol=0, atol=2e-5)


def test_motor_states_of_r_runs_are_each_runs_and_the_wind_comes_before_them(params, rng):
    T = (0.05, 0.02)
    many = make_with_motors(params, T, wind=True, runs=3, rng=rng)
    ones = [make_with_motors(params, T, wind=True) for _ in range(3)]
    for r, one in enumerate(ones):
        one.x = many.x[r:r + 1].copy()
    assert many.n == 12 and many.force_slice == slice(8, 10) and many.motor_slice == slice(10, 12)
    from ..conftest import assert_filters_alike

    assert_filters_alike(many, ones, [(equilibrium_input(params) + rng.normal(scale=[1.0, 0.05], size=(3, 2)),
                                       rng.normal(scale=0.05, size=(3, 4)) + [0.0, 1.0, 0.0, 0.0]) for _ in range(20)])


@pytest.mark.parametrize('sensors', ['positions', 'accelerometer'])
def test_the_measurements_correct_motors_slower_than_their_model(params, rng, sensors):
    # the plant's motors lag twice as long as the filter's model. An accelerometer reads what the motors
    # give, so it pulls the motor states to the truth: the estimate is much closer to it than the model
    # alone (the same lag fed the same commands). Positions see the output only through its second
    # integral: over 1 cm noise the correction is nil, and the estimate is the model's (no worse).
    from uav_payload_core.motors import Motors
    from uav_payload_core.sensing import MeasurementModel

    T_model, T_true = (0.05, 0.02), (0.1, 0.04)
    flt = make_with_motors(params, T_model)
    u_eq = equilibrium_input(params)
    plant_motors = Motors([T_true], [[0.0, 0.0]], [u_eq])
    model_alone = Motors([T_model], [[0.0, 0.0]], [u_eq])
    accel = MeasurementModel(('y', 'z', 'theta', 'phi', 'accel_y', 'accel_z'), params, PHYSICAL)
    R6 = np.diag(np.r_[NOISE_STD, 0.05, 0.05] ** 2)
    x = np.zeros(8)
    x[2] = flt.x[0, 2] = 1.0
    errors = {'filter': [], 'model alone': []}
    for k in range(400):
        u = u_eq + [1.0 if (k // 25) % 2 else -1.0, 0.0]  # a square wave in the lift, 0.5 s a period
        felt = plant_motors.substep(u[None, :], 0.01)[0]
        model_alone.substep(u[None, :], 0.01)
        x = step(x, felt, params, 0.01)
        flt.predict(u[None, :])
        if sensors == 'positions':
            flt.update(x[list(MEASURED_INDEX)][None, :] + rng.normal(scale=NOISE_STD))
        else:
            reading = accel.h(x.tolist(), plant_motors.output[0].tolist()) + rng.normal(scale=np.sqrt(np.diag(R6)))
            flt.update_channels(reading, accel, R6)
        if k >= 100:
            errors['filter'].append(flt.x[0, 8] - plant_motors.output[0, 0])
            errors['model alone'].append(model_alone.output[0, 0] - plant_motors.output[0, 0])
    rms = {name: float(np.sqrt(np.mean(np.square(e)))) for name, e in errors.items()}
    # RMS (N), filter and model alone: positions 0.308 and 0.308; accelerometer below half the model's
    assert rms['filter'] < {'positions': 1.01, 'accelerometer': 0.5}[sensors] * rms['model alone'], rms


def test_the_batchs_spd_inverses_are_the_inverses_and_refuse_what_is_not_positive_definite():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(6, 8, 8))
    M = A @ np.swapaxes(A, 1, 2) + 0.01 * np.eye(8)
    M[2] = -M[2]  # negative definite
    M[4, 0, 0] = np.nan
    inverse, ok = _spd_inverse_batch(M)
    assert ok.tolist() == [True, True, False, True, False, True]
    for r in np.flatnonzero(ok):
        np.testing.assert_allclose(inverse[r] @ M[r], np.eye(8), atol=1e-9)
        assert np.array_equal(inverse[r], inverse[r].T)
    assert np.isfinite(inverse).all()  # a refused one is not used (the identity), never NaN
