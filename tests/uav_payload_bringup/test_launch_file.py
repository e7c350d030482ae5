"""The ROS 2 launch file, checked without ros2launch (not installable here). The file is executed
with a stand-in for the launch API that records what the file asks for (nodes, their parameters,
arguments), and that is compared with what the project launcher starts: the same executables with
the same per-node settings. It is installed into the package's share folder, with the config."""

import importlib.util
import sys
import types
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_share_directory

from uav_payload_bringup.launcher import NODES, Suite, SuiteConfig, executable_path
from uav_payload_ros.middleware import LOCALHOST_PROFILE, PROFILES_VARIABLE
from uav_payload_bringup.overrides import selected_nodes
from uav_payload_core.contract import RECORDER_NODE

from ..conftest import PARAMS_FILE, REPO

LAUNCH = REPO / 'src' / 'uav_payload_bringup' / 'launch' / 'uav_payload.launch.py'


class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration:
    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context[self.name]


@pytest.fixture
def launch_api(monkeypatch):
    """Modules launch, launch.actions, launch.substitutions, launch_ros.actions as the file imports them."""
    modules = {
        'launch': types.SimpleNamespace(LaunchDescription=_Recorded),
        'launch.actions': types.SimpleNamespace(DeclareLaunchArgument=_Recorded, OpaqueFunction=_Recorded),
        'launch.substitutions': types.SimpleNamespace(LaunchConfiguration=_LaunchConfiguration),
        'launch_ros': types.SimpleNamespace(),
        'launch_ros.actions': types.SimpleNamespace(Node=_Recorded),
    }
    for name, module in modules.items():
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location('uav_payload_launch', LAUNCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def nodes_of(module, **arguments):
    description = module.generate_launch_description()
    declared = {a.args[0]: a.kwargs['default_value'] for a in description.args[0] if 'default_value' in a.kwargs}
    context = {**declared, **arguments}
    (opaque,) = [a for a in description.args[0] if 'function' in a.kwargs]
    return {n.kwargs['executable']: n for n in opaque.kwargs['function'](context)}, declared


@pytest.mark.parametrize('lockstep', [False, True])
@pytest.mark.parametrize('record', [False, True])
def test_launch_file_starts_what_the_project_launcher_starts(launch_api, lockstep, record):
    nodes, declared = nodes_of(launch_api, params_file=str(PARAMS_FILE), lockstep=str(lockstep).lower(),
                               record=str(record).lower(), namespace='/drone1', bag_directory='bags')
    assert Path(declared['params_file']).name == 'uav_payload.yaml'
    config = SuiteConfig(PARAMS_FILE, '/drone1', lockstep, record, Path('bags'))
    expected = config.node_overrides()
    started = {(n.kwargs['package'], name) for name, n in nodes.items()}
    assert started == {(p, e) for p, e in NODES if record or e != 'recorder_node'}
    for name, node in nodes.items():
        params_file, overrides = node.kwargs['parameters']
        assert params_file == str(PARAMS_FILE) and node.kwargs['namespace'] == '/drone1'
        assert overrides == expected.get(name, {}), name
        assert executable_path(node.kwargs['package'], name).exists()
        # the launcher's middleware settings: UDP, no shared memory
        launcher_env = Suite(config).env
        assert node.kwargs['additional_env'] == {k: launcher_env[k] for k in node.kwargs['additional_env']}
        assert node.kwargs['additional_env'][PROFILES_VARIABLE] == str(LOCALHOST_PROFILE)


def test_launch_file_and_config_are_installed():
    share = Path(get_package_share_directory('uav_payload_bringup'))
    assert (share / 'launch' / 'uav_payload.launch.py').exists()
    assert (share / 'config' / 'uav_payload.yaml').read_text() == (REPO / 'config' / 'uav_payload.yaml').read_text()
    assert (share / 'config' / 'fastdds_localhost.xml').read_text() == LOCALHOST_PROFILE.read_text()


@pytest.mark.parametrize('share', ['estimator_node,controller_node', 'sim_node, recorder_node'])
def test_launch_file_starts_one_hosts_share_as_the_launcher_does(launch_api, share):
    nodes, _ = nodes_of(launch_api, params_file=str(PARAMS_FILE), lockstep='false', record='true',
                        namespace='', bag_directory='bags', nodes=share)
    chosen = selected_nodes(share)
    assert set(nodes) == set(chosen)
    config = SuiteConfig(PARAMS_FILE, '', False, RECORDER_NODE in chosen, Path('bags'), nodes=chosen)
    expected = config.node_overrides()
    for name, node in nodes.items():
        assert node.kwargs['parameters'][1] == expected.get(name, {}), name


def test_launch_file_refuses_a_node_the_suite_does_not_have(launch_api):
    with pytest.raises(ValueError, match=r"unknown node\(s\) \['planner_node'\]"):
        nodes_of(launch_api, params_file=str(PARAMS_FILE), lockstep='false', record='true', namespace='',
                 bag_directory='bags', nodes='sim_node,planner_node')
