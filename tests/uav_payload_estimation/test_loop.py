"""The estimator's sequencing without processes: which command, how many predictions, repeated,
late, waiting and missing measurements, restarts. Checked against the filter driven by hand."""

import numpy as np
import pytest

from uav_payload_core.config import load_suite_parameters, physical_params
from uav_payload_core.layout import MEASURED_INDEX, PHIDOT, THETA
from uav_payload_core.model import equilibrium_input
from uav_payload_estimation.factory import filter_from_parameters
from uav_payload_estimation.loop import EstimatorLoop, StampError

from ..conftest import PARAMS_FILE

TS_NS = 10_000_000


@pytest.fixture
def values():
    values = dict(load_suite_parameters(PARAMS_FILE).estimator)
    values['warmup_steps'] = 0  # the sequencing step for step; the warm-up has its own test
    return values


def measurements(rng, n):
    """n steps' measurements of the one run, (1, 4) each."""
    return [np.array([[0.01 * k, 1.0 + 0.002 * k, 0.0, 0.0]]) + 0.005 * rng.standard_normal((1, 4)) for k in range(n)]


def commands(n):
    """n steps' inputs of the one run, (1, 2) each."""
    return [np.array([[12.75 + 0.01 * k, 0.001 * k]]) for k in range(n)]


def by_hand(values, ys, us, steps_between=None):
    """The filter driven directly: the first update, then predict (n times) and update."""
    f = filter_from_parameters(values, ys[0])
    f.update(ys[0])
    out = [f.x.copy()]
    for k in range(1, len(ys)):
        for _ in range((steps_between or [1] * len(ys))[k]):
            f.predict(us[k - 1])
        f.update(ys[k])
        out.append(f.x.copy())
    return out


def test_in_order_steps_are_the_filter_step_for_step(values, rng):
    ys, us = measurements(rng, 50), commands(50)
    loop = EstimatorLoop(values, wait_for_command=True)
    got = []
    for k, (y, u) in enumerate(zip(ys, us)):
        (est,) = loop.on_measurement(y, k * TS_NS)
        assert est.stamp_ns == k * TS_NS
        got.append(est.x)
        assert loop.on_command(u, k * TS_NS) == []
    np.testing.assert_array_equal(np.array(got), np.array(by_hand(values, ys, us)))


def test_a_measurement_waits_for_the_command_of_the_step_before(values, rng):
    ys, us = measurements(rng, 3), commands(3)
    loop = EstimatorLoop(values, wait_for_command=True)
    loop.on_measurement(ys[0], 0)
    assert loop.on_measurement(ys[1], TS_NS) == [] and loop.waiting  # the command of step 0 is late
    (est,) = loop.on_command(us[0], 0)
    assert not loop.waiting and est.stamp_ns == TS_NS
    np.testing.assert_array_equal(est.x, by_hand(values, ys[:2], us)[1])
    # in real time it does not wait: it predicts with the latest command it has (the equilibrium input)
    rt = EstimatorLoop(values, wait_for_command=False)
    rt.on_measurement(ys[0], 0)
    (est,) = rt.on_measurement(ys[1], TS_NS)
    hover = equilibrium_input(physical_params(values), 'physical')[None, :]
    np.testing.assert_array_equal(est.x, by_hand(values, ys[:2], [hover])[1])


def test_a_repeated_step_gets_the_same_answer_and_an_older_one_is_refused(values, rng):
    ys = measurements(rng, 3)
    loop = EstimatorLoop(values, wait_for_command=False)
    loop.on_measurement(ys[0], 0)
    (first,) = loop.on_measurement(ys[1], TS_NS)
    (again,) = loop.on_measurement(ys[2], TS_NS)  # a lockstep re-send of the same step
    np.testing.assert_array_equal(first.x, again.x)
    with pytest.raises(StampError, match='backwards'):
        loop.on_measurement(ys[2], 0)


def test_missing_measurements_are_predicted_through_and_redone_when_the_next_comes(values, rng):
    ys, us = measurements(rng, 2), commands(2)
    loop = EstimatorLoop(values, wait_for_command=False)
    loop.on_measurement(ys[0], 0, clock_ns=0)
    loop.on_command(us[0], 0)
    assert loop.tick(clock_ns=TS_NS) is None  # not late yet
    predicted = [loop.tick(clock_ns=k * 20_000_000) for k in (1, 2, 3)]
    assert [p.stamp_ns for p in predicted] == [TS_NS, 2 * TS_NS, 3 * TS_NS]
    assert loop.predicted_without_measurement == 3
    # the measurement of step 4: four predictions from the last update, as if none had been made
    (est,) = loop.on_measurement(ys[1], 4 * TS_NS, clock_ns=90_000_000)
    np.testing.assert_array_equal(est.x, by_hand(values, ys, us, [0, 4])[1])
    assert loop.gap_steps == 3 and loop.predicted_without_measurement == 0
    assert loop.tick(clock_ns=90_000_000, on_time=False) is None  # a stall of our own says nothing


def test_predictions_fly_the_controllers_commands_newer_than_the_applied_input(values, rng):
    # the plant stalls: no measurement, no applied input; the controller answers each predicted estimate
    ys = measurements(rng, 1)
    applied, sent = np.array([[12.75, 0.1]]), [np.array([[12.75, -0.05 * k]]) for k in range(4)]
    loop = EstimatorLoop(values, wait_for_command=False)
    loop.on_measurement(ys[0], 0, clock_ns=0)
    loop.on_command(applied, 0)
    loop.on_command_sent(sent[0], 0)  # as old as the applied input: the applied one wins
    f = filter_from_parameters(values, ys[0])
    f.update(ys[0])
    first = loop.tick(clock_ns=20_000_000)
    f.predict(applied)
    np.testing.assert_array_equal(first.x, f.x)
    for k in (1, 2, 3):
        loop.on_command_sent(sent[k], k * TS_NS)
        estimate = loop.tick(clock_ns=(k + 1) * 20_000_000)
        f.predict(sent[k])
        np.testing.assert_array_equal(estimate.x, f.x)
    # the held applied input would have predicted another roll rate
    held = filter_from_parameters(values, ys[0])
    held.update(ys[0])
    for _ in range(4):
        held.predict(applied)
    assert abs(held.x[0, PHIDOT] - f.x[0, PHIDOT]) > 0.1


def test_the_prediction_limit_withholds_the_estimate_and_a_longer_gap_restarts_the_filter(values, rng):
    values['max_prediction_steps'] = 5
    ys = measurements(rng, 2)
    loop = EstimatorLoop(values, wait_for_command=False)
    loop.on_measurement(ys[0], 0, clock_ns=0)
    out = [loop.tick(clock_ns=k * 20_000_000) for k in range(1, 20)]
    assert sum(e is not None for e in out) == 5 and loop.withheld
    (est,) = loop.on_measurement(ys[1], 100 * TS_NS, clock_ns=10**9)
    assert loop.restarts == 1 and not loop.withheld
    fresh = filter_from_parameters(values, ys[1])
    fresh.update(ys[1])
    np.testing.assert_array_equal(est.x, fresh.x)


def test_a_fresh_or_restarted_filter_warms_up_in_real_time_only(values, rng):
    values['warmup_steps'] = 5
    values['max_prediction_steps'] = 3
    ys = measurements(rng, 30)
    rt = EstimatorLoop(values, wait_for_command=False)
    out = [rt.on_measurement(y, k * TS_NS, clock_ns=k * TS_NS) for k, y in enumerate(ys[:10])]
    assert [len(o) for o in out] == [0] * 5 + [1] * 5  # the 6th measurement's estimate is the first out
    assert rt.tick(clock_ns=11 * TS_NS) is not None  # warm: it predicts through a gap
    # a gap beyond the prediction limit restarts the filter, which warms up again
    later = [rt.on_measurement(y, (100 + k) * TS_NS, clock_ns=(100 + k) * TS_NS) for k, y in enumerate(ys[10:20])]
    assert rt.restarts == 1 and [len(o) for o in later] == [0] * 5 + [1] * 5
    # the warm-up only withholds: the first estimate out is what a loop without one gives at that step
    values_now = dict(values, warmup_steps=0)
    plain = EstimatorLoop(values_now, wait_for_command=False)
    plain_out = [plain.on_measurement(y, k * TS_NS, clock_ns=k * TS_NS) for k, y in enumerate(ys[:10])]
    np.testing.assert_array_equal(out[5][0].x, plain_out[5][0].x)
    # simulated time: every step is answered at once (the sim waits for each step's command)
    lockstep = EstimatorLoop(values, wait_for_command=True)
    assert len(lockstep.on_measurement(ys[0], 0)) == 1


def test_a_late_measurement_corrects_the_estimate_and_carries_it_forward(values, rng):
    ys, us = measurements(rng, 2), commands(2)
    loop = EstimatorLoop(values, wait_for_command=False)
    loop.on_measurement(ys[0], 0, clock_ns=0)
    loop.on_command(us[0], 0)
    loop.tick(clock_ns=20_000_000)
    loop.tick(clock_ns=40_000_000)  # estimates of steps 1 and 2 are out by prediction
    assert loop.on_measurement(ys[1], TS_NS, clock_ns=45_000_000) == []  # step 1 arrives late
    f = filter_from_parameters(values, ys[0])
    f.update(ys[0])
    f.predict(us[0])
    f.update(ys[1])
    f.predict(us[0])
    np.testing.assert_array_equal(loop.filter.x, f.x)
    assert loop.predicted_without_measurement == 1


def test_resync_continues_from_a_given_estimate(values, rng):
    ys, us = measurements(rng, 2), commands(2)
    loop = EstimatorLoop(values, wait_for_command=False)
    with pytest.raises(ValueError, match='running filter'):
        loop.resync(np.zeros(8), 0)
    loop.on_measurement(ys[0], 0)
    x = loop.filter.x + 0.01
    loop.resync(x, 0)
    loop.on_command(us[0], 0)
    (est,) = loop.on_measurement(ys[1], TS_NS)
    f = filter_from_parameters(values, ys[0])
    f.update(ys[0])
    f.x = x
    f.predict(us[0])
    f.update(ys[1])
    np.testing.assert_array_equal(est.x, f.x)


def test_new_noise_levels_apply_and_a_bad_combination_changes_nothing(values, rng):
    loop = EstimatorLoop(values, wait_for_command=False)
    loop.on_measurement(measurements(rng, 1)[0], 0)
    changed = dict(values, measurement_noise_std=[0.02, 0.02, 0.01, 0.01])
    loop.configure(changed)
    np.testing.assert_allclose(np.diag(loop.filter.R), [4e-4, 4e-4, 1e-4, 1e-4])
    with pytest.raises(ValueError):
        loop.configure(dict(values, process_noise_diag=[0.0] * 8))
    np.testing.assert_allclose(np.diag(loop.filter.R), [4e-4, 4e-4, 1e-4, 1e-4])


# the multi-rate path: a sensor suite's samples of any channels, some of them late

def gnss_values(values):
    return dict(values, sensor_suite='payload_gnss')


def test_a_suites_step_sample_gives_its_estimate_and_a_late_one_none(values):
    loop = EstimatorLoop(gnss_values(values), wait_for_command=True)
    u = equilibrium_input(physical_params(values), values['inputs'])[None, :]
    first = loop.on_sample(('y', 'z', 'phi', 'payload_y', 'payload_z'), [0.0, 1.0, 0.0, 0.0, 0.2], 0)
    assert [e.stamp_ns for e in first] == [0]
    for k in range(1, 8):
        loop.on_command(u, (k - 1) * TS_NS)
        (estimate,) = loop.on_sample(('y', 'z', 'phi'), [0.0, 1.0, 0.0], k * TS_NS)
        assert estimate.stamp_ns == k * TS_NS
    before = loop.filter.x.copy()
    assert loop.on_sample(('payload_y', 'payload_z'), [0.05, 0.2], 2 * TS_NS) == []  # 50 ms late
    assert not np.array_equal(loop.filter.x, before)  # carried to step 7 with the late fix
    assert loop.fusion.samples_at(2 * TS_NS) == {'y': 0.0, 'z': 1.0, 'phi': 0.0, 'payload_y': 0.05, 'payload_z': 0.2}
    # a lockstep re-send of step 7 gives step 7's estimate again; an empty sample is a step's tick
    (again,) = loop.on_sample(('y', 'z', 'phi'), [0.0, 1.0, 0.0], 7 * TS_NS)
    np.testing.assert_array_equal(again.x, loop.filter.x)
    loop.on_command(u, 7 * TS_NS)
    (tick,) = loop.on_sample((), [], 8 * TS_NS)
    assert tick.stamp_ns == 8 * TS_NS
    with pytest.raises(StampError):
        loop.on_sample(('payload_y',), [0.0], -5 * TS_NS)  # older than the history
    assert loop.refused_samples == 1


def test_a_suites_sample_waits_for_the_command_of_the_step_before(values):
    loop = EstimatorLoop(gnss_values(values), wait_for_command=True)
    u = equilibrium_input(physical_params(values), values['inputs'])[None, :]
    loop.on_sample(('y', 'z', 'phi'), [0.0, 1.0, 0.0], 0)
    assert loop.on_sample(('y', 'z', 'phi'), [0.0, 1.0, 0.0], TS_NS) == []  # step 0's command not yet here
    assert loop.waiting
    (released,) = loop.on_command(u + np.array([1.0, 0.0]), 0)
    assert released.stamp_ns == TS_NS
    assert loop.fusion._steps[-2].u_next == (u + np.array([1.0, 0.0]))[0].tolist()


def test_the_paper_suite_through_on_sample_is_on_measurement(values):
    # the encoder suite reads y, z, theta, phi every step, theta with its own std of 0.002 rad: with the
    # paper's theta std set to that, the multi-rate path is the paper's to rounding
    values = dict(values, measurement_noise_std=[0.01, 0.01, 0.002, 0.005])
    rng = np.random.default_rng(4)
    ys, us = measurements(rng, 30), commands(30)
    paper = EstimatorLoop(values, wait_for_command=True)
    named = EstimatorLoop(dict(values, sensor_suite='encoder'), wait_for_command=True)
    for k, y in enumerate(ys):
        if k:
            paper.on_command(us[k - 1], (k - 1) * TS_NS)
            named.on_command(us[k - 1], (k - 1) * TS_NS)
        (a,) = paper.on_measurement(y, k * TS_NS)
        (b,) = named.on_sample(('y', 'z', 'theta', 'phi'), y[0], k * TS_NS)
        np.testing.assert_allclose(b.x, a.x, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match='run by run'):
        EstimatorLoop(dict(values, sensor_suite='camera'), wait_for_command=True, runs=3)
    with pytest.raises(ValueError, match='multi-rate'):
        paper.on_sample(('y',), [0.0], 40 * TS_NS)


def test_a_filter_that_models_the_motors_is_the_filter_with_motor_states_and_a_resent_step_counts_once(values, rng):
    T = (0.06, 0.03)  # lift, torque
    modelled = dict(values, filter_lift_time_constant_s=T[0], filter_torque_time_constant_s=T[1])
    loop = EstimatorLoop(modelled, wait_for_command=True)
    ys, us = measurements(rng, 20), [np.array([[16.0, 0.2]])] * 20  # a step in both inputs
    out = []
    for k, (y, u) in enumerate(zip(ys, us)):
        (est,) = loop.on_measurement(y, k * TS_NS)
        out.append((est.x.copy(), est.actuators.copy()))
        loop.on_command(u, k * TS_NS)
        if k == 5:
            loop.on_command(u, k * TS_NS)  # a lockstep re-send of step 5: the motors do not move twice
        np.testing.assert_array_equal(loop.u, u)  # the filter is told the command; its motors lag it
    hand = filter_from_parameters(modelled, ys[0])
    assert hand.n == 10 and hand.motor_slice == slice(8, 10)
    u_eq = equilibrium_input(physical_params(values), values['inputs'])
    np.testing.assert_array_equal(hand.x[:, 8:], [u_eq])  # the motors start at hover
    for k, y in enumerate(ys):
        if k:
            hand.predict(us[k - 1])
        hand.update(y)
        np.testing.assert_allclose(out[k][0], hand.x[:, :8], rtol=0, atol=1e-12)
        np.testing.assert_allclose(out[k][1], hand.x[:, 8:], rtol=0, atol=1e-12)
    # the lift's estimate goes from hover towards the command as a 60 ms lag does (the position
    # measurements correct it only a little over 0.2 s of noise)
    lift = [a[0, 0] for _, a in out]
    assert lift[0] == u_eq[0] and 14.5 < lift[-1] < 16.0
    # and without the model the filter has the 8 states and the estimate no motors
    plain = EstimatorLoop(values, wait_for_command=True)
    (est,) = plain.on_measurement(ys[0], 0)
    assert est.actuators is None and plain.filter.n == 8


def test_with_the_motors_modelled_the_filter_follows_a_lagging_plant_more_closely(values):
    from uav_payload_core.scenarios import load_scenarios
    from uav_payload_offline.closed_loop import run_closed_loop

    suite = load_suite_parameters(PARAMS_FILE)
    lateral = load_scenarios()[2]
    errors = {}
    for modelled in (False, True):
        s = suite.replace(sim={'lift_time_constant_s': 0.03, 'torque_time_constant_s': 0.03},
                          estimator={'filter_lift_time_constant_s': 0.03, 'filter_torque_time_constant_s': 0.03}
                          if modelled else None)
        result = run_closed_loop(s, lateral)
        assert not result.failure_reason
        # the roll rate: where a torque that acts late shows first
        errors[modelled] = np.sqrt(np.mean((result.estimate[:, PHIDOT] - result.state[:, PHIDOT]) ** 2))
    assert errors[True] < 0.8 * errors[False]


@pytest.mark.parametrize('sensor_suite', ['paper', 'vehicle_imu'])
def test_with_wind_states_a_smooth_filter_follows_the_velocities_in_a_wind(values, sensor_suite):
    # a 0.8 N wind on the UAV the filter is not told of, through the paper's sensors and through the
    # accelerometer's multi-rate path (its reading carries the force). A filter that trusts its model
    # (a thirtieth of the default process noise) lags the drift the wind makes, unless the wind is in
    # its state; the default filter follows it by trusting the model less, so it is noisier.
    from uav_payload_core.layout import YDOT
    from uav_payload_core.scenarios import load_scenarios
    from uav_payload_offline.closed_loop import run_closed_loop

    suite = load_suite_parameters(PARAMS_FILE)
    suite = type(suite)(*(dict(v, sensor_suite=sensor_suite) for v in (suite.sim, suite.estimator, suite.controller)))
    lateral = load_scenarios()[2]
    smooth = [v / 30.0 for v in suite.estimator['process_noise_diag']]
    errors = {}
    for name, estimator in (('default', {}), ('smooth', {'process_noise_diag': smooth}),
                            ('smooth with wind', {'process_noise_diag': smooth, 'wind_force_noise_n2_s': 0.01})):
        s = suite.replace(sim={'wind_force_n': [0.8, 0.0]}, controller={'integral_action': True}, estimator=estimator)
        result = run_closed_loop(s, lateral)
        assert not result.failure_reason
        assert result.estimate.shape[1] == 8  # the force stays in the filter: the estimate is the 8 states
        half = len(result.t) // 2
        errors[name] = np.sqrt(np.mean((result.estimate[half:, YDOT] - result.state[half:, YDOT]) ** 2))
    # ydot RMS (m/s): paper 0.076, 0.146, 0.014; vehicle_imu 0.064, 0.050, 0.019
    assert errors['smooth with wind'] < 0.5 * min(errors['default'], errors['smooth'])


def test_resync_keeps_the_force_estimate(values, rng):
    values = dict(values, wind_force_noise_n2_s=0.01)
    ys, us = measurements(rng, 3), commands(3)
    loop = EstimatorLoop(values, wait_for_command=True)
    for k in range(2):
        loop.on_measurement(ys[k], k * TS_NS)
        loop.on_command(us[k], k * TS_NS)
    force = loop.wind_force_estimate_n.copy()
    assert loop.filter.x.shape == (1, 10) and np.abs(force).max() > 0.0
    assert EstimatorLoop(dict(values, wind_force_noise_n2_s=0.0), wait_for_command=True).wind_force_estimate_n is None
    (est,) = loop.on_measurement(ys[2], 2 * TS_NS)
    assert est.x.shape == (1, 8)
    loop.resync(est.x + 0.01, 2 * TS_NS)
    np.testing.assert_array_equal(loop.filter.x, np.concatenate([est.x + 0.01, loop.filter.x[:, 8:]], axis=1))
    np.testing.assert_array_equal(loop.filter.x[:, 8:], loop._posterior[0][:, 8:])


def test_predictions_fly_the_controllers_commands_through_the_filters_motor_states(values, rng):
    # real time with the motors modelled: a predicted step flies the newer command through the filter's
    # motor states, on from where the applied inputs left them; the next measurement redoes the
    # prediction from the posterior with the applied input
    T = (0.06, 0.03)
    modelled = dict(values, filter_lift_time_constant_s=T[0], filter_torque_time_constant_s=T[1])
    ys = measurements(rng, 4)
    applied, sent = np.array([[14.0, 0.1]]), [np.array([[12.75, -0.2 * k]]) for k in range(1, 4)]
    loop = EstimatorLoop(modelled, wait_for_command=False)
    loop.on_measurement(ys[0], 0, clock_ns=0)
    loop.on_command(applied, 0)
    f = filter_from_parameters(modelled, ys[0])
    f.update(ys[0])
    posterior = (f.x, f.P)
    first = loop.tick(clock_ns=20_000_000)  # nothing newer: the applied input
    f.predict(applied)
    np.testing.assert_array_equal(first.x, f.x[:, :8])
    np.testing.assert_array_equal(first.actuators, f.x[:, 8:])
    for k, u in enumerate(sent, start=1):
        loop.on_command_sent(u, k * TS_NS)
        estimate = loop.tick(clock_ns=(k + 1) * 20_000_000)
        f.predict(u)
        assert np.abs(f.x[0, 8:] - u[0]).max() > 0.01  # the motors lag the command
        np.testing.assert_allclose(estimate.x, f.x[:, :8], rtol=0, atol=1e-12)
        np.testing.assert_allclose(estimate.actuators, f.x[:, 8:], rtol=0, atol=1e-12)
    # the next measurement, of step 5: from the posterior of step 0 with the applied input, five steps
    (est,) = loop.on_measurement(ys[3], 5 * TS_NS, clock_ns=9 * 20_000_000)
    f.x, f.P = posterior
    for _ in range(5):
        f.predict(applied)
    f.update(ys[3])
    np.testing.assert_allclose(est.actuators, f.x[:, 8:], rtol=0, atol=1e-12)


def vehicle_imu_flight(x0, **estimator_changes):
    """(plant, hover input (1, m), estimator loop) of the vehicle_imu suite, the plant at x0 (8,)."""
    from uav_payload_sim.plant import Plant

    suite = load_suite_parameters(PARAMS_FILE).replace(sensor_suite='vehicle_imu')
    values = dict(suite.estimator, **estimator_changes)
    plant = Plant.from_parameters([suite.sim], [x0])
    u = equilibrium_input(physical_params(values), values['inputs'])[None, :]
    return plant, u, EstimatorLoop(values, wait_for_command=False)


def test_a_suites_filter_starts_at_its_first_position_fix_not_before(values):
    # live, the sim's first message can go before the estimator's subscription has matched: with the
    # vehicle_imu suite the first sample it hears may then be the IMU's alone. A filter started there
    # took the vehicle at z = 0 and lurched to the first GNSS fix (z 2.8 m, climbing at 14 m/s, in a
    # live run of a vehicle resting at 1 m); it waits for a fix instead, and warms up from it
    plant, u, loop = vehicle_imu_flight((0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    estimates = []
    for k in range(60):
        arrivals = plant.arrivals()
        loop.on_command(u, k * TS_NS)
        for arrival in arrivals if k else []:  # step 0's message (the GNSS fix with the IMU's) is lost
            estimates += loop.on_sample(arrival.channels, arrival.values[0], arrival.taken * TS_NS, k * TS_NS)
        plant.advance(u, None)
    # the IMU's samples of steps 1-14, before the fix taken at step 10 arrives, 50 ms late
    assert loop.samples_before_position == 14
    assert estimates and estimates[0].stamp_ns > 10 * TS_NS  # and its warm-up
    x = np.array([e.x[0] for e in estimates])
    assert np.abs(x[:, 2] - 1.0).max() < 0.05 and np.abs(x[:, 3]).max() < 0.3, (x[:, 2], x[:, 3])


def test_the_prior_predicted_when_the_input_comes_is_the_one_its_measurement_gets(values, rng):
    """on_command predicts the next step's prior at once (the measurement then only updates): exactly the
    filter's own step, with a second command for the same step taking its place, a later one stamped the
    step before not predicted from, and the filter's estimate until the measurement still the posterior."""
    ys, us = measurements(rng, 40), commands(40)
    loop = EstimatorLoop(values, wait_for_command=False)
    flown, got = [], []
    for k, y in enumerate(ys):
        (est,) = loop.on_measurement(y, k * TS_NS, k * TS_NS)
        got.append(est.x)
        posterior = loop.filter.x
        if k % 3 == 1:
            loop.on_command(us[k], k * TS_NS)
            # then one stamped the step before (a late one): nothing predicted from it, and it flies, the
            # latest input received, as it would without the prediction
            loop.on_command(us[k] - 0.03, (k - 1) * TS_NS)
            flown.append(us[k] - 0.03)
        elif k % 3 == 2:
            loop.on_command(us[k], k * TS_NS)
            loop.on_command(us[k] + 0.05, k * TS_NS)  # the same step again: this one flies
            flown.append(us[k] + 0.05)
        else:
            loop.on_command(us[k], k * TS_NS)
            flown.append(us[k])
            assert loop._ahead is not None
        assert loop.filter.x is posterior
    np.testing.assert_array_equal(np.array(got), np.array(by_hand(values, ys, flown)))


@pytest.mark.parametrize('theta_std, worst_rms_rad', [(0.5, 0.05), (0.005, None)], ids=['unsure', 'sure'])
def test_a_suite_without_a_payload_sensor_starts_unsure_of_the_swing(theta_std, worst_rms_rad):
    # vehicle_imu senses nothing on the payload: its filter starts at theta = 0 with the prior std
    # unsensed_initial_std. The payload swinging 0.3 rad at the start, with the wind states on (which may
    # take the swing's pull for a force): unsure, the filter finds the swing within 0.5 s; sure of theta = 0
    # (the measured channels' std, as before), it put the pull down to wind and was 0.12-0.25 rad off for 3 s
    plant, u, loop = vehicle_imu_flight((0.0, 0.0, 5.0, 0.0, 0.3, 0.0, 0.0, 0.0), wind_force_noise_n2_s=10.0,
                                        unsensed_initial_std=[1.0, 1.0, theta_std, 0.5])
    errors = []
    for k in range(300):
        arrivals = plant.arrivals()
        loop.on_command(u, k * TS_NS)
        for arrival in arrivals:
            for estimate in loop.on_sample(arrival.channels, arrival.values[0], arrival.taken * TS_NS, k * TS_NS):
                errors.append((estimate.stamp_ns * 1e-9, estimate.x[0][THETA] - plant.states[0][THETA]))
        plant.advance(u, None)
    t, error = np.array(errors).T
    rms = [float(np.sqrt(np.mean(error[(t >= a) & (t < a + 0.5)] ** 2))) for a in (0.5, 1.0, 1.5, 2.0, 2.5)]
    if worst_rms_rad is not None:
        assert max(rms) < worst_rms_rad, rms
    else:
        assert min(rms) > 0.1, rms  # the narrow prior's failure, which the default prior removes


def test_the_start_says_what_was_sensed_for_each_measured_position(values):
    sure = filter_from_parameters(values, np.zeros((1, 4)))
    unsure = filter_from_parameters(values, np.zeros((1, 4)), sensed=(True, True, False, True))
    np.testing.assert_allclose(np.diag(sure.P[0])[list(MEASURED_INDEX)], np.square(values['measurement_noise_std']))
    assert np.diag(unsure.P[0])[THETA] == values['unsensed_initial_std'][MEASURED_INDEX.index(THETA)] ** 2
    with pytest.raises(ValueError, match='sensed must say'):
        filter_from_parameters(values, np.zeros((1, 4)), sensed=(True, True, False))
