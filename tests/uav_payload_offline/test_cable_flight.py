"""The cable in closed loop: a descent on step references with the lift cut to nothing goes slack and
re-tightens, the shaped descent stays taut; the paper's 4 m step takes the tension below 0.1 m g, the
shaped move keeps it near m g; and the bag and its analysis say so."""

import numpy as np
import pytest
import yaml

from uav_payload_analysis.analysis import analyse_bag
from uav_payload_core.config import SuiteParameters, load_suite_parameters, load_yaml, merge_node_overrides
from uav_payload_core.scenarios import load_scenarios
from uav_payload_offline.closed_loop import FailureLimits, run_closed_loop, write_run_bag

from ..conftest import PARAMS_FILE

#: the paper's law as published: no clamp on the position error; a vehicle that can cut its lift to 0
AS_PUBLISHED = {'position_error_clamp_m': 100.0, 'lift_force_min_n': 0.0}


def fly(scenario: int, mode: str, **sim):
    base = load_suite_parameters(PARAMS_FILE)
    suite = SuiteParameters(dict(base.sim, link='cable', payload_drag_n_s2_m2=0.014, **sim), base.estimator,
                            dict(base.controller, reference_mode=mode, **AS_PUBLISHED))
    return suite, run_closed_loop(suite, load_scenarios()[scenario], FailureLimits())


def test_a_descent_on_step_references_goes_slack_and_the_shaped_one_stays_taut(tmp_path):
    suite, step = fly(4, 'step')
    _, shaped = fly(4, 'shaped')
    mg = 0.3 * 9.81
    assert step.slack.any() and step.retightenings >= 1 and step.failure_reason == ''
    assert not shaped.slack.any() and shaped.tension_n.min() > 0.9 * mg
    # the bag carries the tension as the state's effort, and the analysis reads the slack back
    bag = tmp_path / 'descent'
    params = yaml.safe_dump(merge_node_overrides(load_yaml(PARAMS_FILE), {'sim_node': {'link': 'cable'}}))
    write_run_bag(step, bag, params)
    link = analyse_bag(bag)['link']
    assert link['time_slack_s'] == pytest.approx(step.slack.sum() * 0.01)
    assert link['retightenings'] == step.retightenings
    assert link['min_tension_n'] == 0.0 and link['time_below_threshold_s'] > 0.0


def test_the_papers_4_m_step_leaves_the_rigid_link_model_and_the_shaped_move_does_not():
    _, step = fly(5, 'step')
    _, shaped = fly(5, 'shaped')
    mg = 0.3 * 9.81
    assert step.tension_n.min() < 0.1 * mg  # below it the rigid link the laws assume is not true
    assert shaped.tension_n.min() > 0.9 * mg and not shaped.slack.any()
    # a cable that never goes slack flies as the rigid link
    base = load_suite_parameters(PARAMS_FILE)
    rigid = run_closed_loop(SuiteParameters(base.sim, base.estimator, dict(base.controller, **AS_PUBLISHED)),
                            load_scenarios()[5], FailureLimits())
    cable = run_closed_loop(SuiteParameters(dict(base.sim, link='cable'), base.estimator,
                                            dict(base.controller, **AS_PUBLISHED)), load_scenarios()[5], FailureLimits())
    assert not cable.slack.any()
    np.testing.assert_allclose(cable.state, rigid.state, rtol=0, atol=1e-9)
    np.testing.assert_allclose(cable.tension_n, rigid.tension_n, rtol=0, atol=1e-9)
