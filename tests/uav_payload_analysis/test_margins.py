"""Each law's margins from the hover linearisation: the sampled loop with a fractional delay against
a fine simulation of the same linear loop, known scalar margins, the figures the suite's laws have,
and the cross-check with the nonlinear closed loop flown offline."""

import math

import numpy as np
import pytest

from uav_payload_analysis import margins as mg
from uav_payload_core.config import load_suite_parameters
from uav_payload_core.scenarios import Scenario, SetpointChange

from ..conftest import PARAMS_FILE


def integrator(k, Ts=0.01):
    return mg.HoverLoop(np.zeros((1, 1)), np.ones((1, 1)), np.array([[k]]), None, Ts)


def test_an_integrator_loop_has_its_textbook_margins():
    # x' = u, u = -k x: L = k / s crosses at w = k with 90 degrees, a delay margin of pi / (2 k) in
    # continuous time; sampled with a hold, the roots of z^2 + (k (Ts - tau) - 1) z + k tau leave the unit
    # circle at k tau = 1
    (crossing,) = mg.continuous_crossings(integrator(150.0))
    assert crossing.crossover_rad_s == pytest.approx(150.0, rel=1e-6)
    assert crossing.phase_margin_rad == pytest.approx(math.pi / 2, rel=1e-6)
    assert crossing.delay_margin_s == pytest.approx(math.pi / 300.0, rel=1e-6)
    assert mg.sampled_delay_margin(integrator(150.0)) == pytest.approx(1.0 / 150.0, abs=1e-4)


def test_the_sampled_loop_with_a_fractional_delay_is_the_linear_loop_flown_finely(params):
    # the law's commands, each acting 13 ms after its sample, through the hover linearisation integrated
    # in 0.1 ms pieces: the same states as iterating the sampled loop's transition matrix
    values = load_suite_parameters(PARAMS_FILE).controller
    loop = mg.hover_loop(dict(values, integral_action=True))
    delay, Ts, fine = 0.013, loop.Ts, 1e-4
    M = mg.sampled_loop(loop, delay)
    z = np.zeros(len(M))
    z[4] = 0.1  # a swing
    x = z[:8].copy()
    xi = np.zeros(2)
    sent = []  # (time it acts, input)
    expA, gamma = mg._held(loop.A, loop.B, fine)
    states, expected = [], []
    for k in range(60):
        u = -loop.K_x @ x - loop.K_xi @ xi
        sent.append((k * Ts + delay, u))
        xi = xi + Ts * x[[0, 2]]
        for j in range(int(round(Ts / fine))):
            t = k * Ts + (j + 0.5) * fine
            acting = [v for when, v in sent if when <= t]
            x = expA @ x + gamma @ (acting[-1] if acting else np.zeros(2))
        states.append(x.copy())
        z = M @ z
        expected.append(z[:8].copy())
    np.testing.assert_allclose(states, expected, rtol=0, atol=1e-9)


def test_the_suites_laws_have_the_margins_measured_from_outside():
    # the figures the issue measured: the paper's law stable to 8 ms (1.053 at 9 ms, 1.107 a step late),
    # its roll loop crossing at 116 rad/s with 12.8 ms; the hover LQR to 5 ms (1.036 at 6 ms)
    values = load_suite_parameters(PARAMS_FILE).controller
    hinf = mg.hover_loop(values)
    assert mg.spectral_radius(hinf, 0.009) == pytest.approx(1.053, abs=1e-3)
    assert mg.spectral_radius(hinf, 0.010) == pytest.approx(1.107, abs=1e-3)
    assert 0.008 < mg.sampled_delay_margin(hinf) < 0.0085
    roll = mg.continuous_crossings(hinf)[-1]
    assert roll.crossover_rad_s == pytest.approx(116.6, abs=0.5) and roll.delay_margin_s == pytest.approx(0.0128, abs=1e-4)
    lqr = mg.hover_loop(dict(values, controller_type='lqr'))
    assert mg.spectral_radius(lqr, 0.006) == pytest.approx(1.036, abs=2e-3)
    assert 0.005 < mg.sampled_delay_margin(lqr) < 0.006
    # the state gain from the law's own response is its hover gain
    from uav_payload_control.factory import controller_from_parameters
    np.testing.assert_allclose(lqr.K_x, controller_from_parameters(dict(values, controller_type='lqr')).hover_gain,
                               rtol=1e-6, atol=1e-6)


def test_the_theory_margin_brackets_the_nonlinear_loop_flown_offline():
    # the paper's law at hover with a swing to damp, noise on, the filter in the loop: at 80 % of the
    # theory's delay margin the roll torque stays well inside its limit; at 120 % the roll loop limit-cycles
    # on the torque limit (the saturation bounds it: the position and the swing hardly show it)
    from uav_payload_offline.closed_loop import run_closed_loop

    suite = load_suite_parameters(PARAMS_FILE)
    margin = mg.sampled_delay_margin(mg.hover_loop(suite.controller))
    limit = suite.controller['roll_torque_max_nm']
    hover = Scenario(0, 'hover', 'a swing to damp at hover', 4.0, (0.0, 0.0, 2.0, 0.0, 0.1, 0.0, 0.0, 0.0),
                     (SetpointChange(0.0, 0.0, 2.0),))
    torque = {}
    for share in (0.8, 1.2):
        delayed = suite.replace(sim={'command_delay_s': share * margin})
        torque[share] = run_closed_loop(delayed, hover).command[-200:, 1]
    assert np.abs(torque[0.8]).max() < 0.8 * limit and torque[0.8].std() < 0.6
    assert np.mean(np.abs(torque[1.2]) >= limit - 1e-9) > 0.2 and torque[1.2].std() > 1.0
