"""The architecture: a package for each role, imports only downward, every import declared.

Layers (a package may import only packages of a lower layer; packages of one layer are peers and
do not import each other):

    0 uav_payload_core        ROS-free: layout, model, checks, parameter specs, config, commands,
                              scenarios, the interface contract, the bag format
      tf2_msgs                ROS 2's /tf messages, built from their .msg files (no wheel on PyPI)
    1 uav_payload_ros         the ROS side every node shares
    2 uav_payload_sim, uav_payload_estimation, uav_payload_control
                              each role: its ROS-free core modules and its node (*_node.py)
    3 uav_payload_analysis    bags -> metrics and reports (ROS-free; the filter for NEES/NIS)
    4 uav_payload_offline, uav_payload_bringup
                              orchestration: offline runner, compare; launcher, recorder, demo

ROS-free: core, analysis and offline import no ROS package, and in the role packages only the
node modules (*_node.py) do, so that the analysis and the offline runner can use the filter or the
plant without ROS.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from .conftest import REPO

LAYERS = {
    'uav_payload_core': 0, 'tf2_msgs': 0,
    'uav_payload_ros': 1,
    'uav_payload_sim': 2, 'uav_payload_estimation': 2, 'uav_payload_control': 2,
    'uav_payload_analysis': 3,
    'uav_payload_offline': 4, 'uav_payload_bringup': 4,
}
ROS_FREE = {'uav_payload_core', 'uav_payload_analysis', 'uav_payload_offline'}
#: Import name -> the package.xml key that provides it (rosdep keys; *-pip: from PyPI).
THIRD_PARTY = {
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml', 'matplotlib': 'python3-matplotlib',
    'PIL': 'python3-pil', 'rosbags': 'python3-rosbags-pip', 'mcap': 'python3-mcap-pip',
    'casadi': 'python3-casadi-pip', 'pyarrow': 'python3-pyarrow-pip', 'dask': 'python3-dask-pip',
    'distributed': 'python3-distributed-pip', 'optuna': 'python3-optuna-pip', 'numba': 'python3-numba',
}
#: ROS packages: the import name is the package name.
ROS_PACKAGES = {'rclpy', 'rcl_interfaces', 'diagnostic_msgs', 'sensor_msgs', 'geometry_msgs', 'rosgraph_msgs',
                'visualization_msgs', 'std_msgs', 'tf2_msgs', 'trajectory_msgs', 'nav_msgs', 'builtin_interfaces',
                'ament_index_python', 'launch', 'launch_ros'}
BUILD_ONLY = {'setuptools'}  # setup.py


def manifest(package_dir: Path) -> tuple[str, set[str]]:
    """(name, exec/build/test dependencies) of a package.xml."""
    root = ET.parse(package_dir / 'package.xml').getroot()
    deps = {e.text.strip() for tag in ('depend', 'exec_depend', 'build_depend', 'test_depend')
            for e in root.findall(tag)}
    return root.findtext('name').strip(), deps


def imports(path: Path) -> set[str]:
    """Top-level names of the absolute imports of a Python file, wherever they stand in it."""
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split('.')[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module != '__future__':
            names.add(node.module.split('.')[0])
    return names


def violations(src: Path, layers: dict[str, int]) -> list[str]:
    """Every breach of the rules above in a source tree of packages (src/<package>/package.xml)."""
    found = []
    for package_dir in sorted(p for p in src.iterdir() if (p / 'package.xml').is_file()):
        name, declared = manifest(package_dir)
        if name not in layers:
            found.append(f'{name}: a package with no layer')
            continue
        used_project = set()
        for path in sorted(package_dir.rglob('*.py')):
            where = path.relative_to(src)
            node_module = path.name.endswith('_node.py') or path.name.endswith('.launch.py')
            for mod in imports(path) - set(sys.stdlib_module_names) - BUILD_ONLY:
                if mod == name:
                    continue
                if mod in layers:
                    used_project.add(mod)
                    if layers[mod] >= layers[name]:
                        kind = 'a peer' if layers[mod] == layers[name] else 'a higher layer'
                        found.append(f'{where}: imports {mod}, {kind} (layer {layers[mod]} >= {layers[name]})')
                    key = mod
                elif mod in ROS_PACKAGES:
                    key = mod
                    ros_free = name in ROS_FREE or (layers[name] == 2 and not node_module)
                    if ros_free and mod not in ('ament_index_python',):
                        found.append(f'{where}: imports {mod}, but this module is ROS-free')
                elif mod in THIRD_PARTY:
                    key = THIRD_PARTY[mod]
                else:
                    found.append(f'{where}: imports {mod}, which no rule here knows')
                    continue
                if key not in declared:
                    found.append(f'{where}: imports {mod}, not declared in {name}/package.xml ({key})')
        for stale in sorted((declared & set(layers)) - used_project):
            found.append(f'{name}/package.xml declares {stale}, which it does not import')
    return found


def sibling_imports(path: Path, package: str) -> set[str]:
    """The modules of its own package a file imports (relative or absolute, anywhere in it, type-only
    imports too: a cycle of those is still two files that each need the other to be read)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            if node.module:
                names.add(node.module.split('.')[0])
            else:
                names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or '').startswith(package + '.'):
            names.add(node.module.split('.')[1])
        elif isinstance(node, ast.Import):
            names |= {a.name.split('.')[1] for a in node.names if a.name.startswith(package + '.')}
    return names - {path.stem}


def file_cycles(src: Path) -> list[str]:
    """Every cycle of imports between the files of one package: 'pkg: a.py -> b.py -> a.py'."""
    found = []
    for package_dir in sorted(p for p in src.iterdir() if (p / 'package.xml').is_file()):
        name = manifest(package_dir)[0]
        modules = {path.stem: path for path in (package_dir / name).glob('*.py')}
        graph = {m: sibling_imports(path, name) & set(modules) for m, path in modules.items()}
        seen: set[tuple[str, ...]] = set()

        def walk(module: str, trail: list[str]) -> None:
            for nxt in sorted(graph[module]):
                if nxt in trail:
                    cycle = trail[trail.index(nxt):]
                    key = tuple(sorted(cycle))
                    if key not in seen:
                        seen.add(key)
                        found.append(f'{name}: ' + ' -> '.join(f'{m}.py' for m in cycle + [nxt]))
                elif len(trail) < len(graph):
                    walk(nxt, trail + [nxt])

        for module in sorted(graph):
            walk(module, [module])
    return found


def test_no_two_files_of_a_package_import_each_other():
    assert file_cycles(REPO / 'src') == []


def test_the_cycle_check_catches_a_cycle_through_a_lazy_and_a_type_only_import(tmp_path):
    _package(tmp_path, 'uav_payload_offline', [], {
        'campaign.py': 'def main():\n    from .campaign_report import main\n',
        'campaign_report.py': 'from .campaign import read_table\n',
        'base.py': 'from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .shaping import Shaping\n',
        'shaping.py': 'from uav_payload_offline.base import Limits\n',
        'alone.py': 'from . import base\n'})
    assert sorted(file_cycles(tmp_path)) == ['uav_payload_offline: base.py -> shaping.py -> base.py',
                                             'uav_payload_offline: campaign.py -> campaign_report.py -> campaign.py']


def test_the_project_follows_its_layers_and_declares_its_imports():
    assert violations(REPO / 'src', LAYERS) == []


def test_every_package_of_the_tree_has_a_layer():
    names = {manifest(p)[0] for p in (REPO / 'src').iterdir() if (p / 'package.xml').is_file()}
    assert names == set(LAYERS)


def _package(root: Path, name: str, deps: list[str], files: dict[str, str]) -> None:
    d = root / name
    (d / name).mkdir(parents=True)
    depends = ''.join(f'<exec_depend>{x}</exec_depend>' for x in deps)
    (d / 'package.xml').write_text(f'<package format="3"><name>{name}</name>{depends}</package>')
    for file, text in files.items():
        (d / name / file).write_text(text)


def test_the_check_catches_the_old_cycle_and_an_undeclared_import(tmp_path):
    # the layout before the redesign: the sim package held the offline runner, which imported the
    # controller, while the controller (and the estimator) imported the sim package
    _package(tmp_path, 'uav_payload_sim', ['python3-numpy'],
             {'offline.py': 'from uav_payload_control.parameters import controller_from_parameters\n'
                            'import numpy\n'})
    _package(tmp_path, 'uav_payload_control', ['uav_payload_sim'],
             {'controller.py': 'from uav_payload_sim.model import Params\nimport scipy.linalg\n'})
    layers = {'uav_payload_sim': 2, 'uav_payload_control': 2}
    found = violations(tmp_path, layers)
    assert any('offline.py: imports uav_payload_control, a peer' in f for f in found)
    assert any('offline.py: imports uav_payload_control, not declared' in f for f in found)
    assert any('controller.py: imports uav_payload_sim, a peer' in f for f in found)
    assert any('controller.py: imports scipy, not declared' in f for f in found)


def test_a_ros_import_in_a_core_module_is_caught(tmp_path):
    _package(tmp_path, 'uav_payload_estimation', ['rclpy'],
             {'hinf_filter.py': 'import rclpy\n', 'estimator_node.py': 'import rclpy\n'})
    found = violations(tmp_path, {'uav_payload_estimation': 2})
    assert found == ['uav_payload_estimation/uav_payload_estimation/hinf_filter.py: imports rclpy, but this '
                     'module is ROS-free']


@pytest.mark.parametrize('module', ['uav_payload_analysis.cli', 'uav_payload_core.bagread',
                                    'uav_payload_offline.closed_loop', 'uav_payload_offline.campaign'])
def test_reading_and_analysing_a_bag_imports_no_ros_and_no_controller_unless_it_flies(module):
    code = (f'import sys, {module}\n'
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'rclpy', 'casadi', 'uav_payload_control'}))")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, check=True).stdout.strip()
    # the offline runner flies the controllers (and so imports them), never ROS; CasADi only once NMPC
    # flies (the laws' registry loads a law when it is asked for)
    expected = "['uav_payload_control']" if module.startswith('uav_payload_offline') else '[]'
    assert out == expected


#: lines: a function longer than this is split into named steps
MAX_FUNCTION_LINES = 60


def test_no_function_of_the_project_is_longer_than_60_lines():
    long = []
    for path in sorted([*(REPO / 'src').rglob('*.py'), *(REPO / 'benchmarks').glob('*.py')]):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    long.append(f'{path.relative_to(REPO)}:{node.lineno} {node.name} ({lines} lines)')
    assert not long, long
