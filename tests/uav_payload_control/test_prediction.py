"""Delay compensation: the prediction over the command delay is where the plant is when the command
arrives (its link and its motors flown by the sim's own code), and it gives the law its margin back."""

import numpy as np
import pytest

from uav_payload_control.prediction import DelayCompensation
from uav_payload_core.config import load_suite_parameters, node_parameters
from uav_payload_core.layout import PHYSICAL
from uav_payload_core.model import equilibrium_input, step
from uav_payload_core.parameters import SHARED_PARAMETERS, SIM_PARAMETERS
from uav_payload_core.scenarios import load_scenarios
from uav_payload_sim.link import RunLinks
from uav_payload_sim.plant import Plant

from ..conftest import PARAMS_FILE

TS_NS = 10_000_000


@pytest.mark.parametrize('delay_s', [0.02, 0.015, 0.004])
def test_the_prediction_is_where_the_plant_is_when_the_command_arrives(params, delay_s):
    # the sim's own link flies random commands; from the plant's state at each step the prediction must
    # give the plant's state delay_s later: at step k + d, then the fraction f of the next step with the
    # command then in force (the one sent at k - 1)
    values = node_parameters(PARAMS_FILE, 'sim_node', SHARED_PARAMETERS + SIM_PARAMETERS).replace(
        sensor_noise_std=[0.0] * 4, command_delay_s=delay_s, initial_state=[0.0, 0.2, 2.0, 0.0, 0.1, 0.3, 0.05, 0.0])
    plant = Plant.from_parameters([values])
    links = RunLinks.from_parameters([values])
    hover = equilibrium_input(params)
    prediction = DelayCompensation(params, PHYSICAL, 0.01, delay_s, hover[None, :])
    rng = np.random.default_rng(4)
    states, sent, predicted = [], [], []
    for k in range(80):
        states.append(plant.states[0].copy())
        predicted.append(prediction.predict(plant.states[0].copy()[None, :])[0])
        u = hover + [rng.normal(0.0, 1.0), rng.normal(0.0, 0.05)]
        sent.append(u)
        prediction.sent(u[None, :])
        wrench = np.array([[0.0, u[0], u[1]]])  # physical: (force_y, force_z, torque_x) = (0, f, tau)
        flown, switch = links.deliver(k * TS_NS, wrench, TS_NS)
        plant.advance(flown[:, 1:], None if switch is None else (switch[0], switch[1][:, 1:]))
    d = int(delay_s // 0.01 + 1e-9)
    f = delay_s - d * 0.01
    for k in range(1, len(states) - d - 1):
        x = states[k + d] if f == 0 else step(states[k + d], sent[k - 1], params, f, PHYSICAL, 2)
        # the same time cut into other RK4 pieces: the integration's own error, not the prediction's
        np.testing.assert_allclose(predicted[k], x, rtol=0, atol=1e-9 if f == 0 else 5e-6)


def test_compensation_gives_the_paper_law_its_margin_back_over_a_20_ms_link():
    from uav_payload_offline.closed_loop import run_closed_loop

    scenario = load_scenarios()[2]
    torque = {}
    for compensated in (0.0, 0.02):
        suite = load_suite_parameters(PARAMS_FILE).replace(sim={'command_delay_s': 0.02},
                                                           controller={'delay_compensation_s': compensated})
        result = run_closed_loop(suite, scenario)
        torque[compensated] = result.command[-200:, 1].std()
    assert torque[0.0] > 1.0  # past the 8 ms margin: the roll loop limit-cycles on the torque limit
    assert torque[0.02] < 0.35  # as without a delay (0.27 here)


def test_with_the_design_motors_the_prediction_flies_them_from_their_estimate(params):
    # the plant's motors (the sim's own, 50 and 30 ms) behind a 20 ms link: from the plant's state and its
    # motors' outputs, the prediction gives both 20 ms later (the motors exactly: the same lag)
    T = (0.05, 0.03)
    values = node_parameters(PARAMS_FILE, 'sim_node', SHARED_PARAMETERS + SIM_PARAMETERS).replace(
        sensor_noise_std=[0.0] * 4, command_delay_s=0.02, lift_time_constant_s=T[0], torque_time_constant_s=T[1],
        initial_state=[0.0, 0.2, 2.0, 0.0, 0.1, 0.3, 0.05, 0.0])
    plant = Plant.from_parameters([values])
    links = RunLinks.from_parameters([values])
    hover = equilibrium_input(params)
    prediction = DelayCompensation(params, PHYSICAL, 0.01, 0.02, hover[None, :], motor_time_constants_s=T)
    rng = np.random.default_rng(5)
    states, motors, predicted = [], [], []
    for k in range(60):
        states.append(plant.states[0].copy())
        motors.append(plant.actuators.output[0].copy())
        predicted.append(prediction.predict(plant.states[0].copy()[None, :], plant.actuators.output.copy()))
        u = hover + [rng.normal(0.0, 1.0), rng.normal(0.0, 0.05)]
        prediction.sent(u[None, :])
        flown, switch = links.deliver(k * TS_NS, np.array([[0.0, u[0], u[1]]]), TS_NS)
        plant.advance(flown[:, 1:], None if switch is None else (switch[0], switch[1][:, 1:]))
    for k in range(1, len(states) - 2):
        x, a = predicted[k]
        np.testing.assert_allclose(a[0], motors[k + 2], rtol=0, atol=1e-12)
        # the plant's arithmetic: two RK4 substeps a step, each with the motors' mean over it
        np.testing.assert_allclose(x[0], states[k + 2], rtol=0, atol=1e-9)
    # without the motors' estimate the prediction is the commands' at once, as before
    assert prediction.predict(states[5][None, :]).shape == (1, 8)


@pytest.mark.parametrize('motors', [None, (0.072, 0.05)])
@pytest.mark.parametrize('force', [None, (0.3, -0.1)])
def test_one_runs_prediction_on_floats_is_the_batchs(params, motors, force):
    # the node's one run takes the float branch; a batch of two identical runs, numpy's: the same numbers
    hover = equilibrium_input(params)
    one = DelayCompensation(params, PHYSICAL, 0.01, 0.055, hover[None, :], motor_time_constants_s=motors)
    two = DelayCompensation(params, PHYSICAL, 0.01, 0.055, np.tile(hover, (2, 1)), motor_time_constants_s=motors)
    rng = np.random.default_rng(11)
    x = np.array([[0.1, 0.3, 2.0, -0.1, 0.2, 0.4, 0.05, 0.1]])
    a = hover[None, :] + [[0.4, 0.02]]
    w = None if force is None else np.array([force])
    for _ in range(8):
        u = hover + [rng.normal(0.0, 1.0), rng.normal(0.0, 0.05)]
        one.sent(u[None, :])
        two.sent(np.tile(u, (2, 1)))
        single = one.predict(x, None if motors is None else a, w)
        batch = two.predict(np.tile(x, (2, 1)), None if motors is None else np.tile(a, (2, 1)),
                            None if w is None else np.tile(w, (2, 1)))
        if motors is None:
            assert single.shape == (1, 8)
            np.testing.assert_allclose(single[0], batch[0], rtol=0, atol=1e-13)
        else:
            np.testing.assert_allclose(single[0][0], batch[0][0], rtol=0, atol=1e-13)
            np.testing.assert_allclose(single[1][0], batch[1][0], rtol=0, atol=1e-13)
            assert single[0].shape == (1, 8) and single[1].shape == (1, 2)
