"""Metrics against signals with known answers, read back from bags written here."""

import math

import numpy as np
import pytest

from uav_payload_analysis import metrics
from uav_payload_analysis.analysis import analyse_bag
from uav_payload_core.bagread import read_suite_topics

from .synthetic import TS, first_order_step, second_order_step, write_run, write_ros2_bag_record_style


def test_first_order_step_has_its_known_rise_and_settling_times(tmp_path):
    tau = 0.5
    t, pos = first_order_step(tau)
    result = analyse_bag(write_run(tmp_path / 'b', t, pos))
    (seg,) = result['segments']
    assert seg['rise_time_s'] == pytest.approx(tau * math.log(9), abs=TS)  # 10 % to 90 %
    assert seg['settling_time_s'] == pytest.approx(tau * math.log(50), abs=TS)  # 2 % band of 1 m
    assert seg['overshoot_percent'] == pytest.approx(0.0, abs=1e-9)
    assert seg['steady_state_error_m'] < 1e-5 and seg['final_error_m'] < 1e-6


def test_second_order_step_has_its_known_overshoot(tmp_path):
    zeta = 0.5
    t, pos = second_order_step(zeta, wn=3.0)
    result = analyse_bag(write_run(tmp_path / 'b', t, pos))
    expected = 100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))  # 16.3 %
    assert result['segments'][0]['overshoot_percent'] == pytest.approx(expected, rel=2e-3)


def test_tiny_step_uses_the_absolute_settling_floor(tmp_path):
    t, pos = first_order_step(0.5, step_m=0.05)
    result = analyse_bag(write_run(tmp_path / 'b', t, pos, setpoints=[(0.0, 0.0, 0.05)]))
    seg = result['segments'][0]
    assert seg['settling_band_m'] == metrics.SETTLING_FLOOR_M
    assert seg['settling_time_s'] == pytest.approx(0.5 * math.log(0.05 / 0.01), abs=TS)


def test_sine_swing_rms_peak_and_decay(tmp_path):
    t = np.arange(1001) * TS
    pos = np.zeros((len(t), 4))
    pos[:, 1] = 1.0
    amplitude = 0.2
    pos[:, 2] = amplitude * np.sin(2 * np.pi * 0.5 * t) * (t < 6.0)  # stops after 6 s
    result = analyse_bag(write_run(tmp_path / 'b', t, pos))
    seg = result['segments'][0]
    assert seg['peak_theta_rad'] == pytest.approx(amplitude, rel=1e-3)
    assert seg['rms_theta_rad'] == pytest.approx(amplitude / math.sqrt(2) * math.sqrt(6.0 / 10.01), rel=2e-3)
    assert 5.9 < seg['swing_decay_time_s'] <= 6.0 + TS


def test_latency_and_rate_percentiles(tmp_path):
    t = np.arange(2000) * TS
    pos = np.zeros((len(t), 4))
    latency = (np.arange(len(t)) % 100 + 1) * 1e-4  # 0.1 ms .. 10 ms, uniformly
    result = analyse_bag(write_run(tmp_path / 'b', t, pos, latency_s=latency))
    lat = result['loop']['measurement_to_command_latency_ms']
    assert lat['p50'] == pytest.approx(np.percentile(latency * 1e3, 50), abs=1e-6)
    assert lat['p99'] == pytest.approx(np.percentile(latency * 1e3, 99), abs=1e-6)
    assert lat['max'] == pytest.approx(10.0, abs=1e-6)
    state = result['loop']['topics']['state']
    assert state['rate_hz'] == pytest.approx(100.0, rel=1e-9) and state['gaps'] == 0
    assert state['jitter_ms']['max'] < 1e-6 and state['missed_steps'] == 0


def test_missed_steps_and_gaps(tmp_path):
    t = np.arange(500) * TS
    keep = np.ones(len(t), bool)
    keep[[100, 101, 102, 300]] = False
    pos = np.zeros((keep.sum(), 4))
    result = analyse_bag(write_run(tmp_path / 'b', t[keep], pos))
    state = result['loop']['topics']['state']
    assert state['missed_steps'] == 4 and state['gaps'] == 2


def test_control_metrics_and_estimation_error(tmp_path):
    t = np.arange(1000) * TS
    pos = np.zeros((len(t), 4))
    f = 12.0 + np.sin(t)
    tau = np.where(t < 5.0, 0.5, -0.5)
    result = analyse_bag(write_run(tmp_path / 'b', t, pos, command=np.column_stack([f, tau]), estimate_offset=0.01))
    c = result['control']
    assert c['lift_force_n']['max'] == pytest.approx(f.max()) and c['roll_torque_nm']['peak'] == 0.5
    assert c['roll_torque_nm']['total_variation'] == pytest.approx(1.0)
    expected_energy = np.sum((f[:-1] ** 2 + tau[:-1] ** 2) * TS)
    assert c['control_energy'] == pytest.approx(expected_energy, rel=1e-9)
    rms = result['estimation']['rms_error']
    assert rms['y'] == pytest.approx(0.01) and rms['theta'] == pytest.approx(0.01) and rms['ydot'] < 1e-12


def test_a_bag_written_like_ros2_bag_record(tmp_path):
    t, pos = first_order_step(0.4)
    path = write_ros2_bag_record_style(tmp_path / 'rec', '/drone1', t, pos)
    topics = read_suite_topics(path)
    np.testing.assert_allclose(topics['state'].position, pos, atol=1e-12)  # names reordered back
    result = analyse_bag(path)
    assert result['segments'][0]['settling_time_s'] == pytest.approx(0.4 * math.log(50), abs=TS)
    assert set(result['missing_topics']) == {'measurement', 'state_estimate', 'command'}
    assert any('parameter' in n for n in result['not_computed'])


def test_before_the_first_setpoint_message_the_initial_setpoint_of_the_params_file_is_a_segment(tmp_path):
    # a live run flies to the controller's initial_setpoint (0, 1) until someone publishes one
    from ..conftest import PARAMS_FILE

    tau = 0.5
    t, pos = first_order_step(tau)  # from (0, 0) to (0, 1) from t = 0
    pos[:, 1] = np.where(t < 4.0, pos[:, 1], 1.0 + (1.0 - np.exp(-(t - 4.0) / tau)))  # then (0, 2) at 4 s
    path = write_run(tmp_path / 'b', t, pos, setpoints=((4.0, 0.0, 2.0),), params_text=PARAMS_FILE.read_text())
    result = analyse_bag(path)
    assert result['initial_setpoint_from_params']
    first, second = result['segments']
    assert (first['setpoint_y_m'], first['setpoint_z_m'], first['start_s']) == (0.0, 1.0, 0.0)
    assert first['settling_time_s'] == pytest.approx(tau * math.log(50), abs=TS)
    assert (second['setpoint_z_m'], second['start_s']) == (2.0, 4.0)
    assert second['settling_time_s'] == pytest.approx(tau * math.log(50), abs=TS)
    # without the params file there is nothing to say where the controller was flying at first
    (only,) = analyse_bag(write_run(tmp_path / 'c', t, pos, setpoints=((4.0, 0.0, 2.0),)))['segments']
    assert only['start_s'] == 4.0


def test_at_limit_is_one_definition_for_the_report_and_the_campaign():
    limits = {'lift_force_min_n': 3.0, 'lift_force_max_n': 30.0, 'roll_torque_max_nm': 2.0}
    lift = np.array([3.0, 3.0 + 2e-6, 15.0, 30.0 - 5e-7, 15.0, 15.0, np.hypot(18.0, 24.0)])
    torque = np.array([0.0, 0.0, 0.0, 0.0, -2.0, 1.999, 0.0])
    assert metrics.at_limit(lift, torque, limits).tolist() == [True, False, False, True, True, False, True]


def test_a_signals_statistics_the_arrival_and_the_payloads_distance_from_their_definitions():
    t = np.arange(0.0, 4.0, 0.01)
    s = metrics.signal_metrics(np.sin(2 * np.pi * t))  # four whole periods of a unit sine
    assert s['peak'] == pytest.approx(1.0, abs=1e-3) and s['min'] == pytest.approx(-1.0, abs=1e-3)
    assert s['rms'] == pytest.approx(1 / math.sqrt(2), rel=1e-3) and s['total_variation'] == pytest.approx(16.0, rel=5e-3)
    # the UAV closes on (1, 2) as exp(-t), its swing decays faster: inside the 2 cm band from ln(1 / 0.02) s on
    x = np.zeros((len(t), 8))
    x[:, 0], x[:, 2] = 1.0 - np.exp(-t), 2.0
    x[:, 4] = 0.1 * np.exp(-3 * t)
    assert metrics.arrival_time_s(t, x, (1.0, 2.0)) == pytest.approx(math.log(1 / metrics.ARRIVAL_BAND_M), abs=0.011)
    assert math.isnan(metrics.arrival_time_s(t, x, (3.0, 2.0)))  # never there
    # the payload l along the link: a reference at the same state is 0 away, one link 0.1 m longer 0.1 m
    assert np.allclose(metrics.payload_errors_m(x, x, 0.8, 0.8), 0.0)
    assert np.allclose(metrics.payload_errors_m(x, x, 0.8, 0.9), 0.1)
