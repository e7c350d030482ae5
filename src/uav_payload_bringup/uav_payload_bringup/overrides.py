"""The per-node settings with which the suite is started, on top of the params file: one place, used
by the launch file (uav_payload.launch.py) and by the project's launcher, so both start the same suite."""

from __future__ import annotations

from pathlib import Path

import yaml

from uav_payload_core.contract import CONTROLLER_NODE, ESTIMATOR_NODE, RECORDER_NODE, SIM_NODE

#: (package, executable) of each node, in start order (the recorder first, so the bag misses nothing;
#: the sim waits for the others anyway).
SUITE_NODES: tuple[tuple[str, str], ...] = (
    ('uav_payload_bringup', RECORDER_NODE),
    ('uav_payload_estimation', ESTIMATOR_NODE),
    ('uav_payload_control', CONTROLLER_NODE),
    ('uav_payload_sim', SIM_NODE),
)


def selected_nodes(text: str) -> tuple[str, ...] | None:
    """A host's share of a suite split across hosts, 'estimator_node,controller_node' -> the names;
    '' -> None (all). ValueError naming what is not a node of the suite."""
    names = tuple(n.strip() for n in text.split(',') if n.strip())
    if not names:
        return None
    known = [name for _, name in SUITE_NODES]
    unknown = sorted(set(names) - set(known))
    if unknown:
        msg = f'unknown node(s) {unknown}; the suite has {known}'
        raise ValueError(msg)
    return names


def parse_settings(texts: list[str]) -> dict[str, dict]:
    """The command line's `--set NODE.PARAM=VALUE` (VALUE in YAML: 0.02, true, [1.0, 2.0]) as node name ->
    parameters; ValueError naming a setting that is not of that form or not of a node of the suite. The
    nodes validate the values as they would the params file's."""
    known = [name for _, name in SUITE_NODES]
    out: dict[str, dict] = {}
    for text in texts:
        target, sep, value = text.partition('=')
        node, dot, param = target.strip().partition('.')
        if not sep or not dot or not param:
            msg = f'--set {text!r}: expected NODE.PARAM=VALUE, e.g. sim_node.command_delay_s=0.02'
            raise ValueError(msg)
        if node not in known:
            msg = f'--set {text!r}: unknown node {node!r}; the suite has {known}'
            raise ValueError(msg)
        try:
            out.setdefault(node, {})[param] = yaml.safe_load(value)
        except yaml.YAMLError:
            msg = f'--set {text!r}: the value is not YAML'
            raise ValueError(msg) from None
    return out


#: s: after its subscribers and the controller are there, the sim waits this long for the rest of discovery.
START_DELAY_S = 0.5


def node_overrides(*, lockstep: bool, record: bool, bag_directory: str | Path = 'bags', bag_name: str = '',
                   params_file: str | Path = '') -> dict[str, dict]:
    """Node name -> the parameters the suite sets on it (only nodes with something to set).

    lockstep: simulated time, the sim stepping only when the command of the last step has come.
    record: the recorder runs, and the sim's first step waits for it as well as for the estimator
    (the recorder subscribes to the measurements once it hears the sim, the estimator and the
    controller, so the bag has the run from its first step).
    """
    out: dict[str, dict] = {name: {} for _, name in SUITE_NODES}
    if lockstep:
        out[SIM_NODE]['time_mode'] = 'lockstep'
        for name in (ESTIMATOR_NODE, CONTROLLER_NODE, RECORDER_NODE):
            out[name]['use_sim_time'] = True
    out[SIM_NODE]['start_subscribers'] = 2 if record else 1
    out[SIM_NODE]['start_delay_s'] = START_DELAY_S
    if record:
        out[RECORDER_NODE].update(bag_directory=str(bag_directory), bag_name=bag_name, params_file=str(params_file))
    else:
        del out[RECORDER_NODE]
    return {name: values for name, values in out.items() if values}
