"""Shared fixtures: the repository's config files and the default physical parameters."""

import os
import random
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from uav_payload_core.model import Params

REPO = Path(__file__).resolve().parents[1]
PARAMS_FILE = REPO / 'config' / 'uav_payload.yaml'


def params_file_with(path: Path, node: str, **values) -> Path:
    """The project's parameters file written to path with values set in node's section (at its top)."""
    section = f'/**/{node}:\n  ros__parameters:\n'
    text = PARAMS_FILE.read_text()
    if section not in text:
        raise KeyError(f'no section {node} in {PARAMS_FILE}')
    path.write_text(text.replace(section, section + ''.join(f'    {k}: {v}\n' for k, v in values.items())))
    return path
SCENARIOS_FILE = REPO / 'config' / 'scenarios.yaml'


def one_step(controller, xhat, x_d, u_d=None, preview=None):
    """One step of a law of one run (the node's): (u (m,), its ControlStatus as scalars)."""
    from uav_payload_control.base import ControlStatus

    u, status = controller.compute([xhat], [x_d], None if u_d is None else [u_d],
                                   None if preview is None else (lambda _: preview))
    return u[0], ControlStatus(*(field[0] for field in status))


def one_run_plant(params, x0, seed=0, *, inputs='physical', disturbance=None, mass_step=None, **kwargs):
    """A Plant of one run (the sim node's float path) from x0 (8,), a seed, one disturbance and a mass
    step (time s, kg) or None; the other keywords are Plant's."""
    from uav_payload_sim.plant import Plant

    return Plant(params, inputs=inputs, x0=[x0], rngs=[np.random.default_rng(seed)],
                 disturbances=None if disturbance is None else [disturbance],
                 mass_step_time_s=None if mass_step is None else [mass_step[0]],
                 mass_step_kg=None if mass_step is None else [mass_step[1]], **kwargs)
def assert_filters_alike(many, ones, steps) -> None:
    """A filter of R runs against R filters of one, fed each run's input and measurement, (u (R, m),
    y (R, 4)) a step: states and covariances equal to 1e-9 at every step."""
    for u, y in steps:
        many.predict(u)
        many.update(y)
        for r, one in enumerate(ones):
            one.predict(u[r:r + 1])
            one.update(y[r:r + 1])
            np.testing.assert_allclose(many.x[r], one.x[0], rtol=0, atol=1e-9)
            np.testing.assert_allclose(many.P[r], one.P[0], rtol=0, atol=1e-9)


Q_DEFAULT = np.diag([10.0, 1.0, 10.0, 1.0, 1.0, 1.0, 1.0, 1.0])


#: Every process the tests start inherits this variable, with this session's value: one still running after
#: the session (a node, a fitting process, a Dask worker left behind) is found by it, and fails make test.
LEFTOVER_VARIABLE = 'UAV_PAYLOAD_TEST_SESSION'
os.environ[LEFTOVER_VARIABLE] = f'{os.getpid()}-{time.time_ns()}'


def tagged_processes(value: str) -> dict[int, str]:
    """pid -> command line of every other process whose environment has LEFTOVER_VARIABLE=value."""
    needle = f'{LEFTOVER_VARIABLE}={value}'.encode()
    found = {}
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            if needle not in (entry / 'environ').read_bytes().split(b'\0'):
                continue
            state, parent = (entry / 'stat').read_text().rsplit(')', 1)[1].split()[:2]
            if state == 'Z':
                continue  # ended, not yet reaped by its parent
            command = (entry / 'cmdline').read_bytes().replace(b'\0', b' ').decode(errors='replace')
            if int(parent) == os.getpid() and 'multiprocessing.resource_tracker' in command:
                continue  # this process's own (a campaign run in the test process): it ends with this process
            found[int(entry.name)] = command
        except OSError:  # it ended meanwhile, or is not ours to read
            continue
    return found


def leftovers(value: str, grace_s: float = 5.0) -> dict[int, str]:
    """tagged_processes(value) once they had grace_s to end (an orphaned fitting process notices its node's
    end within a second)."""
    end = time.monotonic() + grace_s
    while True:
        found = tagged_processes(value)
        if not found or time.monotonic() > end:
            return found
        time.sleep(0.2)


#: The tests that start the suite's processes or time a live loop: under pytest-xdist (make test: -n 2
#: --dist loadgroup) they run one after another on one worker, never two suites at once, while the
#: other worker takes the offline tests beside them (a busy machine, as a user's laptop is).
LIVE_DIRECTORIES = ('uav_payload_bringup', 'uav_payload_ros', 'benchmarks')


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.path.parent.name in LIVE_DIRECTORIES:
            item.add_marker(pytest.mark.xdist_group('live'))


def _xdist_controller(config) -> bool:
    """This process hands tests to xdist workers and runs none (each worker checks its own processes)."""
    return not hasattr(config, 'workerinput') and bool(getattr(config.option, 'numprocesses', None))


def pytest_sessionfinish(session, exitstatus):
    if _xdist_controller(session.config):
        return
    found = leftovers(os.environ[LEFTOVER_VARIABLE], 15.0)
    if found:
        print('\nprocesses left behind by the tests (killed now):')
        for pid, command in sorted(found.items()):
            print(f'  {pid}: {command[:200]}')
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


@pytest.fixture
def params() -> Params:
    return Params(M=1.0, m=0.3, l=0.8, J=0.02)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture(scope='session', autouse=True)
def ros_domain():
    """A DDS domain of our own, so that concurrent runs on the machine do not hear each other."""
    # under xdist the workers share the run's base (from the controller's pid) and take one domain each
    worker = os.environ.get('PYTEST_XDIST_WORKER', '')
    base = random.Random(os.getppid() if worker else os.getpid()).randint(100, 190)
    os.environ['ROS_DOMAIN_ID'] = str(base + (int(worker[2:]) if worker.startswith('gw') else 0))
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
