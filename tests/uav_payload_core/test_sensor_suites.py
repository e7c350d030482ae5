"""The sensor suites: rates on the sim's grid, latencies in steps, and what each suite senses."""

import pytest

from uav_payload_core.sensor_suites import SUITES, Sensor, channel_units, suite

TS = 0.01


@pytest.mark.parametrize('rate_hz, per_second', [(100.0, 100), (30.0, 30), (10.0, 10), (7.0, 7)])
def test_a_sensor_samples_at_its_rate_on_the_grid_of_the_sim(rate_hz, per_second):
    sensor = Sensor('s', ('y',), rate_hz)
    ticks = [k for k in range(1, 1001) if sensor.sampled_at(k, TS)]
    assert len(ticks) == 10 * per_second
    gaps = {b - a for a, b in zip(ticks, ticks[1:])}
    assert max(gaps) - min(gaps) <= 1  # as even as a grid of Ts allows (30 Hz: 3 or 4 steps)


def test_latencies_become_whole_steps_and_the_suites_sense_what_they_say():
    assert Sensor('gnss', ('payload_y', 'payload_z'), 10.0, 0.05).latency_steps(TS) == 5
    assert Sensor('late', ('y',), 10.0, 0.051).latency_steps(TS) == 6
    assert Sensor('now', ('y',), 10.0).latency_steps(TS) == 0
    sensed = {name: {c for s in sensors for c in s.channels} for name, sensors in SUITES.items()}
    assert sensed['paper'] == {'y', 'z', 'theta', 'phi'}
    assert 'theta' not in sensed['payload_gnss'] and {'payload_y', 'payload_z'} <= sensed['payload_gnss']
    assert not sensed['vehicle_imu'] & {'theta', 'payload_y', 'payload_z'}
    assert {'accel_y', 'accel_z'} <= sensed['vehicle_imu']
    assert channel_units('vehicle_imu')['accel_y'] == 'm/s^2'


def test_bad_sensors_and_unknown_suites_are_clear_errors():
    with pytest.raises(ValueError, match='rate_hz'):
        Sensor('s', ('y',), 0.0)
    with pytest.raises(ValueError, match='latency_s'):
        Sensor('s', ('y',), 10.0, -0.01)
    with pytest.raises(ValueError, match='noise_std'):
        Sensor('s', ('y', 'z'), 10.0, noise_std=(0.1,))
    with pytest.raises(ValueError, match='unknown sensor suite'):
        suite('lidar')
