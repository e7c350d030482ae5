"""The project's parameters file, written from the declarations (uav_payload_core.parameters): every
parameter at its default, with its unit, range and what it does, so that the file and the nodes cannot
drift apart (a test compares them).

    python -m uav_payload_core.params_file config/uav_payload.yaml          # write it
    python -m uav_payload_core.params_file --check config/uav_payload.yaml  # exit 1 if it differs
"""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path
from typing import Any

from .contract import RECORDER_NODE
from .parameters import NODE_PARAMETERS, SHARED_PARAMETERS, ParamSpec

WIDTH = 110

HEADER = """\
# Parameters of the uav-payload suite: a standard ROS 2 parameters file.
#   ros2 run uav_payload_sim sim_node --ros-args --params-file config/uav_payload.yaml
# Every parameter at its default, with its unit and range (SI units; `ros2 param describe <node> <name>`
# says the same). Written from the declarations (uav_payload_core/parameters.py) by
#   python -m uav_payload_core.params_file config/uav_payload.yaml
# Copy it to change values. A node's own section wins over `-p name:=value`: to override a value of this
# file, pass a second params file after it (the launcher does that).
"""

RECORDER_NOTE = """\
# recorder_node: set per run on its command line (-p bag_directory:=bags -p params_file:=...). A section
# here would win over those -p values, so its parameters are listed, not set:
"""


class ParamsFileError(ValueError):
    """A value that a parameters file cannot hold as written."""


def yaml_value(value: Any) -> str:
    """A parameter value as YAML that rcl and PyYAML both read back as the same type and number."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        text = repr(value)
        if 'e' in text:  # PyYAML reads 1e-06 as a string: it wants a point and a signed exponent
            mantissa, exponent = text.split('e')
            mantissa += '' if '.' in mantissa else '.0'
            exponent = exponent if exponent[0] in '+-' else f'+{exponent}'
            text = f'{mantissa}e{exponent}'
        elif '.' not in text:
            msg = f'cannot write {value!r} as a YAML float'
            raise ParamsFileError(msg)
        return text
    if isinstance(value, str):
        plain = value and value.replace('_', '').replace('-', '').isalnum() and value not in ('true', 'false')
        return value if plain else "'" + value.replace("'", "''") + "'"
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(yaml_value(v) for v in value) + ']'
    msg = f'cannot write {value!r} ({type(value).__name__}) in a parameters file'
    raise ParamsFileError(msg)


def _entry(spec: ParamSpec, commented: bool = False) -> list[str]:
    unit, *limits = spec.limits()
    facts = ([unit] if unit else []) + limits + (['read-only'] if spec.read_only else [])
    about = ('; '.join(facts) + ': ' if facts else '') + spec.description
    lines = textwrap.wrap(about, WIDTH - 6, initial_indent='    # ', subsequent_indent='    #   ')
    line = f'{spec.name}: {yaml_value(spec.default)}'
    return lines + [f'    # {line}' if commented else f'    {line}']


def params_file_text() -> str:
    """The whole file: the shared section `/**`, then a `/**/<node>` section per node."""
    out = [HEADER + '/**:', '  ros__parameters:']
    for spec in SHARED_PARAMETERS:
        out += _entry(spec)
    for node, specs in NODE_PARAMETERS.items():
        if node == RECORDER_NODE:
            out += ['', RECORDER_NOTE.rstrip('\n')]
            for spec in specs:
                out += _entry(spec, commented=True)
            continue
        out += ['', f'/**/{node}:', '  ros__parameters:']
        for spec in specs:
            out += _entry(spec)
    return '\n'.join(out) + '\n'


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='python -m uav_payload_core.params_file',
                                     description='write the parameters file from the declarations')
    parser.add_argument('path', type=Path)
    parser.add_argument('--check', action='store_true', help='exit 1 if the file differs from the declarations')
    args = parser.parse_args(argv)
    text = params_file_text()
    if args.check:
        same = args.path.is_file() and args.path.read_text() == text
        print(f"{args.path}: {'as declared' if same else 'differs from the declarations: write it anew'}")
        return 0 if same else 1
    args.path.write_text(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
