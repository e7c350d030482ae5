"""The controllers as peers behind one protocol, and run-time reconfiguration that updates what
changed and rebuilds nothing else."""

import os

import numpy as np
import pytest

from uav_payload_control.base import Controller, hover_target
from uav_payload_control.factory import controller_from_parameters, law, reconfigure
from uav_payload_core.config import load_suite_parameters
from uav_payload_core.layout import INPUT_CONVENTIONS, n_inputs
from uav_payload_core.parameters import registered_laws

from ..conftest import one_step, PARAMS_FILE


def values(inputs='physical', **changes):
    v = dict(load_suite_parameters(PARAMS_FILE, inputs).controller)
    v.update(changes)
    return v


@pytest.mark.parametrize('inputs', INPUT_CONVENTIONS)
@pytest.mark.parametrize('kind', registered_laws())
def test_every_law_implements_the_protocol_and_holds_a_setpoint(kind, inputs):
    ctl = controller_from_parameters(values(inputs, controller_type=kind))
    assert ctl.kind == kind and law(kind).controller is type(ctl) and law(kind).compare
    assert all(v['controller_type'] == kind for v in law(kind).compare.values())
    for name in ('compute', 'reset', 'configure', 'describe', 'from_parameters'):
        assert callable(getattr(ctl, name)), name
    for name in Controller.__annotations__:
        assert hasattr(ctl, name), name
    x = hover_target([1.0, 2.0])
    u, status = one_step(ctl, x, x)
    assert u.shape == (n_inputs(inputs),) and status.riccati_ok and not status.saturated
    hover = ctl.shaping.saturate(ctl.u_ref)[0]
    np.testing.assert_allclose(u, hover, atol=1e-6)


def test_a_gain_change_updates_the_hinf_law_in_place():
    ctl = controller_from_parameters(values())
    before = ctl.hover_gain.copy()
    same = reconfigure(ctl, values(rho=20.0))
    assert same is ctl and ctl.rho == 20.0 and not np.allclose(ctl.hover_gain, before)
    with pytest.raises(ValueError, match=r'rho\* = '):
        reconfigure(ctl, values(rho=1.0))
    assert ctl.rho == 20.0  # a refused change keeps the old configuration
    shaping = ctl.shaping
    reconfigure(ctl, values(rho=20.0, roll_torque_max_nm=1.0))
    assert ctl.shaping is not shaping and ctl.shaping.limits.roll_torque_max_nm == 1.0
    reconfigure(ctl, values(rho=20.0, roll_torque_max_nm=1.0, integral_action=True))
    assert ctl.shaping.n == 10 and ctl.hover_gain.shape == (2, 10) and ctl.gain.shape == (1, 2, 10)
    u, status = one_step(ctl, hover_target([0.0, 1.0]), hover_target([0.1, 1.0]))
    assert status.riccati_ok and np.all(np.isfinite(u))


def test_retuning_the_nmpc_does_not_recompile_it_but_a_new_horizon_does():
    ctl = controller_from_parameters(values(controller_type='nmpc'))
    solver = ctl._solver
    reconfigure(ctl, values(controller_type='nmpc', Q_diag=[20.0, 1.0, 20.0, 1.0, 1.0, 1.0, 1.0, 1.0], r=0.2,
                            lift_force_max_n=25.0))
    assert ctl._solver is solver and ctl.r == 0.2 and ctl._ubx[-2] == 25.0
    x = hover_target([0.0, 1.0])
    _, status = one_step(ctl, x, hover_target([0.2, 1.0]))
    assert status.riccati_ok
    reconfigure(ctl, values(controller_type='nmpc', nmpc_horizon_steps=10))
    assert ctl._solver is not solver and ctl.horizon_steps == 10


def test_a_new_controller_type_builds_the_other_law():
    ctl = controller_from_parameters(values())
    other = reconfigure(ctl, values(controller_type='lqr'))
    assert other is not ctl and other.kind == 'lqr'


def test_the_registry_names_the_five_laws_and_refuses_an_unknown_one():
    assert registered_laws() == ('geometric', 'hinf', 'lqr', 'nmpc', 'swing_damper')
    with pytest.raises(ValueError, match="no law 'pid' is registered"):
        law('pid')


THIRD_PARTY_LAW = '''
"""A law from another package: the feedforward alone, with the shared saturation (no feedback)."""
import numpy as np
from uav_payload_control.base import EachRun, Law
from uav_payload_control.shaping import ErrorShaping
from uav_payload_core.config import physical_params
from uav_payload_core.model import equilibrium_input


class Feedforward(EachRun):
    kind = 'feedforward'

    def __init__(self, values, runs):
        self._start_counts(runs)
        self.params, self.inputs = physical_params(values), values['inputs']
        self.shaping = ErrorShaping.from_parameters(values, self.params)
        self.u_ref = equilibrium_input(self.params, self.inputs)

    @classmethod
    def from_parameters(cls, values, runs=1, *, newton=True):
        return cls(values, runs)

    def _step(self, run, xhat, x_d, u_d, preview):
        u, saturated = self.shaping.saturate(u_d)
        return u, True, '', 0.0, saturated

    def describe(self):
        return 'feedforward only'

    def reset(self):
        pass

    def configure(self, values):
        pass


LAW = Law('feedforward', Feedforward, {'feedforward': {'controller_type': 'feedforward'}})
'''


def test_a_law_of_another_package_is_one_module_and_one_entry_point(tmp_path):
    """Registered the way a package's setup.py registers it (its metadata's entry_points.txt), a new
    law is accepted as controller_type, built by the factory, listed by compare and flown offline."""
    import subprocess
    import sys
    (tmp_path / 'feedforward_law.py').write_text(THIRD_PARTY_LAW)
    info = tmp_path / 'feedforward_law-0.1.dist-info'
    info.mkdir()
    (info / 'METADATA').write_text('Metadata-Version: 2.1\nName: feedforward-law\nVersion: 0.1\n')
    (info / 'entry_points.txt').write_text('[uav_payload.laws]\nfeedforward = feedforward_law:LAW\n')
    params = tmp_path / 'params.yaml'
    params.write_text(PARAMS_FILE.read_text().replace('controller_type: hinf', 'controller_type: feedforward'))
    code = f'''
import dataclasses
from uav_payload_core.config import load_suite_parameters
from uav_payload_core.parameters import registered_laws
from uav_payload_core.scenarios import load_scenarios
from uav_payload_offline.closed_loop import run_closed_loop
from uav_payload_offline.compare import compared_laws
suite = load_suite_parameters({str(params)!r})
scenario = dataclasses.replace(load_scenarios()[1], duration_s=2.0)
result = run_closed_loop(suite, scenario)
print(registered_laws(), sorted(compared_laws()), len(result.t), result.command[0, 0] - suite.controller['M'] * 9.81 - suite.controller['m'] * 9.81)
'''
    env = dict(os.environ, PYTHONPATH=f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "'feedforward'" in out.stdout and "'hinf', 'lqr', 'nmpc'" in out.stdout
    # flown: 2 s of steps, from the hover feedforward of a reference at rest
    assert out.stdout.split()[-2] == '201' and abs(float(out.stdout.split()[-1])) < 1e-9
