"""Reading the parameters and scenario files: defaults, overrides, and clear errors."""

import pytest

from uav_payload_core.parameters import CONTROLLER_PARAMETERS
from uav_payload_core.config import ConfigError, node_parameters, physical_params
from uav_payload_core.config import load_suite_parameters
from uav_payload_core.parameters import SHARED_PARAMETERS, SIM_PARAMETERS, ParameterError, ParamSpec
from uav_payload_core.scenarios import load_scenarios

from ..conftest import PARAMS_FILE, SCENARIOS_FILE, params_file_with


def test_the_shipped_files_load_for_every_node():
    suite = load_suite_parameters(PARAMS_FILE)
    assert suite.sim['Ts'] == suite.controller['Ts'] == suite.estimator['Ts'] == 0.01
    assert physical_params(suite.sim).hover_force_n == pytest.approx(1.3 * 9.81)
    assert suite.controller['rho'] == 10.0 and suite.estimator['theta'] == 1e-3
    scenarios = load_scenarios(SCENARIOS_FILE)
    assert sorted(scenarios) == [1, 2, 3, 4, 5, 6]
    assert scenarios[5].setpoint_at(3.0) == (4.0, 2.0)


def test_every_parameter_in_the_file_is_declared_and_every_default_is_valid():
    for spec in SHARED_PARAMETERS + SIM_PARAMETERS + CONTROLLER_PARAMETERS:
        assert spec.validate(spec.default) == spec.default
        assert spec.unit is not None and spec.description


def test_a_node_section_overrides_a_shared_value(tmp_path):
    suite = load_suite_parameters(params_file_with(tmp_path / 'p.yaml', 'controller_node', m=0.45))
    assert suite.controller['m'] == 0.45 and suite.sim['m'] == 0.3 and suite.estimator['m'] == 0.3


@pytest.mark.parametrize('text, match', [
    ('/**:\n  ros__parameters:\n    M: [1.0\n', 'not valid YAML at line'),
    ('- just a list\n', 'must map node names'),
    ('/**:\n  parameters: {M: 1.0}\n', "must hold a 'ros__parameters'"),
    ('/**:\n  ros__parameters: {M: -1.0}\n', "parameter 'M' = -1 is out of range"),
    ('/**:\n  ros__parameters: {Ts: fast}\n', "parameter 'Ts' must be a number"),
    ('/**:\n  ros__parameters: {inputs: magic}\n', "parameter 'inputs' = 'magic' must be one of"),
    ('/**/sim_node:\n  ros__parameters: {sensor_noise_std: [0.1]}\n', 'must have 4 entries'),
    ('/**/sim_node:\n  ros__parameters: {seeed: 3}\n', 'unknown parameter.*seeed'),
    ('/**/sim_node:\n  ros__parameters: {wind_force_n: [.nan, 0.0]}\n', 'must be finite'),
])
def test_malformed_params_file_gives_one_clear_error(tmp_path, text, match):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError, match=match):
        node_parameters(path, 'sim_node', SIM_PARAMETERS)


def test_missing_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match='cannot read'):
        node_parameters(tmp_path / 'none.yaml', 'sim_node', SIM_PARAMETERS)


def test_param_spec_kinds():
    spec = ParamSpec('n', 1, '', 'count', kind='int', low=1, high=3)
    assert spec.validate(2) == 2
    for bad in (0, 4, 2.5, True, '2'):
        with pytest.raises(ParameterError, match="parameter 'n'"):
            spec.validate(bad)
    flag = ParamSpec('b', False, '', 'flag', kind='bool')
    with pytest.raises(ParameterError, match='true or false'):
        flag.validate(1)
    assert 'range (0, 5]' in ParamSpec('x', 1.0, 'm', 'x', low=0.0, high=5.0, exclusive_low=True).full_description()


@pytest.mark.parametrize('body, match', [
    ('scenarios: 3\n', "top-level 'scenarios' list"),
    ('scenarios:\n  - {number: 1, name: a, duration_s: 5, initial_state: [0,0,0,0,0,0,0], setpoints: []}\n',
     'initial_state must have 8'),
    ('scenarios:\n  - {number: 1, name: a, duration_s: 5, initial_state: [0,0,0,0,0,0,0,0], setpoints: []}\n',
     'non-empty list'),
    ('scenarios:\n  - {number: 1, name: a, duration_s: 5, initial_state: [0,0,0,0,0,0,0,0],'
     ' setpoints: [{t: 1, y: 0, z: 1}]}\n', 'must start at t = 0'),
    ('scenarios:\n  - {name: a}\n', 'missing or bad field'),
])
def test_malformed_scenarios_file(tmp_path, body, match):
    path = tmp_path / 's.yaml'
    path.write_text(body)
    with pytest.raises(ConfigError, match=match):
        load_scenarios(path)


def test_a_runs_settings_are_validated_read_only_and_changed_only_into_new_settings(tmp_path):
    import yaml

    from uav_payload_core.config import SuiteParameters, merge_node_overrides

    suite = load_suite_parameters(PARAMS_FILE)
    with pytest.raises(TypeError):
        suite.sim['m'] = 0.5  # read-only
    assert isinstance(suite.sim['sensor_noise_std'], tuple)  # the arrays too
    windy = suite.replace(sim={'wind_force_n': [0.4, 0.0]}, inputs='virtual')
    assert windy.sim['wind_force_n'] == (0.4, 0.0) and suite.sim['wind_force_n'] != (0.4, 0.0)
    assert {windy.sim['inputs'], windy.estimator['inputs'], windy.controller['inputs']} == {'virtual'}
    # plain mappings are validated as they become settings: a bad value names its node and parameter
    with pytest.raises(ConfigError, match=r"controller_node: parameter 'rho' = -1 is out of range"):
        SuiteParameters(suite.sim, suite.estimator, dict(suite.controller, rho=-1.0))
    with pytest.raises(ConfigError, match='sim_node: unknown parameter.*: wind_speed'):
        SuiteParameters(dict(suite.sim, wind_speed=3.0), suite.estimator, suite.controller)
    with pytest.raises(ConfigError, match="parameter 'Q_diag' must have 8 entries"):
        suite.replace(controller={'Q_diag': [1.0]})
    with pytest.raises(ConfigError, match='Ts and inputs must be the same'):
        suite.replace(controller={'Ts': 0.02})
    # written as a params file and read back: the same settings
    document = merge_node_overrides({}, {'sim_node': windy.sim.as_dict(), 'estimator_node': windy.estimator.as_dict(),
                                         'controller_node': windy.controller.as_dict()})
    path = tmp_path / 'settings.yaml'
    path.write_text(yaml.safe_dump(document))
    assert load_suite_parameters(path) == windy
