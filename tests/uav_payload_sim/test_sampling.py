"""The plant's sensor suites: each sample arrives its latency after it was taken, stamped when taken,
reads the channels of the true state with the sensor's noise, and leaves the plant's own draws alone."""

import numpy as np
import pytest

from uav_payload_core.layout import PHYSICAL
from uav_payload_core.model import equilibrium_input
from uav_payload_core.sensing import MeasurementModel
from uav_payload_core.sensor_suites import suite
from uav_payload_sim.disturbances import Disturbance, ForceNoise

from ..conftest import one_run_plant

SWINGING = [0.0, 0.0, 2.0, 0.0, 0.3, 0.0, 0.0, 0.0]
STD = [0.01, 0.01, 0.005, 0.005]


def make(params, sensor_suite, seed=3, **kwargs):
    return one_run_plant(params, SWINGING, seed, inputs=PHYSICAL, Ts=0.01,
                 sensor_noise_std=STD, sensor_suite=sensor_suite, **kwargs)


def fly(plant, steps, u):
    """Every step's arrivals and the true state and the input held before each step."""
    arrivals, states, held = [], [], []
    last = u
    for _ in range(steps):
        arrivals.append(plant.arrivals())
        states.append(plant.states[0].copy())
        held.append(last)
        plant.advance([u])
        last = u
    return arrivals, np.array(states), held


@pytest.mark.parametrize('name, channel, period, latency', [('payload_gnss', 'payload_y', 10, 5),
                                                            ('camera', 'theta', None, 5),
                                                            ('vehicle_imu', 'y', 10, 5)])
def test_a_sample_arrives_its_latency_after_it_was_taken_stamped_when_taken(params, name, channel, period, latency):
    arrivals, _, _ = fly(make(params, name), 200, equilibrium_input(params))
    taken = [(k, a.taken) for k, step in enumerate(arrivals) for a in step if channel in a.channels]
    assert taken[0] == (0, 0)  # the sample before the start is there at step 0
    assert all(k - t == latency for k, t in taken[1:])
    stamps = [t for _, t in taken]
    if period is not None:
        assert stamps == list(range(0, 200 - latency, period))
    else:  # 30 Hz on a 100 Hz grid: every 3 or 4 steps, 30 a second
        assert set(np.diff(stamps)) == {3, 4} and len([t for t in stamps if t < 100]) == 30
    for step, k in zip(arrivals, range(len(arrivals))):
        assert step[-1].taken == k  # the step's own comes last, after any late one
        assert [a.taken for a in step] == sorted(a.taken for a in step)


@pytest.mark.parametrize('name', ['payload_gnss', 'vehicle_imu', 'camera', 'encoder'])
def test_readings_are_the_true_channels_with_the_sensors_noise(params, name):
    u = equilibrium_input(params)
    arrivals, states, held = fly(make(params, name), 3000, u)
    stds = {c: std for sensor in suite(name) for c, std in zip(sensor.channels, sensor.std(STD))}
    errors: dict[str, list] = {}
    for step in arrivals:
        for a in step:
            model = MeasurementModel(a.channels, params, PHYSICAL)
            truth = model.h(states[a.taken], held[a.taken])
            for c, e in zip(a.channels, a.values[0] - truth):
                errors.setdefault(c, []).append(e)
    assert set(errors) == set(stds)
    for c, e in errors.items():
        e = np.array(e)
        assert abs(e.mean()) < 4 * stds[c] / np.sqrt(len(e)), c
        assert e.std() == pytest.approx(stds[c], rel=0.12 if len(e) < 400 else 0.05), c


def test_the_accelerometer_reads_g_up_at_hover(params):
    still = one_run_plant(params, [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0], 1, Ts=0.01, sensor_noise_std=STD, sensor_suite='vehicle_imu')
    arrivals, _, _ = fly(still, 500, equilibrium_input(params))
    accel = np.array([a.values[0][list(a.channels).index('accel_z')] for step in arrivals for a in step
                      if 'accel_z' in a.channels])
    assert accel.mean() == pytest.approx(params.g, abs=0.01)


def test_the_suite_leaves_the_flight_and_its_noise_alone(params):
    gusty = Disturbance(terms=(ForceNoise(0.5, 0.5),))
    flights = []
    for name in ('paper', 'vehicle_imu', 'payload_gnss'):
        plant = make(params, name, disturbance=gusty)
        u = equilibrium_input(params)
        for _ in range(300):
            if name != 'paper':
                plant.arrivals()
            else:
                plant.measure()[0]
            plant.advance([u])
        flights.append(plant.states[0].copy())
    np.testing.assert_array_equal(flights[0], flights[1])
    np.testing.assert_array_equal(flights[0], flights[2])


def test_the_paper_suite_is_measure_and_another_is_arrivals(params):
    with pytest.raises(ValueError, match='measure'):
        make(params, 'paper').arrivals()
    with pytest.raises(ValueError, match='unknown sensor suite'):
        make(params, 'sonar')
