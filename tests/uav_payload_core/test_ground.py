"""The ground: which body touches first, at what speed, and the plant at rest after a touch-down."""

import math

import numpy as np
import pytest

from uav_payload_core.ground import PAYLOAD, UAV, Ground
from uav_payload_core.layout import N_STATES, PHYSICAL, THETA, THETADOT, Z, ZDOT

from ..conftest import one_run_plant


def state(z, zdot=0.0, theta=0.0, thetadot=0.0):
    x = [0.0] * N_STATES
    x[Z], x[ZDOT], x[THETA], x[THETADOT] = z, zdot, theta, thetadot
    return x


def test_the_hanging_payload_touches_first_with_its_own_vertical_speed(params):
    ground = Ground(0.0, 1.0)
    assert ground.contact(state(params.l + 0.01), params, 0.0) is None
    # payload z = z - l cos(theta); its vertical rate zdot + l sin(theta) thetadot
    x = state(params.l * math.cos(0.3) - 0.001, zdot=-0.4, theta=0.3, thetadot=-1.0)
    hit = ground.contact(x, params, 2.0)
    assert hit.body == PAYLOAD and hit.t_s == 2.0
    assert hit.speed_m_s == pytest.approx(0.4 + params.l * math.sin(0.3) * 1.0)
    assert hit.crashed == (hit.speed_m_s > 1.0)
    # the link above the UAV (theta beyond pi/2): the UAV is the lowest point
    assert ground.contact(state(-0.01, zdot=-0.2, theta=math.pi), params, 0.0).body == UAV


def test_many_states_at_once_are_judged_by_their_lowest_point(params):
    rng = np.random.default_rng(3)
    ground = Ground(0.2, 1.0)
    xs = [state(z, zd, th, thd) for z, zd, th, thd in rng.uniform([-0.5, -3, -3.5, -3], [2.0, 3, 3.5, 3], (200, 4))]
    hits = ground.touchdowns(np.array(xs).T, np.full(len(xs), params.l), 1.5)
    assert 20 < sum(h is not None for h in hits) < 180
    for x, hit in zip(xs, hits):
        payload_z = x[Z] - params.l * math.cos(x[THETA])
        assert (hit is not None) == (min(x[Z], payload_z) <= 0.2)
        if hit is not None:
            # the lowest body's downward speed, from its height's time derivative
            rate = x[ZDOT] + params.l * math.sin(x[THETA]) * x[THETADOT] if hit.body == PAYLOAD else x[ZDOT]
            assert hit.body == (PAYLOAD if payload_z <= x[Z] else UAV) and hit.t_s == 1.5
            assert hit.speed_m_s == pytest.approx(max(0.0, -rate)) and hit.crashed == (hit.speed_m_s > 1.0)
        assert ground.contact(x, params, 1.5) == hit


def test_a_free_fall_crashes_at_the_speed_energy_says(params):
    # motors off from rest at height h above the touch-down: speed sqrt(2 g h) when the payload arrives
    z0, ground = 3.0, Ground(0.5, 1.0)
    plant = one_run_plant(params, state(z0), 0, inputs=PHYSICAL, Ts=0.01, substeps=4,
                  ground=ground)
    while plant.touchdown_of(0) is None:
        plant.advance([[0.0, 0.0]])
    hit = plant.touchdown_of(0)
    drop = z0 - params.l - ground.height_m
    assert hit.crashed and hit.body == PAYLOAD
    assert hit.t_s == pytest.approx(math.sqrt(2 * drop / params.g), abs=0.011)
    # the step overshoots the contact by at most one step of fall
    assert math.sqrt(2 * params.g * drop) <= hit.speed_m_s <= math.sqrt(2 * params.g * drop) + params.g * 0.01
    # at rest on the ground from then on: the payload on it, nothing moves, time goes on
    rest = plant.states[0]
    assert rest[Z] - params.l == pytest.approx(ground.height_m)
    assert all(rest[i] == 0.0 for i in (1, 3, 5, 7))
    k = plant.k
    plant.advance([[100.0, 1.0]])
    np.testing.assert_array_equal(plant.states[0], rest)
    assert plant.k == k + 1


def test_a_plant_cannot_start_below_its_ground(params):
    with pytest.raises(ValueError, match='below the ground'):
        one_run_plant(params, state(0.5), 0, inputs=PHYSICAL, Ts=0.01, ground=Ground(0.0, 1.0))


def test_ground_settings_are_checked():
    with pytest.raises(ValueError, match='crash_speed'):
        Ground(0.0, 0.0)
    with pytest.raises(ValueError, match='height_m'):
        Ground(math.nan, 1.0)
