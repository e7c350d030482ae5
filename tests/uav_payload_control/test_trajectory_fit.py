"""The trajectory fit: the same path sampled anywhere from 0.02 s to 2 s gives the same reference, with
derivatives 4..6 that do not grow with the density (the spline through every point did: 81, 2.5e3 and
3.6e4 at the last point at 0.2 s against 3, 20 and 58 at 1 s); it continues the running reference and
ends at rest; what is not a smooth path, or more points than the controller takes, is refused."""

import numpy as np
import pytest

from uav_payload_control.reference import (
    FIT_TOLERANCE_M, MAX_TRAJECTORY_POINTS, MoveLimits, ReferenceGenerator, TrajectoryError,
)
from uav_payload_control.trajectory_fit import fit_path
from uav_payload_core.flatness import ORDER
from uav_payload_core.scenarios import lemniscate

TS_NS = 10_000_000
SPACINGS = (0.02, 0.1, 0.2, 1.0)


def reference_of(params, period_s, spacing_s):
    """The payload lemniscate of the issue (2 m x 1 m, flown twice between 3 s ramps) from hover."""
    g = ReferenceGenerator(params, 'physical', 0.01, MoveLimits(1.0, 1.0, 12.0), target='payload')
    g.start((0.0, 1.8), 0)
    g.set_setpoint((0.0, 1.0), 0)
    times, points = lemniscate(2.0, 1.0, period_s, 2, (0.0, 1.0), 3.0, spacing_s=spacing_s)
    g.set_trajectory(times, points, 200 * TS_NS)
    return g, np.array(times), np.array(points)


def test_the_issues_lemniscate_is_accepted_at_every_spacing_and_the_references_agree(params):
    refs = {s: reference_of(params, 10.0, s)[0] for s in SPACINGS}
    dense = refs[0.02]
    for spacing, g in refs.items():
        assert g._p.shape == dense._p.shape
        gap = np.abs(g._p[0] - dense._p[0]).max()
        # 1 s samples of this path (5 a period of its vertical part) say less about it than that: the
        # spline through them is 6 mm off the path too
        assert gap < (1e-3 if spacing <= 0.2 else 1.2e-2), (spacing, gap)
        # the flat map's inputs: the torque feedforward agrees within 20 % across the samplings
        tau = np.abs(g._u[:, 1]).max()
        assert tau == pytest.approx(np.abs(dense._u[:, 1]).max(), rel=0.2 if spacing <= 0.2 else 2.0), spacing
        # derivatives 4..6 stay the path's: no growth with the density
        for k in (4, 5, 6):
            bound = 2.0 * np.abs(dense._p[k]).max() + 1.0 if spacing <= 0.2 else 1e3
            assert np.abs(g._p[k]).max() < bound, (spacing, k)
    assert np.abs(dense._p[6]).max() < 200.0  # the path's own (its ramps are not C4), not 3.6e4


def test_a_slower_path_agrees_within_a_few_mm_at_every_spacing(params):
    refs = {s: reference_of(params, 20.0, s)[0] for s in SPACINGS}
    for spacing, g in refs.items():
        assert np.abs(g._p[0] - refs[0.02]._p[0]).max() < (1e-3 if spacing <= 0.2 else 3e-3), spacing


def test_the_fit_stays_within_its_bound_of_the_points_and_continues_the_reference(params):
    for spacing in SPACINGS:
        g, times, points = reference_of(params, 10.0, spacing)
        k = 200 + np.rint(times / 0.01).astype(int)
        miss = np.hypot(*(g._p[0, k - 200] - points).T)
        assert miss.max() < FIT_TOLERANCE_M / 10, spacing  # 0.15 mm at most here
    # it starts with the running reference's derivatives 0..3, exactly, and ends at rest, exactly
    g = ReferenceGenerator(params, 'physical', 0.01, MoveLimits(1.0, 2.0, 12.0), target='payload')
    g.start((0.0, 1.8), 0)
    g.set_setpoint((0.5, 1.2), 0)  # a move under way when the trajectory comes
    before = g.payload_derivatives(150 * TS_NS).copy()
    times, points = lemniscate(2.0, 1.0, 10.0, 1, (0.0, 1.0), 3.0, spacing_s=0.02)
    g.set_trajectory(np.array(times) + 2.0, points, 150 * TS_NS)  # 2 s to get to the figure
    np.testing.assert_allclose(g.payload_derivatives(150 * TS_NS)[:4], before[:4], atol=1e-9)
    end = g.payload_derivatives(10 ** 12)
    np.testing.assert_array_equal(end[1:], np.zeros((ORDER, 2)))
    np.testing.assert_allclose(end[0], points[-1], atol=1e-12)


def test_the_fit_meets_its_constraints_for_a_handful_of_points_too():
    start = np.array([[0.0, 1.0], [0.2, 0.0], [0.0, 0.1], [0.0, 0.0]])
    fit = fit_path([2.0], [[1.0, 1.0]], start, 12.0, rest_s=2.0)
    d = fit.derivatives(np.array([0.0, 4.0]), 6)
    np.testing.assert_allclose(d[:4, 0], start, atol=1e-9)
    np.testing.assert_allclose(d[0, 1], [1.0, 1.0], atol=1e-9)
    np.testing.assert_allclose(d[1:4, 1], 0.0, atol=1e-6)
    np.testing.assert_allclose(d[4:, 1], 0.0, atol=1e-3)  # rounding, scaled by (1 / 0.05 s)^k
    np.testing.assert_allclose(fit.derivatives(np.array([2.0]), 0)[0, 0], [1.0, 1.0], atol=1e-3)


def test_a_point_off_the_smooth_path_is_refused_with_where_and_by_how_much(params):
    g = ReferenceGenerator(params, 'physical', 0.01, MoveLimits(1.0, 1.0, 12.0), target='payload')
    g.start((0.0, 1.8), 0)
    times, points = lemniscate(2.0, 1.0, 10.0, 1, (0.0, 1.0), 3.0, spacing_s=0.02)
    points = np.array(points)
    points[300] += (0.05, 0.0)  # one point 5 cm off the figure
    with pytest.raises(TrajectoryError, match=r'not a smooth path: the fit misses point 300 \(t = 6.02 s\)'):
        g.set_trajectory(times, points, 0)


def test_more_points_than_the_controller_takes_is_refused_before_any_fit(params):
    g = ReferenceGenerator(params, 'physical', 0.01)
    g.start((0.0, 1.8), 0)
    n = MAX_TRAJECTORY_POINTS + 1
    times = 0.01 * np.arange(1, n + 1)
    with pytest.raises(TrajectoryError, match=f'has {n} points, more than the {MAX_TRAJECTORY_POINTS}'):
        g.plan_trajectory(times, np.zeros((n, 2)), 0)


def test_a_fit_sent_without_the_running_table_plans_the_same_and_pickles_small(params):
    # the controller sends its fitting process the generator without its table: after a long trajectory
    # that table is megabytes, and the plan does not need it
    import pickle

    g = ReferenceGenerator(params, 'physical', 0.01, MoveLimits(1.0, 1.0, 12.0), target='payload')
    g.start((0.0, 1.8), 0)
    times, points = lemniscate(2.0, 1.0, 10.0, 6, (0.0, 1.0), 3.0, spacing_s=0.02)
    g.set_trajectory(times, points, 0)  # a minute of reference in its table
    t_ns = 70_000_000_000  # at rest at the figure's centre again, where the next one starts
    current = g.payload_derivatives(t_ns).copy()
    again = lemniscate(2.0, 1.0, 10.0, 1, (0.0, 1.0), 3.0, spacing_s=0.02)
    full = g.plan_trajectory(*again, t_ns, current=current).compute()
    light = pickle.loads(pickle.dumps(g.without_table()))
    plan = light.plan_trajectory(*again, t_ns, current=current).compute()
    np.testing.assert_array_equal(plan.x, full.x)
    np.testing.assert_array_equal(plan.p, full.p)
    assert len(pickle.dumps(g.without_table())) < 0.01 * len(pickle.dumps(g))
    g.install(plan)  # the node's own generator flies it
    assert g.moving(t_ns)
