"""The reference generator: shaped moves within the limits, smooth replacement, trajectories and
their refusals, and the feedforward reproducing the reference open loop."""

import numpy as np
import pytest

from uav_payload_control.reference import MoveLimits, ReferenceGenerator, ReferenceTables, TrajectoryError, \
    _bang_coast_bang
from uav_payload_core.flatness import ORDER
from uav_payload_core.layout import INPUT_CONVENTIONS, PHYSICAL, THETA, Y, Z
from uav_payload_core.model import equilibrium_input, state_derivative
from uav_payload_core.scenarios import lemniscate

TS_NS = 10_000_000


def generator(params, inputs=PHYSICAL, Ts=0.01, **kwargs):
    g = ReferenceGenerator(params, inputs, Ts, kwargs.pop('limits', MoveLimits()), **kwargs)
    g.start([0.0, 1.0], 0)
    return g


@pytest.mark.parametrize('q0, v0, q1', [(0, 0, 1), (0, 0.5, 1), (0, -0.5, 1), (0, 0.8, 0.1), (0, 0, -4), (0, 1.2, 4)])
def test_the_input_plan_stops_at_the_goal_within_the_limits(q0, v0, q1):
    q, v = q0, v0
    for duration, accel in _bang_coast_bang(q0, v0, q1, 1.0, 0.5):
        assert duration >= 0 and abs(accel) <= 0.5
        q, v = q + v * duration + 0.5 * accel * duration ** 2, v + accel * duration
        assert abs(v) <= max(1.0, abs(v0)) + 1e-12
    assert q == pytest.approx(q1, abs=1e-9) and v == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize('inputs', INPUT_CONVENTIONS)
@pytest.mark.parametrize('target', ['uav', 'payload'])
def test_a_shaped_move_ends_at_the_setpoint_at_rest_within_the_limits(params, inputs, target):
    g = generator(params, inputs, target=target, limits=MoveLimits(0.8, 0.5, 10.0))
    g.set_setpoint([3.0, 2.0], 0)
    p = g._p
    assert np.hypot(p[1, :, 0], p[1, :, 1]).max() <= 0.8 + 1e-9  # the filter keeps the limits exactly
    assert np.hypot(p[2, :, 0], p[2, :, 1]).max() <= 0.5 + 1e-9
    x_end, u_end = g.sample(10**12)
    where = (3.0, 2.0) if target == 'uav' else (3.0, 2.0 + params.l)
    np.testing.assert_allclose([x_end[Y], x_end[Z]], where, atol=1e-9)
    np.testing.assert_allclose(x_end[[1, 3, 4, 5, 6, 7]], 0.0, atol=1e-8)
    np.testing.assert_allclose(u_end, equilibrium_input(params, inputs), atol=1e-7)
    assert not g.moving(10**12) and g.moving(TS_NS)
    # the swing follows the payload's acceleration: atan(a / g) at most
    assert np.abs(g._x[:, THETA]).max() <= np.arctan(0.5 / params.g) + 1e-6


def test_a_new_setpoint_mid_move_continues_the_reference_without_a_jump(params):
    g = generator(params)
    g.set_setpoint([2.0, 1.0], 0)
    switch = 150 * TS_NS
    before = g.payload_derivatives(switch).copy()
    assert np.abs(before[1]).max() > 0.1  # moving fast
    g.set_setpoint([-1.0, 1.5], switch)
    np.testing.assert_allclose(g.payload_derivatives(switch), before, rtol=0, atol=1e-9)
    # and every derivative stays continuous across the switch: steps as small as before it
    p = g._p
    jumps = np.abs(np.diff(p[:, :3], axis=1)).max(axis=(1, 2))
    assert np.all(jumps < np.abs(np.diff(p, axis=1)).max(axis=(1, 2)) + 1e-12)
    x_end, _ = g.sample(10**12)
    np.testing.assert_allclose([x_end[Y], x_end[Z]], [-1.0, 1.5], atol=1e-9)


def test_step_mode_is_the_setpoint_itself(params):
    g = generator(params, mode='step')
    g.set_setpoint([1.0, 2.0], TS_NS)
    x, u = g.sample(TS_NS)
    np.testing.assert_array_equal(x, [1.0, 0, 2.0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(u, [params.hover_force_n, 0.0])


def fly_open_loop(params, inputs, g, duration_s, fine_Ts):
    """Integrate the model with u_d(t) from a reference tabulated every fine_Ts (RK4 of step 2 fine_Ts,
    the input at its sub-times); returns (max |x - x_d| over the steps, samples)."""
    h = 2 * fine_Ts
    fine_ns = int(round(fine_Ts * 1e9))
    x = g.sample(0)[0].copy()
    worst = 0.0
    n = int(duration_s / h)
    for k in range(n):
        t = 2 * k * fine_ns
        u0, u1, u2 = (g.sample(t + j * fine_ns)[1] for j in range(3))
        k1 = state_derivative(x, u0, params, inputs)
        k2 = state_derivative(x + 0.5 * h * k1, u1, params, inputs)
        k3 = state_derivative(x + 0.5 * h * k2, u1, params, inputs)
        k4 = state_derivative(x + h * k3, u2, params, inputs)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        worst = max(worst, float(np.abs(x - g.sample(t + 2 * fine_ns)[0]).max()))
    return worst


@pytest.mark.parametrize('inputs', INPUT_CONVENTIONS)
def test_the_feedforward_flies_the_shaped_move_open_loop(params, inputs):
    """Open loop the roll is a double integrator feeding the position, so any error grows fast: the
    integrator's steps meet the input plan's switches (0.3 and 0.4 m at 0.5 m/s^2: 1 s and 2 s), where
    the feedforward torque has a kink; then RK4 converges at 4th order (1e-7, 9e-9, 6e-10 at 2, 1, 0.5 ms)."""
    g = ReferenceGenerator(params, inputs, 0.00025, MoveLimits(10.0, 0.5, 10.0))
    g.start([0.0, 1.0], 0)
    g.set_setpoint([0.3, 1.4], 0)
    assert fly_open_loop(params, inputs, g, 5.0, 0.00025) < 1e-8


def test_the_feedforward_flies_a_trajectory_open_loop(params):
    g = ReferenceGenerator(params, PHYSICAL, 0.00025, MoveLimits(2.0, 2.0, 10.0), target='payload')
    g.start([0.0, 1.8], 0)
    times, points = lemniscate(1.0, 0.5, 6.0, 1, (0.0, 1.0), 2.0)  # knots every 0.1 s: on the grid
    g.set_trajectory(times, points, 0)
    assert fly_open_loop(params, PHYSICAL, g, 8.0, 0.00025) < 1e-7


def test_a_trajectory_starts_from_the_running_reference_and_ends_at_rest(params):
    g = generator(params, target='payload', limits=MoveLimits(1.0, 1.0, 10.0))
    g.set_setpoint([0.0, 1.0], 0)
    times, points = lemniscate(2.0, 1.0, 10.0, 1, (0.0, 1.0), 3.0)
    start = 300 * TS_NS
    before = g.payload_derivatives(start).copy()
    g.set_trajectory(times, points, start)
    np.testing.assert_allclose(g.payload_derivatives(start)[:4], before[:4], atol=1e-9)
    # the fit is a low-pass of the points, not an interpolation: within 0.2 mm of them here
    for t, (y, z) in zip(times[::25], points[::25]):
        np.testing.assert_allclose(g.payload_derivatives(start + int(round(t * 1e9)))[0], (y, z), atol=2e-4)
    end = g.payload_derivatives(10**12)
    np.testing.assert_allclose(end[0], points[-1], atol=1e-12)
    np.testing.assert_array_equal(end[1:], np.zeros((ORDER, 2)))


@pytest.mark.parametrize('times, points, extra, reason', [
    ([1.0, 0.5], [[0, 1], [0.2, 1]], {}, 'increasing'),
    ([0.0, 1.0], [[0, 1], [0.2, 1]], {}, '> 0'),
    ([1.0, 2.0], [[0, 1], [np.nan, 1]], {}, 'finite'),
    ([1.0], [[5.0, 1.0]], {}, 'speed limit'),
    ([3.0], [[1.8, 1.0]], {}, 'acceleration limit'),
    ([4.0], [[1.0, 1.0]], {'envelope': ((-0.5, 0.5), (0.0, 10.0))}, 'envelope'),
    ([4.0, 8.0], [[1.0, 1.0], [0.0, 1.0]], {'velocities': [[1.0, 0.0], [0.0, 0.0]]}, 'velocities disagree'),
    ([1.0, 2.0], [[0, 1]], {}, 'n times and n'),
])
def test_a_bad_trajectory_is_refused_with_its_reason_and_the_running_reference_kept(params, times, points, extra,
                                                                                    reason):
    g = generator(params)
    g.set_setpoint([0.5, 1.0], 0)
    before = g._x.copy()
    with pytest.raises(TrajectoryError, match=reason):
        g.set_trajectory(times, points, 100 * TS_NS, **extra)
    np.testing.assert_array_equal(g._x, before)


def test_given_velocities_that_agree_are_accepted(params):
    g = generator(params)
    g.set_trajectory([4.0, 8.0], [[1.0, 1.0], [0.0, 1.0]], 0)
    fitted_v = [g.payload_derivatives(400 * TS_NS)[1], g.payload_derivatives(800 * TS_NS)[1]]
    g2 = generator(params)
    g2.set_trajectory([4.0, 8.0], [[1.0, 1.0], [0.0, 1.0]], 0, velocities=fitted_v)


def test_bad_limits_modes_and_targets_are_refused(params):
    with pytest.raises(ValueError, match='max_acceleration_m_s2'):
        MoveLimits(1.0, 0.0, 10.0)
    with pytest.raises(ValueError, match='reference mode'):
        ReferenceGenerator(params, PHYSICAL, 0.01, mode='smooth')
    with pytest.raises(ValueError, match='reference target'):
        ReferenceGenerator(params, PHYSICAL, 0.01, target='camera')


@pytest.mark.parametrize('inputs', INPUT_CONVENTIONS)
def test_the_stacked_tables_sample_each_reference_as_it_samples_itself(params, inputs):
    """ReferenceTables (the offline loop's one lookup for all runs) against each generator's sample, with
    tables of different lengths and starts, before a table's start, after its end, and after a change."""
    refs = [generator(params, inputs) for _ in range(4)]
    refs[1].set_setpoint([2.0, 1.5], 5 * TS_NS)
    refs[2].set_setpoint([-0.5, 3.0], 12 * TS_NS)
    refs[3].set_trajectory([2.0, 4.0, 6.0], [[0.1, 1.0], [0.3, 1.1], [0.4, 1.05]], 3 * TS_NS)
    tables = ReferenceTables(refs)
    rows = np.array([3, 0, 2, 1])
    for t_ns in (0, 4 * TS_NS, 12 * TS_NS + 3, 250 * TS_NS + TS_NS // 2, 10**12):
        x, u = tables.sample(rows, t_ns)
        for i, r in enumerate(rows):
            x_r, u_r = refs[r].sample(t_ns)
            np.testing.assert_array_equal(x[i], x_r)
            np.testing.assert_array_equal(u[i], u_r)
    refs[0].set_setpoint([1.0, 1.0], 300 * TS_NS)  # a new table: the stack follows
    x, _ = tables.sample(np.array([0]), 400 * TS_NS)
    np.testing.assert_array_equal(x[0], refs[0].sample(400 * TS_NS)[0])
    assert not np.array_equal(x[0], refs[1].sample(400 * TS_NS)[0])
    # wall-clock stamps (the live nodes' ~1.8e18 ns), where a float stamp would miss the step
    t0 = 1_798_185_401_976_129_781
    live = generator(params, inputs)
    live.start([0.0, 1.0], t0)
    live.set_setpoint([0.7, 1.2], t0 + 3 * TS_NS + 4_999_999)
    for t_ns in (t0, t0 + 5 * TS_NS + 4_999_999, t0 + 5 * TS_NS + 5_000_001, t0 + 123 * TS_NS):
        x, u = ReferenceTables([live]).sample(np.array([0]), t_ns)
        np.testing.assert_array_equal(x[0], live.sample(t_ns)[0])
        np.testing.assert_array_equal(u[0], live.sample(t_ns)[1])
