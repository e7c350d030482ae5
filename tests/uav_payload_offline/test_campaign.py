"""Robustness campaigns on real Dask clusters: a LocalCluster, a scheduler and two workers started
as separate commands, a worker killed mid-campaign, Ctrl-C and resume, reproducibility, failures
and exceptions recorded with the run, the report, and the campaign file's one-line errors."""

import dataclasses
import json
import re
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from uav_payload_core.bagread import read_suite_topics
from uav_payload_offline.campaign import Task, build_tasks, fly_task
from uav_payload_offline.campaign_table import TIMING_COLUMNS, read_table
from uav_payload_offline.campaign_cli import main
from uav_payload_offline.campaign_report import wilson_interval
from uav_payload_offline.campaign_spec import CampaignError, SuccessBounds, load_campaign
from ..conftest import LEFTOVER_VARIABLE, decode_every_channel, leftovers

VENV_BIN = Path(sys.executable).parent

CAMPAIGN = """\
scenarios:
  - {{number: 1, name: short_move, duration_s: {duration}, initial_state: [0, 0, 2, 0, 0, 0, 0, 0],
     setpoints: [{{t: 0, y: 0.4, z: 2.0}}]}}
samples: {samples}
seed: {seed}
sampler: {sampler}
batch_size: {batch}
variants:
  hinf: {{controller_type: hinf}}
  hinf+integral: {{controller_type: hinf, integral_action: true}}
  lqr: {{controller_type: lqr}}
uncertain:
  payload_mass_ratio: {{uniform: [0.5, 1.5]}}
  link_length_ratio: {{uniform: [0.8, 1.2]}}
  wind_y_n: {{uniform: [0.0, 1.0]}}
  initial_theta_rad: {{normal: [0.0, 0.1]}}
success: {{max_steady_error_m: 0.05, max_final_swing_rad: 0.05}}
"""


def campaign_file(tmp_path, name='campaign.yaml', duration=3.0, samples=8, seed=5, sampler='sobol', batch=4):
    path = tmp_path / name
    path.write_text(CAMPAIGN.format(duration=duration, samples=samples, seed=seed, sampler=sampler, batch=batch))
    return path


def deterministic(table):
    """The table without the machine-dependent columns, sorted by run, NaN as a string (NaN != NaN)."""
    cols = {name: table.column(name).to_pylist() for name in table.column_names if name not in TIMING_COLUMNS}
    order = np.argsort(cols['run_id'])
    return {name: [_same(values[i]) for i in order] for name, values in cols.items()}


def _same(value):
    return 'nan' if isinstance(value, float) and value != value else value


def cli(*args, **kwargs):
    return subprocess.Popen([str(VENV_BIN / 'uav_payload_campaign'), *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


def test_a_small_campaign_on_a_local_cluster_fills_the_table(tmp_path, capsys):
    path = campaign_file(tmp_path)
    out = tmp_path / 'out'
    assert main([str(path), '--out', str(out), '--workers', '2']) == 0
    table = pq.read_table(out / 'runs.parquet')
    assert table.num_rows == 3 * 8
    cols = table.to_pydict()
    assert sorted(set(cols['variant'])) == ['hinf', 'hinf+integral', 'lqr']
    # every variant sees the same draws and the same seeds
    for variant in ('hinf', 'lqr'):
        mine = [i for i, v in enumerate(cols['variant']) if v == variant]
        assert [cols['payload_mass_ratio'][i] for i in mine] == [cols['payload_mass_ratio'][i] for i in
                                                                 [j for j, v in enumerate(cols['variant']) if v == 'hinf']]
    assert len(set(cols['seed'])) == 8
    assert all(0.5 <= m <= 1.5 for m in cols['payload_mass_ratio'])
    assert all(r == '' for r in cols['failure_reason'])
    # integral action removes the steady error that wind and a wrong mass leave the paper's law
    hinf = [e for v, e in zip(cols['variant'], cols['steady_error_m']) if v == 'hinf']
    integral = [e for v, e in zip(cols['variant'], cols['steady_error_m']) if v == 'hinf+integral']
    assert np.median(integral) < np.median(hinf)
    meta = table.schema.metadata
    assert meta[b'campaign'].decode() == path.read_text()
    assert 'uav_payload_offline' in json.loads(meta[b'versions'])
    err = capsys.readouterr().err
    assert '24/24 runs' in err
    # the throughput: simulated seconds per CPU second of the workers, a figure and not a column
    rate = float(re.search(r'(\d+) simulated s per CPU s', err.strip().splitlines()[-1]).group(1))
    assert rate > 0 and 'cpu_s' not in table.column_names


def test_the_same_seed_gives_the_same_table_and_another_seed_other_draws(tmp_path):
    path = campaign_file(tmp_path, samples=6)
    campaign = load_campaign(path)
    first = [row for task in build_tasks(campaign) for row in fly_task(task)]
    again = [row for task in build_tasks(load_campaign(path)) for row in fly_task(task)]
    strip = [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in first]
    assert json.dumps(strip, default=str) == json.dumps([{k: v for k, v in r.items() if k not in TIMING_COLUMNS}
                                                         for r in again], default=str)
    other = load_campaign(campaign_file(tmp_path, 'other.yaml', samples=6, seed=6))
    assert not np.array_equal(other.draws(), campaign.draws())
    for sampler in ('random', 'lhs'):
        draws = load_campaign(campaign_file(tmp_path, f'{sampler}.yaml', samples=6, sampler=sampler)).draws()
        assert draws.shape == (6, 4) and np.all((draws[:, 0] >= 0.5) & (draws[:, 0] <= 1.5))


@pytest.fixture
def dask_cluster(tmp_path):
    """A scheduler and two workers started as separate commands on localhost: (scheduler file, workers)."""
    scheduler_file = tmp_path / 'scheduler.json'
    env = dict(os.environ, OMP_NUM_THREADS='1', OPENBLAS_NUM_THREADS='1')
    procs = [subprocess.Popen([str(VENV_BIN / 'dask'), 'scheduler', '--host', '127.0.0.1', '--port', '0',
                               '--no-dashboard', '--scheduler-file', str(scheduler_file)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, start_new_session=True)]
    end = time.monotonic() + 30.0
    while not scheduler_file.exists() and time.monotonic() < end:
        time.sleep(0.1)
    assert scheduler_file.exists(), 'the scheduler did not start'
    workers = [subprocess.Popen([str(VENV_BIN / 'dask'), 'worker', '--scheduler-file', str(scheduler_file),
                                 '--host', '127.0.0.1', '--nthreads', '1', '--no-dashboard', '--name', f'w{i}'],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, start_new_session=True)
               for i in range(2)]
    procs += workers
    from distributed import Client

    with Client(scheduler_file=str(scheduler_file), timeout='30s') as client:
        client.wait_for_workers(2, timeout=60)
    yield scheduler_file, workers
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)


def test_a_campaign_on_a_scheduler_and_two_workers_by_address(tmp_path, dask_cluster):
    scheduler_file, _ = dask_cluster
    address = json.loads(scheduler_file.read_text())['address']
    assert address.startswith('tcp://127.0.0.1:')
    path = campaign_file(tmp_path, samples=6, batch=2)
    proc = cli(path, '--out', tmp_path / 'out', '--scheduler', address)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    table = pq.read_table(tmp_path / 'out' / 'runs.parquet')
    assert table.num_rows == 18
    from distributed import Client

    with Client(address, timeout='30s') as client:
        assert len(client.scheduler_info()['workers']) == 2


def test_a_worker_killed_mid_campaign_and_the_campaign_still_ends_with_every_run(tmp_path, dask_cluster):
    scheduler_file, workers = dask_cluster
    path = campaign_file(tmp_path, duration=3.0, samples=6, batch=1)  # 18 runs in 18 parts
    out = tmp_path / 'out'
    proc = cli(path, '--out', out, '--scheduler-file', scheduler_file)
    end = time.monotonic() + 120.0
    while time.monotonic() < end and len(list((out / 'runs').glob('*.parquet'))) < 3:
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()[1]
    os.killpg(workers[0].pid, signal.SIGKILL)  # the worker and its nanny, mid-task
    stdout, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    table = pq.read_table(out / 'runs.parquet')
    assert table.num_rows == 3 * 6 and len(set(table.column('run_id').to_pylist())) == 18


def test_ctrl_c_then_the_same_command_gives_the_table_of_an_uninterrupted_run(tmp_path):
    # 24 runs of 3 s in 24 parts of one run (a run alone takes the one-run path, the quickest), about
    # 3 s of flying here: the Ctrl-C goes as soon as the first part has landed, so the campaign is
    # always mid-way (waiting for the 4th part of 48 runs missed the end twice on a loaded machine)
    path = campaign_file(tmp_path, duration=3.0, samples=8, batch=1)
    out = tmp_path / 'interrupted'
    tag = f'campaign-{time.time_ns()}'
    proc = cli(path, '--out', out, '--workers', '2', start_new_session=True, env={**os.environ, LEFTOVER_VARIABLE: tag})
    end = time.monotonic() + 120.0
    while time.monotonic() < end and not any((out / 'runs').glob('*.parquet')):
        time.sleep(0.02)
    assert len(leftovers(tag, 0.0)) >= 3  # the campaign and its two workers at least
    os.killpg(proc.pid, signal.SIGINT)  # as Ctrl-C in a terminal: the whole process group
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert leftovers(tag, 10.0) == {}  # no worker, nanny or spawned process left behind
    assert 'the same command resumes' in err and not (out / 'runs.parquet').exists()
    parts = len(list((out / 'runs').glob('*.parquet')))
    assert 1 <= parts < 24
    resumed = cli(path, '--out', out, '--workers', '2')
    stdout, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err
    assert f'{3 * 8 - parts} runs flown now' in stdout  # only what was missing
    whole = tmp_path / 'whole'
    assert main([str(path), '--out', str(whole), '--workers', '2']) == 0
    assert deterministic(read_table(out)) == deterministic(read_table(whole))
    assert read_table(out).num_rows == 24


def test_a_diverging_run_is_a_failure_with_its_reason_and_an_exception_is_kept_with_its_traceback(tmp_path):
    path = campaign_file(tmp_path, samples=4)
    text = path.read_text() + 'limits: {y_range_m: [-0.2, 0.2]}\n'  # the 0.4 m move leaves this envelope
    path.write_text(text)
    campaign = load_campaign(path)
    tasks = build_tasks(campaign)
    rows = [row for task in tasks for row in fly_task(task)]
    assert all(r['failure_reason'] == 'left the flight envelope' and not r['success'] for r in rows)
    assert all(r['flown_s'] < 3.0 for r in rows)
    # a run that raises: its task's other runs still fly, its row keeps the traceback and its inputs
    # (settings are validated when they are made: the run that raises starts below the ground)
    good = tasks[0].runs[0]
    underground = dataclasses.replace(good.scenario, initial_state=(0.0, 0.0, -5.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    broken = type(good)(good.run_id + '-broken', good.variant, good.sample, good.values, good.suite, underground)
    task = Task('t', (broken, good), campaign.limits, SuccessBounds(1.0, 1.0), True)
    bad_row, good_row = fly_task(task)
    assert bad_row['failure_reason'].startswith('exception: ValueError') and 'below the ground' in bad_row['traceback']
    assert bad_row['payload_mass_ratio'] == good.values['payload_mass_ratio']
    assert good_row['traceback'] == '' and good_row['failure_reason'] == 'left the flight envelope'


def test_the_report_has_rates_percentiles_maps_and_worst_runs_that_analyse_as_bags(tmp_path):
    path = campaign_file(tmp_path, samples=8)
    out = tmp_path / 'out'
    assert main([str(path), '--out', str(out), '--workers', '1']) == 0
    assert main(['report', str(out), '--worst', '1', '--factors', 'payload_mass_ratio,wind_y_n']) == 0
    report = out / 'report'
    md = (report / 'report.md').read_text()
    assert '## Success rate' in md and '95 % interval' in md and 'steady_error_m [m]' in md
    assert len(list((report / 'maps').glob('*.png'))) == 3
    bags = sorted((report / 'worst').iterdir())
    assert len(bags) == 3
    topics = read_suite_topics(bags[0])
    assert len(topics['state'].stamp_s) > 100
    html = (report / 'report.html').read_text()
    assert 'data:image/png;base64' in html
    # a re-flown run is the run of the table
    table = read_table(out).to_pydict()
    run = bags[0].name.replace('_1_', '/1/').replace('hinf_integral', 'hinf+integral')
    i = table['run_id'].index(run)
    assert main(['refly', str(out), run, '--bag', str(tmp_path / 'again')]) == 0
    again = read_suite_topics(tmp_path / 'again')
    assert decode_every_channel(tmp_path / 'again')['/uav_payload/state'] == len(again['state'].stamp_s)
    assert decode_every_channel(bags[0])['/uav_payload/state'] == len(topics['state'].stamp_s)
    np.testing.assert_allclose(np.abs(again['state'].position[:, 2]).max(), table['peak_swing_rad'][i], rtol=1e-9)


def test_wilson_interval_brackets_the_rate():
    lo, hi = wilson_interval(0, 20)
    assert lo == 0.0 and 0.1 < hi < 0.2
    lo, hi = wilson_interval(50, 100)
    assert lo < 0.5 < hi and hi - lo == pytest.approx(2 * 1.96 * 0.05, rel=0.05)


@pytest.mark.parametrize('change, message', [
    ('samples: 8', None),
    ('sampler: sobol', None),
    ('samples: -3', 'samples must be >= 1'),
    ('sampler: halton', 'sampler must be one of random, sobol, lhs'),
])
def test_campaign_file_errors_are_one_line_naming_the_key(tmp_path, change, message):
    path = campaign_file(tmp_path)
    if message is None:
        load_campaign(path)
        return
    key = change.split(':')[0]
    text = '\n'.join(change if line.startswith(key + ':') else line for line in path.read_text().splitlines())
    path.write_text(text + '\n')
    with pytest.raises(CampaignError, match=message):
        load_campaign(path)


@pytest.mark.parametrize('text, message', [
    ('uncertain:\n  payload_mass: {uniform: [0.5, 1.5]}\n', "unknown quantity 'payload_mass'"),
    ('uncertain:\n  wind_force_n[2]: {uniform: [0.0, 1.0]}\n', "unknown quantity 'wind_force_n\\[2\\]'"),
    ('uncertain:\n  sensor_noise_std[1]: {uniform: [-1.0, 0.0]}\n', 'sensor_noise_std'),
    ('uncertain:\n  wind_y_n: {uniform: [1.0, 0.0]}\n', 'uncertain.wind_y_n.uniform needs low < high'),
    ('uncertain:\n  payload_mass_ratio: {normal: [0.0, 0.5]}\n', 'gives a bad plant'),
    ('variants:\n  x: {controller_type: pid}\n', 'variants.x'),
    ('variants:\n  x: {rho: 20.0, gain: 2}\n', "unknown controller parameter 'gain'"),
    ('scenarios: [42]\n', 'scenarios\\[0\\]: no scenario 42'),
    ('colour: red\n', 'unknown key\\(s\\) colour'),
])
def test_bad_campaign_files_name_what_is_wrong(tmp_path, capsys, text, message):
    path = tmp_path / 'bad.yaml'
    base = 'samples: 4\nvariants:\n  hinf: {controller_type: hinf}\n' if not text.startswith('variants') else 'samples: 4\n'
    path.write_text(base + text)
    with pytest.raises(CampaignError, match=message):
        load_campaign(path)
    assert main([str(path), '--out', str(tmp_path / 'o')]) == 2
    err = capsys.readouterr().err
    assert err.startswith('error:') and len(err.strip().splitlines()) == 1 and 'Traceback' not in err


def test_a_sim_parameter_is_a_quantity_by_its_own_name_and_sets_what_the_named_one_sets(tmp_path):
    # a new disturbance's parameter needs no campaign code: wind_force_n[0] is wind_y_n, drag by its name
    runs = {}
    for name in ('wind_y_n', 'wind_force_n[0]'):
        path = tmp_path / f'{name}.yaml'
        path.write_text(f'samples: 3\nvariants:\n  hinf: {{controller_type: hinf}}\nuncertain:\n'
                        f'  {name}: {{uniform: [0.2, 0.6]}}\n  payload_drag_n_s2_m2: {{uniform: [0.0, 0.05]}}\n')
        campaign = load_campaign(path)
        values = dict(zip(campaign.uncertain, campaign.draws()[1]))
        suite, _ = campaign.run(campaign.variants[0], campaign.scenarios[0], 1, values)
        runs[name] = suite.sim
        assert 0.2 <= suite.sim['wind_force_n'][0] <= 0.6 and suite.sim['wind_force_n'][1] == 0.0
        assert 0.0 <= suite.sim['payload_drag_n_s2_m2'] <= 0.05
    assert runs['wind_y_n'] == runs['wind_force_n[0]']


def test_a_results_folder_of_another_campaign_is_refused(tmp_path, capsys):
    out = tmp_path / 'out'
    assert main([str(campaign_file(tmp_path, samples=2)), '--out', str(out), '--workers', '1']) == 0
    assert main([str(campaign_file(tmp_path, 'b.yaml', samples=3)), '--out', str(out), '--workers', '1']) == 2
    assert 'another campaign' in capsys.readouterr().err


def test_the_sensor_suite_and_the_link_are_variants_with_their_metrics(tmp_path):
    path = tmp_path / 'variants.yaml'
    path.write_text(CAMPAIGN.replace('''  hinf: {{controller_type: hinf}}
  hinf+integral: {{controller_type: hinf, integral_action: true}}
  lqr: {{controller_type: lqr}}''', '''  paper: {{controller_type: hinf, integral_action: true}}
  gnss: {{controller_type: hinf, integral_action: true, sensor_suite: payload_gnss}}
  imu: {{controller_type: hinf, integral_action: true, sensor_suite: vehicle_imu}}
  cable: {{controller_type: hinf, integral_action: true, link: cable}}''').format(
        duration=3.0, samples=4, seed=5, sampler='sobol', batch=4))
    out = tmp_path / 'out'
    assert main([str(path), '--out', str(out), '--workers', '1']) == 0
    cols = pq.read_table(out / 'runs.parquet').to_pydict()
    by = {v: [i for i, w in enumerate(cols['variant']) if w == v] for v in ('paper', 'gnss', 'imu', 'cable')}
    rms = {v: [cols['theta_estimate_rms_rad'][i] for i in rows] for v, rows in by.items()}
    assert all(len(r) == 4 and all(0.0 < e < 0.5 for e in r) for r in rms.values())
    # theta sensed, from the payload's position, from the accelerometer alone: the last one reads the
    # wind on the vehicle and a wrong payload mass as the cable's pull (README: sensor suites)
    assert max(rms['paper']) < 0.005 < min(rms['gnss']) and np.median(rms['gnss']) < np.median(rms['imu'])
    # a short move never slackens the cable: it flies as the rigid link, tension and all
    for i, j in zip(by['paper'], by['cable']):
        assert cols['min_tension_n'][i] == pytest.approx(cols['min_tension_n'][j], abs=1e-9)
        assert cols['slack_fraction'][j] == 0.0 and cols['retightenings'][j] == 0 and cols['min_tension_n'][j] > 0.5
    for old, new, message in (('sensor_suite: payload_gnss', 'sensor_suite: sonar', 'sensor_suite must be one of'),
                              ('link: cable', 'link: rope', 'link must be one of')):
        bad = tmp_path / 'bad.yaml'
        bad.write_text(path.read_text().replace(old, new))
        with pytest.raises(CampaignError, match=message):
            load_campaign(bad)


def test_the_reflight_params_file_flies_every_variant_of_the_projects_campaign_as_the_campaign_did(tmp_path):
    """Written back to YAML, a run's settings are the campaign's: every node's values (the filter's too:
    a tuned variant's process noise and wind state), and the run flies the same to 1e-9."""

    from uav_payload_core.config import load_suite_parameters
    from uav_payload_offline.campaign_report import reflight_params_text
    from uav_payload_offline.closed_loop import run_closed_loop

    from ..conftest import REPO

    campaign = load_campaign(REPO / 'config' / 'campaign.yaml')
    values = dict(zip(campaign.uncertain, map(float, campaign.draws()[3])))
    tuned = [v for v in campaign.variants if v.estimator]
    assert tuned, 'the campaign has a variant with filter settings of its own'
    for variant in campaign.variants:
        suite, scenario = campaign.run(variant, campaign.scenarios[0], 3, values)
        path = tmp_path / f'{variant.name.replace("+", "_")}.yaml'
        path.write_text(reflight_params_text(campaign, suite, scenario, variant.name))
        again = load_suite_parameters(path)
        # the sim starts where the scenario does (the offline runner takes its initial state from it)
        assert again.sim == suite.sim.replace(initial_state=scenario.initial_state), variant.name
        assert again.estimator == suite.estimator and again.controller == suite.controller, variant.name
    suite, scenario = campaign.run(tuned[0], campaign.scenarios[0], 3, values)
    path = tmp_path / 'tuned.yaml'
    path.write_text(reflight_params_text(campaign, suite, scenario, 'tuned'))
    short = dataclasses.replace(scenario, duration_s=3.0)
    flown, reflown = run_closed_loop(suite, short), run_closed_loop(load_suite_parameters(path), short)
    np.testing.assert_allclose(reflown.state, flown.state, rtol=0, atol=1e-9)
    np.testing.assert_allclose(reflown.estimate, flown.estimate, rtol=0, atol=1e-9)
