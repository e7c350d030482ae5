"""Margin sweeps in a campaign: a grid of command delays flown at hover, the sweep's margin with its
Wilson interval beside the hover linearisation's, and the maps' factors picked by what decides."""

import numpy as np
import pytest

from uav_payload_offline.campaign import build_tasks, fly_task
from uav_payload_offline.campaign_report import deciding_factors, margin_rows, theory_margin
from uav_payload_offline.campaign_spec import CampaignError, load_campaign

SWEEP = """\
scenarios:
  - {number: 1, name: hover, duration_s: 3.0, initial_state: [0, 0, 2, 0, 0.1, 0, 0, 0],
     setpoints: [{t: 0, y: 0.0, z: 2.0}]}
samples: 12
seed: 3
sampler: sobol
batch_size: 12
variants:
  hinf: {controller_type: hinf}
uncertain:
  command_delay_s: {grid: [0.0, 0.004, 0.012]}
  motor_time_constant_s: 0.0
success: {max_steady_error_m: 0.05, max_final_swing_rad: 0.05, max_final_saturated_fraction: 0.05}
"""


def test_a_delay_sweep_finds_the_margin_the_hover_linearisation_predicts(tmp_path):
    path = tmp_path / 'sweep.yaml'
    path.write_text(SWEEP)
    campaign = load_campaign(path)
    assert campaign.uncertain['command_delay_s'].values == (0.0, 0.004, 0.012)
    rows = [row for task in build_tasks(campaign) for row in fly_task(task)]
    assert sorted({r['command_delay_s'] for r in rows}) == [0.0, 0.004, 0.012]
    cols = {name: np.array([r[name] for r in rows]) for name in rows[0]}
    (hinf,) = margin_rows(cols, 'command_delay_s', campaign.uncertain['command_delay_s'].values)
    rates = {value: rate for value, _, _, rate, _, _ in hinf['rates']}
    # 12 ms is past the paper's law's margin: its roll loop limit-cycles on the torque limit
    assert rates[0.0] == 1.0 and rates[0.004] == 1.0 and rates[0.012] == 0.0
    assert hinf['margin'] == 0.004 and hinf['high'] == 0.004
    theory = theory_margin(campaign, 'hinf', 'command_delay_s')
    assert 0.004 < theory < 0.012
    saturated = cols['final_saturated_fraction'][cols['command_delay_s'] == 0.012]
    assert saturated.min() > 0.05 and cols['final_torque_std_nm'][cols['command_delay_s'] == 0.0].max() < 0.6


def test_a_law_that_compensates_each_runs_delay_holds_past_its_margin(tmp_path):
    path = tmp_path / 'sweep.yaml'
    path.write_text(SWEEP.replace('  hinf: {controller_type: hinf}\n',
                                  '  hinf compensated: {controller_type: hinf, compensate_delay: true}\n'))
    campaign = load_campaign(path)
    tasks = build_tasks(campaign)
    # a batch shares the controller's values: a task for each delay
    assert len(tasks) == 3 and len({t.key for t in tasks}) == 3
    for task in tasks:
        assert len({r.values['command_delay_s'] for r in task.runs}) == 1
        for r in task.runs:
            assert r.suite.controller['delay_compensation_s'] == r.suite.sim['command_delay_s'] == \
                r.values['command_delay_s']
    rows = [row for task in tasks for row in fly_task(task)]
    cols = {name: np.array([r[name] for r in rows]) for name in rows[0]}
    (compensated,) = margin_rows(cols, 'command_delay_s', campaign.uncertain['command_delay_s'].values)
    # 12 ms, three times the uncompensated law's margin (the test above), is flown as if on time
    assert compensated['margin'] == 0.012
    assert cols['final_torque_std_nm'].max() < 0.6
    assert np.isnan(theory_margin(campaign, 'hinf compensated', 'command_delay_s'))
    # with jitter the law compensates the mean delay: the jitter's half is as likely to come as not
    (variant,) = campaign.variants
    suite, _ = campaign.run(variant, campaign.scenarios[0], 0, {'command_delay_s': 0.05, 'command_delay_jitter_s': 0.004})
    assert suite.controller['delay_compensation_s'] == pytest.approx(0.052, abs=1e-15)
    path.write_text(SWEEP.replace('{controller_type: hinf}', '{controller_type: hinf, compensate_delay: 1}'))
    with pytest.raises(CampaignError, match='compensate_delay must be true or false'):
        load_campaign(path)
    path.write_text(SWEEP.replace('{controller_type: hinf}',
                                  '{controller_type: hinf, compensate_delay: true, delay_compensation_s: 0.01}'))
    with pytest.raises(CampaignError, match='give one or the other'):
        load_campaign(path)


def test_a_grid_must_increase_and_a_bound_must_be_known(tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text(SWEEP.replace('[0.0, 0.004, 0.012]', '[0.0, 0.012, 0.004]'))
    with pytest.raises(CampaignError, match='command_delay_s.grid must increase'):
        load_campaign(path)
    path.write_text(SWEEP.replace('max_final_saturated_fraction', 'max_chatter'))
    with pytest.raises(CampaignError, match='success'):
        load_campaign(path)
    bound = 'max_final_saturated_fraction: 0.05'
    path.write_text(SWEEP.replace(bound, f'{bound}, require_settled: 1'))
    with pytest.raises(CampaignError, match='success.require_settled must be true or false'):
        load_campaign(path)
    path.write_text(SWEEP.replace(bound, f'{bound}, require_settled: false'))
    assert not load_campaign(path).success.require_settled


def test_the_maps_default_to_the_quantities_that_decide_failure():
    rng = np.random.default_rng(0)
    n = 400
    cols = {'link_length_ratio': rng.uniform(0.8, 1.2, n), 'wind_y_n': rng.uniform(0, 1, n),
            'payload_mass_ratio': rng.uniform(0.5, 1.5, n)}
    cols['success'] = cols['wind_y_n'] + 0.5 * cols['payload_mass_ratio'] < 1.0
    cols['steady_error_m'] = np.where(cols['success'], 0.01 * cols['wind_y_n'], np.nan)
    assert deciding_factors(cols, ['link_length_ratio', 'payload_mass_ratio', 'wind_y_n']) == \
        ('wind_y_n', 'payload_mass_ratio')
    assert deciding_factors(cols, ['wind_y_n']) is None


def test_every_campaign_file_of_the_project_loads_and_its_batches_share_their_nodes():
    from pathlib import Path

    import yaml

    config = Path(__file__).resolve().parents[2] / 'config'
    files = [p for p in sorted(config.glob('*.yaml')) if 'variants' in (yaml.safe_load(p.read_text()) or {})]
    assert {'campaign.yaml', 'margins_delay.yaml', 'margins_jitter.yaml', 'margins_lag.yaml'} <= {p.name for p in files}
    for path in files:
        campaign = load_campaign(path)
        tasks = build_tasks(campaign)
        assert sum(len(t.runs) for t in tasks) == sum(v.samples for v in campaign.variants) * len(campaign.scenarios)
        for task in tasks:
            first = task.runs[0].suite
            assert all(r.suite.controller == first.controller and r.suite.estimator == first.estimator
                       for r in task.runs), (path.name, task.key)


def test_the_tuned_law_in_other_campaign_files_is_campaign_yamls():
    # a campaign file cannot include another: the copies of the tuned weights must not drift from it
    from pathlib import Path

    config = Path(__file__).resolve().parents[2] / 'config'
    tuned = next(v for v in load_campaign(config / 'campaign.yaml').variants if v.name == 'hinf+integral tuned')
    copies = [v for v in load_campaign(config / 'campaign_sensors_laws.yaml').variants
              if v.name.startswith('hinf+integral tuned/')]
    assert len(copies) == 5
    for copy in copies:
        assert copy.estimator == tuned.estimator, copy.name
        assert {k: v for k, v in copy.controller.items() if k != 'sensor_suite'} == \
            {k: v for k, v in tuned.controller.items() if k != 'sensor_suite'}, copy.name


def test_a_variant_whose_filter_models_the_motors_gets_each_runs(tmp_path):
    path = tmp_path / 'lag.yaml'
    path.write_text(SWEEP.replace('{controller_type: hinf}', '{controller_type: hinf, model_motors: true}')
                    .replace('command_delay_s: {grid: [0.0, 0.004, 0.012]}', 'command_delay_s: 0.0')
                    .replace('motor_time_constant_s: 0.0', 'motor_time_constant_s: {grid: [0.0, 0.03]}'))
    campaign = load_campaign(path)
    tasks = build_tasks(campaign)
    assert len(tasks) == 2
    for task in tasks:
        for r in task.runs:
            T = r.values['motor_time_constant_s']
            assert r.suite.estimator['filter_lift_time_constant_s'] == r.suite.estimator['filter_torque_time_constant_s'] \
                == r.suite.sim['lift_time_constant_s'] == r.suite.sim['torque_time_constant_s'] == T
    path.write_text(SWEEP.replace('{controller_type: hinf}', '{controller_type: hinf, model_motors: true, '
                                  'estimator: {filter_lift_time_constant_s: 0.01}}'))
    with pytest.raises(CampaignError, match='give one or the other'):
        load_campaign(path)


def test_the_tuned_law_keeps_at_least_the_default_laws_margins():
    # its quiet torque is not bought with margin: the sampled hover loop's delay and lag margins
    from pathlib import Path

    from uav_payload_analysis.margins import hover_loop, sampled_delay_margin, sampled_lag_margin

    campaign = load_campaign(Path(__file__).resolve().parents[2] / 'config' / 'campaign.yaml')
    margins = {}
    for name in ('hinf+integral', 'hinf+integral tuned'):
        variant = next(v for v in campaign.variants if v.name == name)
        loop = hover_loop(dict(campaign.base.controller, **variant.controller))
        margins[name] = (sampled_delay_margin(loop), sampled_lag_margin(loop))
    # 2026-12-18: 8.0 ms and 41 ms, tuned 9.8 ms and 50 ms
    assert margins['hinf+integral tuned'][0] >= margins['hinf+integral'][0]
    assert margins['hinf+integral tuned'][1] >= margins['hinf+integral'][1]
