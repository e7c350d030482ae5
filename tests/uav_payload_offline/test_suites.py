"""Every sensor suite flies offline: the lateral moves within 2 cm, the swing estimated from what the
suite senses, and a bag whose measurements are the samples as they arrived, stamped when taken."""

import numpy as np
import pytest
import yaml

from uav_payload_analysis.analysis import analyse_bag
from uav_payload_core.bagread import read_suite_topics
from uav_payload_core.config import SuiteParameters, load_suite_parameters, load_yaml, merge_node_overrides
from uav_payload_core.layout import THETA, Y, Z
from uav_payload_core.scenarios import load_scenarios
from uav_payload_offline.closed_loop import FailureLimits, fly_runs, run_closed_loop, write_run_bag

from ..conftest import PARAMS_FILE, decode_every_channel

#: the RMS error of the swing estimate (rad) each suite keeps over the lateral moves (measured: paper
#: 0.0026, encoder 0.0012, payload_gnss 0.018, camera 0.0084, vehicle_imu 0.0070)
THETA_RMS_RAD = {'paper': 0.004, 'encoder': 0.002, 'payload_gnss': 0.03, 'camera': 0.015, 'vehicle_imu': 0.012}


def with_suite(name: str) -> SuiteParameters:
    base = load_suite_parameters(PARAMS_FILE)
    return SuiteParameters(*(dict(v, sensor_suite=name) for v in (base.sim, base.estimator, base.controller)))


@pytest.mark.parametrize('name', sorted(THETA_RMS_RAD))
def test_every_suite_flies_the_lateral_moves_within_2_cm(name):
    scenario = load_scenarios()[2]
    result = run_closed_loop(with_suite(name), scenario, FailureLimits())
    assert result.failure_reason == ''
    end = scenario.setpoints[-1]
    assert np.hypot(result.state[-1, Y] - end.y_m, result.state[-1, Z] - end.z_m) < 0.02
    theta_error = result.estimate[:, THETA] - result.state[:, THETA]
    assert np.sqrt(np.mean(theta_error ** 2)) < THETA_RMS_RAD[name]
    assert np.abs(result.state[:, THETA]).max() < 0.1


def test_a_suites_bag_has_each_sample_at_its_arrival_stamped_when_taken(tmp_path):
    scenario = load_scenarios()[2]
    result = run_closed_loop(with_suite('payload_gnss'), scenario, FailureLimits())
    bag = tmp_path / 'gnss'
    write_run_bag(result, bag)
    counts = decode_every_channel(bag)
    topics = read_suite_topics(bag)
    assert not topics['malformed']
    samples = topics['measurement_samples']
    assert counts['/uav_payload/measurement'] == len(samples) == len(result.samples)
    fixes = [s for s in samples if 'payload_y' in s.channels]
    assert len(fixes) == pytest.approx(10 * scenario.duration_s, abs=1)
    assert all(abs(s.log_s - s.stamp_s - 0.05) < 1e-9 for s in fixes[1:])  # 50 ms late
    vehicle = [s for s in samples if 'y' in s.channels]
    assert len(vehicle) == len(result.t) and all(s.log_s == s.stamp_s for s in vehicle)
    report = analyse_bag(bag)
    assert report['segments'] and report['estimation']['rms_error']['theta'] < 0.03
    # the samples are the measurement topic, and the accepted setpoints the setpoints: nothing is missing
    assert report['missing_topics'] == []
    # the encoder's step messages are y, z, theta, phi: the paper's channels, but not its suite
    encoder = tmp_path / 'encoder'
    params = yaml.safe_dump(merge_node_overrides(load_yaml(PARAMS_FILE), {name: {'sensor_suite': 'encoder'} for name in
                                                                         ('sim_node', 'estimator_node')}))
    write_run_bag(run_closed_loop(with_suite('encoder'), scenario, FailureLimits()), encoder, params)
    assert any("paper's sensors only" in m for m in analyse_bag(encoder)['not_computed'])


def test_a_batch_of_a_suite_flies_run_by_run_as_each_alone():
    scenario = load_scenarios()[5]
    suite = with_suite('camera')
    alone = run_closed_loop(suite, scenario, FailureLimits())
    batch = fly_runs([(suite, scenario)] * 2, FailureLimits())
    for result in batch:
        np.testing.assert_array_equal(result.state, alone.state)
    mixed = SuiteParameters(suite.sim, dict(suite.estimator, sensor_suite='paper'), suite.controller)
    with pytest.raises(ValueError, match='one suite'):
        run_closed_loop(mixed, scenario)
