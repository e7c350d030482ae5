"""The sensor channels' models: values against the model's own quantities, Jacobians against finite
differences, and the accelerometer's reading at rest and under the cable's pull."""

import math

import numpy as np
import pytest

from uav_payload_core.layout import PHI, PHYSICAL, THETA, VIRTUAL, YDOT, ZDOT
from uav_payload_core.model import Loads, equilibrium_input, payload_position, state_derivative
from uav_payload_core.sensing import CHANNELS, ChannelError, MeasurementModel


def random_point(rng, params, inputs):
    x = rng.normal(scale=[1.0, 0.5, 1.0, 0.5, 0.4, 0.8, 0.2, 0.5])
    u = equilibrium_input(params, inputs) + rng.normal(scale=0.5, size=len(equilibrium_input(params, inputs)))
    return x, u


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_every_channel_jacobian_matches_finite_differences(params, rng, inputs):
    model = MeasurementModel(CHANNELS, params, inputs)
    for _ in range(5):
        x, u = random_point(rng, params, inputs)
        H = model.H(x, u)
        eps = 1e-6
        numeric = np.column_stack([(model.h(x + eps * e, u) - model.h(x - eps * e, u)) / (2 * eps)
                                   for e in np.eye(8)])
        np.testing.assert_allclose(H, numeric, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_values_are_the_state_the_payload_and_the_specific_force(params, rng, inputs):
    model = MeasurementModel(CHANNELS, params, inputs)
    wind = Loads(uav_y_n=0.7, uav_z_n=-0.2)
    x, u = random_point(rng, params, inputs)
    h = dict(zip(CHANNELS, model.h(x, u, wind)))
    assert (h['y'], h['z'], h['theta'], h['phi']) == (x[0], x[2], x[4], x[6])
    assert (h['payload_y'], h['payload_z']) == pytest.approx(payload_position(x, params), abs=1e-15)
    xdot = state_derivative(x, u, params, inputs, wind)
    world = np.array([xdot[YDOT], xdot[ZDOT] + params.g])
    body_y = np.array([math.cos(x[PHI]), math.sin(x[PHI])])
    body_z = np.array([-math.sin(x[PHI]), math.cos(x[PHI])])
    assert h['accel_y'] == pytest.approx(world @ body_y, abs=1e-12)
    assert h['accel_z'] == pytest.approx(world @ body_z, abs=1e-12)


def test_the_accelerometer_reads_g_at_rest_and_the_cables_pull_when_the_payload_hangs_aside(params):
    model = MeasurementModel(('accel_y', 'accel_z'), params, PHYSICAL)
    hover = equilibrium_input(params, PHYSICAL)
    np.testing.assert_allclose(model.h(np.zeros(8), hover), [0.0, params.g], atol=1e-12)
    # the payload held out at theta > 0 (to +y) at rest: the cable pulls the vehicle towards +y, so the
    # lateral specific force is positive and grows with theta, which is what makes theta observable
    readings = [model.h(np.eye(8)[THETA] * theta, hover)[0] for theta in (0.05, 0.1, 0.2)]
    assert 0.0 < readings[0] < readings[1] < readings[2]


def test_unknown_or_repeated_channels_and_a_missing_input_are_clear_errors(params):
    with pytest.raises(ChannelError, match='unknown measurement channel'):
        MeasurementModel(('y', 'payload_x'), params, PHYSICAL)
    with pytest.raises(ChannelError, match='distinct'):
        MeasurementModel(('y', 'y'), params, PHYSICAL)
    with pytest.raises(ValueError, match='need the input'):
        MeasurementModel(('accel_y',), params, PHYSICAL).h(np.zeros(8))


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_the_jacobian_with_a_force_on_the_uav_matches_finite_differences(params, rng, inputs):
    # the filter with wind states: h and dh/d(x, force) at its estimate of the force
    model = MeasurementModel(CHANNELS, params, inputs)
    eps = 1e-6
    for _ in range(5):
        x, u = random_point(rng, params, inputs)
        force = rng.normal(scale=1.0, size=2)
        H = model.H(x, u, *force, uav_force_columns=True)
        xa = np.concatenate([x, force])

        def h(xa_):
            return model.h(xa_[:8], u, Loads(uav_y_n=xa_[8], uav_z_n=xa_[9]))

        numeric = np.column_stack([(h(xa + eps * e) - h(xa - eps * e)) / (2 * eps) for e in np.eye(10)])
        np.testing.assert_allclose(H, numeric, rtol=1e-6, atol=1e-6)
        assert np.abs(H[:6, 8:]).max() == 0.0  # only the accelerometer feels the force
