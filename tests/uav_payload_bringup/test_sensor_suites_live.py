"""The sensor suites live: the sim publishes each sample when it arrives, stamped when it was taken and
named by its channels; the estimator fuses the late ones at their step, and the vehicle flies."""

import numpy as np

from uav_payload_analysis.analysis import loop_failure_windows
from uav_payload_core.bagread import read_suite_topics

from .conftest import unexplained_failures
from .test_suite import current_stamp, fly_lockstep_move, publish_setpoint, sim_time_reaches, wait_for_commands


def suite_overrides(name, **sim):
    return {'sim_node': {'sensor_suite': name, **sim}, 'estimator_node': {'sensor_suite': name}}


def test_lockstep_payload_gnss_flies_a_lateral_move_on_fixes_50_ms_late(ros_node, start_suite):
    # the filter carries the wind states too: the node runs them live and reports the force it finds
    extra = suite_overrides('payload_gnss')
    extra['estimator_node']['wind_force_noise_n2_s'] = 0.01
    _, topics, t_set = fly_lockstep_move(ros_node, start_suite, 'gnss', extra, 1.0, 1.0, 9.0)
    samples = topics['measurement_samples']
    assert not topics['malformed']
    fixes = [s for s in samples if 'payload_y' in s.channels]
    # a step the sim re-sent while its command was late (lockstep) has its samples in the bag twice
    stamps = np.unique([s.stamp_s for s in fixes])
    # 10 Hz fixes stamped on the sim's grid of 0.1 s; each one recorded after the vehicle's of its step
    assert len(stamps) > 80 and np.allclose(np.round(stamps * 10) / 10, stamps, atol=1e-9)
    assert set(np.round(np.diff(stamps), 6)) == {0.1}
    vehicle_stamps = np.array([s.stamp_s for s in samples if 'y' in s.channels])
    np.testing.assert_allclose(np.diff(np.unique(vehicle_stamps)), 0.01, atol=1e-9)
    state = topics['state']
    final = state.position[state.stamp_s > t_set + 8.0]
    assert np.abs(final[:, 0] - 1.0).max() < 0.02 and np.abs(final[:, 1] - 1.0).max() < 0.02
    estimator = [d for d in topics['diagnostics'] if d.name.endswith('estimator_node')]
    assert estimator[-1].values['sensor_suite'] == 'payload_gnss' and estimator[-1].values['refused_samples'] == '0'
    # no wind in this sim, and the filter's model is the plant's: the force it finds is small
    assert abs(float(estimator[-1].values['wind_force_estimate_y_n'])) < 0.1
    assert abs(float(estimator[-1].values['wind_force_estimate_z_n'])) < 0.1


def test_realtime_vehicle_imu_holds_and_moves_on_its_own_sensors(ros_node, start_suite, machine):
    suite = start_suite(name='imu', extra=suite_overrides('vehicle_imu'))
    wait_for_commands(ros_node)
    publish_setpoint(ros_node, 0.5, 1.2)
    t_set = current_stamp(ros_node)
    assert sim_time_reaches(ros_node, t_set + 8.0, 60.0)
    suite.stop()
    topics = read_suite_topics(suite.bag_path)
    state, est = topics['state'], topics['state_estimate']
    final = state.position[state.stamp_s > t_set + 7.0]
    assert np.abs(final[:, 0] - 0.5).max() < 0.03 and np.abs(final[:, 1] - 1.2).max() < 0.03
    # no theta sensor: the swing estimate from the accelerometer, within 0.03 rad of the truth
    common, i_s, i_e = np.intersect1d(np.round(state.stamp_s, 6), np.round(est.stamp_s, 6), return_indices=True)
    assert len(common) > 500
    theta_error = est.position[i_e, 2] - state.position[i_s, 2]
    assert np.sqrt(np.mean(theta_error ** 2)) < 0.03
    failures = loop_failure_windows(topics['diagnostics'], state)
    assert not unexplained_failures(failures, machine.stop()), (failures, machine.stalls.describe())
