"""The flat map against the model, and the jet arithmetic against known Taylor series."""

import math

import numpy as np
import pytest

from uav_payload_core import flatness
from uav_payload_core.flatness import ORDER, flat_state_and_input
from uav_payload_core.layout import INPUT_CONVENTIONS, PHI, PHYSICAL, THETA, Y, Z
from uav_payload_core.model import state_derivative


def curve(t):
    """Derivatives 0..6 (7, N, 2) of a smooth payload path: two sines of different frequencies."""
    d = np.zeros((ORDER + 1, len(t), 2))
    for k in range(ORDER + 1):
        d[k, :, 0] = 0.7 * 1.3 ** k * np.sin(1.3 * t + k * np.pi / 2)
        d[k, :, 1] = 0.4 * 2.1 ** k * np.cos(2.1 * t + k * np.pi / 2) + (1.0 if k == 0 else 0.0)
    return d


@pytest.mark.parametrize('inputs', INPUT_CONVENTIONS)
def test_the_flat_state_and_input_satisfy_the_model(params, inputs):
    t = np.linspace(0.0, 4.0, 9)
    x, u = flat_state_and_input(curve(t), params, inputs)
    h = 1e-5
    x_plus, _ = flat_state_and_input(curve(t + h), params, inputs)
    x_minus, _ = flat_state_and_input(curve(t - h), params, inputs)
    dxdt = (x_plus - x_minus) / (2 * h)
    for k in range(len(t)):
        np.testing.assert_allclose(state_derivative(x[k], u[k], params, inputs), dxdt[k], atol=1e-8)
    # the payload, l along the link from the UAV, is at p; at rest the link hangs and the input holds
    np.testing.assert_allclose(x[:, Y] + params.l * np.sin(x[:, THETA]), curve(t)[0, :, 0], atol=1e-14)
    np.testing.assert_allclose(x[:, Z] - params.l * np.cos(x[:, THETA]), curve(t)[0, :, 1], atol=1e-14)
    if inputs != PHYSICAL:
        assert np.all(x[:, PHI] == 0.0) and np.all(u[:, 2] == 0.0)


def test_at_rest_the_map_is_the_hover(params):
    p = np.zeros((ORDER + 1, 1, 2))
    p[0, 0] = (1.0, 2.0)
    x, u = flat_state_and_input(p, params, PHYSICAL)
    np.testing.assert_allclose(x[0], [1.0, 0, 2.0 + params.l, 0, 0, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(u[0], [params.hover_force_n, 0.0], atol=1e-12)


def test_jets_carry_the_taylor_series_of_products_quotients_roots_and_angles():
    t = 0.3
    e = flatness.jet(np.array([math.exp(t)] * 7))  # exp
    s = flatness.jet(np.array([math.sin(t + k * math.pi / 2) for k in range(7)]))  # sin
    c = flatness.jet(np.array([math.cos(t + k * math.pi / 2) for k in range(7)]))  # cos
    np.testing.assert_allclose(flatness.mul(e, e), flatness.jet(np.array([2 ** k * math.exp(2 * t) for k in range(7)])))
    np.testing.assert_allclose(flatness.div(s, c)[:3], [math.tan(t), 1 / math.cos(t) ** 2,
                                                      math.tan(t) / math.cos(t) ** 2], rtol=1e-12)
    np.testing.assert_allclose(flatness.sqrt(flatness.mul(e, e)), e, rtol=1e-12)
    np.testing.assert_allclose(flatness.atan2(s, c)[:3], [t, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(flatness.derivatives(flatness.jet(np.arange(7.0))), np.arange(7.0))


def test_bad_shapes_are_named(params):
    with pytest.raises(ValueError, match=r'p must have shape \(7, N, 2\)'):
        flat_state_and_input(np.zeros((5, 3, 2)), params)
