"""Shared fixtures: the repository's config files and the default physical parameters."""

from pathlib import Path

import numpy as np
import pytest

from uav_payload_sim.model import Params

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
