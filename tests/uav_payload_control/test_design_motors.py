"""The motors in the design model (design_*_time_constant_s): the augmented linearisation, the Riccati
equation on it, the law on the filter's motor estimates, R runs against one, and the loop on lagging
motors offline."""

import numpy as np
import pytest

from uav_payload_control.hinf import HinfController
from uav_payload_control.lqr import LqrController
from uav_payload_control.shaping import ErrorShaping
from uav_payload_core.commands import CommandError, actuator_efforts, input_from_efforts
from uav_payload_core.config import load_suite_parameters
from uav_payload_core.layout import PHYSICAL, THETA, VIRTUAL, Y, Z
from uav_payload_core.model import equilibrium_input, jacobians_unchecked, state_derivative
from uav_payload_core.motors import per_input

from ..conftest import PARAMS_FILE, Q_DEFAULT


def shaping(params, inputs, T=(0.05, 0.02), integral=False):
    return ErrorShaping(params, inputs, integral_weights=[5.0, 5.0] if integral else None,
                        motor_time_constants_s=per_input(inputs, *T))


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_the_design_model_is_the_jacobian_of_the_plant_with_its_motors(params, rng, inputs):
    # z = [x, a], z' = [f(x, a), (u - a) / T], its integral states after: the augmented A, B against
    # central differences of those dynamics at a point off hover
    s = shaping(params, inputs, integral=True)
    T = s.motor_time_constants_s
    m = len(T)
    x = rng.normal(scale=0.2, size=8)
    a = equilibrium_input(params, inputs) + rng.normal(scale=0.3, size=m)
    u = equilibrium_input(params, inputs) + rng.normal(scale=0.3, size=m)

    def f(z, u):
        return np.r_[state_derivative(z[:8], z[8:8 + m], params, inputs), (u - z[8:8 + m]) / T, z[Y], z[Z]]

    A, B = s.augment(*jacobians_unchecked(x.tolist(), a.tolist(), params, inputs))
    assert A.shape == (10 + m, 10 + m) and B.shape == (10 + m, m) and s.n == 10 + m
    z, h = np.r_[x, a, 0.0, 0.0], 1e-6
    eye = np.eye(len(z))
    numeric_A = np.column_stack([(f(z + h * e, u) - f(z - h * e, u)) / (2 * h) for e in eye])
    numeric_B = np.column_stack([(f(z, u + h * e) - f(z, u - h * e)) / (2 * h) for e in np.eye(m)])
    np.testing.assert_allclose(A, numeric_A, rtol=0, atol=1e-6)
    np.testing.assert_allclose(B, numeric_B, rtol=0, atol=1e-6)
    # the motors weigh nothing in Q: the law weighs what they do to the motion
    Q = s.state_weights(Q_DEFAULT)
    assert np.all(Q[8:8 + m] == 0.0) and np.array_equal(Q[:8, :8], Q_DEFAULT) and np.all(np.diag(Q)[-2:] == 5.0)


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_the_law_solves_the_riccati_equation_of_the_design_model_and_acts_on_the_motor_estimates(params, rng, inputs):
    s = shaping(params, inputs)
    law = HinfController(params, Q_DEFAULT, 0.1, 10.0, inputs=inputs, shaping=s)
    m = len(s.motor_time_constants_s)
    u_eq = equilibrium_input(params, inputs)
    assert law.hover_gain.shape == (m, 8 + m)
    # at rest, motors at the equilibrium input: the equilibrium input
    u, status = law.compute(np.zeros((1, 8)), np.zeros((1, 8)), actuators=[u_eq])
    assert status.riccati_ok.all()
    np.testing.assert_allclose(u[0], u_eq, rtol=0, atol=1e-12)
    # off hover: the gain is (1/r) B'P of the design model linearised at (xhat, the motors' outputs),
    # P its equation's stabilising solution (residual ~ 0)
    x = rng.normal(scale=0.1, size=8)
    a = u_eq + rng.normal(scale=0.2, size=m)
    u, _ = law.compute([x], np.zeros((1, 8)), actuators=[a])
    A, B = s.augment(*jacobians_unchecked(x.tolist(), a.tolist(), params, inputs))
    K = law.gain[0]
    e = np.r_[x, a - u_eq]
    np.testing.assert_allclose(u[0], s.saturate(u_eq - K @ e)[0], rtol=0, atol=1e-12)
    from uav_payload_control.riccati import solve_hinf_riccati

    P = solve_hinf_riccati(A, B, s.state_weights(Q_DEFAULT), 0.1, 10.0)
    residual = A.T @ P + P @ A + s.state_weights(Q_DEFAULT) - P @ ((2 / 0.1) * B @ B.T - np.eye(8 + m) / 100.0) @ P
    assert np.abs(residual).max() < 1e-8 * np.abs(P).max()
    np.testing.assert_allclose(K, B.T @ P / 0.1, rtol=1e-7, atol=1e-9)
    assert np.linalg.eigvals(A - B @ K).real.max() < 0.0
    # the motor columns act: a lift output above the equilibrium asks for less lift
    assert K[0, 8] > 0.0
    # without an estimate of them the law takes its last command as the motors' outputs
    law.reset()
    u1, _ = law.compute([x], np.zeros((1, 8)))
    law.reset()
    u2, _ = law.compute([x], np.zeros((1, 8)), actuators=[u_eq])
    np.testing.assert_allclose(u1, u2, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match=r'actuators must be finite with shape \(1, %d\)' % m):
        law.compute([x], np.zeros((1, 8)), actuators=[[np.nan] * m])


def test_r_runs_of_the_designed_law_are_each_runs_own(params, rng):
    s = shaping(params, PHYSICAL, integral=True)
    many = HinfController(params, Q_DEFAULT, 0.1, 10.0, shaping=s, runs=3)
    ones = [HinfController(params, Q_DEFAULT, 0.1, 10.0, shaping=s) for _ in range(3)]
    u_eq = equilibrium_input(params)
    for _ in range(15):
        x = rng.normal(scale=0.1, size=(3, 8))
        a = u_eq + rng.normal(scale=0.3, size=(3, 2))
        x_d = np.zeros((3, 8))
        x_d[:, Y] = 0.5
        u, _ = many.compute(x, x_d, actuators=a)
        for r, one in enumerate(ones):
            u_one, _ = one.compute(x[r:r + 1], x_d[r:r + 1], actuators=a[r:r + 1])
            np.testing.assert_allclose(u[r], u_one[0], rtol=0, atol=1e-9)
    lqr = LqrController(params, Q_DEFAULT, 0.1, shaping=s)
    assert lqr.gain.shape == (2, 12)


def test_the_design_motors_need_a_lag_on_every_input(params):
    with pytest.raises(ValueError, match='one per input'):
        ErrorShaping(params, PHYSICAL, motor_time_constants_s=[0.05, 0.0])
    values = dict(load_suite_parameters(PARAMS_FILE).controller, design_lift_time_constant_s=0.05)
    with pytest.raises(ValueError, match='one per input'):
        ErrorShaping.from_parameters(values, params)
    # NMPC and the cascades stay on the 8 states
    both = dict(values, design_torque_time_constant_s=0.02)
    assert ErrorShaping.from_parameters(both, params, augmented=False).n == 8
    assert ErrorShaping.from_parameters(both, params).n == 10


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_the_estimates_effort_carries_the_motors_outputs_as_generalised_forces(params, inputs):
    u = equilibrium_input(params, inputs) + per_input(inputs, 0.7, 0.03)
    phi = 0.2
    effort = actuator_efforts(u, phi, inputs, params)
    if inputs == PHYSICAL:  # the lift along the body axis, turned by the roll
        np.testing.assert_allclose(effort, [-u[0] * np.sin(phi), u[0] * np.cos(phi), 0.0, u[1]], rtol=1e-15)
    else:
        np.testing.assert_allclose(effort, [u[0], u[1] + params.hover_force_n, 0.0, u[2]], rtol=1e-15)
    np.testing.assert_allclose(input_from_efforts(effort, phi, inputs, params), u, rtol=0, atol=1e-12)
    with pytest.raises(CommandError, match='four finite values'):
        input_from_efforts([0.0, np.nan, 0.0, 0.0], phi, inputs, params)


def suite_with_motors(T, design=None, filter_T=None):
    design = T if design is None else design
    filter_T = design if filter_T is None else filter_T
    return load_suite_parameters(PARAMS_FILE).replace(
        sim={'lift_time_constant_s': T, 'torque_time_constant_s': T},
        estimator={'filter_lift_time_constant_s': filter_T, 'filter_torque_time_constant_s': filter_T},
        controller={'design_lift_time_constant_s': design, 'design_torque_time_constant_s': design})


def test_on_72_ms_motors_the_designed_law_settles_where_the_papers_limit_cycles():
    # scenario 2 offline on RotorPy's Crazyflie lag: the paper's law (its margin is 44 ms) swings on
    # in a limit cycle, the law designed for the motors settles at the setpoint
    from uav_payload_core.scenarios import load_scenarios
    from uav_payload_offline.closed_loop import run_closed_loop

    lateral = load_scenarios()[2]
    target = np.array([lateral.setpoints[-1].y_m, lateral.setpoints[-1].z_m])
    swing = {}
    for name, suite in (('paper', suite_with_motors(0.072, design=0.0, filter_T=0.0)),
                        ('designed', suite_with_motors(0.072))):
        result = run_closed_loop(suite, lateral)
        assert not result.failure_reason
        swing[name] = np.abs(result.state[-100:, THETA]).max()
        if name == 'designed':
            assert np.hypot(*(result.state[-1, [Y, Z]] - target)) < 0.02
    # |theta| over the last second (rad): paper 0.27, designed 0.005
    assert swing['paper'] > 0.1 and swing['designed'] < 0.01, swing


@pytest.mark.parametrize('true_lag_s', [0.02, 0.1])
def test_one_design_lag_of_50_ms_holds_true_lags_of_20_to_100_ms(true_lag_s):
    from uav_payload_analysis.margins import hover_loop, spectral_radius
    from uav_payload_core.scenarios import load_scenarios
    from uav_payload_offline.closed_loop import run_closed_loop

    suite = suite_with_motors(true_lag_s, design=0.05)
    assert spectral_radius(hover_loop(suite.controller), 0.0, true_lag_s) < 1.0  # the theory
    lateral = load_scenarios()[2]
    result = run_closed_loop(suite, lateral)
    assert not result.failure_reason
    assert np.abs(result.state[-100:, THETA]).max() < 0.01
    assert np.hypot(*(result.state[-1, [Y, Z]] - [lateral.setpoints[-1].y_m, lateral.setpoints[-1].z_m])) < 0.02


def test_the_matched_lag_margin_of_the_designed_law_is_beyond_150_ms():
    # the paper's law holds 44 ms; designed for the lag it flies, the law holds it to the sweep's end
    from uav_payload_analysis.margins import hover_loop, matched_lag_margin, sampled_lag_margin

    values = load_suite_parameters(PARAMS_FILE).controller
    assert 0.04 < sampled_lag_margin(hover_loop(values)) < 0.05
    assert matched_lag_margin(values) == 0.15
