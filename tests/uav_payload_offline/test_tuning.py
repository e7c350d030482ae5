"""Robust tuning on a real Dask cluster: the study searches the law's weights over the campaign's
draws, resumes, writes the best as a params file the suite loads, and evaluates it on held-out draws."""

import json

import pytest
import yaml

from uav_payload_core.config import load_suite_parameters
from uav_payload_offline.campaign_table import RUNS_DIR
from uav_payload_offline.campaign_cli import main
from uav_payload_offline.tuning import score, search_space

CAMPAIGN = """\
scenarios:
  - {number: 1, name: short_move, duration_s: 3.0, initial_state: [0, 0, 2, 0, 0, 0, 0, 0],
     setpoints: [{t: 0, y: 0.4, z: 2.0}]}
samples: 6
seed: 7
sampler: sobol
batch_size: 3
variants:
  hinf+integral: {controller_type: hinf, integral_action: true, reference_mode: step}
uncertain:
  payload_mass_ratio: {uniform: [0.8, 1.2]}
  wind_y_n: {uniform: [0.0, 0.5]}
success: {max_steady_error_m: 0.05, max_final_swing_rad: 0.05, require_settled: false}
"""


def test_a_study_tunes_resumes_and_writes_params_the_suite_loads(tmp_path, capsys):
    path = tmp_path / 'campaign.yaml'
    path.write_text(CAMPAIGN)
    out = tmp_path / 'tuned'
    args = [str(path), '--out', str(out), '--law', 'hinf+integral', '--samples', '3', '--workers', '2']
    assert main(['tune', *args, '--trials', '2']) == 0
    first = capsys.readouterr().out
    assert sum(line.startswith('trial ') for line in first.splitlines()) == 2 and 'held out (seed 8)' in first
    # the same command with more trials resumes the study: only the third trial is flown
    assert main(['tune', *args, '--trials', '3']) == 0
    again = capsys.readouterr().out
    assert 'trial 2:' in again and 'trial 0:' not in again
    summary = json.loads((out / 'held_out.json').read_text())
    assert summary['trials'] == 3 and set(summary['held_out']) >= {'best', 'start', 'seed'}
    # the held-out flight of the best is in a folder of its trial's own: a new best never meets an old one's
    assert (out / f"held_out_best_{summary['best_trial']:04d}" / 'runs.parquet').exists()
    # trial 0 is the law as it was: its settings are the variant's own
    assert (out / 'trials' / '0000' / 'runs.parquet').exists()
    # a trial's 3 runs in a task for each of the 2 workers (2 + 1), not the campaign's batch of 3 on one
    assert len(list((out / 'trials' / '0000' / RUNS_DIR).glob('*.parquet'))) == 2
    tuned = load_suite_parameters(out / 'best_params.yaml')
    best = summary['best_settings']
    assert tuned.controller['controller_type'] == 'hinf' and tuned.controller['integral_action'] is True
    assert tuned.controller['r'] == pytest.approx(best.get('r', tuned.controller['r']))
    assert yaml.safe_load((out / 'best_params.yaml').read_text())  # a params file, the suite's layout
    assert main(['tune', str(path), '--out', str(tmp_path / 'x'), '--law', 'nope', '--trials', '1']) == 2
    assert "no variant 'nope'" in capsys.readouterr().err


def test_the_objective_puts_success_first_and_penalises_slow_settling():
    rows = {'success': [True] * 10, 'peak_swing_rad': [0.2] * 10, 'steady_error_m': [0.01] * 10,
            'final_torque_std_nm': [0.05] * 10, 'settling_time_s': [5.0] * 10}
    good = score(rows, 6.4)
    one_failure = score(dict(rows, success=[False] + [True] * 9), 6.4)
    no_swing = score(dict(rows, peak_swing_rad=[0.0] * 10), 6.4)
    slow = score(dict(rows, settling_time_s=[8.0] * 10), 6.4)
    assert one_failure.objective - good.objective == pytest.approx(10.0)
    assert 0 < good.objective - no_swing.objective < one_failure.objective - good.objective
    assert slow.objective > good.objective
    values = {'position_bandwidth_rad_s': 1.5, 'position_damping': 1.0, 'attitude_bandwidth_rad_s': 25.0,
              'swing_damping_gain': 0.6}
    assert [w.name for w in search_space('swing_damper', values, {'process_noise_diag': [1.0]})][-2:] == \
        ['filter_process_noise_factor', 'filter_rotation_noise_factor']


def test_the_filter_noise_factors_scale_all_of_it_then_the_swing_and_roll_part():
    values = {'Q_diag': [10.0, 1.0, 10.0, 1.0, 1.0, 1.0, 1.0, 1.0], 'r': 0.1, 'rho': 10.0}
    base = [1e-6, 1e-3] * 4  # positions, rates: y, z, theta, phi
    space = search_space('hinf', values, {'process_noise_diag': base})
    controller, estimator = dict(values), {'process_noise_diag': list(base)}
    for name, value in (('filter_process_noise_factor', 0.5), ('filter_rotation_noise_factor', 0.1)):
        next(w for w in space if w.name == name).apply(controller, estimator, value)
    # y, ydot, z, zdot halved; theta, thetadot, phi, phidot halved and then a tenth of that
    assert estimator['process_noise_diag'] == pytest.approx([5e-7, 5e-4, 5e-7, 5e-4, 5e-8, 5e-5, 5e-8, 5e-5])
    assert [w.name for w in space].index('filter_rotation_noise_factor') > \
        [w.name for w in space].index('filter_process_noise_factor')


def test_the_clamp_is_searched_around_the_laws_own_and_stays_off_where_it_is_off():
    values = {'Q_diag': [10.0, 1.0, 10.0, 1.0, 1.0, 1.0, 1.0, 1.0], 'r': 0.1, 'rho': 10.0,
              'position_error_clamp_m': 0.5}
    space = {w.name: w for w in search_space('hinf', values, {'process_noise_diag': [1.0]})}
    assert (space['position_error_clamp_m'].low, space['position_error_clamp_m'].high) == pytest.approx((0.05, 5.0))
    controller = dict(values)
    space['position_error_clamp_m'].apply(controller, {}, 0.3)
    assert controller['position_error_clamp_m'] == 0.3
    assert (space['filter_process_noise_factor'].low, space['filter_process_noise_factor'].high) == (0.01, 10.0)
    off = search_space('hinf', dict(values, position_error_clamp_m=0.0), {'process_noise_diag': [1.0]})
    assert 'position_error_clamp_m' not in {w.name for w in off}


def test_a_study_whose_every_trial_the_campaign_refuses_stops_and_says_why(tmp_path, monkeypatch):
    from uav_payload_offline import tuning
    from uav_payload_offline.campaign_spec import CampaignError

    path = tmp_path / 'campaign.yaml'
    path.write_text(CAMPAIGN)
    flown = []

    def refused(*args, **kwargs):
        flown.append(1)
        raise CampaignError('params_file: unknown parameter(s) for estimator_node: a_new_one')

    monkeypatch.setattr(tuning, '_fly', refused)
    with pytest.raises(CampaignError, match='5 trials in a row failed; the last: .*a_new_one'):
        tuning.tune(path, 'hinf+integral', 3, tmp_path / 'out', client=None, progress=lambda line: None)
    assert len(flown) == tuning.MAX_FAILED_IN_A_ROW  # not for ever


def test_the_wind_states_noise_is_searched_where_the_filter_has_them():
    values = {'Q_diag': [10.0, 1.0, 10.0, 1.0, 1.0, 1.0, 1.0, 1.0], 'r': 0.1, 'rho': 10.0}
    space = {w.name: w for w in search_space('hinf', values, {'process_noise_diag': [1.0],
                                                              'wind_force_noise_n2_s': 0.01})}
    weight = space['wind_force_noise_n2_s']
    assert (weight.low, weight.high) == pytest.approx((0.01 / 30, 0.3))
    estimator = {'wind_force_noise_n2_s': 0.01}
    weight.apply(dict(values), estimator, 0.05)
    assert estimator['wind_force_noise_n2_s'] == 0.05
    off = search_space('hinf', values, {'process_noise_diag': [1.0], 'wind_force_noise_n2_s': 0.0})
    assert 'wind_force_noise_n2_s' not in {w.name for w in off}
