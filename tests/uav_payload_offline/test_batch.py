"""The batched closed loop against the plain runner, and each batched part against its one-run
counterpart: plant (noise included), filter, shaping, Newton-Kleinman against the Schur solve."""

import dataclasses
import math

import numpy as np
import pytest

from uav_payload_control.riccati import LyapunovOperator, newton_kleinman_batch, schur_solve
from uav_payload_control.shaping import ErrorShaping
from uav_payload_core.feedback import ActuatorLimits
from uav_payload_core.config import SuiteParameters, load_suite_parameters, physical_params
from uav_payload_core.layout import INPUT_CONVENTIONS, PHYSICAL, n_inputs
from uav_payload_core.model import Params, equilibrium_input, jacobians_unchecked
from uav_payload_core.scenarios import load_scenarios
from uav_payload_estimation.factory import filter_from_parameters
from uav_payload_offline.closed_loop import FailureLimits, fly_batch, run_closed_loop
from uav_payload_sim.plant import Plant

from ..conftest import PARAMS_FILE, Q_DEFAULT

SCENARIOS = load_scenarios()


def varied_runs(inputs, controller_changes, n=5, scenario=2, seed=3, duration_s=None):
    """n runs of one variant with different plants: mass, link, wind, force noise, drag, initial swing;
    the scenario's own duration unless duration_s is given."""
    base = load_suite_parameters(PARAMS_FILE, inputs)
    controller = dict(base.controller, **controller_changes)
    rng = np.random.default_rng(seed)
    sc = SCENARIOS[scenario]
    runs = []
    for r in range(n):
        sim = dict(base.sim, m=0.3 * rng.uniform(0.5, 1.5), l=0.8 * rng.uniform(0.8, 1.2), seed=100 + r,
                   wind_force_n=[rng.uniform(0.0, 1.0), 0.0], gust_amplitude_n=[0.2 * (r % 2), 0.0],
                   force_noise_std_n=[0.1, 0.05] if r % 2 else [0.0, 0.0], payload_drag_n_s2_m2=0.02 * (r % 3))
        x0 = list(sc.initial_state)
        x0[4] = rng.uniform(-0.3, 0.3)
        flown = dataclasses.replace(sc, initial_state=tuple(x0), duration_s=duration_s or sc.duration_s)
        runs.append((SuiteParameters(sim, base.estimator, controller), flown))
    return runs


@pytest.mark.parametrize('inputs', INPUT_CONVENTIONS)
@pytest.mark.parametrize('law', [{'controller_type': 'hinf'}, {'controller_type': 'hinf', 'integral_action': True},
                                 {'controller_type': 'lqr'}], ids=['hinf', 'hinf+integral', 'lqr'])
def test_the_batch_flies_what_the_plain_runner_flies(inputs, law):
    runs = varied_runs(inputs, law, duration_s=14.0)  # the setpoint change at 12 s in it
    limits = FailureLimits()
    batch = fly_batch(runs, limits)
    for (suite, scenario), b in zip(runs, batch):
        plain = run_closed_loop(suite, scenario, limits)
        assert len(b.t) == len(plain.t) and b.failure_reason == plain.failure_reason == ''
        np.testing.assert_allclose(b.state, plain.state, rtol=0, atol=1e-8)
        np.testing.assert_allclose(b.estimate, plain.estimate, rtol=0, atol=1e-8)
        np.testing.assert_allclose(b.command, plain.command, rtol=0, atol=1e-7)
        assert (b.riccati_failures, b.filter_violations) == (plain.riccati_failures, plain.filter_violations)
        assert b.saturated_steps == plain.saturated_steps


def test_a_run_that_fails_leaves_the_batch_with_its_reason_and_the_others_fly_on():
    runs = varied_runs(PHYSICAL, {'controller_type': 'hinf'}, n=3, scenario=2)
    limits = FailureLimits(y_range_m=(-0.5, 0.5))  # the 1 m move of scenario 2 leaves this envelope
    narrow = fly_batch(runs[:2], limits)
    wide = fly_batch(runs[2:], FailureLimits())
    for (suite, scenario), b in zip(runs[:2], narrow):
        plain = run_closed_loop(suite, scenario, limits)
        assert b.failure_reason == plain.failure_reason == 'left the flight envelope'
        assert len(b.t) == len(plain.t) < 2401
        np.testing.assert_allclose(b.state, plain.state, atol=1e-8)
    assert wide[0].failure_reason == '' and len(wide[0].t) == 2401
    mixed = fly_batch([runs[0], runs[2]], FailureLimits(y_range_m=(-0.5, 0.5)))
    assert mixed[0].failure_reason == 'left the flight envelope'


def test_a_touch_down_ends_its_run_in_a_batch_as_it_ends_it_alone_and_every_run_has_its_commands():
    """A descent to 1 m: the run with a 1.3 m link puts its payload on the ground; the other flies on."""
    base = load_suite_parameters(PARAMS_FILE)
    scenario = dataclasses.replace(SCENARIOS[1], duration_s=6.0, initial_state=(0.0, 0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0),
                                   setpoints=(dataclasses.replace(SCENARIOS[1].setpoints[0], z_m=1.0),))
    runs = [(SuiteParameters(dict(base.sim, l=length), base.estimator, base.controller), scenario) for length in (0.8, 1.3)]
    batch = fly_batch(runs, FailureLimits())
    alone = [run_closed_loop(suite, sc, FailureLimits()) for suite, sc in runs]
    assert batch[0].touchdown is None and batch[0].failure_reason == '' and len(batch[0].t) == 601
    hit = batch[1].touchdown
    assert hit is not None and hit.body == 'payload' and batch[1].failure_reason == hit.describe()
    for b, a in zip(batch, alone):
        assert len(b.t) == len(a.t) and (b.touchdown is None) == (a.touchdown is None)
        if a.touchdown is not None:  # the batch's equations in numpy, the single run's in floats
            assert b.touchdown._replace(speed_m_s=0.0) == a.touchdown._replace(speed_m_s=0.0)
            assert b.touchdown.speed_m_s == pytest.approx(a.touchdown.speed_m_s, rel=1e-12)
        np.testing.assert_allclose(b.state, a.state, atol=1e-8)
        # the command's fields as the bag gets them: lift on force.z, torque on torque.x
        np.testing.assert_array_equal(b.wrench[:, 1:], b.command)
        np.testing.assert_array_equal(a.wrench[:, 1:], a.command)


def test_the_batch_plant_draws_the_same_noise_and_moves_as_each_plant():
    base = load_suite_parameters(PARAMS_FILE)
    values = [dict(base.sim, seed=7, force_noise_std_n=[0.2, 0.1], payload_mass_step_kg=0.4,
                   payload_mass_step_time_s=0.05, m=0.35),
              dict(base.sim, seed=8, wind_force_n=[0.5, -0.2], gust_amplitude_n=[0.3, 0.0], payload_drag_n_s2_m2=0.1)]
    x0 = np.array([[0.0, 0.1, 1.0, 0.0, 0.2, 0.0, 0.0, 0.0], [0.5, 0.0, 2.0, 0.1, -0.1, 0.3, 0.05, 0.0]])
    batch = Plant.from_parameters(values, x0)
    plants = [Plant.from_parameters([v], [x]) for v, x in zip(values, x0)]  # one run each: the float path
    u = np.array([[13.0, 0.01], [12.0, -0.02]])
    for _ in range(300):  # past a chunk of noise draws
        np.testing.assert_allclose(batch.measure(), [p.measure()[0] for p in plants], rtol=0, atol=1e-15)
        batch.advance(u)
        for p, ui in zip(plants, u):
            p.advance([ui])
        np.testing.assert_allclose(batch.states, [p.states[0] for p in plants], rtol=0, atol=1e-13)


@pytest.mark.parametrize('wind_force_noise_n2_s', [0.0, 0.01])
@pytest.mark.parametrize('inputs', INPUT_CONVENTIONS)
def test_a_filter_of_r_runs_estimates_as_each_run_on_its_own(inputs, wind_force_noise_n2_s, rng):
    # the R-run arithmetic (the campaign's) against one run each (the node's float path), through a
    # violated condition in one of the runs too (its fallback to theta = 0 is that run's alone)
    values = dict(load_suite_parameters(PARAMS_FILE, inputs).estimator, wind_force_noise_n2_s=wind_force_noise_n2_s)
    y0 = rng.normal(scale=0.1, size=(4, 4)) + [0.0, 1.0, 0.0, 0.0]
    filters = [filter_from_parameters(values, [y]) for y in y0]
    batch = filter_from_parameters(values, y0)
    u = np.tile(equilibrium_input(physical_params(values), inputs), (4, 1)) + rng.normal(scale=0.1, size=(4, n_inputs(inputs)))
    for k in range(50):
        y = y0 + 0.01 * k + rng.normal(scale=0.01, size=(4, 4))
        if k:
            batch.predict(u)
            for f, ui in zip(filters, u):
                f.predict([ui])
        if k == 20:  # run 2's prior made too wide for the H-infinity condition, in both forms
            batch.P_prior = batch.P_prior.copy()
            batch.P_prior[2] *= 1e6
            filters[2].P_prior = filters[2].P_prior * 1e6
            batch.set_theta(50.0, np.eye(batch.n))
            for f in filters:
                f.set_theta(50.0, np.eye(f.n))
        status = batch.update(y)
        for f, yi in zip(filters, y):
            f.update([yi])
        if k == 20:
            assert status.violations.tolist() == [f.violations[0] for f in filters] and status.violations.any()
            batch.set_theta(values['theta'])
            for f in filters:
                f.set_theta(values['theta'])
        # the two inverses (LAPACK's Cholesky solve, numpy's batched inverse) differ in their last digits;
        # past the widened prior (condition ~1e7) those digits show at 1e-11
        np.testing.assert_allclose(batch.x, [f.x[0] for f in filters], rtol=0, atol=1e-12 if k < 20 else 1e-9)
        np.testing.assert_allclose(batch.P, [f.P[0] for f in filters], rtol=1e-10 if k < 20 else 1e-7, atol=1e-16)
    assert batch.x.shape == (4, 10 if wind_force_noise_n2_s else 8)


def shaped_by_hand(params, inputs, limits, clamp, gain, x, x_d, u_d, integral, Ts=0.01, integral_limit=2.0):
    """One run's clamp, feedback, saturation and anti-windup, written out in scalars: (u, saturated, integral)."""
    e = list(x - x_d)
    clamped = abs(e[0]) > clamp or abs(e[2]) > clamp
    e[0], e[2] = min(clamp, max(-clamp, e[0])), min(clamp, max(-clamp, e[2]))
    if integral is not None:
        e += list(integral)
    u = [u_d[i] - sum(gain[i][j] * e[j] for j in range(len(e))) for i in range(len(u_d))]
    saturated = abs(u[-1]) > limits.roll_torque_max_nm
    u[-1] = min(limits.roll_torque_max_nm, max(-limits.roll_torque_max_nm, u[-1]))
    if inputs == PHYSICAL:
        f = min(limits.lift_force_max_n, max(limits.lift_force_min_n, u[0]))
        saturated |= f != u[0]
        u[0] = f
    else:
        fy, fz = u[0], u[1] + params.hover_force_n
        norm = math.hypot(fy, fz)
        clipped = min(limits.lift_force_max_n, max(limits.lift_force_min_n, norm))
        if clipped != norm:
            saturated = True
            u[0], u[1] = fy * clipped / norm, fz * clipped / norm - params.hover_force_n
    if integral is not None and not (saturated or clamped):
        integral = [min(integral_limit, max(-integral_limit, integral[0] + Ts * e[0])),
                    min(integral_limit, max(-integral_limit, integral[1] + Ts * e[2]))]
    return u, saturated, integral


@pytest.mark.parametrize('inputs', INPUT_CONVENTIONS)
@pytest.mark.parametrize('integral', [None, [5.0, 5.0]])
def test_the_shaping_clamps_integrates_and_saturates_each_run_as_written_out_by_hand(params, rng, inputs, integral):
    limits = ActuatorLimits(4.0, 20.0, 0.5)
    shaping = ErrorShaping(params, inputs, limits, position_error_clamp_m=0.7, integral_weights=integral)
    many, single = shaping.integral_start(40), shaping.integral_start(1)  # R runs' and one run's integral states
    by_hand = [None if integral is None else [0.0, 0.0] for _ in range(40)]
    gain = rng.normal(scale=3.0, size=(40, n_inputs(inputs), shaping.n))
    for _ in range(5):
        x, x_d = rng.normal(scale=0.6, size=(40, 8)), rng.normal(scale=0.6, size=(40, 8))
        u_d = equilibrium_input(params, inputs) + rng.normal(scale=2.0, size=(40, n_inputs(inputs)))
        u, saturated, many = shaping.apply(gain, x, x_d, u_d, many)
        for r in range(40):
            ur, sr, by_hand[r] = shaped_by_hand(params, inputs, limits, 0.7, gain[r], x[r], x_d[r], u_d[r], by_hand[r])
            np.testing.assert_allclose(u[r], ur, rtol=0, atol=1e-12)
            assert saturated[r] == sr
            if integral is not None:
                np.testing.assert_allclose(many[r], by_hand[r], rtol=0, atol=1e-15)
        # one run (its float path) is one row of the same arithmetic
        u0, s0, single = shaping.apply(gain[:1], x[:1], x_d[:1], u_d[:1], single)
        np.testing.assert_array_equal(u0, u[:1])
        assert s0[0] == saturated[0] and np.array_equal(single, many[:1])
    assert saturated.any() and not saturated.all()


@pytest.mark.parametrize('chord', [False, True])
@pytest.mark.parametrize('inputs', INPUT_CONVENTIONS)
@pytest.mark.parametrize('scenario', [5, 6])
def test_newton_from_the_last_solution_gives_the_schur_solution(inputs, scenario, chord):
    """Along a closed-loop trajectory (the re-linearisations the controller makes), warm-started
    Newton-Kleinman agrees with the ordered Schur solve to 1e-9 relative at every step; with the chord
    steps (an earlier step's inverted Lyapunov system) too, and then most steps invert nothing."""
    suite = load_suite_parameters(PARAMS_FILE, inputs)
    run = run_closed_loop(suite, SCENARIOS[scenario])
    p = Params(1.0, 0.3, 0.8, 0.02)
    u_prev = np.vstack([equilibrium_input(p, inputs), run.command[:-1]])
    A, B = zip(*(jacobians_unchecked(x.tolist(), u.tolist(), p, inputs) for x, u in zip(run.estimate, u_prev)))
    A, B = np.array(A)[::4], np.array(B)[::4]
    S = (2.0 / 0.1) * B @ np.swapaxes(B, 1, 2) - np.eye(8) / 100.0
    schur = np.array([schur_solve(a, s, Q_DEFAULT) for a, s in zip(A, S)])
    operator = LyapunovOperator(8)
    inverse = np.full((1, operator.size, operator.size), np.nan) if chord else None
    P = schur[:1]
    worst = 0.0
    converged_steps = inverted_steps = 0
    for k in range(1, len(A)):
        last = None if inverse is None else inverse.copy()
        P, converged, _ = newton_kleinman_batch(A[k:k + 1], S[k:k + 1], Q_DEFAULT, P, operator, inverse=inverse)
        inverted_steps += last is not None and not np.array_equal(last, inverse, equal_nan=True)
        if not converged[0]:
            P = schur[k:k + 1]  # what the batch law does: the Schur solve
            continue
        converged_steps += 1
        worst = max(worst, float(np.abs(P[0] - schur[k]).max() / np.abs(schur[k]).max()))
    assert worst < 1e-9
    assert converged_steps > 0.95 * (len(A) - 1)
    if chord:
        assert 0 < inverted_steps < 0.5 * (len(A) - 1), inverted_steps


def test_newton_from_a_far_start_does_not_converge_to_a_wrong_solution(params):
    A, B = jacobians_unchecked([0.0] * 8, [params.hover_force_n, 0.0], params, PHYSICAL)
    S = (2.0 / 0.1) * B @ B.T - np.eye(8) / 100.0
    schur = schur_solve(A, S, Q_DEFAULT)
    far = -np.eye(8)[None] * 50.0  # negative definite: nowhere near the stabilising solution
    P, converged, _ = newton_kleinman_batch(A[None], S[None], Q_DEFAULT, far, LyapunovOperator(8))
    assert not converged[0] or np.abs(P[0] - schur).max() < 1e-9 * np.abs(schur).max()


def test_after_a_newton_step_chord_steps_with_its_system_finish_the_solve(params):
    """One Newton step (one inverted system) then chord steps with that system reach the Schur solution
    to 1e-9 from a start 5 % off, where Newton's step alone does not converge."""
    A, B = jacobians_unchecked([0.3, 0.0, 2.0, 0.0, 0.2, 0.0, -0.1, 0.0], [params.hover_force_n, 0.05], params,
                               PHYSICAL)
    S = (2.0 / 0.1) * B @ B.T - np.eye(8) / 100.0
    schur = schur_solve(A, S, Q_DEFAULT)
    operator = LyapunovOperator(8)
    inverse = np.full((1, operator.size, operator.size), np.nan)  # none yet: Newton's step first
    P, converged, steps = newton_kleinman_batch(A[None], S[None], Q_DEFAULT, 1.05 * schur[None], operator,
                                                inverse=inverse, max_iterations=1)
    assert converged[0] and steps[0] > 1
    assert np.abs(P[0] - schur).max() < 1e-9 * np.abs(schur).max()
    assert np.isfinite(inverse).all()  # the step's system, kept for the next call's chord steps
