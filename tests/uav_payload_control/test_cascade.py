"""The cascaded baselines: the equilibrium input at rest, the attitude loop pointing the thrust, the
link loop turning the link the right way, the swing damper damping, and both flying offline."""

import math

import numpy as np
import pytest

from uav_payload_control.cascade import AttitudeLoop, Gains, GeometricController, SwingDamperController
from uav_payload_control.factory import controller_from_parameters, law
from uav_payload_core.config import SuiteParameters, load_suite_parameters
from uav_payload_core.layout import PHYSICAL, THETA, THETADOT, VIRTUAL, Y, Z
from uav_payload_core.model import equilibrium_input, world_force
from uav_payload_core.parameters import registered_laws
from uav_payload_core.scenarios import load_scenarios
from uav_payload_offline.closed_loop import FailureLimits, run_closed_loop

from ..conftest import one_step, PARAMS_FILE

HOVER = np.array([0.5, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0])


def controller(kind, inputs=PHYSICAL, **changes):
    values = dict(load_suite_parameters(PARAMS_FILE, inputs).controller, controller_type=kind, **changes)
    return controller_from_parameters(values)


@pytest.mark.parametrize('kind', ['geometric', 'swing_damper'])
@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_at_rest_on_the_reference_the_input_is_the_equilibrium(kind, inputs):
    law_ = controller(kind, inputs)
    u, status = one_step(law_, HOVER, HOVER)
    np.testing.assert_allclose(u, equilibrium_input(law_.params, inputs), rtol=0, atol=1e-12)
    assert status.riccati_ok and not status.saturated
    assert kind in registered_laws() and law(kind).compare


def test_the_attitude_loop_points_the_thrust_along_the_force(params):
    loop = AttitudeLoop(params, PHYSICAL, Gains(25.0, 0.9))
    x = np.zeros(8)
    x[6] = math.atan2(-2.0, 13.0)  # already at the roll the force asks for
    f, tau = loop.input(2.0, 13.0, x)
    np.testing.assert_allclose(world_force([f, tau], x[6], params, PHYSICAL)[:2], [2.0, 13.0], atol=1e-12)
    assert tau == pytest.approx(0.0, abs=1e-12)
    x[6] = 0.0  # level: it rolls towards the force (phi < 0 tilts the thrust to +y)
    assert loop.input(2.0, 13.0, x)[1] < 0.0


def test_the_link_loop_turns_the_link_towards_the_direction_the_payload_needs():
    law_ = controller('geometric')
    # the payload out to +y at rest, the reference under the UAV: the force across the link brings it back
    swung = HOVER.copy()
    swung[THETA] = 0.2
    u, _ = one_step(law_, swung, HOVER)
    # the torque starts the roll that moves the UAV under the payload (+y): a negative roll
    assert u[1] < 0.0
    # a payload that must accelerate to +y needs the link to trail (theta < 0): at theta = 0 it pushes
    ahead = HOVER.copy()
    ahead[Y] -= 0.5
    assert one_step(law_, ahead, HOVER)[0][1] < 0.0


def test_the_swing_damper_damps_a_swinging_payload_faster_than_a_plain_position_loop():
    base = load_suite_parameters(PARAMS_FILE)
    scenario = load_scenarios()[6]  # starts swinging at 0.5 rad
    residual = {}
    for gain in (0.0, 0.6):
        suite = SuiteParameters(base.sim, base.estimator,
                                dict(base.controller, controller_type='swing_damper', swing_damping_gain=gain))
        result = run_closed_loop(suite, scenario, FailureLimits())
        window = (result.t > 3.0) & (result.t < 6.0)
        residual[gain] = np.abs(result.state[window, THETA]).max()
    assert residual[0.6] < 0.7 * residual[0.0]  # measured: 0.067 against 0.119 rad


@pytest.mark.parametrize('kind', ['geometric', 'swing_damper'])
def test_each_baseline_flies_the_lateral_moves_offline(kind):
    base = load_suite_parameters(PARAMS_FILE)
    scenario = load_scenarios()[2]
    result = run_closed_loop(SuiteParameters(base.sim, base.estimator, dict(base.controller, controller_type=kind)),
                             scenario, FailureLimits())
    end = scenario.setpoints[-1]
    assert result.failure_reason == ''
    assert np.hypot(result.state[-1, Y] - end.y_m, result.state[-1, Z] - end.z_m) < 0.01
    assert np.abs(result.state[:, THETA]).max() < 0.12 and np.abs(result.state[-100:, THETADOT]).max() < 0.1


def test_bad_gains_are_clear_errors(params):
    with pytest.raises(ValueError, match='bandwidth'):
        Gains(0.0, 1.0)
    with pytest.raises(ValueError, match='swing_gain'):
        SwingDamperController(params, PHYSICAL, controller('swing_damper').shaping, Gains(1.5, 1.0), -1.0,
                              Gains(25.0, 0.9))
    assert isinstance(controller('geometric'), GeometricController)
