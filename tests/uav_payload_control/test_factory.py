"""The controllers as peers behind one protocol, and run-time reconfiguration that updates what
changed and rebuilds nothing else."""

import numpy as np
import pytest

from uav_payload_control.base import Controller, hover_target
from uav_payload_control.factory import CONTROLLER_TYPES, controller_from_parameters, reconfigure
from uav_payload_core.config import load_suite_parameters
from uav_payload_core.layout import INPUT_CONVENTIONS, n_inputs

from ..conftest import PARAMS_FILE


def values(inputs='physical', **changes):
    v = dict(load_suite_parameters(PARAMS_FILE, inputs).controller)
    v.update(changes)
    return v


@pytest.mark.parametrize('inputs', INPUT_CONVENTIONS)
@pytest.mark.parametrize('kind', sorted(CONTROLLER_TYPES))
def test_every_law_implements_the_protocol_and_holds_a_setpoint(kind, inputs):
    ctl = controller_from_parameters(values(inputs, controller_type=kind))
    assert ctl.kind == kind
    for name in ('compute', 'reset', 'configure'):
        assert callable(getattr(ctl, name)), name
    for name in Controller.__annotations__:
        assert hasattr(ctl, name), name
    x = hover_target([1.0, 2.0])
    u, status = ctl.compute(x, x)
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
    assert ctl.shaping.n == 10 and ctl.hover_gain.shape == (2, 10) and ctl.gain.shape == (2, 10)
    u, status = ctl.compute(hover_target([0.0, 1.0]), hover_target([0.1, 1.0]))
    assert status.riccati_ok and np.all(np.isfinite(u))


def test_retuning_the_nmpc_does_not_recompile_it_but_a_new_horizon_does():
    ctl = controller_from_parameters(values(controller_type='nmpc'))
    solver = ctl._solver
    reconfigure(ctl, values(controller_type='nmpc', Q_diag=[20.0, 1.0, 20.0, 1.0, 1.0, 1.0, 1.0, 1.0], r=0.2,
                            lift_force_max_n=25.0))
    assert ctl._solver is solver and ctl.r == 0.2 and ctl._ubx[-2] == 25.0
    x = hover_target([0.0, 1.0])
    _, status = ctl.compute(x, hover_target([0.2, 1.0]))
    assert status.riccati_ok
    reconfigure(ctl, values(controller_type='nmpc', nmpc_horizon_steps=10))
    assert ctl._solver is not solver and ctl.horizon_steps == 10


def test_a_new_controller_type_builds_the_other_law():
    ctl = controller_from_parameters(values())
    other = reconfigure(ctl, values(controller_type='lqr'))
    assert other is not ctl and other.kind == 'lqr'
