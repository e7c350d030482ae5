"""Reading config/uav_payload.yaml (a standard ROS 2 parameters file) without ROS.

Each node's values come from the `/**` section, overridden by the node's own section
(`/**/<node>` or `<node>`), the way rcl resolves a params file for a node in any namespace.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from .contract import CONTROLLER_NODE, ESTIMATOR_NODE, LOOP_NODES, SIM_NODE
from .layout import INPUT_CONVENTIONS
from .model import Params
from .parameters import NODE_PARAMETERS, SHARED_PARAMETERS, NodeValues, ParameterError, ParamSpec

#: The project's files (config/ of the repository, installed with this package): the defaults of every
#: command, wherever a user's own params file lives.
PROJECT_CONFIG_DIR = Path(__file__).resolve().parent / 'config'
DEFAULT_PARAMS_FILE = PROJECT_CONFIG_DIR / 'uav_payload.yaml'
DEFAULT_SCENARIOS_FILE = PROJECT_CONFIG_DIR / 'scenarios.yaml'

#: Parameters every ROS 2 node has; accepted in the file, ignored offline.
ROS_BUILTIN_PARAMETERS = frozenset({'use_sim_time', 'start_type_description_service'})


class ConfigError(ValueError):
    """The parameters or scenarios file is missing, malformed or has a bad value."""


def load_yaml(path: str | Path) -> Any:
    """Parsed YAML of a file; ConfigError with the file name on any failure."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        msg = f'cannot read {path}: {exc.strerror}'
        raise ConfigError(msg) from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        where = getattr(exc, 'problem_mark', None)
        line = f' at line {where.line + 1}' if where is not None else ''
        msg = f'{path} is not valid YAML{line}: {getattr(exc, "problem", exc)}'
        raise ConfigError(msg) from None


def node_section(document: Any, node_name: str, path: str | Path = '<params>') -> dict[str, Any]:
    """The merged ros__parameters for node_name: `/**` first, then the node's own section."""
    if not isinstance(document, dict):
        msg = f'{path}: a ROS 2 params file must map node names to sections'
        raise ConfigError(msg)
    merged: dict[str, Any] = {}
    for key in ('/**', f'/**/{node_name}', node_name, f'/{node_name}'):
        if key not in document:
            continue
        section = document[key]
        if not isinstance(section, dict) or not isinstance(section.get('ros__parameters'), dict):
            msg = f"{path}: section '{key}' must hold a 'ros__parameters' mapping"
            raise ConfigError(msg)
        merged.update(section['ros__parameters'])
    return merged


def merge_node_overrides(document: Any, overrides: dict[str, dict]) -> dict:
    """A copy of a parsed params file with per-node values set, each in the section that wins for
    its node (the last of node_section's order that exists, else `/**/<node>`)."""
    merged = copy.deepcopy(document) if isinstance(document, dict) else {}
    for name, values in overrides.items():
        key = next((k for k in (f'/{name}', name, f'/**/{name}') if k in merged), f'/**/{name}')
        merged.setdefault(key, {}).setdefault('ros__parameters', {}).update(values)
    return merged


def node_parameters(
    path: str | Path, node_name: str, specs: tuple[ParamSpec, ...], document: Any = None
) -> NodeValues:
    """Validated values of the shared and node specs for node_name (defaults for what is absent)."""
    if document is None:
        document = load_yaml(path)
    values = node_section(document, node_name, path)
    all_specs = SHARED_PARAMETERS + specs
    known = {s.name for s in all_specs} | ROS_BUILTIN_PARAMETERS
    unknown = sorted(set(values) - known)
    if unknown:
        msg = f"{path}: unknown parameter(s) for {node_name}: {', '.join(unknown)}"
        raise ConfigError(msg)
    try:
        return NodeValues(all_specs, {k: v for k, v in values.items() if k not in ROS_BUILTIN_PARAMETERS})
    except ParameterError as exc:
        msg = f'{path}: {node_name}: {exc}'
        raise ConfigError(msg) from None


def physical_params(values: Mapping[str, Any]) -> Params:
    """Params from validated parameter values."""
    return Params(values['M'], values['m'], values['l'], values['J'], values['g'])


@dataclass(frozen=True)
class SuiteParameters:
    """A run's settings: each loop node's parameter values (NodeValues: every declared parameter,
    validated, read-only), as the nodes would see them. Given plain mappings, it validates them
    (ConfigError naming the node and the value); Ts and inputs must agree across the nodes. The one
    object the nodes' params file, the offline runs, the campaign, its re-flights and tuning pass on."""

    sim: NodeValues
    estimator: NodeValues
    controller: NodeValues

    def __post_init__(self) -> None:
        for name, node in ((SIM_NODE, 'sim'), (ESTIMATOR_NODE, 'estimator'), (CONTROLLER_NODE, 'controller')):
            values = getattr(self, node)
            if not isinstance(values, NodeValues):
                try:
                    values = NodeValues(SHARED_PARAMETERS + NODE_PARAMETERS[name], values)
                except ParameterError as exc:
                    msg = f'{name}: {exc}'
                    raise ConfigError(msg) from None
                object.__setattr__(self, node, values)
        nodes = (self.sim, self.estimator, self.controller)
        if len({v['Ts'] for v in nodes}) != 1 or len({v['inputs'] for v in nodes}) != 1:
            msg = 'Ts and inputs must be the same for every node'
            raise ConfigError(msg)

    def replace(self, *, sim: Mapping[str, Any] | None = None, estimator: Mapping[str, Any] | None = None,
                controller: Mapping[str, Any] | None = None, **every_node: Any) -> SuiteParameters:
        """These settings with changes: sim, estimator, controller a node's changes; every_node values set
        for all three (inputs, sensor_suite). Validated; ConfigError if a value is bad."""
        parts = []
        for values, changes in ((self.sim, sim), (self.estimator, estimator), (self.controller, controller)):
            merged = {**values, **every_node, **(changes or {})}
            try:
                parts.append(values.replace(**merged))
            except ParameterError as exc:
                raise ConfigError(str(exc)) from None
        return SuiteParameters(*parts)


def load_suite_parameters(path: str | Path, inputs: str | None = None, document: Any = None) -> SuiteParameters:
    """Every loop node's values from a params file; inputs overrides the convention for all nodes.
    document: the parsed file, if the caller has it already."""
    if document is None:
        document = load_yaml(path)
    values = {name: node_parameters(path, name, NODE_PARAMETERS[name], document) for name in LOOP_NODES}
    if inputs is not None:
        if inputs not in INPUT_CONVENTIONS:
            msg = f'inputs must be one of {INPUT_CONVENTIONS}, got {inputs!r}'
            raise ConfigError(msg)
        values = {name: v.replace(inputs=inputs) for name, v in values.items()}
    try:
        return SuiteParameters(values[SIM_NODE], values[ESTIMATOR_NODE], values[CONTROLLER_NODE])
    except ConfigError as exc:
        msg = f'{path}: {exc}'
        raise ConfigError(msg) from None


def suite_params_text(path: str | Path, inputs: str | None = None) -> str:
    """The params file to keep with a bag: the file itself, or with inputs set for every node when
    the run overrode the convention (so that the bag says what was flown)."""
    path = Path(path)
    if inputs is None:
        return path.read_text()
    document = merge_node_overrides(load_yaml(path), {name: {'inputs': inputs} for name in LOOP_NODES})
    return f'# {path.name} with inputs: {inputs} for every node\n' + yaml.safe_dump(document, sort_keys=False)
