"""NEES and NIS from a bag by replaying the filter's covariance: the replay reproduces the recorded
estimates exactly, a well-tuned filter is consistent, an overconfident one is caught."""

import dataclasses

import numpy as np
import pytest
import yaml

from uav_payload_analysis.analysis import analyse_bag
from uav_payload_core.bagread import read_suite_topics
from uav_payload_analysis.consistency import filter_consistency
from uav_payload_core.layout import INPUT_CONVENTIONS
from uav_payload_core.config import load_suite_parameters, suite_params_text
from uav_payload_offline.closed_loop import run_closed_loop, write_run_bag
from uav_payload_core.scenarios import load_scenarios

from ..conftest import PARAMS_FILE, SCENARIOS_FILE


def fly(tmp_path, name, estimator_overrides=None, inputs=None):
    document = yaml.safe_load(PARAMS_FILE.read_text())
    document['/**/estimator_node']['ros__parameters'].update(estimator_overrides or {})
    params_file = tmp_path / f'{name}.yaml'
    params_file.write_text(yaml.safe_dump(document))
    suite = load_suite_parameters(params_file, inputs)
    scenario = dataclasses.replace(load_scenarios(SCENARIOS_FILE)[1], duration_s=8.0)
    path = tmp_path / name
    write_run_bag(run_closed_loop(suite, scenario), path, suite_params_text(params_file, inputs))
    return path, suite


@pytest.mark.parametrize('inputs', INPUT_CONVENTIONS)
def test_the_replay_reproduces_the_estimates_and_a_tuned_filter_is_consistent(tmp_path, inputs):
    path, _ = fly(tmp_path, 'tuned', inputs=inputs)
    result = analyse_bag(path)['estimation']['nees_nis']
    assert result['replay_max_abs_diff'] < 1e-9 and result['replay_mismatch_steps'] == 0
    assert result['steps'] == 800 - result['warmup_steps']
    # R matches the sensor noise: the innovations are chi-square with 4 dof
    assert 3.4 < result['nis']['mean'] < 4.6
    assert 0.9 < result['nis']['fraction_in_interval'] < 0.99
    # Q > 0 for a plant with no process noise: P bounds the error from above, so NEES sits below 8
    assert result['nees']['mean'] < 8.0


def test_an_overconfident_filter_shows_in_nis(tmp_path):
    # the filter believes the sensors are 5x better than they are: innovations 25x the assumed variance
    path, _ = fly(tmp_path, 'overconfident', {'measurement_noise_std': [0.002, 0.002, 0.001, 0.001]})
    result = analyse_bag(path)['estimation']['nees_nis']
    assert result['replay_max_abs_diff'] < 1e-9
    assert result['nis']['mean'] > 20.0 and result['nis']['fraction_in_interval'] < 0.5
    assert result['nees']['mean'] > 8.0


def test_estimates_the_filter_did_not_produce_are_counted(tmp_path):
    path, suite = fly(tmp_path, 'tampered')
    topics = read_suite_topics(path)
    est = topics['state_estimate']
    est.position[400:410, 0] += 0.01
    result = filter_consistency(topics['state'], topics['measurement'], est, topics['command'], suite.estimator)
    # the ten tampered estimates differ from their replays, and so does the first honest one, which the
    # replay predicts from a tampered estimate; from the next on the replay follows the bag again
    assert result['replay_mismatch_steps'] == 11
    assert 0.005 < result['replay_max_abs_diff'] < 0.1  # m and m/s: the 1 cm offset and what it does to the rates


def test_a_bag_without_commands_gives_no_replay(tmp_path):
    path, suite = fly(tmp_path, 'nocmd')
    topics = read_suite_topics(path)
    cmd = topics['command']
    empty = dataclasses.replace(cmd, stamp_s=cmd.stamp_s[:0], log_s=cmd.log_s[:0], frame_id=[],
                                wrench=np.zeros((0, 3)))
    assert filter_consistency(topics['state'], topics['measurement'], topics['state_estimate'], empty,
                              suite.estimator) is None


def test_a_filter_with_the_wind_states_replays_exactly_and_its_nees_is_of_the_8_states(tmp_path):
    # the force is not in the bag: the replay estimates it again, by the same recursion
    path, _ = fly(tmp_path, 'windy', {'wind_force_noise_n2_s': 0.01})
    result = analyse_bag(path)['estimation']['nees_nis']
    assert result['replay_max_abs_diff'] < 1e-9 and result['replay_mismatch_steps'] == 0
    assert 3.4 < result['nis']['mean'] < 4.6
    assert result['nees']['mean'] < 8.0
