"""The simulated plant: seeded noise, disturbance forces, the command contract."""

import numpy as np
import pytest

from uav_payload_core.commands import CommandError, input_from_wrench, wrench_from_input
from uav_payload_core.layout import PHYSICAL, VIRTUAL, YDOT, ZDOT
from uav_payload_core.model import equilibrium_input
from uav_payload_core.model import Loads
from uav_payload_sim.disturbances import Disturbance, Disturbances, ForceNoise, Gust
from uav_payload_sim.plant import Plant

from ..conftest import one_run_plant

HOVER = [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]


def make(params, seed=7, **kwargs):
    return one_run_plant(params, HOVER, seed, Ts=0.01, **kwargs)


def test_same_seed_same_noise_and_its_statistics(params):
    std = np.array([0.01, 0.02, 0.005, 0.001])
    a, b = make(params, sensor_noise_std=std), make(params, sensor_noise_std=std)
    hover = equilibrium_input(params)[None, :]

    def readings(plant):
        out = []
        for _ in range(20000):
            out.append(plant.measure()[0])
            plant.advance(hover)
        return np.array(out)

    ya, yb = readings(a), readings(b)
    np.testing.assert_array_equal(ya, yb)
    np.testing.assert_allclose(ya.std(axis=0), std, rtol=0.03)
    assert np.all(np.abs(ya.mean(axis=0) - [0.0, 2.0, 0.0, 0.0]) < 4 * std / np.sqrt(20000))


def test_a_step_is_measured_once_however_often_it_is_asked(params):
    # a lockstep re-send publishes the same step again: the same reading, and the same noise after it
    std = np.array([0.01, 0.02, 0.005, 0.001])
    once, twice = make(params, sensor_noise_std=std), make(params, sensor_noise_std=std)
    hover = equilibrium_input(params)[None, :]
    for k in range(50):
        first = twice.measure()
        if k % 7 == 0:
            np.testing.assert_array_equal(twice.measure(), first)
        np.testing.assert_array_equal(once.measure(), first)
        once.advance(hover)
        twice.advance(hover)
    assert not np.array_equal(once.measure(), first)  # a new step, a new draw


def test_constant_wind_accelerates_the_centre_of_mass(params):
    # with the payload hanging still, a force F on the UAV gives the whole system F / (M + m) at first
    plant = make(params, disturbance=Disturbance.of(wind_force_n=[0.65, -1.3]))
    plant.advance(equilibrium_input(params)[None, :])
    total = params.total_mass
    x = plant.states[0]
    com_vel_y = (params.M * x[YDOT] + params.m * (x[YDOT] + params.l * np.cos(x[4]) * x[5])) / total
    assert com_vel_y == pytest.approx(0.65 / total * 0.01, rel=1e-6)
    assert x[ZDOT] == pytest.approx(-1.3 / total * 0.01, rel=1e-2)


def test_gust_and_force_noise(params):
    d = Disturbance.of(gust_amplitude_n=[1.0, 0.0], gust_period_s=4.0, force_noise_std_n=[0.0, 0.5])
    assert d.terms == (Gust(1.0, 0.0, 4.0), ForceNoise(0.0, 0.5)) and d.draws == 2
    assert Disturbance.of(gust_amplitude_n=[1.0, 0.0]).draws == 0 and Disturbance.of().terms == ()
    loads = d.loads(1.0, [0.0, 0.0])
    assert loads == Loads(uav_y_n=pytest.approx(1.0, abs=1e-15), uav_z_n=0.0)  # sin(pi / 2)
    # 5000 runs of it: the force noise is the std times each run's unit draws, on z only
    noise = np.random.default_rng(1).standard_normal((5000, 2))
    batch = Disturbances([d] * 5000).loads(0.0, noise)
    assert np.all(batch.uav_y_n == 0.0) and batch.uav_z_n.std() == pytest.approx(0.5, rel=0.05)


def test_each_run_of_a_batch_of_mixed_disturbances_is_its_own_single_run(params):
    # one term per run, all of them, none: the batch's columns give each run's single-run loads bit for bit,
    # and its plant the single plant's states
    kinds = [{}, {'wind_force_n': [0.4, -0.1]}, {'gust_amplitude_n': [0.3, 0.2], 'gust_period_s': 2.5},
             {'force_noise_std_n': [0.2, 0.1]}, {'payload_drag_n_s2_m2': 0.05},
             {'wind_force_n': [0.1, 0.0], 'force_noise_std_n': [0.0, 0.3], 'payload_drag_n_s2_m2': 0.02}]
    each = [Disturbance.of(**kind) for kind in kinds]
    noise = np.random.default_rng(2).standard_normal((len(each), 2))
    batch = Disturbances(each).loads(0.7, noise)
    for r, d in enumerate(each):
        assert Loads(*(float(column[r]) for column in batch)) == d.loads(0.7, noise[r, :d.draws].tolist())
    x0 = [0.0, 0.3, 2.0, 0.0, 0.2, 0.0, 0.0, 0.0]
    singles = [one_run_plant(params, x0, r, Ts=0.01, disturbance=d, sensor_noise_std=[0.01] * 4)
               for r, d in enumerate(each)]
    runs = len(each)
    plant = Plant(params, inputs=PHYSICAL, x0=[x0] * runs, Ts=0.01, rngs=[np.random.default_rng(r) for r in range(runs)],
                  sensor_noise_std=[0.01] * 4, disturbances=each)
    hover = equilibrium_input(params)[None, :]
    for _ in range(300):
        readings = plant.measure()
        for r, single in enumerate(singles):
            np.testing.assert_array_equal(readings[r], single.measure()[0])
            single.advance(hover)
        plant.advance(np.tile(hover, (runs, 1)))
    np.testing.assert_allclose(plant.states, [s.states[0] for s in singles], rtol=0, atol=1e-12)


@pytest.mark.parametrize('inputs, u', [(PHYSICAL, [13.0, 0.1]), (VIRTUAL, [0.5, -0.2, 0.1])])
def test_command_round_trip_and_wrong_frame(params, inputs, u):
    wrench = wrench_from_input(u, inputs, params)
    np.testing.assert_allclose(input_from_wrench(*wrench, inputs, params), u, atol=1e-12)
    other = VIRTUAL if inputs == PHYSICAL else PHYSICAL
    with pytest.raises(CommandError, match='does not match'):
        input_from_wrench(*wrench, other, params)
    with pytest.raises(CommandError, match='non-finite'):
        input_from_wrench(wrench[0], float('nan'), 1.0, 0.0, inputs, params)


def test_virtual_command_carries_the_world_force(params):
    frame, fy, fz, tx = wrench_from_input(equilibrium_input(params, VIRTUAL), VIRTUAL, params)
    assert frame == 'world' and fy == 0.0 and fz == pytest.approx(params.hover_force_n)


def test_sensor_bias_and_a_payload_mass_step(params):
    plant = make(params, sensor_bias=[0.0, 0.0, 0.02, -0.01], mass_step=(0.05, 0.6))
    np.testing.assert_allclose(plant.measure()[0], [0.0, 2.0, 0.02, -0.01])
    hover = equilibrium_input(params)[None, :]
    for _ in range(5):
        plant.advance(hover)
    assert plant.params.m[0] == 0.3 and abs(plant.states[0, ZDOT]) < 1e-12  # before the step: hover holds
    for _ in range(5):
        plant.advance(hover)
    assert plant.params.m[0] == 0.6 and plant.states[0, ZDOT] < -0.01  # after it: the same thrust sinks


def test_payload_drag_from_the_params_file_damps_the_swing(params):
    from uav_payload_core.config import node_parameters
    from uav_payload_core.parameters import SIM_PARAMETERS
    from ..conftest import PARAMS_FILE

    values = node_parameters(PARAMS_FILE, 'sim_node', SIM_PARAMETERS).replace(sensor_noise_std=[0.0] * 4)
    swinging = [0.0, 0.0, 2.0, 0.0, 0.4, 0.0, 0.0, 0.0]
    hover = equilibrium_input(params, PHYSICAL)[None, :]
    peaks = {}
    for k in (0.0, 0.5):
        plant = Plant.from_parameters([values.replace(payload_drag_n_s2_m2=k)], [swinging])
        assert plant.disturbances == [Disturbance.of(payload_drag_n_s2_m2=k)]
        theta = []
        for _ in range(1000):
            plant.advance(hover)
            theta.append(plant.states[0, 4])
        peaks[k] = max(abs(t) for t in theta[-200:])
    assert peaks[0.0] == pytest.approx(0.4, abs=0.01)  # no drag: the swing keeps its amplitude
    assert peaks[0.5] < 0.5 * peaks[0.0]  # drag takes more than half of it in 10 s


@pytest.mark.parametrize('case', ['plain', 'motors', 'switch', 'ground', 'cable', 'disturbed'])
def test_one_run_on_floats_flies_as_the_r_run_arithmetic(params, case):
    # the sim node's one-run float path against the same run twice in one plant (the campaign's arithmetic):
    # the same readings, tensions, touch-downs and states to 1e-12, with each feature the float path specialises
    from uav_payload_core.cable import Cable
    from uav_payload_core.ground import Ground
    from uav_payload_core.motors import Motors

    x0 = [0.0, 0.2, 0.9 if case == 'ground' else 2.0, 0.0, 0.15, 0.3, 0.05, -0.2]
    hover = equilibrium_input(params)

    def plant(runs):
        extra = {}
        if case == 'motors':
            extra['actuators'] = Motors(np.full((runs, 2), 0.03), np.full((runs, 2), [0.0, 4.0]), np.tile(hover, (runs, 1)))
        if case == 'ground':
            extra['ground'] = Ground(0.0, 1.0)
        if case == 'cable':
            extra['cable'] = Cable(0.3, runs)
        disturbance = Disturbance.of(wind_force_n=[0.3, -0.1], gust_amplitude_n=[0.2, 0.1], force_noise_std_n=[0.1, 0.2],
                                     payload_drag_n_s2_m2=0.05) if case == 'disturbed' else \
            Disturbance.of(payload_drag_n_s2_m2=0.05 if case == 'cable' else 0.0)  # drag: the falling payload lags
        return Plant(params, inputs=PHYSICAL, x0=[x0] * runs, Ts=0.01, rngs=[np.random.default_rng(5) for _ in range(runs)],
                     substeps=2, sensor_noise_std=[0.01] * 4, disturbances=[disturbance] * runs,
                     mass_step_time_s=[0.5] * runs, mass_step_kg=[0.45] * runs, **extra)

    one, two = plant(1), plant(2)
    for k in range(200):
        u = hover + [np.sin(0.1 * k), 0.02 * np.cos(0.2 * k)]
        if case in ('ground', 'cable'):  # motors off, then (the cable) twice the hover lift: slack, then taut
            u = np.array([0.0 if k < 40 else 2.0 * hover[0], 0.0])
        switch = (np.array([0.004]), (u + [0.5, -0.01])[None, :]) if case == 'switch' and k % 3 == 0 else None
        np.testing.assert_array_equal(one.measure(), two.measure()[:1])
        np.testing.assert_allclose(one.link_tension_n(), two.link_tension_n()[:1], rtol=0, atol=1e-9)
        one.advance(u[None, :], switch)
        two.advance(np.tile(u, (2, 1)), None if switch is None else (np.repeat(switch[0], 2), np.tile(switch[1], (2, 1))))
        np.testing.assert_allclose(one.states, two.states[:1], rtol=0, atol=1e-12)
        assert one.touchdowns()[0] == two.touchdowns()[0]
    assert one.params.m[0] == two.params.m[0] == 0.45
    if case == 'ground':
        assert one.touchdown_of(0) is not None
    if case == 'cable':
        assert one.cable.retightenings[0] == two.cable.retightenings[0] >= 1
