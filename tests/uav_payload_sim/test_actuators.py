"""What real vehicles add between a command and the force: the motors' lag and rate limit, and the
command link's delay and jitter; the defaults are the paper's plant bit for bit."""

import math

import numpy as np
import pytest

from uav_payload_core.config import node_parameters
from uav_payload_core.layout import PHYSICAL, VIRTUAL, ZDOT
from uav_payload_core.model import equilibrium_input
from uav_payload_core.parameters import SHARED_PARAMETERS, SIM_PARAMETERS
from uav_payload_core.motors import Motors, hover_start
from uav_payload_sim.link import CommandLink, RunLinks
from uav_payload_sim.failsafe import FailsafeSettings, FlightModes
from uav_payload_sim.plant import Plant, actuators_from_parameters
from uav_payload_sim.stepper import SimLoop

from ..conftest import PARAMS_FILE, one_run_plant

HOVER = [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]
TS = 0.01


def sim_values(**changes):
    values = node_parameters(PARAMS_FILE, 'sim_node', SHARED_PARAMETERS + SIM_PARAMETERS)
    return values.replace(sensor_noise_std=[0.0] * 4, initial_state=HOVER, **changes)


def test_the_defaults_add_nothing():
    values = sim_values()
    assert actuators_from_parameters([values]) is None and RunLinks.from_parameters([values]) is None
    assert not CommandLink.from_parameters(values).delayed


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_actuators_that_act_at_once_give_the_plant_without_them_bit_for_bit(params, inputs):
    u = equilibrium_input(params, inputs) + (0.3 if inputs == PHYSICAL else 0.1)
    plain = one_run_plant(params, HOVER, inputs=inputs, Ts=TS, substeps=2)
    instant = Motors(np.zeros((1, len(u))), np.zeros((1, len(u))), [u])
    with_motors = one_run_plant(params, HOVER, inputs=inputs, Ts=TS, substeps=2, actuators=instant)
    for k in range(100):
        plain.advance([u * (1 + 0.01 * math.sin(k))])
        with_motors.advance([u * (1 + 0.01 * math.sin(k))])
    np.testing.assert_array_equal(plain.states, with_motors.states)


def test_the_lift_step_response_recovers_the_motor_time_constant(params):
    # at hover with the payload hanging straight, the system rises as one body: zdot(t) =
    # df / (M + m) (t - T (1 - exp(-t / T))) for a lift step df through a lag T; fit T to the plant's zdot
    T, df = 0.03, 1.5
    plant = Plant.from_parameters([sim_values(lift_time_constant_s=T, integration_substeps=4)])
    u = equilibrium_input(params) + [df, 0.0]
    t, zdot = [], []
    for k in range(40):
        plant.advance([u])
        t.append((k + 1) * TS)
        zdot.append(plant.states[0, ZDOT])
    t, zdot = np.array(t), np.array(zdot)

    def model(T_guess):
        return df / params.total_mass * (t - T_guess * (1.0 - np.exp(-t / T_guess)))

    grid = np.linspace(0.5 * T, 1.5 * T, 2001)
    fitted = grid[np.argmin([np.sum((model(g) - zdot) ** 2) for g in grid])]
    assert fitted == pytest.approx(T, rel=0.02)
    # and the motor's own output is the exact exponential at every step
    motors = plant.actuators
    assert motors.output[0, 0] == pytest.approx(u[0] - df * math.exp(-0.4 / T), rel=1e-12)


def test_a_rate_limit_turns_a_torque_step_into_a_ramp(params):
    rate = 5.0  # N m / s
    motors = Motors([[0.0, 0.0]], [[0.0, rate]], [[params.hover_force_n, 0.0]])
    outputs = [motors.substep(np.array([[params.hover_force_n, 0.2]]), TS)[0, 1] for _ in range(8)]
    # the mean over each step of a ramp of 0.05 N m a step, until it reaches 0.2 N m
    np.testing.assert_allclose(outputs[:4], [0.025, 0.075, 0.125, 0.175], rtol=1e-12)
    np.testing.assert_allclose(outputs[4:], 0.2, rtol=1e-12)


def test_a_batch_with_mixed_motors_flies_each_run_as_its_single_plant(params):
    settings = [{}, {'lift_time_constant_s': 0.04}, {'torque_time_constant_s': 0.02, 'torque_rate_limit_nm_s': 3.0},
                {'lift_rate_limit_n_s': 20.0}]
    values = [sim_values(**s, seed=r) for r, s in enumerate(settings)]
    batch = Plant.from_parameters(values)
    singles = [Plant.from_parameters([v]) for v in values]
    u = equilibrium_input(params) + [1.0, 0.05]
    for k in range(60):
        batch.advance(np.tile(u if k % 20 < 10 else equilibrium_input(params), (len(values), 1)))
        for single in singles:
            single.advance([u if k % 20 < 10 else equilibrium_input(params)])
    np.testing.assert_allclose(batch.states, [s.states[0] for s in singles], rtol=0, atol=1e-12)
    assert not np.allclose(batch.states[0], batch.states[1])  # the lag does change the flight


def test_a_delayed_command_shows_up_exactly_k_steps_later_and_a_fraction_of_a_step_within_it():
    hover = hover_start(PHYSICAL, np.array([12.753]))
    for delay_s, steps in ((0.05, 5), (0.0, 0)):
        links = RunLinks([int(round(delay_s * 1e9))], [0], [None], hover, 10_000_000)
        flown = [links.deliver(k * 10_000_000, np.array([[100.0 + k, 0.0]]), 10_000_000) for k in range(20)]
        assert all(switch is None for _, switch in flown)
        assert [u[0, 0] for u, _ in flown] == [12.753] * steps + [100.0 + k for k in range(20 - steps)]
    # 15 ms: step k starts with command k - 2 and switches to command k - 1 5 ms in
    links = RunLinks([15_000_000], [0], [None], hover, 10_000_000)
    flown = [links.deliver(k * 10_000_000, np.array([[100.0 + k, 0.0]]), 10_000_000) for k in range(10)]
    assert [u[0, 0] for u, _ in flown] == [12.753] * 2 + [100.0 + k for k in range(8)]
    assert flown[0][1] is None
    for k in range(1, 10):
        switch_s, after = flown[k][1]
        assert switch_s[0] == pytest.approx(0.005, abs=1e-12) and after[0, 0] == 100.0 + k - 1


def test_a_switch_within_the_step_integrates_the_two_pieces(params):
    from uav_payload_core.model import step

    u1, u2 = equilibrium_input(params) + [0.5, 0.02], equilibrium_input(params) + [-0.3, -0.01]
    x0 = [0.1, 0.2, 2.0, -0.1, 0.15, 0.3, 0.05, -0.2]
    plant = one_run_plant(params, x0, Ts=TS, substeps=2)
    plant.advance([u1], (np.array([0.004]), np.array([u2])))
    expected = step(step(x0, u1, params, 0.004, PHYSICAL, 2), u2, params, 0.006, PHYSICAL, 2)
    np.testing.assert_allclose(plant.states[0], expected, rtol=0, atol=1e-14)
    batch = Plant(params, inputs=PHYSICAL, x0=[x0, x0], Ts=TS, rngs=[np.random.default_rng(0)] * 2, substeps=2)
    batch.advance(np.array([u1, u1]), (np.array([0.004, TS]), np.array([u2, u2])))
    np.testing.assert_allclose(batch.states[0], expected, rtol=0, atol=1e-14)
    np.testing.assert_allclose(batch.states[1], step(x0, u1, params, TS, PHYSICAL, 2), rtol=0, atol=1e-14)


def test_the_sim_loop_flies_a_late_command_late_and_counts_its_silence_from_arrival(params):
    values = sim_values(command_delay_s=0.05)
    plant = Plant.from_parameters([values])
    modes = FlightModes(params, PHYSICAL, FailsafeSettings.from_parameters(values), 0.0)
    loop = SimLoop(plant, modes, 10_000_000, values['command_timeout_s'], CommandLink.from_parameters(values))
    loop.start(0)
    hold = []
    for k in range(12):
        loop.command(k * 10_000_000, equilibrium_input(params) + [0.1 * k, 0.0])
        hold.append(loop.advance())
    # until step 5 the onboard hold flies (no command has reached the vehicle); then each command 5 steps on
    np.testing.assert_array_equal([u[0] for u in hold[5:]], [equilibrium_input(params)[0] + 0.1 * k for k in range(7)])
    assert modes.failsafe_entries == 0  # a 50 ms link with a 100 ms timeout is not a silence


def test_jitter_is_seeded_bounded_and_keeps_the_order():
    arrivals = {}
    for seed in (3, 3, 4):
        link = CommandLink(20_000_000, 30_000_000, np.random.default_rng(seed))
        arrivals.setdefault(seed, []).append([link.send(k * 10_000_000, k) for k in range(500)])
    a = np.array(arrivals[3][0])
    assert arrivals[3][0] == arrivals[3][1] and arrivals[3][0] != arrivals[4][0]
    stamps = np.arange(500) * 10_000_000
    assert np.all(np.diff(a) >= 0) and np.all(a >= stamps + 20_000_000)
    # a later command can only be held back by an earlier one: never more than delay + jitter late
    assert np.all(a <= stamps + 50_000_000) and (a - stamps).mean() > 30_000_000


def test_a_batch_of_links_delivers_each_run_its_own_delay(params):
    values = [sim_values(command_delay_s=d) for d in (0.0, 0.02, 0.05)]
    links = RunLinks.from_parameters(values)
    # the links carry the command's fields (force_y, force_z, torque_x)
    flown = np.array([links.deliver(k * 10_000_000, np.array([[0.0, 100.0 + k, 0.0]] * 3), 10_000_000)[0][:, 1]
                      for k in range(10)])
    hover = (params.M + params.m) * params.g
    np.testing.assert_array_equal(flown[:, 0], 100.0 + np.arange(10))
    np.testing.assert_array_equal(flown[:, 1], [hover] * 2 + list(100.0 + np.arange(8)))
    np.testing.assert_array_equal(flown[:, 2], [hover] * 5 + list(100.0 + np.arange(5)))


def test_the_links_of_a_batch_are_each_runs_command_link_to_the_bit():
    # R runs at once against CommandLink one by one: delays on and off the grid, jitter, ties in arrival
    delays, jitters = [0, 20_000_000, 15_000_000, 20_000_000], [0, 0, 7_000_000, 30_000_000]
    start = np.tile([0.0, 12.753, 0.0], (4, 1))
    batch = RunLinks(delays, jitters, [np.random.default_rng(r) if j else None for r, j in enumerate(jitters)],
                     start, 10_000_000)
    singles = [CommandLink(d, j, np.random.default_rng(r) if j else None)
               for r, (d, j) in enumerate(zip(delays, jitters))]
    current = start.copy()
    rng = np.random.default_rng(9)
    for k in range(400):
        t = k * 10_000_000
        u = rng.standard_normal((4, 3))
        flown, switch = batch.deliver(t, u, 10_000_000)
        for r, link in enumerate(singles):
            link.send(t, u[r])
            arrived = link.arrived(t)
            if arrived:
                current[r] = arrived[-1][1]
            within = link.next_within(t, 10_000_000)
            if within is None:
                assert switch is None or switch[0][r] == pytest.approx(0.01, abs=1e-15)
            else:
                assert switch[0][r] == 1e-9 * (within[0] - t)
                np.testing.assert_array_equal(switch[1][r], within[1])
        np.testing.assert_array_equal(flown, current)


def test_one_runs_motors_on_floats_are_the_batchs():
    # lagged, rate-bounded, both and neither, commands that the bound does and does not reach
    rng = np.random.default_rng(4)
    T = [[0.05, 0.0, 0.03, 0.0]]
    rate = [[0.0, 5.0, 2.0, 0.0]]
    start = [[13.0, 0.1, -0.2, 0.0]]
    one, two = Motors(T, rate, start), Motors(T * 2, rate * 2, start * 2)
    for _ in range(40):
        u = np.array([13.0, 0.0, 0.0, 0.0]) + rng.normal(0.0, [2.0, 0.05, 0.3, 0.1])
        mean_one, mean_two = one.substep(u[None, :], 0.005), two.substep(np.tile(u, (2, 1)), 0.005)
        np.testing.assert_allclose(mean_one[0], mean_two[0], rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(one.output[0], two.output[0], rtol=1e-15, atol=1e-15)
        assert mean_one.shape == one.output.shape == (1, 4)
