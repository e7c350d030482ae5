"""The payload learnt in flight (estimator payload_estimation): the filter's mass and length states, a
mass step tracked, a wrong length found from a swing, and what cannot be observed said so."""

import numpy as np
import pytest

from uav_payload_core.config import load_suite_parameters, physical_params
from uav_payload_core.layout import MEASURED_INDEX, PHYSICAL
from uav_payload_core.model import equilibrium_input, jacobians_unchecked, step
from uav_payload_core.scenarios import Scenario, SetpointChange
from uav_payload_estimation.factory import filter_from_parameters
from uav_payload_estimation.hinf_filter import discretise
from uav_payload_estimation.loop import EstimatorLoop

from ..conftest import PARAMS_FILE, assert_filters_alike

TS_NS = 10_000_000
#: with the payload in its state the model's error is the filter's own, so the rates' process noise can
#: be a tenth of the default's (docs/estimation.md): the swing's frequency then tells the length
LEARNING_NOISE = [1e-6, 1e-4] * 4
NOISE_STD = [0.01, 0.01, 0.005, 0.005]


def estimator_values(**changes):
    values = dict(load_suite_parameters(PARAMS_FILE).estimator, payload_estimation=True,
                  process_noise_diag=LEARNING_NOISE)
    return dict(values, **changes)


def test_the_payload_states_fly_the_model_with_the_learnt_mass_and_length(rng):
    values = estimator_values(wind_force_noise_n2_s=0.01, filter_lift_time_constant_s=0.05,
                              filter_torque_time_constant_s=0.02)
    flt = filter_from_parameters(values, [[0.0, 2.0, 0.05, 0.0]])
    assert flt.n == 14 and flt.payload_slice == slice(10, 12) and flt.motor_slice == slice(12, 14)
    params = physical_params(values)
    np.testing.assert_array_equal(flt.x[0, 10:12], [params.m, params.l])  # the model's, to start
    flt.x = flt.x.copy()
    flt.x[0, 10:12] = [0.4, 0.7]
    x0 = flt.x[0].copy()
    u = equilibrium_input(params) + [0.5, 0.01]
    flt.predict([u])
    from dataclasses import replace

    from uav_payload_core.model import Loads

    c = [t / 0.01 * (1 - np.exp(-0.01 / t)) for t in (0.05, 0.02)]
    felt = u + (x0[12:] - u) * c
    learnt = replace(params, m=0.4, l=0.7)
    expected = step(x0[:8], felt, learnt, 0.01, loads=Loads(uav_y_n=x0[8], uav_z_n=x0[9]))
    np.testing.assert_allclose(flt.x[0, :8], expected, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(flt.x[0, 8:12], x0[8:12])  # random walks stay where they are

    # the covariance's transition against differences of the prediction map, the payload's columns
    # included: P- = Ad P Ad' + Q for a P of every state
    def moved(z):
        f = filter_from_parameters(values, [[0.0, 2.0, 0.05, 0.0]])
        f.x = z[None, :]
        f.predict([u])
        return f.x[0]

    h = 1e-6
    Ad = np.column_stack([(moved(x0 + h * e) - moved(x0 - h * e)) / (2 * h) for e in np.eye(len(x0))])
    G = rng.normal(size=(14, 14))
    P = G @ G.T / 14 + np.eye(14)
    f = filter_from_parameters(values, [[0.0, 2.0, 0.05, 0.0]])
    f.x, f.P = x0[None, :], P[None, :, :]
    f.predict([u])
    np.testing.assert_allclose(f.P_prior[0], Ad @ P @ Ad.T + f.Q, rtol=0, atol=1e-4)


def test_r_runs_of_payload_states_are_each_runs_own(rng):
    values = estimator_values()
    starts = rng.normal(scale=0.05, size=(3, 4)) + [0.0, 2.0, 0.0, 0.0]
    many = filter_from_parameters(values, starts)
    ones = [filter_from_parameters(values, starts[r:r + 1]) for r in range(3)]
    u_eq = equilibrium_input(physical_params(values))
    assert_filters_alike(many, ones, [(u_eq + rng.normal(scale=[0.5, 0.02], size=(3, 2)),
                                       starts + rng.normal(scale=0.02, size=(3, 4))) for _ in range(30)])


def hover(duration_s):
    return Scenario(90, 'hover', 'hold at (0, 2)', duration_s, (0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0),
                    (SetpointChange(0.0, 0.0, 2.0),))


@pytest.mark.parametrize('sensor_suite', ['paper', 'vehicle_imu'])
@pytest.mark.parametrize('ratio', [1.3, 0.7])
def test_a_mass_step_of_30_percent_is_learnt_within_5_percent_in_5_s(sensor_suite, ratio):
    # the sim picks up (or drops) 30 % of its payload at t = 3 s while it hovers; the controller keeps
    # its model (integral action holds the height)
    from uav_payload_offline.closed_loop import run_closed_loop

    suite = load_suite_parameters(PARAMS_FILE)
    mass = physical_params(suite.sim).m * ratio
    suite = suite.replace(sim={'payload_mass_step_kg': mass, 'payload_mass_step_time_s': 3.0},
                          estimator={'payload_estimation': True, 'process_noise_diag': LEARNING_NOISE},
                          controller={'integral_action': True}, sensor_suite=sensor_suite)
    result = run_closed_loop(suite, hover(12.0))
    assert not result.failure_reason
    error = np.abs(result.payload_estimate[:, 0] / mass - 1.0)
    after = result.t >= 3.0 + 5.0
    # within 5 % from 2.2 and 3.0 s after the step (paper), 0.1 s (vehicle_imu); the largest error from 5 s
    # after it to the end (%): paper 1.6 (1.3x) and 2.7 (0.7x), vehicle_imu 1.7 and 2.9
    assert error[after].max() < 0.05, error[after].max()
    assert result.payload_observed[after, 0].all()  # and the estimator says it sees the mass


@pytest.mark.parametrize('length_m', [0.6, 1.0])
def test_a_length_25_percent_wrong_is_found_within_3_percent_after_5_s_of_a_01_rad_swing(rng, length_m):
    # the filter's model says the link is 0.6 or 1.0 m (the plant's is 0.8) and the payload swings 0.1 rad
    # under a hovering thrust; the swing's frequency tells the length
    values = estimator_values(l=length_m)
    truth = physical_params(load_suite_parameters(PARAMS_FILE).sim)
    loop = EstimatorLoop(values, wait_for_command=True)
    x, u = np.array([0.0, 0.0, 2.0, 0.0, 0.1, 0.0, 0.0, 0.0]), equilibrium_input(truth)
    for k in range(501):
        (estimate,) = loop.on_measurement((x[list(MEASURED_INDEX)] + rng.normal(scale=NOISE_STD))[None, :],
                                          k * TS_NS)
        loop.on_command(u[None, :], k * TS_NS)
        x = step(x, u, truth, 0.01)
    learnt = estimate.payload
    assert abs(learnt.value[0, 1] / truth.l - 1.0) < 0.03, learnt.value
    assert learnt.observed[0].all(), learnt.std


def test_a_still_payload_leaves_the_length_unobserved_and_a_slack_link_both(rng):
    values = estimator_values()
    params = physical_params(values)
    u = equilibrium_input(params)
    loop = EstimatorLoop(values, wait_for_command=True)
    x = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    for k in range(300):  # 3 s hanging still: the mass shows in the hover, the length in nothing
        (estimate,) = loop.on_measurement((x[list(MEASURED_INDEX)] + rng.normal(scale=NOISE_STD))[None, :],
                                          k * TS_NS)
        loop.on_command(u[None, :], k * TS_NS)
    assert estimate.payload.observed[0].tolist() == [True, False]
    # the length's std is its prior's, grown by its random walk: the measurements said nothing of it
    assert estimate.payload.std[0, 1] > 0.9 * values['payload_initial_std'][1]
    # no thrust: UAV and payload fall together and the link carries nothing
    for k in range(300, 320):
        x = step(x, np.zeros(2), params, 0.01)
        loop.on_command(np.zeros((1, 2)), (k - 1) * TS_NS)
        (estimate,) = loop.on_measurement((x[list(MEASURED_INDEX)] + rng.normal(scale=NOISE_STD))[None, :],
                                          k * TS_NS)
    assert estimate.payload.observed[0].tolist() == [False, False]


def test_the_learnt_payload_is_recorded_and_analysed(tmp_path):
    from uav_payload_analysis.analysis import analyse_bag, format_tables
    from uav_payload_core.bagread import read_suite_topics
    import yaml

    from uav_payload_core.config import load_yaml, merge_node_overrides
    from uav_payload_offline.closed_loop import run_closed_loop, write_run_bag

    changes = {'sim_node': {'payload_mass_step_kg': 0.39, 'payload_mass_step_time_s': 2.0},
               'estimator_node': {'payload_estimation': True, 'process_noise_diag': LEARNING_NOISE},
               'controller_node': {'integral_action': True}}
    text = yaml.safe_dump(merge_node_overrides(load_yaml(PARAMS_FILE), changes), sort_keys=False)
    (tmp_path / 'params.yaml').write_text(text)
    result = run_closed_loop(load_suite_parameters(tmp_path / 'params.yaml'), hover(8.0))
    bag = tmp_path / 'bag'
    write_run_bag(result, bag, text)
    series = read_suite_topics(bag)['payload_estimate']
    np.testing.assert_allclose(series.mass_kg, result.payload_estimate[:, 0], rtol=1e-12)
    np.testing.assert_allclose(series.length_m, result.payload_estimate[:, 1], rtol=1e-12)
    payload = analyse_bag(bag)['payload']
    assert payload['true_mass_kg'] == 0.39 and abs(payload['mass_error_share']) < 0.05
    assert payload['payload_mass_observed'] and not payload['cable_length_observed']
    assert payload['cable_length_observed_share'] == 0.0
    line = next(x for x in format_tables(analyse_bag(bag)).splitlines() if x.startswith('payload learnt'))
    assert 'not at the end (no swing, or a slack link)' in line and 'true 0.390' in line
