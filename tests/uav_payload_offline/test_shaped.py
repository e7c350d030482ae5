"""Swing-free transport in closed loop, read back from the bags: the 1 m and 4 m moves from hover and
the payload's lemniscate within the targets, and the step reference of the paper for comparison."""

import numpy as np
import pytest
import yaml

from uav_payload_analysis.analysis import analyse_bag
from uav_payload_core.bagread import read_suite_topics
from uav_payload_core.config import SuiteParameters, load_suite_parameters, load_yaml, merge_node_overrides, \
    suite_params_text
from uav_payload_offline.closed_loop import run_closed_loop, write_run_bag
from uav_payload_offline.compare import SHAPED

from ..conftest import PARAMS_FILE


def fly_to_bag(tmp_path, case, law, inputs='physical', **changes):
    scenario, overrides = SHAPED[case]
    base = load_suite_parameters(PARAMS_FILE, inputs)
    suite = SuiteParameters(base.sim, base.estimator, dict(base.controller, controller_type=law, **overrides, **changes))
    result = run_closed_loop(suite, scenario)
    bag = tmp_path / f'{case.replace(" ", "_")}_{law}_{inputs}'
    params = tmp_path / f'{bag.name}.yaml'
    params.write_text(yaml.safe_dump(merge_node_overrides(load_yaml(PARAMS_FILE),
                                                          {'controller_node': suite.controller})))
    write_run_bag(result, bag, suite_params_text(params, inputs))
    return bag, scenario


@pytest.mark.parametrize('law, inputs', [('hinf', 'physical'), ('hinf', 'virtual'), ('lqr', 'physical')])
def test_a_1_m_move_arrives_in_3_5_s_swinging_at_most_0_06_rad(tmp_path, law, inputs):
    bag, scenario = fly_to_bag(tmp_path, '1 m move', law, inputs)
    move = analyse_bag(bag)['moves'][-1]
    assert move['start_s'] == pytest.approx(scenario.setpoints[-1].t_s, abs=0.05)  # moving once its speed shows
    assert move['end_yz_m'] == pytest.approx([1.0, 1.0], abs=1e-3)  # where the reference comes to rest
    assert move['peak_swing_rad'] <= 0.06
    assert move['arrival_s'] <= 3.5
    assert move['residual_swing_rad'] < 0.02
    topics = read_suite_topics(bag)
    cmd = topics['command']
    after = cmd.log_s >= scenario.setpoints[-1].t_s
    assert np.abs(cmd.wrench[after, 2]).max() < 2.0  # tau never at its 2 N m limit
    # the reference on the bag is the one the controller tracked: it ends at rest at the setpoint
    ref = topics['reference']
    np.testing.assert_allclose(ref.position[-1], [1.0, 1.0, 0.0, 0.0], atol=1e-9)


def test_a_4_m_move_swings_at_most_0_08_rad(tmp_path):
    bag, _ = fly_to_bag(tmp_path, '4 m move', 'hinf')
    move = analyse_bag(bag)['moves'][-1]
    assert move['end_yz_m'] == pytest.approx([4.0, 1.0], abs=1e-3)
    assert move['peak_swing_rad'] <= 0.08 and move['residual_swing_rad'] < 0.02


@pytest.mark.parametrize('law', ['hinf', 'lqr'])
def test_the_payload_flies_a_lemniscate_within_2_cm(tmp_path, law):
    bag, scenario = fly_to_bag(tmp_path, 'lemniscate', law)
    moves = analyse_bag(bag)['moves']
    lemniscate = max(moves, key=lambda m: m['duration_s'])
    assert lemniscate['duration_s'] > 20.0
    assert lemniscate['tracking_rms_payload_m'] <= 0.02
    assert lemniscate['peak_swing_rad'] <= 0.1
    # and it is the commanded figure: the payload reference passes through the points (the fit is a
    # low-pass of them at 12 rad/s, within 5 um of these)
    topics = read_suite_topics(bag)
    ref = topics['reference']
    change = scenario.trajectories[0]
    t = change.t_s + np.array(change.times_s[::20])
    k = np.searchsorted(ref.stamp_s, t - 1e-9)
    payload = np.column_stack([ref.position[k, 0] + 0.8 * np.sin(ref.position[k, 2]),
                               ref.position[k, 1] - 0.8 * np.cos(ref.position[k, 2])])
    np.testing.assert_allclose(payload, np.array(change.points[::20]), atol=1e-5)


def test_the_step_reference_of_the_paper_swings_five_times_more(tmp_path):
    shaped, _ = fly_to_bag(tmp_path, '1 m move', 'hinf')
    (tmp_path / 'step').mkdir()
    step, _ = fly_to_bag(tmp_path / 'step', '1 m move', 'hinf', reference_mode='step')
    peak_step = np.abs(read_suite_topics(step)['state'].position[:, 2]).max()
    peak_shaped = np.abs(read_suite_topics(shaped)['state'].position[:, 2]).max()
    assert peak_step > 0.25 and peak_step > 4 * peak_shaped


def test_the_lemniscate_sampled_from_0_02_s_to_1_s_flies_alike(tmp_path):
    """The issue's case: the same payload lemniscate sent as 1,150 points 0.02 s apart, or 230, 115 or
    23 points; each is accepted, the payload flies each within 2 cm RMS of the points, and the peak
    torque flown stays within 20 % across the four."""
    import dataclasses

    from uav_payload_core.scenarios import TrajectoryChange, lemniscate

    scenario, overrides = SHAPED['lemniscate']
    base = load_suite_parameters(PARAMS_FILE)
    suite = SuiteParameters(base.sim, base.estimator, dict(base.controller, **overrides))
    peaks, references = {}, {}
    for spacing in (0.02, 0.1, 0.2, 1.0):
        times, points = lemniscate(2.0, 1.0, 10.0, 2, (0.0, 1.0), 3.0, spacing_s=spacing)
        change = TrajectoryChange(2.0, times, points)
        result = run_closed_loop(suite, dataclasses.replace(scenario, trajectories=(change,)))
        assert result.touchdown is None and result.riccati_failures == 0
        k = np.rint((2.0 + np.array(times)) / 0.01).astype(int)
        x = result.state[k]
        payload = np.column_stack([x[:, 0] + 0.8 * np.sin(x[:, 4]), x[:, 2] - 0.8 * np.cos(x[:, 4])])
        rms = float(np.sqrt(np.mean(np.sum((payload - np.array(points)) ** 2, axis=1))))
        assert rms <= 0.02, (spacing, rms)
        peaks[spacing] = float(np.abs(result.command[:, 1]).max())
        references[spacing] = result.reference
    for spacing, peak in peaks.items():
        assert peak == pytest.approx(peaks[0.02], rel=0.2), peaks
    # the references flown agree within 1 mm (1 cm at 1 s: what 1 s samples of this path say of it)
    for spacing, ref in references.items():
        gap = np.abs(ref[:, [0, 2]] - references[0.02][:, [0, 2]]).max()
        assert gap < (1e-3 if spacing <= 0.2 else 1.2e-2), (spacing, gap)
