"""Force compensation (controller force_compensation): the law's reference takes the force on the UAV the
filter estimates beyond its model (its wind states)."""

import dataclasses

import numpy as np
import pytest

from uav_payload_control.factory import controller_from_parameters
from uav_payload_control.force_compensation import FORCE_SHARE_LIMIT, ForcePrediction, bounded_force, check_law, \
    compensate_force
from uav_payload_core.config import load_suite_parameters, physical_params
from uav_payload_core.layout import PHYSICAL, VIRTUAL, Y, Z
from uav_payload_core.model import Loads, equilibrium_input, state_derivative

from ..conftest import PARAMS_FILE

SUITE = load_suite_parameters(PARAMS_FILE)
PARAMS = physical_params(SUITE.controller)


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_the_compensated_reference_flies_the_same_motion_in_the_force(inputs):
    # any reference state and feedforward: with the force w on the UAV, the compensated pair gives every
    # rate the uncompensated one gives without it (the UAV's world force is the same; the roll and its
    # torque are the reference's own), so the motion the reference plans is flown exactly
    rng = np.random.default_rng(7)
    for _ in range(20):
        x_d = rng.normal(0.0, [1.0, 0.5, 1.0, 0.5, 0.3, 0.5, 0.2, 0.5])
        u_d = equilibrium_input(PARAMS, inputs) + rng.normal(0.0, 0.5, len(equilibrium_input(PARAMS, inputs)))
        w = rng.normal(0.0, 0.8, 2)
        x_c, u_c = compensate_force(x_d[None, :], u_d[None, :], w[None, :], PARAMS, inputs)
        with_force = state_derivative(x_c[0], u_c[0], PARAMS, inputs, Loads(uav_y_n=w[0], uav_z_n=w[1]))
        np.testing.assert_allclose(with_force, state_derivative(x_d, u_d, PARAMS, inputs), atol=1e-12)
        np.testing.assert_array_equal(np.delete(x_c[0], 6), np.delete(x_d, 6))  # only the roll moves


def test_at_rest_in_a_side_wind_the_vehicle_leans_into_it():
    w = np.array([[0.5, 0.0]])  # N, to +y
    x_c, u_c = compensate_force(np.zeros((1, 8)), equilibrium_input(PARAMS)[None, :], w, PARAMS, PHYSICAL)
    # the lift's horizontal part -f sin(phi) pushes -0.5 N: a positive roll, the lift the weight and the wind
    assert x_c[0, 6] == pytest.approx(np.arctan2(0.5, PARAMS.hover_force_n), rel=1e-12)
    assert u_c[0, 0] == pytest.approx(np.hypot(0.5, PARAMS.hover_force_n), rel=1e-12)


def test_a_wild_or_broken_estimate_is_bounded():
    limit = FORCE_SHARE_LIMIT * PARAMS.hover_force_n
    w = bounded_force([[100.0, 0.0], [np.nan, 1.0], [0.3, -0.2]], PARAMS)
    np.testing.assert_allclose(w, [[limit, 0.0], [0.0, 0.0], [0.3, -0.2]], rtol=1e-12)


def test_a_law_without_a_reference_operating_point_is_refused():
    with pytest.raises(ValueError, match='force_compensation is for hinf and lqr'):
        check_law(controller_from_parameters(dict(SUITE.controller, controller_type='geometric')))


def test_in_a_side_wind_the_compensating_law_holds_the_setpoint_without_integral_action():
    # a 0.6 N wind the law is not told of: the paper's law ends pushed off the setpoint until its error
    # makes the lean; with the filter's wind states and the force compensation it holds it, and the
    # force estimate, recorded in the bag, reads back as the wind
    from uav_payload_core.scenarios import load_scenarios
    from uav_payload_offline.closed_loop import run_closed_loop

    scenario = load_scenarios()[2]
    last = scenario.setpoints[-1]
    ends = {}
    for compensated in (False, True):
        suite = SUITE.replace(sim={'wind_force_n': [0.6, 0.0]},
                              estimator={'wind_force_noise_n2_s': 0.01 if compensated else 0.0},
                              controller={'force_compensation': compensated})
        result = run_closed_loop(suite, scenario)
        assert not result.failure_reason
        ends[compensated] = np.hypot(result.state[-1, Y] - last.y_m, result.state[-1, Z] - last.z_m)
    # end errors: 18.5 cm uncompensated, 0.4 cm compensated
    assert ends[False] > 0.05 and ends[True] < 0.01, ends
    np.testing.assert_allclose(result.force_estimate[-100:].mean(axis=0), [0.6, 0.0], atol=0.03)


def test_the_force_estimate_is_recorded_and_read_back(tmp_path):
    from uav_payload_core.bagread import read_suite_topics
    from uav_payload_core.scenarios import load_scenarios
    from uav_payload_offline.closed_loop import run_closed_loop, write_run_bag

    scenario = dataclasses.replace(load_scenarios()[1], duration_s=6.0)
    suite = SUITE.replace(sim={'wind_force_n': [0.4, -0.2]}, estimator={'wind_force_noise_n2_s': 0.01},
                          controller={'force_compensation': True})
    result = run_closed_loop(suite, scenario)
    write_run_bag(result, tmp_path / 'bag')
    topics = read_suite_topics(tmp_path / 'bag')
    series = topics['force_estimate']
    assert len(series.stamp_s) == len(result.t) and set(series.frame_id) == {'world'}
    np.testing.assert_allclose(series.wrench[:, :2], result.force_estimate, atol=1e-12)
    # the analysis summarises it beside the sim's wind: over the last second it reads as the wind
    from uav_payload_analysis.analysis import analyse_topics, format_tables

    report = analyse_topics(topics, suite=suite)
    force = report['force_estimate']
    assert (force['sim_wind_y_n'], force['sim_wind_z_n']) == (0.4, -0.2) and force['messages'] == len(result.t)
    last = series.stamp_s >= series.stamp_s[-1] - 1.0
    np.testing.assert_allclose([force['last_second_mean_y_n'], force['last_second_mean_z_n']],
                               result.force_estimate[last].mean(axis=0), atol=1e-12)
    np.testing.assert_allclose([force['last_second_mean_y_n'], force['last_second_mean_z_n']], [0.4, -0.2], atol=0.05)
    assert 'force estimate (beyond the filter' in format_tables(report)


def test_the_prediction_carries_a_ramp_ahead_by_its_lead_and_a_steady_force_as_it_is():
    # a force rising at 0.5 N/s (y) and falling at 0.2 N/s (z): once the rate's low-pass has settled the
    # prediction is the force lead_s later; a steady force is taken as it is; a repeated step keeps the rate
    prediction = ForcePrediction(0.3, 0.05)
    rate = np.array([0.5, -0.2])
    for k in range(200):
        t_s = 0.01 * k
        ahead = prediction.update((rate * t_s)[None, :], int(round(t_s * 1e9)))
    np.testing.assert_allclose(ahead[0], rate * (t_s + 0.3), rtol=1e-9)
    np.testing.assert_allclose(prediction.update((rate * t_s)[None, :], int(round(t_s * 1e9)))[0], rate * (t_s + 0.3),
                               rtol=1e-9)
    steady = ForcePrediction(0.3, 0.05)
    for k in range(200):
        ahead = steady.update([[0.4, -0.1]], k * 10_000_000)
    np.testing.assert_allclose(ahead, [[0.4, -0.1]], atol=1e-15)
    with pytest.raises(ValueError, match='lead_s'):
        ForcePrediction(-0.1, 0.2)
    with pytest.raises(ValueError, match='rate_time_constant_s'):
        ForcePrediction(0.1, 0.0)


#: make test flies the lateral moves and the 4 m step (the largest swing); make test-full all six
HARD_SCENARIOS = [pytest.param(n, marks=() if n in (2, 5) else pytest.mark.slow) for n in range(1, 7)]


@pytest.mark.parametrize('number', HARD_SCENARIOS)
def test_the_hard_case_holds_within_2_cm_over_the_last_second_and_the_swing_below_0_05_rad(number):
    # 72 ms motors, a 50 ms link with 10 ms jitter (compensated over its mean), a 0.3 N side gust and the
    # vehicle_imu sensors; the law designed for the motors, with integral action, compensating the gust
    # the filter finds, predicted 0.2 s ahead, the filter trusting the model between the fixes
    # (docs/margins.md). Mean errors over the last second here: 0.52-1.16 cm (5.9-6.6 cm without the force
    # compensation, with the default Q), swing 0.030-0.048 rad
    from uav_payload_core.layout import THETA
    from uav_payload_core.scenarios import load_scenarios
    from uav_payload_offline.closed_loop import run_closed_loop

    suite = SUITE.replace(sensor_suite='vehicle_imu', sim=HARD_CASE['sim'], estimator=HARD_CASE['estimator'],
                          controller=HARD_CASE['controller'])
    scenario = load_scenarios()[number]
    result = run_closed_loop(suite, scenario)
    assert not result.failure_reason
    last_second = result.t > result.t[-1] - 1.0
    target = scenario.setpoints[-1]
    error = np.hypot(result.state[last_second, Y] - target.y_m, result.state[last_second, Z] - target.z_m)
    assert error.mean() < 0.02 and np.abs(result.state[last_second, THETA]).max() < 0.05, error.mean()


MOTORS_S = 0.072
#: the hard case's settings (config/campaign_hard.yaml flies them over 200 draws of the plant)
HARD_CASE = {
    'sim': {'lift_time_constant_s': MOTORS_S, 'torque_time_constant_s': MOTORS_S, 'command_delay_s': 0.05,
            'command_delay_jitter_s': 0.01, 'gust_amplitude_n': [0.3, 0.0]},
    'estimator': {'filter_lift_time_constant_s': MOTORS_S, 'filter_torque_time_constant_s': MOTORS_S,
                  'wind_force_noise_n2_s': 10.0,
                  'process_noise_diag': [1e-6, 1e-5, 1e-6, 1e-5, 1e-6, 1e-4, 1e-6, 1e-4]},
    'controller': {'design_lift_time_constant_s': MOTORS_S, 'design_torque_time_constant_s': MOTORS_S,
                   'delay_compensation_s': 0.055, 'integral_action': True, 'force_compensation': True,
                   'force_lead_s': 0.2, 'Q_diag': [30.0, 1.0, 30.0, 1.0, 1.0, 15.0, 1.0, 1.0], 'r': 0.3},
}


def test_the_delay_prediction_of_a_vehicle_leaning_into_a_steady_wind_keeps_it_at_rest():
    # at rest in a 0.3 N side wind, leaning into it: predicted over a 55 ms link with the force, the
    # vehicle stays where it is; predicted without, it would be seen to accelerate against the wind (the
    # law's answer to that velocity held it 1.6 cm off the setpoint)
    from uav_payload_control.prediction import DelayCompensation

    w = np.array([[0.3, 0.0]])
    x_c, u_c = compensate_force(np.zeros((1, 8)), equilibrium_input(PARAMS)[None, :], w, PARAMS, PHYSICAL)
    prediction = DelayCompensation(PARAMS, PHYSICAL, 0.01, 0.055, u_c)
    np.testing.assert_allclose(prediction.predict(x_c, uav_force_n=w), x_c, atol=1e-12)
    drift = prediction.predict(x_c) - x_c
    assert abs(drift[0, 1]) > 0.01  # m/s: the lean's push, 0.3 N / 1.3 kg over 55 ms
