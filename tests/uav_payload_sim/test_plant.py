"""The simulated plant: seeded noise, disturbance forces, the command contract."""

import numpy as np
import pytest

from uav_payload_core.commands import CommandError, input_from_wrench, wrench_from_input
from uav_payload_core.layout import PHYSICAL, VIRTUAL, YDOT, ZDOT
from uav_payload_core.model import equilibrium_input
from uav_payload_core.model import Loads
from uav_payload_sim.disturbances import Disturbance, Disturbances, ForceNoise, Gust
from uav_payload_sim.plant import BatchPlant, Plant

HOVER = [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]


def make(params, seed=7, **kwargs):
    return Plant(params, inputs=PHYSICAL, x0=HOVER, Ts=0.01, rng=np.random.default_rng(seed), **kwargs)


def test_same_seed_same_noise_and_its_statistics(params):
    std = np.array([0.01, 0.02, 0.005, 0.001])
    a, b = make(params, sensor_noise_std=std), make(params, sensor_noise_std=std)
    hover = equilibrium_input(params)

    def readings(plant):
        out = []
        for _ in range(20000):
            out.append(plant.measure())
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
    hover = equilibrium_input(params)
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
    plant.advance(equilibrium_input(params))
    total = params.total_mass
    com_vel_y = (params.M * plant.x[YDOT] + params.m * (plant.x[YDOT] + params.l * np.cos(plant.x[4]) * plant.x[5])) / total
    assert com_vel_y == pytest.approx(0.65 / total * 0.01, rel=1e-6)
    assert plant.x[ZDOT] == pytest.approx(-1.3 / total * 0.01, rel=1e-2)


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
    singles = [Plant(params, inputs=PHYSICAL, x0=x0, Ts=0.01, rng=np.random.default_rng(r), disturbance=d,
                     sensor_noise_std=[0.01] * 4) for r, d in enumerate(each)]
    runs = len(each)
    plant = BatchPlant(singles[0]._params._replace(**{k: np.repeat(v, runs) for k, v in
                                                     zip('MmlJ', (params.M, params.m, params.l, params.J))}),
                       inputs=PHYSICAL, x0=[x0] * runs, Ts=0.01, rngs=[np.random.default_rng(r) for r in range(runs)],
                       sensor_noise_std=[[0.01] * 4] * runs, disturbances=each)
    hover = equilibrium_input(params)
    for _ in range(300):
        readings = plant.measure_runs()
        for r, single in enumerate(singles):
            np.testing.assert_array_equal(readings[r], single.measure())
            single.advance(hover)
        plant.advance_runs(np.tile(hover, (runs, 1)))
    np.testing.assert_allclose(plant.states, [s.state for s in singles], rtol=0, atol=1e-12)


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
    np.testing.assert_allclose(plant.measure(), [0.0, 2.0, 0.02, -0.01])
    hover = equilibrium_input(params)
    for _ in range(5):
        plant.advance(hover)
    assert plant.params.m == 0.3 and abs(plant.x[ZDOT]) < 1e-12  # before the step: hover holds
    for _ in range(5):
        plant.advance(hover)
    assert plant.params.m == 0.6 and plant.x[ZDOT] < -0.01  # after it: the same thrust sinks


def test_payload_drag_from_the_params_file_damps_the_swing(params):
    from uav_payload_core.config import node_parameters
    from uav_payload_core.parameters import SIM_PARAMETERS
    from uav_payload_sim.plant import plant_from_parameters

    from ..conftest import PARAMS_FILE

    values = node_parameters(PARAMS_FILE, 'sim_node', SIM_PARAMETERS)
    values['sensor_noise_std'] = [0.0] * 4
    swinging = [0.0, 0.0, 2.0, 0.0, 0.4, 0.0, 0.0, 0.0]
    hover = equilibrium_input(params, PHYSICAL)
    peaks = {}
    for k in (0.0, 0.5):
        values['payload_drag_n_s2_m2'] = k
        plant = plant_from_parameters(values, params, x0=swinging)
        assert plant.disturbance == Disturbance.of(payload_drag_n_s2_m2=k)
        theta = []
        for _ in range(1000):
            plant.advance(hover)
            theta.append(plant.x[4])
        peaks[k] = max(abs(t) for t in theta[-200:])
    assert peaks[0.0] == pytest.approx(0.4, abs=0.01)  # no drag: the swing keeps its amplitude
    assert peaks[0.5] < 0.5 * peaks[0.0]  # drag takes more than half of it in 10 s
