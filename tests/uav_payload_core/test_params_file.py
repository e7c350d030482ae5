"""The parameters file is written from the declarations: every parameter at its default with its unit and
range; the file in config/ is that text (a declaration changed without the file fails here)."""

import math

import pytest
import yaml

from uav_payload_core.config import DEFAULT_PARAMS_FILE, load_suite_parameters
from uav_payload_core.contract import RECORDER_NODE
from uav_payload_core.parameters import NODE_PARAMETERS, SHARED_PARAMETERS
from uav_payload_core.params_file import ParamsFileError, main, params_file_text, yaml_value


def test_the_projects_file_is_the_declarations():
    assert DEFAULT_PARAMS_FILE.read_text() == params_file_text(), \
        'run: python -m uav_payload_core.params_file config/uav_payload.yaml'


def test_every_parameter_is_in_it_at_its_default_with_its_type():
    sections = yaml.safe_load(params_file_text())
    shared = sections['/**']['ros__parameters']
    assert [s.name for s in SHARED_PARAMETERS] == list(shared)
    for node, specs in NODE_PARAMETERS.items():
        if node == RECORDER_NODE:
            assert f'/**/{node}' not in sections  # its values come per run, with -p
            continue
        values = sections[f'/**/{node}']['ros__parameters']
        assert [s.name for s in specs] == list(values)
        for spec in specs:
            assert values[spec.name] == spec.default and type(values[spec.name]) is type(spec.default), spec.name
    # the suite's loader reads it as the defaults
    loaded = load_suite_parameters(DEFAULT_PARAMS_FILE)
    assert loaded.controller['controller_type'] == 'hinf' and loaded.sim['link'] == 'rigid'


def test_the_comments_give_unit_range_and_choices():
    text = params_file_text()
    assert '# kg; range (0, 1000]; read-only: UAV mass\n    M: 1.0\n' in text
    laws = NODE_PARAMETERS['controller_node'][0].choices
    assert len(laws) == 5 and ('one of ' + ', '.join(laws)) in text.replace('\n    #   ', ' ')
    assert '    # bag_directory: bags' in text


@pytest.mark.parametrize('value', [1e-06, 1e20, -2.5e-300, 0.1, 3.0, -0.0, 7, 0, True, False, 'hinf', 'a b', '',
                                   'true', "it's", [1.0e-6, 2.0], [0, 1]])
def test_a_value_reads_back_as_itself(value):
    back = yaml.safe_load(f'x: {yaml_value(value)}')['x']
    assert back == value and type(back) is type(value)
    if isinstance(value, float):
        assert math.copysign(1.0, back) == math.copysign(1.0, value)


def test_what_a_file_cannot_hold_and_the_check(tmp_path):
    with pytest.raises(ParamsFileError, match='dict'):
        yaml_value({'a': 1})
    with pytest.raises(ParamsFileError):
        yaml_value(float('inf'))
    path = tmp_path / 'p.yaml'
    assert main([str(path), '--check']) == 1
    assert main([str(path)]) == 0 and main([str(path), '--check']) == 0
