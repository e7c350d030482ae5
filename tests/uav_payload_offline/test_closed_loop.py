"""The offline closed loop, checked from the bags it writes: every scenario, both conventions."""

import dataclasses

import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader

from uav_payload_analysis.analysis import analyse_bag
from uav_payload_core.bag import PARAMS_FILE_NAME
from uav_payload_core.bagread import read_suite_topics
from uav_payload_core.config import load_suite_parameters, merge_node_overrides
from uav_payload_core.contract import DIAGNOSTICS, SUITE_TOPICS
from uav_payload_core.layout import INPUT_CONVENTIONS
from uav_payload_core.scenarios import load_scenarios
from uav_payload_offline.cli import main
from uav_payload_offline.closed_loop import run_closed_loop, segment_table, write_run_bag

from ..conftest import PARAMS_FILE, SCENARIOS_FILE, params_file_with

SCENARIOS = load_scenarios(SCENARIOS_FILE)
CASES = [(n, inputs) for inputs in INPUT_CONVENTIONS for n in sorted(SCENARIOS)]


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('bags')
    out = {}
    for number, inputs in CASES:
        result = run_closed_loop(load_suite_parameters(PARAMS_FILE, inputs), SCENARIOS[number])
        path = root / f's{number}_{inputs}'
        write_run_bag(result, path, PARAMS_FILE.read_text())
        out[number, inputs] = (path, result)
    return out


@pytest.mark.parametrize('number, inputs', CASES)
def test_every_setpoint_is_reached_and_the_estimate_tracks(bags, number, inputs):
    path, result = bags[number, inputs]
    topics = read_suite_topics(path)
    state, est = topics['state'], topics['state_estimate']
    scenario = SCENARIOS[number]
    t = state.stamp_s
    assert len(t) == int(round(scenario.duration_s / 0.01)) + 1
    sp_changes = topics['accepted_setpoint']  # as live: what the controller acted on
    assert [tuple(v) for v in sp_changes.yz] == [(c.y_m, c.z_m) for c in scenario.setpoints]
    for i, change in enumerate(scenario.setpoints):
        end = scenario.setpoints[i + 1].t_s if i + 1 < len(scenario.setpoints) else scenario.duration_s
        last = (t > end - 0.5) & (t < end - 1e-6)  # the last half second before the next change
        pos = state.position[last]
        err = np.hypot(pos[:, 0] - change.y_m, pos[:, 1] - change.z_m)
        assert err.max() < 0.02, f'setpoint {i} ({change.y_m}, {change.z_m}): error {err.max():.3f} m'
        assert np.abs(pos[:, 2]).max() < 0.02, f'setpoint {i}: payload swing {np.abs(pos[:, 2]).max():.3f} rad'
    settled = t > 2.0
    pos_rms = np.sqrt(np.mean((est.position[settled] - state.position[settled]) ** 2, axis=0))
    vel_rms = np.sqrt(np.mean((est.velocity[settled] - state.velocity[settled]) ** 2, axis=0))
    assert pos_rms[:2].max() < 0.01 and pos_rms[2:].max() < 0.01
    assert vel_rms.max() < 0.1
    assert result.riccati_failures == 0 and result.filter_violations == 0


def test_bag_holds_the_contract_topics_with_simulated_stamps(bags):
    path, result = bags[5, 'physical']
    assert (path / 'metadata.yaml').exists() and (path / PARAMS_FILE_NAME).read_text() == PARAMS_FILE.read_text()
    with AnyReader([path]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types == {t.resolved(): t.msgtype for t in SUITE_TOPICS + (DIAGNOSTICS,)}
        counts = {c.topic: c.msgcount for c in reader.connections}
    n = len(result.t)
    assert counts['/uav_payload/state'] == counts['/uav_payload/command'] == n
    topics = read_suite_topics(path)
    cmd, est, meas = topics['command'], topics['state_estimate'], topics['measurement']
    np.testing.assert_array_equal(cmd.stamp_s, est.stamp_s)  # each command names the estimate it came from
    np.testing.assert_allclose(np.diff(meas.stamp_s), 0.01, atol=1e-9)
    np.testing.assert_array_equal(meas.stamp_s, meas.log_s)
    assert set(cmd.frame_id) == {'uav_body'} and meas.velocity.shape == (n, 0)
    assert np.all(np.isfinite(cmd.wrench))
    assert 3.0 - 1e-9 <= cmd.wrench[:, 1].min() and cmd.wrench[:, 1].max() <= 30.0 + 1e-9


def test_virtual_bag_uses_the_world_frame(bags):
    topics = read_suite_topics(bags[1, 'virtual'][0])
    assert set(topics['command'].frame_id) == {'world'}


def test_a_wrong_payload_mass_in_the_controller_is_applied(tmp_path):
    suite = load_suite_parameters(params_file_with(tmp_path / 'p.yaml', 'controller_node', m=0.45))
    result = run_closed_loop(suite, SCENARIOS[1])
    # without integral action the heavier model over-lifts: the UAV settles above the setpoint
    final_z = result.state[-1, 2]
    assert 4.02 < final_z < 5.0
    assert result.riccati_failures == 0


def test_command_line_runs_one_scenario_and_reports_bad_files(tmp_path, capsys):
    bag = tmp_path / 'run'
    assert main(['--params-file', str(PARAMS_FILE), '--scenario', '4', '--inputs', 'virtual', '--bag', str(bag)]) == 0
    assert 'descent' in capsys.readouterr().out and (bag / 'metadata.yaml').exists()
    # the params file kept with the bag says what was flown: the convention given on the command line
    kept = load_suite_parameters(bag / PARAMS_FILE_NAME)
    assert {kept.sim['inputs'], kept.estimator['inputs'], kept.controller['inputs']} == {'virtual'}
    assert kept.controller['Q_diag'] == load_suite_parameters(PARAMS_FILE).controller['Q_diag']
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters: {Ts: -1}\n')
    assert main(['--params-file', str(bad), '--scenario', '1']) == 2
    assert "parameter 'Ts'" in capsys.readouterr().err
    assert main(['--params-file', str(PARAMS_FILE), '--scenario', '9']) == 2
    assert 'no scenario' in capsys.readouterr().err
    assert main(['--params-file', str(PARAMS_FILE), '--scenario', '4', '--bag', str(bag)]) == 2
    assert 'exists already' in capsys.readouterr().err


@pytest.mark.parametrize('inputs', INPUT_CONVENTIONS)
def test_integral_action_holds_the_setpoints_with_wind_and_a_heavier_payload(tmp_path, inputs):
    text = PARAMS_FILE.read_text().replace('    wind_force_n: [0.0, 0.0]', '    wind_force_n: [0.5, 0.0]\n    m: 0.45')
    plain, integral = tmp_path / 'plain.yaml', tmp_path / 'integral.yaml'
    plain.write_text(text)
    integral.write_text(text.replace('integral_action: false', 'integral_action: true'))
    scenario = SCENARIOS[2]
    for path, bound in ((plain, None), (integral, 0.01)):
        result = run_closed_loop(load_suite_parameters(path, inputs), scenario)
        assert result.riccati_failures == 0
        for i, change in enumerate(scenario.setpoints):
            end = scenario.setpoints[i + 1].t_s if i + 1 < len(scenario.setpoints) else scenario.duration_s
            last = (result.t > end - 0.5) & (result.t < end)
            err = np.hypot(result.state[last, 0] - change.y_m, result.state[last, 2] - change.z_m).max()
            if bound is None:
                assert err > 0.1  # the paper's law: a steady error of 27-30 cm
            else:
                assert err < bound


@pytest.mark.parametrize('kind', ['lqr', 'nmpc'])
@pytest.mark.parametrize('inputs', INPUT_CONVENTIONS)
def test_baselines_reach_every_nominal_setpoint(tmp_path, inputs, kind):
    path = tmp_path / f'{kind}.yaml'
    path.write_text(PARAMS_FILE.read_text().replace('controller_type: hinf', f'controller_type: {kind}'))
    suite = load_suite_parameters(path, inputs)
    # NMPC (about 1 s of CPU a simulated second) flies the first 10 s of the lateral move (physical) or of
    # the descent (virtual), its first setpoint; `make compare` flies it through all six in both conventions
    first = SCENARIOS[2] if inputs == 'physical' else SCENARIOS[4]
    nmpc_scenarios = (dataclasses.replace(first, duration_s=10.0, setpoints=first.setpoints[:1]),)
    for scenario in (SCENARIOS.values() if kind == 'lqr' else nmpc_scenarios):
        result = run_closed_loop(suite, scenario)
        assert result.riccati_failures == 0, f'scenario {scenario.number}: {result.riccati_failures} failed solves'
        for i, change in enumerate(scenario.setpoints):
            end = scenario.setpoints[i + 1].t_s if i + 1 < len(scenario.setpoints) else scenario.duration_s
            last = (result.t > end - 0.5) & (result.t < end)
            err = np.hypot(result.state[last, 0] - change.y_m, result.state[last, 2] - change.z_m).max()
            assert err < 0.02, f'scenario {scenario.number}, setpoint {i}: {err:.3f} m'


@pytest.mark.parametrize('inputs', INPUT_CONVENTIONS)
def test_integral_action_recovers_from_picking_up_a_load(tmp_path, inputs):
    text = PARAMS_FILE.read_text().replace('payload_mass_step_kg: 0.0', 'payload_mass_step_kg: 0.45')
    text = text.replace('payload_mass_step_time_s: 10.0', 'payload_mass_step_time_s: 2.0')
    path = tmp_path / 'step.yaml'
    path.write_text(text.replace('integral_action: false', 'integral_action: true'))
    scenario = SCENARIOS[1]  # setpoint changes at 10 s: 8 s after the load is picked up
    result = run_closed_loop(load_suite_parameters(path, inputs), scenario)
    for end, change in ((10.0, scenario.setpoints[0]), (scenario.duration_s, scenario.setpoints[1])):
        last = (result.t > end - 0.5) & (result.t < end)
        err = np.hypot(result.state[last, 0] - change.y_m, result.state[last, 2] - change.z_m).max()
        assert err < 0.01, f'{err:.3f} m before t = {end} s'
    plain = tmp_path / 'plain.yaml'
    plain.write_text(text)
    result = run_closed_loop(load_suite_parameters(plain, inputs), scenario)
    last = (result.t > 9.5) & (result.t < 10.0)
    assert np.abs(result.state[last, 2] - 2.0).min() > 0.05  # the paper's law stays low with the load


def test_a_copy_of_the_params_file_elsewhere_flies_the_projects_scenarios(tmp_path, capsys):
    # a new user copies the params file to change one value: the project's scenarios stay the default
    copy = tmp_path / 'elsewhere' / 'copy.yaml'
    copy.parent.mkdir()
    copy.write_text(PARAMS_FILE.read_text().replace('rho: 10.0', 'rho: 12.0'))
    assert main(['--params-file', str(copy), '--scenario', '3']) == 0
    assert 'scenario 3 (combined)' in capsys.readouterr().out


def test_the_runner_summary_and_the_report_give_the_same_settling_times(bags):
    path, result = bags[2, 'physical']
    summary = segment_table(result)
    report = analyse_bag(path)['segments']
    assert len(summary) == len(report) == 2
    for ours, theirs in zip(summary, report):
        assert ours['settling_band_m'] == theirs['settling_band_m']
        assert ours['settling_time_s'] == pytest.approx(theirs['settling_time_s'], abs=1e-9)


def test_a_touch_down_offline_is_reported_in_the_summary_the_bag_and_the_report(tmp_path, capsys):
    """A descent to 0.5 m with a step setpoint: the payload, 0.8 m below the UAV, hits the ground. The
    runner says so and exits 1, the bag has the sim's diagnostics and modes as the live sim publishes
    them, and the analysis reports it."""
    from uav_payload_analysis.analysis import analyse_bag
    from uav_payload_offline.cli import main

    scenarios = tmp_path / 'scenarios.yaml'
    scenarios.write_text(yaml.safe_dump({'scenarios': [{
        'number': 1, 'name': 'into_the_ground', 'description': 'a step down to 0.5 m', 'duration_s': 6.0,
        'initial_state': [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0], 'setpoints': [{'t': 0.0, 'y': 0.0, 'z': 0.5}]}]}))
    params = tmp_path / 'params.yaml'
    params.write_text(yaml.safe_dump(merge_node_overrides(yaml.safe_load(PARAMS_FILE.read_text()),
                                                          {'controller_node': {'reference_mode': 'step'}})))
    code = main(['--params-file', str(params), '--scenarios-file', str(scenarios), '--scenario', '1',
                 '--bag', str(tmp_path / 'bag')])
    out = capsys.readouterr()
    assert code == 1 and 'crashed in scenario(s) [1]' in out.err
    assert 'TOUCH-DOWN, crashed: the payload touched the ground at' in out.out
    result = analyse_bag(tmp_path / 'bag')
    down = result['touchdown']
    assert down['crashed'] and down['body'] == 'payload' and down['speed_m_s'] > 1.0 and 0.5 < down['t_s'] < 6.0
    assert [c['mode'] for c in result['flight_modes']['changes']] == ['external', 'crashed']
    # the state stays where it touched
    state = read_suite_topics(tmp_path / 'bag')['state']
    after = state.stamp_s > down['sim_time_s'] + 0.05
    assert np.ptp(state.position[after], axis=0).max() == 0.0


def test_behind_a_50_ms_link_the_bag_applies_at_each_step_the_command_of_five_steps_before(tmp_path):
    """applied_command is what reached the plant: under a 50 ms link with no jitter, step k flies
    the command of step k - 5, to the bit (the first five steps fly the hover hold the link starts with)."""
    params = tmp_path / 'params.yaml'
    params.write_text(yaml.safe_dump(merge_node_overrides(yaml.safe_load(PARAMS_FILE.read_text()),
                                                          {'sim_node': {'command_delay_s': 0.05}})))
    suite = load_suite_parameters(params)
    result = run_closed_loop(suite, SCENARIOS[1])
    write_run_bag(result, tmp_path / 'bag')
    topics = read_suite_topics(tmp_path / 'bag')
    command, applied = topics['command'], topics['applied_command']
    np.testing.assert_array_equal(applied.stamp_s, command.stamp_s)
    np.testing.assert_array_equal(applied.wrench[5:], command.wrench[:-5])
    assert not np.array_equal(applied.wrench[5:], command.wrench[5:])  # not the step's own command
    # the run's own record says the same
    np.testing.assert_array_equal(result.applied_wrench[5:], result.wrench[:-5])
