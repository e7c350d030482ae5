"""The plant model: physics (Lagrangian, energy, equilibrium) and the analytic Jacobians."""

import math

import numpy as np
import pytest

from uav_payload_core.layout import PHIDOT, PHYSICAL, THETA, VIRTUAL, Z
from uav_payload_core.model import (
    BatchParams, Loads, Params, energy, equilibrium_input, jacobians, jacobians_batch, jacobians_unchecked, mass_matrix,
    payload_velocity, state_derivative, state_derivative_batch, step, uav_force_jacobian, uav_force_jacobian_batch,
)


def random_state(rng):
    x = rng.normal(size=8)
    x[THETA] = rng.uniform(-1.2, 1.2)
    return x


def random_input(rng, params, inputs):
    if inputs == PHYSICAL:
        return np.array([params.hover_force_n * rng.uniform(0.3, 2.0), rng.normal()])
    return rng.normal(scale=[3.0, 3.0, 1.0])


@pytest.mark.parametrize('field', ['M', 'm', 'l', 'J', 'g'])
@pytest.mark.parametrize('bad', [0.0, -1.0, float('nan'), float('inf'), 'heavy'])
def test_params_reject_bad_values_naming_the_field(field, bad):
    values = {'M': 1.0, 'm': 0.3, 'l': 0.8, 'J': 0.02, 'g': 9.81, field: bad}
    with pytest.raises(ValueError, match=f'Params.{field}'):
        Params(**values)


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_closed_form_matches_mass_matrix_solve_of_the_lagrangian(params, rng, inputs):
    for _ in range(50):
        x, u = random_state(rng), random_input(rng, params, inputs)
        xdot = state_derivative(x, u, params, inputs)
        th, thd, phi = x[4], x[5], x[6]
        if inputs == PHYSICAL:
            fy, fz = -u[0] * math.sin(phi), u[0] * math.cos(phi)
        else:
            fy, fz = u[0], u[1] + params.hover_force_n
        p = params
        rhs = np.array([
            fy + p.m * p.l * thd**2 * math.sin(th),
            fz - p.total_mass * p.g - p.m * p.l * thd**2 * math.cos(th),
            -p.m * p.g * p.l * math.sin(th),
        ])
        qdd = np.linalg.solve(mass_matrix(th, p), rhs)
        np.testing.assert_allclose(xdot[[1, 3, 5]], qdd, rtol=1e-12, atol=1e-12)
        assert xdot[PHIDOT] == pytest.approx(u[-1] / p.J)


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_energy_is_conserved_without_applied_force(params, inputs):
    # physical: f = tau = 0; virtual: v1 = 0, v2 = -(M+m) g, tau = 0. RK4 at 1 ms for 10 s.
    u = np.zeros(2) if inputs == PHYSICAL else np.array([0.0, -params.hover_force_n, 0.0])
    x = np.array([0.3, 1.0, 5.0, -0.5, 0.9, 2.0, 0.2, 0.7])
    e0 = energy(x, params)
    drift = 0.0
    for _ in range(100):
        x = step(x, u, params, 0.1, inputs, substeps=100)
        drift = max(drift, abs(energy(x, params) - e0))
    assert x[Z] < 5.0 - 100.0  # it fell freely for 10 s
    assert drift < 1e-7 * max(1.0, abs(e0))


def test_the_loads_enter_as_the_generalised_forces_of_the_lagrangian(params, rng):
    # an independent route: Q = J_p' F_p with p = (y + l sin th, z - l cos th), F_p = (py, pz) - k |v_p| v_p,
    # and the UAV's force straight on (y, z)
    k, uav, on_payload = 0.2, np.array([0.3, -0.2]), np.array([0.15, -0.1])
    loads = Loads(*uav, *on_payload, k)
    for _ in range(50):
        x, u = random_state(rng), random_input(rng, params, PHYSICAL)
        xdot = state_derivative(x, u, params, PHYSICAL, loads)
        th, thd, phi = x[4], x[5], x[6]
        p = params
        v_p = np.array([x[1] + p.l * thd * math.cos(th), x[3] + p.l * thd * math.sin(th)])
        F_p = on_payload - k * np.linalg.norm(v_p) * v_p
        J_p = np.array([[1.0, 0.0, p.l * math.cos(th)], [0.0, 1.0, p.l * math.sin(th)]])
        rhs = np.array([
            -u[0] * math.sin(phi) + p.m * p.l * thd**2 * math.sin(th),
            u[0] * math.cos(phi) - p.total_mass * p.g - p.m * p.l * thd**2 * math.cos(th),
            -p.m * p.g * p.l * math.sin(th),
        ]) + J_p.T @ F_p + np.array([*uav, 0.0])
        qdd = np.linalg.solve(mass_matrix(th, p), rhs)
        np.testing.assert_allclose(xdot[[1, 3, 5]], qdd, rtol=1e-11, atol=1e-11)


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_payload_drag_dissipates_exactly_its_power(params, inputs):
    # no applied force: dE/dt = F_p . v_p = -k |v_p|^3, so E(T) - E(0) is the integral of it
    k = 0.5
    u = np.zeros(2) if inputs == PHYSICAL else np.array([0.0, -params.hover_force_n, 0.0])
    x = np.array([0.3, 1.0, 5.0, -0.5, 0.9, 2.0, 0.2, 0.7])
    e0, dissipated = energy(x, params), 0.0
    dt = 1e-3

    def power(x):
        return -k * math.hypot(*payload_velocity(x, params)) ** 3

    for _ in range(3000):
        x_next = step(x, u, params, dt, inputs, loads=Loads(payload_drag_n_s2_m2=k))
        dissipated += 0.5 * dt * (power(x) + power(x_next))  # trapezoid, O(dt^2)
        x = x_next
    assert dissipated < -1.0  # it does dissipate, noticeably
    assert energy(x, params) - e0 == pytest.approx(dissipated, rel=1e-5)


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
@pytest.mark.parametrize('drag', ['none', 'some runs', 'one for all'])
def test_the_batch_derivative_and_jacobians_are_each_runs_own(params, rng, inputs, drag):
    # R runs side by side, each with its own model and loads, against the one-run equations run by run
    R = 7
    x = np.column_stack([random_state(rng) for _ in range(R)])
    u = np.column_stack([random_input(rng, params, inputs) for _ in range(R)])
    scale = rng.uniform(0.5, 1.5, size=(4, R))
    p = BatchParams(params.M * scale[0], params.m * scale[1], params.l * scale[2], params.J * scale[3], params.g)
    k = {'none': 0.0, 'some runs': np.where(np.arange(R) % 2 == 0, 0.0, 0.4), 'one for all': 0.4}[drag]
    loads = Loads(rng.normal(size=R), rng.normal(size=R), rng.normal(size=R), rng.normal(size=R), k)
    xdot = state_derivative_batch(x, u, p, inputs, loads)
    A, B = jacobians_batch(x, u, p, inputs, loads.uav_y_n, loads.uav_z_n)
    G = uav_force_jacobian_batch(x[4], p)
    for r in range(R):
        own = Loads(*(float(np.broadcast_to(v, (R,))[r]) for v in loads))
        np.testing.assert_allclose(xdot[:, r], state_derivative(x[:, r], u[:, r], p.run(r), inputs, loads=own),
                                   rtol=1e-12, atol=1e-12)
        A_r, B_r = jacobians_unchecked(x[:, r].tolist(), u[:, r].tolist(), p.run(r), inputs, own.uav_y_n, own.uav_z_n)
        np.testing.assert_allclose(A[r], A_r, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(B[r], B_r, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(G[r], uav_force_jacobian(x[:, r], p.run(r)), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize('bad', [-0.1, float('nan'), float('inf'), 'strong'])
def test_a_bad_drag_coefficient_is_named(params, bad):
    with pytest.raises(ValueError, match='payload_drag_n_s2_m2'):
        state_derivative(np.zeros(8), [12.0, 0.0], params, loads=Loads(payload_drag_n_s2_m2=bad))


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_hover_is_an_equilibrium(params, inputs):
    x = np.array([1.5, 0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    u = equilibrium_input(params, inputs)
    np.testing.assert_allclose(state_derivative(x, u, params, inputs), 0.0, atol=1e-14)
    np.testing.assert_allclose(step(x, u, params, 1.0, inputs, substeps=100), x, atol=1e-12)


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_jacobians_match_central_differences(params, rng, inputs):
    h = 1e-6
    for _ in range(30):
        x, u = random_state(rng), random_input(rng, params, inputs)
        A, B = jacobians(x, u, params, inputs)
        A_fd = np.column_stack([
            (state_derivative(x + h * e, u, params, inputs) - state_derivative(x - h * e, u, params, inputs)) / (2 * h)
            for e in np.eye(8)])
        B_fd = np.column_stack([
            (state_derivative(x, u + h * e, params, inputs) - state_derivative(x, u - h * e, params, inputs)) / (2 * h)
            for e in np.eye(len(u))])
        np.testing.assert_allclose(A, A_fd, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(B, B_fd, rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_payload_oscillates_at_hover_and_system_is_controllable(params, inputs):
    A, B = jacobians(np.zeros(8), equilibrium_input(params, inputs), params, inputs)
    eig = np.linalg.eigvals(A)
    # the corrected (3,3) inertia entry gives an oscillation, not an inverted pendulum
    assert np.abs(eig.real).max() < 1e-9
    assert np.abs(eig.imag).max() == pytest.approx(params.pendulum_frequency_rad_s, rel=1e-9)
    assert params.pendulum_frequency_rad_s == pytest.approx(4.0, abs=0.01)
    ctrb = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(8)])
    assert np.linalg.matrix_rank(ctrb) == 8


@pytest.mark.parametrize('bad_x, bad_u, match', [
    ([np.nan] + [0.0] * 7, [12.0, 0.0], 'x must be finite'),
    ([0.0] * 8, [12.0, np.inf], 'u must be finite'),
    ([0.0] * 7, [12.0, 0.0], r'x must have shape \(8,\)'),
    ([0.0] * 8, [12.0, 0.0, 0.0], r'u must have shape \(2,\)'),
    ([0.0] * 8, 'lift', 'u must be a numeric vector'),
])
def test_bad_state_or_input_gives_a_clear_error(params, bad_x, bad_u, match):
    for fn in (lambda: state_derivative(bad_x, bad_u, params),
               lambda: jacobians(bad_x, bad_u, params),
               lambda: step(bad_x, bad_u, params, 0.01)):
        with pytest.raises(ValueError, match=match):
            fn()


def test_unknown_input_convention_and_bad_dt_are_rejected(params):
    with pytest.raises(ValueError, match='unknown input convention'):
        state_derivative(np.zeros(8), [1.0, 0.0], params, 'magic')
    with pytest.raises(ValueError, match='dt must be'):
        step(np.zeros(8), [12.0, 0.0], params, -0.01)
    with pytest.raises(ValueError, match='substeps'):
        step(np.zeros(8), [12.0, 0.0], params, 0.01, substeps=0)


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_jacobians_under_a_force_on_the_uav_match_central_differences(params, rng, inputs):
    # the filter's wind states: A at (x, u) with a world force on the UAV, and d(dx/dt)/d(force)
    h = 1e-6
    for _ in range(20):
        x, u = random_state(rng), random_input(rng, params, inputs)
        force = rng.normal(scale=1.0, size=2)

        def f(x_, force_=force):
            return state_derivative(x_, u, params, inputs, Loads(uav_y_n=force_[0], uav_z_n=force_[1]))

        A, _ = jacobians_unchecked(x.tolist(), u.tolist(), params, inputs, *force)
        A_fd = np.column_stack([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(8)])
        G_fd = np.column_stack([(f(x, force + h * e) - f(x, force - h * e)) / (2 * h) for e in np.eye(2)])
        np.testing.assert_allclose(A, A_fd, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(uav_force_jacobian(x, params), G_fd, rtol=1e-6, atol=1e-7)
        A_batch, _ = jacobians_batch(np.tile(x, (3, 1)).T, np.tile(u, (3, 1)).T, params, inputs,
                                     np.full(3, force[0]), np.full(3, force[1]))
        np.testing.assert_array_equal(A_batch, np.broadcast_to(A, (3, 8, 8)))
        np.testing.assert_array_equal(uav_force_jacobian_batch(np.full(3, x[4]), params),
                                      np.broadcast_to(uav_force_jacobian(x, params), (3, 8, 2)))
    # without the force they are the Jacobians of before
    np.testing.assert_array_equal(jacobians_unchecked(x.tolist(), u.tolist(), params, inputs, 0.0, 0.0)[0],
                                  jacobians(x, u, params, inputs)[0])
