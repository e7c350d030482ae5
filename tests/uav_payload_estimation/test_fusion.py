"""Multi-rate and late samples: the filter against a textbook Kalman filter on linear channels,
late fusion against in-order fusion, and theta from the vehicle's own accelerometer."""

import numpy as np
import pytest

from uav_payload_core.layout import PHYSICAL, THETA
from uav_payload_core.model import equilibrium_input, jacobians, step
from uav_payload_core.sensing import CHANNELS, MeasurementModel
from uav_payload_estimation.fusion import MultiRateFilter, Sample, SampleError
from uav_payload_estimation.hinf_filter import HinfKalmanFilter, channel_noise, discretise

TS_NS = 10_000_000
NOISE = {'y': 0.01, 'z': 0.01, 'theta': 0.005, 'phi': 0.005, 'payload_y': 0.02, 'payload_z': 0.02,
         'accel_y': 0.05, 'accel_z': 0.05}
Q_PROCESS = np.diag([1e-6, 1e-3] * 4)


def make(params, theta, x0=None, history=30):
    flt = HinfKalmanFilter(params, Q=Q_PROCESS, R=np.diag([0.01, 0.01, 0.005, 0.005]) ** 2, theta=theta, Ts=0.01,
                           x0=[np.zeros(8) if x0 is None else x0], P0=np.eye(8) * 0.1, inputs=PHYSICAL)
    return MultiRateFilter(flt, NOISE, history, 0, equilibrium_input(params))


def flight(params, rng, steps, theta0=0.3):
    """A swinging payload under a hover input with a little roll torque: states (steps, 8), inputs."""
    x = np.zeros(8)
    x[THETA] = theta0
    hover = equilibrium_input(params)
    states, inputs = [], []
    for k in range(steps):
        u = hover + np.array([0.3 * np.sin(0.7 * k * 0.01), 0.002 * np.sin(1.3 * k * 0.01)])
        states.append(x)
        inputs.append(u)
        x = step(x, u, params, 0.01)
    return np.array(states), np.array(inputs)


def suite_samples(params, rng, states, inputs, spec):
    """Samples per spec [(channels, every k steps, late by n steps)], as (arrival step, Sample)."""
    out = []
    for k, x in enumerate(states):
        u_held = inputs[k - 1] if k else equilibrium_input(params)
        for channels, every, late in spec:
            if k % every == 0:
                model = MeasurementModel(channels, params, PHYSICAL)
                values = model.h(x, u_held) + rng.normal(scale=[NOISE[c] for c in channels])
                out.append((k + late, Sample(k * TS_NS, channels, values)))
    return out


def fly(mrf, samples, inputs, steps):
    """Deliver each sample at its arrival step, predict with the inputs; the estimate of every step."""
    estimates = []
    for k in range(steps):
        for _, sample in sorted((s for s in samples if s[0] == k), key=lambda s: s[1].stamp_ns):
            mrf.fuse(sample)
        estimates.append(mrf.filter.x[0].copy())
        mrf.predict(inputs[k])
    return np.array(estimates)


def test_multi_rate_updates_at_theta_zero_are_the_textbook_kalman_filter(params, rng):
    # linear channels at different rates: y, z, phi every step, theta every 3rd step
    steps = 60
    states, inputs = flight(params, rng, steps)
    spec = [(('y', 'z', 'phi'), 1, 0), (('theta',), 3, 0)]
    samples = suite_samples(params, rng, states, inputs, spec)
    mrf = make(params, 0.0)
    x, P = mrf.filter.x_prior[0].copy(), mrf.filter.P_prior[0].copy()
    index = {c: i for i, c in enumerate(('y', 'ydot', 'z', 'zdot', 'theta', 'thetadot', 'phi', 'phidot'))}
    for k in range(steps):
        now = [s for a, s in samples if a == k]
        for sample in now:
            mrf.fuse(sample)
        # the textbook update with every channel of the step stacked (Joseph form)
        readings = {c: v for s in now for c, v in zip(s.channels, s.values)}
        channels = [c for c in CHANNELS if c in readings]
        C = np.zeros((len(channels), 8))
        for row, c in enumerate(channels):
            C[row, index[c]] = 1.0
        R = np.diag([NOISE[c] ** 2 for c in channels])
        K = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
        x = x + K @ (np.array([readings[c] for c in channels]) - C @ x)
        IKC = np.eye(8) - K @ C
        P = IKC @ P @ IKC.T + K @ R @ K.T
        np.testing.assert_allclose(mrf.filter.x[0], x, atol=1e-9)
        np.testing.assert_allclose(mrf.filter.P[0], P, atol=1e-9)
        A, _ = jacobians(x, inputs[k], params)
        Ad = discretise(A, 0.01)
        x, P = step(x, inputs[k], params, 0.01), Ad @ P @ Ad.T + Q_PROCESS
        mrf.predict(inputs[k])


@pytest.mark.parametrize('theta', [0.0, 0.5])
def test_late_samples_give_what_the_same_samples_give_on_time(params, rng, theta):
    steps = 80
    states, inputs = flight(params, rng, steps)
    # the vehicle's GNSS and roll every step; the payload's GNSS at 10 Hz, 5 steps late; the camera's
    # theta every 3rd step, 5 late; the accelerometer on time
    late = [(('y', 'z', 'phi'), 1, 0), (('payload_y', 'payload_z'), 10, 5), (('theta',), 3, 5),
            (('accel_y', 'accel_z'), 1, 0)]
    samples = suite_samples(params, rng, states, inputs, late)
    on_time = [(s.stamp_ns // TS_NS, s) for _, s in samples]
    # fly on 6 steps past the last sample, so that every late one has arrived by the last step
    inputs = np.vstack([inputs, np.tile(inputs[-1], (6, 1))])
    a, b = make(params, theta), make(params, theta)
    delayed = fly(a, samples, inputs, steps + 6)
    in_order = fly(b, on_time, inputs, steps + 6)
    np.testing.assert_allclose(delayed[-1], in_order[-1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.filter.P, b.filter.P, rtol=0, atol=1e-9)
    # before a late sample arrives the estimates differ: the test is not trivially true
    last_fix = max(s.stamp_ns // TS_NS for _, s in samples if s.channels == ('payload_y', 'payload_z'))
    assert np.abs(delayed[last_fix + 2] - in_order[last_fix + 2]).max() > 1e-6


def test_theta_is_estimated_from_the_vehicles_own_accelerometer(params, rng):
    # no payload sensor: GNSS y, z at 10 Hz (5 steps late), roll and the accelerometer every step; the
    # filter starts at theta = 0 with the payload swinging at 0.25 rad
    steps = 600
    states, inputs = flight(params, rng, steps, theta0=0.25)

    def rms_theta_error(spec):
        estimates = fly(make(params, 0.0), suite_samples(params, rng, states, inputs, spec), inputs, steps)
        return float(np.sqrt(np.mean((estimates[100:, THETA] - states[100:, THETA]) ** 2)))

    with_imu = rms_theta_error([(('y', 'z'), 10, 5), (('phi', 'accel_y', 'accel_z'), 1, 0)])
    # the same vehicle without its accelerometer (even with GNSS at 100 Hz): theta only through the dynamics
    without = rms_theta_error([(('y', 'z', 'phi'), 1, 0)])
    assert with_imu < 0.01, with_imu
    assert without > 2.0 * with_imu, (without, with_imu)


def test_a_sample_from_the_future_or_beyond_the_history_is_refused_and_counted(params):
    mrf = make(params, 0.0, history=3)
    hover = equilibrium_input(params)
    for _ in range(5):
        mrf.predict(hover)
    with pytest.raises(SampleError, match='not one of the filter'):
        mrf.fuse(Sample(6 * TS_NS, ('y',), np.array([0.0])))
    with pytest.raises(SampleError, match='not one of the filter'):
        mrf.fuse(Sample(1 * TS_NS, ('y',), np.array([0.0])))
    with pytest.raises(SampleError, match='finite'):
        mrf.fuse(Sample(5 * TS_NS, ('y', 'z'), np.array([0.0, np.nan])))
    assert mrf.refused == 2
    mrf.fuse(Sample(2 * TS_NS, ('y',), np.array([0.01])))  # the oldest step kept
    assert mrf.samples_at(2 * TS_NS) == {'y': 0.01}


def test_the_papers_four_channels_through_update_channels_are_update_to_the_bit(params, rng):
    a, b = make(params, 0.5).filter, make(params, 0.5).filter
    paper = MeasurementModel(('y', 'z', 'theta', 'phi'), params, PHYSICAL)
    hover = equilibrium_input(params)
    for _ in range(10):
        y = rng.normal(scale=0.1, size=4)
        a.update([y])
        b.update_channels(y, paper, a.R)
        assert np.array_equal(a.x, b.x) and np.array_equal(a.P, b.P)
        a.predict([hover])
        b.predict([hover])


def test_a_channel_sets_noise_checked_once_updates_as_its_matrix_and_is_refused_for_other_channels(params, rng):
    a, b = make(params, 0.5).filter, make(params, 0.5).filter
    paper = MeasurementModel(('y', 'z', 'theta', 'phi'), params, PHYSICAL)
    noise = channel_noise(a.R, 4)
    for _ in range(5):
        y = rng.normal(scale=0.1, size=4)
        a.update_channels(y, paper, a.R)
        b.update_channels(y, paper, noise)
        assert np.array_equal(a.x, b.x) and np.array_equal(a.P, b.P)
    with pytest.raises(ValueError, match='R must be 2 x 2'):
        b.update_channels([0.0, 0.0], MeasurementModel(('y', 'z'), params, PHYSICAL), noise)
    with pytest.raises(ValueError, match='R must be positive definite'):
        channel_noise(-np.eye(2), 2)
