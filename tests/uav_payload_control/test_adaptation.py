"""The adaptive option (controller adaptive_payload): the law's model on the learnt payload."""

import numpy as np
import pytest

from uav_payload_control.adaptation import MODEL_FACTOR, PayloadAdaptation
from uav_payload_control.factory import controller_from_parameters
from uav_payload_control.hinf import LEARNING_ESTIMATOR
from uav_payload_core.config import load_suite_parameters, physical_params
from uav_payload_core.model import equilibrium_input

from ..conftest import PARAMS_FILE


def controller_values(**changes):
    return dict(load_suite_parameters(PARAMS_FILE).controller, **changes)


@pytest.mark.parametrize('kind', ['hinf', 'lqr'])
def test_the_law_flies_the_learnt_model_and_the_feedforward_its_hover(kind):
    values = controller_values(controller_type=kind, adaptive_payload=True)
    law = controller_from_parameters(values)
    configured = physical_params(values)
    adaptation = PayloadAdaptation(law, configured)
    adaptation.update(0.45, 0.7)
    assert (law.params.m, law.params.l) == (0.45, 0.7)
    # the feedforward moves by the hover the learnt mass needs
    u_d = equilibrium_input(configured, values['inputs'])
    np.testing.assert_allclose(adaptation.feedforward(u_d[None, :])[0], [(1.0 + 0.45) * configured.g, 0.0],
                               rtol=1e-12)
    # the gain is the law's on that model: as a law built with it (both from their equilibrium input,
    # where the H-infinity law linearises its first step)
    fresh = controller_from_parameters(dict(values, m=0.45, l=0.7))
    law.reset()
    x = np.zeros((1, 8))
    x[0, 0], x[0, 4] = 0.2, 0.05
    u_adapted, _ = law.compute(x, np.zeros((1, 8)), adaptation.feedforward(u_d[None, :]))
    u_fresh, _ = fresh.compute(x, np.zeros((1, 8)))
    np.testing.assert_allclose(u_adapted, u_fresh, rtol=1e-9, atol=1e-9)
    # a wild estimate is bounded; a reset goes back to the configured model
    adaptation.update(100.0, 1e-3)
    assert law.params.m == configured.m * MODEL_FACTOR and law.params.l == configured.l / MODEL_FACTOR
    adaptation.reset()
    assert law.params == configured


def test_a_law_without_a_learnt_model_is_refused():
    law = controller_from_parameters(controller_values(controller_type='swing_damper'))
    with pytest.raises(ValueError, match='adaptive_payload is for hinf and lqr'):
        PayloadAdaptation(law, law.params)


@pytest.mark.parametrize('told', [{'m': 0.15, 'l': 0.6}, {'m': 0.6, 'l': 1.0}], ids=['half', 'twice'])
def test_told_half_or_twice_the_mass_and_a_length_25_percent_wrong_the_adaptive_law_ends_within_2_cm(told):
    # the controller and the filter are told the wrong payload (the plant's is 0.3 kg on 0.8 m): the
    # paper's law ends 26 or 50 cm off (its hover feedforward is the wrong weight's); the adaptive one,
    # on the filter's learnt payload, ends within 2 cm in each of the six scenarios
    from uav_payload_core.scenarios import load_scenarios
    from uav_payload_offline.closed_loop import run_closed_loop

    suite = load_suite_parameters(PARAMS_FILE)
    ends = {}
    for name, scenarios in (('fixed', [2]), ('adaptive', [1, 2, 3, 4, 5, 6])):
        adaptive = name == 'adaptive'
        s = suite.replace(estimator=dict(told, **LEARNING_ESTIMATOR) if adaptive else told,
                          controller=dict(told, adaptive_payload=adaptive))
        for number in scenarios:
            scenario = load_scenarios()[number]
            result = run_closed_loop(s, scenario)
            assert not result.failure_reason
            last = scenario.setpoints[-1]
            ends[name, number] = np.hypot(result.state[-1, 0] - last.y_m, result.state[-1, 2] - last.z_m)
    # end errors (cm): fixed 26.4 (half) and 49.6 (twice); adaptive 0.4-0.6 in every scenario
    assert ends['fixed', 2] > 0.2
    assert max(v for (name, _), v in ends.items() if name == 'adaptive') < 0.02, ends
