"""The nonlinear H-infinity controller: equilibrium, limits, failed solves, bad input."""

import numpy as np
import pytest

from uav_payload_control.base import hover_target
from uav_payload_core.feedback import ActuatorLimits
from uav_payload_control.hinf import ONE_RUN_NEWTON_MAX_STATES, HinfController
from uav_payload_control.shaping import ErrorShaping
from uav_payload_core.layout import PHYSICAL, VIRTUAL, Y, Z
from uav_payload_core.model import Loads, Params, equilibrium_input, step

from ..conftest import one_step, Q_DEFAULT


def make(params, inputs=PHYSICAL, limits=None, integral_weights=None):
    shaping = ErrorShaping(params, inputs, limits, integral_weights=integral_weights)
    return HinfController(params, Q_DEFAULT, 0.1, 10.0, inputs=inputs, shaping=shaping)


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_at_the_setpoint_the_input_is_the_equilibrium_input(params, inputs):
    ctl = make(params, inputs)
    x = np.zeros(8)
    x[Y], x[Z] = 2.0, 3.0
    u, status = one_step(ctl, x, hover_target([2.0, 3.0]))
    np.testing.assert_allclose(u, equilibrium_input(params, inputs), atol=1e-12)
    assert status.riccati_ok and not status.using_fallback_gain and not status.saturated
    assert status.solve_time_s > 0


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_inputs_stay_within_the_actuator_limits(params, rng, inputs):
    limits = ActuatorLimits(5.0, 20.0, 0.5)
    ctl = make(params, inputs, limits=limits)
    for _ in range(200):
        u, status = one_step(ctl, rng.normal(scale=3.0, size=8), hover_target(rng.normal(scale=5.0, size=2)))
        assert abs(u[-1]) <= 0.5 + 1e-12
        force = u[0] if inputs == PHYSICAL else np.hypot(u[0], u[1] + params.hover_force_n)
        assert 5.0 - 1e-9 <= force <= 20.0 + 1e-9


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_the_linearised_loop_converges_on_the_true_model(params, inputs):
    ctl = make(params, inputs)
    x = np.array([0.0, 0.0, 1.0, 0.0, 0.2, 0.0, 0.0, 0.0])
    for _ in range(1000):  # 10 s, perfect state knowledge
        u, status = one_step(ctl, x, hover_target([0.5, 1.5]))
        x = step(x, u, params, 0.01, inputs)
    assert abs(x[Y] - 0.5) < 1e-3 and abs(x[Z] - 1.5) < 1e-3 and abs(x[4]) < 1e-3
    assert ctl.failures == 0


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_the_one_run_solves_from_its_last_solution_to_the_schur_solution(params, inputs):
    # the node's one run takes chord and Newton steps as a batch's runs do; Schur every step is the reference
    stepped, schur = make(params, inputs), make(params, inputs)
    schur.newton = False
    x = np.array([0.0, 0.0, 1.0, 0.0, 0.3, 0.0, 0.0, 0.0])
    worst = 0.0
    for _ in range(300):
        u, _ = one_step(schur, x, hover_target([0.5, 1.5]))
        one_step(stepped, x, hover_target([0.5, 1.5]))
        worst = max(worst, float(np.abs(stepped.gain - schur.gain).max() / np.abs(schur.gain).max()))
        stepped.u_prev = schur.u_prev.copy()  # both linearise at the same input
        x = step(x, u, params, 0.01, inputs)
    assert worst < 1e-9
    assert stepped.newton_iterations >= 300 and stepped.schur_solves <= 1
    assert schur.schur_solves == 300 and schur.newton_iterations == 0


def test_one_run_of_a_large_design_model_solves_by_schur(params):
    # 12 states (integral action and design motors): a Newton step's system costs more than a Schur solve
    shaping = ErrorShaping(params, PHYSICAL, integral_weights=[1.0, 1.0], motor_time_constants_s=[0.05, 0.05])
    ctl = HinfController(params, Q_DEFAULT, 0.1, 10.0, shaping=shaping)
    assert shaping.n > ONE_RUN_NEWTON_MAX_STATES
    x = np.zeros(8)
    for _ in range(3):
        one_step(ctl, x, hover_target([0.1, 0.0]))
    assert ctl.schur_solves == 3 and ctl.newton_iterations == 0


def test_a_failed_solve_keeps_the_last_good_gain(params):
    ctl = make(params)
    x = np.zeros(8)
    x[Y] = 0.5
    one_step(ctl, x, hover_target([0.0, 0.0]))
    good_gain = ctl.gain.copy()
    ctl.u_prev = np.array([[0.0, 0.0]])  # zero lift: the linearisation is not stabilisable
    u, status = one_step(ctl, x, hover_target([0.0, 0.0]))
    assert not status.riccati_ok and status.using_fallback_gain
    assert status.failures == 1 and status.error
    np.testing.assert_array_equal(ctl.gain, good_gain)
    assert np.all(np.isfinite(u))


def test_rho_below_rho_star_is_rejected_with_the_level(params):
    with pytest.raises(ValueError, match=r'rho\* = 2.5'):
        HinfController(params, Q_DEFAULT, 0.1, 2.0)
    ctl = make(params)
    with pytest.raises(ValueError, match='no stabilising solution'):
        ctl.set_gains(Q_DEFAULT, 0.1, 1.0)
    assert ctl.rho == 10.0  # the old gains are kept


@pytest.mark.parametrize('xhat, sp, match', [
    ([np.nan] * 8, [0.0, 1.0], 'xhat must be finite'),
    ([0.0] * 6, [0.0, 1.0], r'xhat must be finite with shape \(1, 8\), got shape \(1, 6\)'),
    ([0.0] * 8, [np.inf, 1.0], 'x_d must be finite'),
])
def test_bad_estimate_or_setpoint_gives_a_clear_error(params, xhat, sp, match):
    with pytest.raises(ValueError, match=match):
        one_step(make(params), xhat, hover_target(sp))


def test_bad_limits_and_model_are_rejected():
    with pytest.raises(ValueError, match='lift_force_max_n'):
        ActuatorLimits(10.0, 5.0, 1.0)
    with pytest.raises(ValueError, match='roll_torque_max_nm'):
        ActuatorLimits(1.0, 5.0, 0.0)
    with pytest.raises(ValueError, match='Params.m'):
        Params(1.0, -0.3, 0.8, 0.02)


def fly_with_mismatch(params, inputs, integral_weights, steps=2000):
    """A plant payload 50 % heavier than the model and a 0.5 N side wind; the virtual command carries
    the world force computed with the controller's model, as on the topic."""
    heavy = Params(params.M, 1.5 * params.m, params.l, params.J)
    ctl = make(params, inputs, integral_weights=integral_weights)
    x = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    for _ in range(steps):
        u, status = one_step(ctl, x, hover_target([1.0, 2.0]))
        if inputs == VIRTUAL:
            u = u + [0.0, params.hover_force_n - heavy.hover_force_n, 0.0]
        x = step(x, u, heavy, 0.01, inputs, loads=Loads(uav_y_n=0.5))
    return x, ctl


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_integral_action_removes_the_steady_error_of_wind_and_a_heavier_payload(params, inputs):
    x_plain, _ = fly_with_mismatch(params, inputs, None)
    assert abs(x_plain[Y] - 1.0) > 0.05 and abs(x_plain[Z] - 2.0) > 0.1  # the paper's law: 7-20 cm off
    x, ctl = fly_with_mismatch(params, inputs, [5.0, 5.0])
    assert abs(x[Y] - 1.0) < 0.01 and abs(x[Z] - 2.0) < 0.01 and abs(x[4]) < 0.01
    assert ctl.failures == 0 and np.all(np.abs(ctl.integral) < ctl.shaping.integral_limit_m_s)


def test_integral_does_not_wind_up_while_saturated_or_clamped(params):
    ctl = make(params, integral_weights=[5.0, 5.0])
    one_step(ctl, np.zeros(8), hover_target([10.0, 0.0]))  # 10 m away: the error is clamped
    np.testing.assert_array_equal(ctl.integral, 0.0)
    ctl.reset()
    x = np.zeros(8)
    x[Y] = 0.05
    _, status = one_step(ctl, x, hover_target([0.0, 0.0]))
    assert not status.saturated and ctl.integral[0, 0] == pytest.approx(0.05 * 0.01)
    x[Y] = 0.8  # a big roll torque: saturated, so no integration
    _, status = one_step(ctl, x, hover_target([0.0, 0.0]))
    assert status.saturated and ctl.integral[0, 0] == pytest.approx(0.05 * 0.01)
    with pytest.raises(ValueError, match='integral_weights'):
        make(params, integral_weights=[1.0, -1.0])


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_lqr_baseline_has_one_fixed_gain_from_the_hover_riccati_equation(params, rng, inputs):
    from uav_payload_control.lqr import LqrController
    from uav_payload_core.model import jacobians

    ctl = LqrController(params, Q_DEFAULT, 0.1, inputs=inputs)
    A, B = jacobians(np.zeros(8), equilibrium_input(params, inputs), params, inputs)
    K = ctl.hover_gain
    # K = (1/r) B'P with P solving the LQR equation: check the equation's residual through P from scipy
    import scipy.linalg
    P = scipy.linalg.solve_continuous_are(A, B, Q_DEFAULT, 0.1 * np.eye(B.shape[1]))
    np.testing.assert_allclose(K, B.T @ P / 0.1, atol=1e-9)
    assert np.abs(A.T @ P + P @ A - P @ B @ B.T @ P / 0.1 + Q_DEFAULT).max() < 1e-8
    for _ in range(20):
        _, status = one_step(ctl, rng.normal(scale=0.3, size=8), hover_target([0.0, 0.0]))
        np.testing.assert_array_equal(ctl.gain, K)  # never re-linearised
    x = np.array([0.0, 0.0, 1.0, 0.0, 0.2, 0.0, 0.0, 0.0])
    for _ in range(1000):
        u, _ = one_step(ctl, x, hover_target([0.5, 1.5]))
        x = step(x, u, params, 0.01, inputs)
    assert abs(x[Y] - 0.5) < 1e-3 and abs(x[Z] - 1.5) < 1e-3


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_nmpc_baseline_reaches_a_setpoint_within_the_limits(params, inputs):
    from uav_payload_control.nmpc import NmpcController

    ctl = NmpcController(params, Q_DEFAULT, 0.1, inputs=inputs,
                         shaping=ErrorShaping(params, inputs, ActuatorLimits(3.0, 30.0, 2.0)))
    x = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    for _ in range(600):
        u, status = one_step(ctl, x, hover_target([1.0, 2.0]))
        assert status.riccati_ok and status.solve_time_s > 0 and abs(u[-1]) <= 2.0 + 1e-9
        x = step(x, u, params, 0.01, inputs)
    assert abs(x[Y] - 1.0) < 0.01 and abs(x[Z] - 2.0) < 0.01 and ctl.failures == 0


def test_nmpc_solver_failure_is_reported_and_falls_back_to_a_safe_command(params):
    from uav_payload_control.nmpc import NmpcController

    ctl = NmpcController(params, Q_DEFAULT, 0.1, max_iterations=1)
    x = np.zeros(8)
    x[Y] = 0.8
    u, status = one_step(ctl, x, hover_target([0.0, 0.0]))
    assert not status.riccati_ok and status.using_fallback_gain and 'NMPC solver' in status.error
    assert np.all(np.isfinite(u)) and 3.0 <= u[0] <= 30.0 and abs(u[1]) <= 2.0
    assert ctl.failures == 1
