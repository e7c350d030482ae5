"""Shared fixtures: the repository's config files and the default physical parameters."""

import os
import random
from pathlib import Path

import numpy as np
import pytest

from uav_payload_core.model import Params

REPO = Path(__file__).resolve().parents[1]
PARAMS_FILE = REPO / 'config' / 'uav_payload.yaml'
SCENARIOS_FILE = REPO / 'config' / 'scenarios.yaml'
Q_DEFAULT = np.diag([10.0, 1.0, 10.0, 1.0, 1.0, 1.0, 1.0, 1.0])


@pytest.fixture
def params() -> Params:
    return Params(M=1.0, m=0.3, l=0.8, J=0.02)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture(scope='session', autouse=True)
def ros_domain():
    """A DDS domain of our own, so that concurrent runs on the machine do not hear each other."""
    os.environ['ROS_DOMAIN_ID'] = str(random.Random(os.getpid()).randint(100, 200))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    yield


def decode_every_channel(path: Path) -> dict[str, int]:
    """Decode every message of an MCAP file (a file, or the bag folder holding one) with the MCAP
    project's strict ROS 2 decoder and with rosbags; fails on any channel either refuses.
    Returns topic -> messages decoded."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    files = [path] if path.is_file() else sorted(path.glob('*.mcap'))
    assert files, f'no MCAP file in {path}'
    counts: dict[str, int] = {}
    for file in files:
        with file.open('rb') as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for schema, channel, message, decoded in reader.iter_decoded_messages():
                assert schema.encoding == 'ros2msg', (channel.topic, schema.encoding)
                assert decoded is not None
                store.deserialize_cdr(message.data, schema.name)
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts
