"""Observing the flight does not disturb it: tools joining the domain and leaving again (each a
participant of its own, as ros2cli's are) while the suite flies at hover cause no plant stall, no
failsafe, no filter restart and no missed step. With the middleware's shared memory each of them
stalled a suite process for up to 0.34 s (config/fastdds_localhost.xml says why)."""

import importlib.util

from ..conftest import REPO
from .conftest import unexplained_failures


def load_observers():
    spec = importlib.util.spec_from_file_location('observers', REPO / 'benchmarks' / 'observers.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_tools_joining_and_leaving_do_not_disturb_the_flight(ros_domain, tmp_path, machine):
    observers = load_observers()
    figures = observers.fly_observed(tmp_path, count=4)  # echo, param get, param set, topic pub
    stalls = machine.stop()
    assert [kind for kind, *_ in figures['observers']] == ['echo', 'param_get', 'param_set', 'pub']
    assert all(ok for *_, ok in figures['observers']), figures['observers']
    assert all(code == 0 for code in figures['exit_codes'].values()), figures['exit_codes']
    # no failsafe and no filter restart, but where the whole machine stalled (the VM's own)
    assert not unexplained_failures(figures['failure_windows'], stalls), (figures, stalls.describe())
    # the plant's modes: external from its first command on (its start in hold may precede the bag)
    if not figures['failure_windows']:
        assert figures['modes'][-1] == 'external' and figures['modes'].count('external') == 1, figures['modes']
    if not stalls.stalled(*figures['observed_s']):
        assert figures['skipped_steps'] == 0, (figures, stalls.describe())
        assert set(figures['missed_steps'].values()) == {0}, (figures['missed_steps'], stalls.describe())
        # a stall was 220-350 ms; what is left is the machine's scheduling (20-40 ms with the observers'
        # interpreters starting on the same 2 cores)
        assert figures['sim_max_period_ms'] < 100.0, (figures, stalls.describe())
