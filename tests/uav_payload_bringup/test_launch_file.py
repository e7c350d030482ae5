"""The ROS 2 launch file, checked without ros2launch (not installable here): it parses, names only
executables that the packages install, and is installed into the package's share folder."""

import ast
from pathlib import Path

from ament_index_python.packages import get_package_share_directory

from uav_payload_bringup.launcher import NODES, executable_path

from ..conftest import REPO

LAUNCH = REPO / 'src' / 'uav_payload_bringup' / 'launch' / 'uav_payload.launch.py'


def test_launch_file_starts_the_same_nodes_as_the_project_launcher():
    tree = ast.parse(LAUNCH.read_text())
    started = set()
    for call in ast.walk(tree):
        if isinstance(call, ast.Call) and getattr(call.func, 'id', '') == 'Node':
            kwargs = {k.arg: k.value for k in call.keywords}
            started.add((kwargs['package'].value, kwargs['executable'].value))
    assert started == set(NODES)
    for package, executable in started:
        assert executable_path(package, executable).exists()
    assert any(isinstance(f, ast.FunctionDef) and f.name == 'generate_launch_description' for f in tree.body)


def test_launch_file_and_config_are_installed():
    share = Path(get_package_share_directory('uav_payload_bringup'))
    assert (share / 'launch' / 'uav_payload.launch.py').exists()
    assert (share / 'config' / 'uav_payload.yaml').read_text() == (REPO / 'config' / 'uav_payload.yaml').read_text()
