"""The cable: taut it is the rigid link with its tension; slack both bodies fly free and keep their
energy; a re-tightening keeps the momentum and loses the model's energy; a drop goes slack to the
ground; and the plant with a cable that never goes slack is the rigid one."""

import numpy as np
import pytest

from uav_payload_core.cable import Cable, retighten, slack_derivative, tension_n, two_body_energy
from uav_payload_core.ground import Ground
from uav_payload_core.layout import PHYSICAL, THETA, THETADOT, YDOT, ZDOT
from uav_payload_core.model import BatchParams, Loads, equilibrium_input, state_derivative_batch
from uav_payload_sim.plant import Plant

from ..conftest import one_run_plant


def batch(params, runs=1):
    return BatchParams(*(np.full(runs, getattr(params, k)) for k in 'MmlJ'), params.g)


def test_the_tension_is_the_force_the_rigid_model_puts_on_the_payload(params, rng):
    # the rigid model's payload acceleration, from its own equations: m a_p = T e + F_p + m g, e from the
    # payload to the UAV; the tension read back from it against tension_n
    p = batch(params, 50)
    x = rng.normal(0.0, [1, 1, 1, 1, 0.6, 2, 0.4, 2], size=(50, 8)).T
    u = np.array([rng.uniform(3.0, 30.0, 50), rng.normal(0.0, 0.5, 50)])
    loads = Loads(rng.normal(size=50), rng.normal(size=50), rng.normal(size=50), rng.normal(size=50), 0.0)
    xdot = state_derivative_batch(x, u, p, PHYSICAL, loads)
    s, c = np.sin(x[THETA]), np.cos(x[THETA])
    thd, thdd = x[THETADOT], xdot[THETADOT]
    a_py = xdot[YDOT] + p.l * (c * thdd - s * thd ** 2)
    a_pz = xdot[ZDOT] + p.l * (s * thdd + c * thd ** 2)
    # e = (-s, c): T = e.(m a_p - F_p - m g)
    expected = -s * (p.m * a_py - loads.payload_y_n) + c * (p.m * a_pz - loads.payload_z_n + p.m * p.g)
    np.testing.assert_allclose(tension_n(x, u, p, PHYSICAL, loads), expected, rtol=1e-12, atol=1e-12)
    hover = tension_n(np.zeros((8, 1)), equilibrium_input(params)[:, None], batch(params), PHYSICAL)
    assert hover[0] == pytest.approx(params.m * params.g, rel=1e-12)


def test_slack_flight_without_input_keeps_its_energy(params):
    p = batch(params)
    x = np.array([[0.0, 0.3, 5.0, 1.0, 0.4, 1.5, 0.1, 0.5]]).T
    r, rdot = np.array([0.5]), np.array([-0.2])
    u = np.zeros((2, 1))
    e0 = two_body_energy(x, r, rdot, p)
    h = 0.001
    for _ in range(200):
        state = np.concatenate([x, r[None], rdot[None]])
        k = []
        for stage in range(4):
            xs = state + (0.5 if stage in (1, 2) else 1.0) * h * k[-1] if k else state
            dx, rdd = slack_derivative(xs[:8], xs[8], xs[9], u, p, PHYSICAL)
            k.append(np.concatenate([dx, xs[9][None], rdd[None]]))
        state = state + h / 6.0 * (k[0] + 2 * k[1] + 2 * k[2] + k[3])
        x, r, rdot = state[:8], state[8], state[9]
    assert 0.1 < r[0] < params.l  # still slack, and moving
    assert two_body_energy(x, r, rdot, p)[0] == pytest.approx(e0[0], rel=1e-10)


@pytest.mark.parametrize('restitution', [0.0, 0.5])
def test_a_retightening_keeps_the_momentum_and_loses_the_models_energy(params, restitution):
    p = batch(params)
    x = np.array([[0.2, 0.5, 3.0, -0.4, 0.7, 0.8, 0.0, 0.0]]).T
    rdot = np.array([1.3])
    r = np.array([params.l])

    def momentum(x, rdot):
        s, c = np.sin(x[THETA]), np.cos(x[THETA])
        v_p = (x[YDOT] + rdot * s + r * x[THETADOT] * c, x[ZDOT] - rdot * c + r * x[THETADOT] * s)
        return np.array([p.M * x[YDOT] + p.m * v_p[0], p.M * x[ZDOT] + p.m * v_p[1]])

    after, rdot_after, impulse = retighten(x, rdot, p, restitution)
    np.testing.assert_allclose(momentum(after, rdot_after), momentum(x, rdot), rtol=0, atol=1e-12)
    assert rdot_after[0] == pytest.approx(-restitution * 1.3)
    mu = p.M * p.m / (p.M + p.m)
    lost = two_body_energy(x, r, rdot, p) - two_body_energy(after, r, rdot_after, p)
    assert lost[0] == pytest.approx(0.5 * mu[0] * 1.3 ** 2 * (1 - restitution ** 2), rel=1e-12)
    assert impulse[0] == pytest.approx(mu[0] * (1 + restitution) * 1.3)


def test_motors_cut_at_2_m_both_fall_slack_and_the_payload_lands_first(params):
    # air drag on the payload holds it back: the cable goes slack and stays so down to the ground
    from uav_payload_sim.disturbances import Disturbance, PayloadDrag

    plant = one_run_plant(params, [0, 0, 2.0, 0, 0, 0, 0, 0], 1, inputs=PHYSICAL, Ts=0.01,
                  substeps=2, cable=Cable(0.0, 1), ground=Ground(), disturbance=Disturbance(terms=(PayloadDrag(0.05),)))
    slack_at = None
    for k in range(200):
        plant.advance([[0.0, 0.0]])
        if plant.cable.slack[0] and slack_at is None:
            slack_at = k
        if plant.touchdown_of(0) is not None:
            break
    assert slack_at is not None and slack_at < 5
    assert plant.cable.slack_substeps[0] >= 2 * (k - slack_at)  # slack all the way down
    assert plant.touchdown_of(0).body == 'payload' and plant.touchdown_of(0).crashed
    # both fell about 1.2 m (to the payload on the ground), the payload held back by its drag
    assert plant.cable.r[0] < params.l and plant.touchdown_of(0).t_s == pytest.approx(np.sqrt(2 * 1.2 / params.g), abs=0.05)


def test_a_cable_that_never_goes_slack_is_the_rigid_link(params):
    x0 = [0.0, 0.0, 2.0, 0.0, 0.3, 0.0, 0.0, 0.0]
    rigid = one_run_plant(params, x0, 2, inputs=PHYSICAL, Ts=0.01, substeps=2)
    cable = one_run_plant(params, x0, 2, inputs=PHYSICAL, Ts=0.01, substeps=2,
                  cable=Cable(0.0, 1))
    u = equilibrium_input(params)
    for k in range(300):
        wiggle = u + [0.5 * np.sin(0.1 * k), 0.05 * np.cos(0.07 * k)]
        rigid.advance([wiggle])
        cable.advance([wiggle])
    assert cable.cable.slack_substeps[0] == 0 and cable.cable.min_tension_n[0] > 0.5
    np.testing.assert_allclose(cable.states[0].copy(), rigid.states[0].copy(), rtol=0, atol=1e-9)
    with pytest.raises(ValueError, match='restitution'):
        Cable(1.5, 1)
    with pytest.raises(ValueError, match="paper's sensors"):
        one_run_plant(params, x0, 2, inputs=PHYSICAL, Ts=0.01, cable=Cable(0.0, 1),
              sensor_suite='payload_gnss')


def test_the_one_run_float_path_is_the_batchs_cable_through_slack_and_retightening(params):
    from uav_payload_sim.disturbances import Disturbance, PayloadDrag

    drag = Disturbance(terms=(PayloadDrag(0.05),))
    x0 = [0.0, 0.0, 50.0, 0.0, 0.2, 0.0, 0.0, 0.0]
    one = one_run_plant(params, x0, 1, inputs=PHYSICAL, Ts=0.01, substeps=2, cable=Cable(0.3, 1), disturbance=drag)
    # two copies of the run: the R-run arithmetic
    many = Plant(params, inputs=PHYSICAL, x0=[x0, x0], Ts=0.01, rngs=[np.random.default_rng(1) for _ in range(2)],
                 substeps=2, cable=Cable(0.3, 2), disturbances=[drag, drag])
    hover = equilibrium_input(params)
    for k in range(150):  # motors off for 0.4 s: slack; then twice the hover lift: the cable snaps taut
        u = [0.0, 0.0] if k < 40 else [2.0 * hover[0], 0.0]
        one.advance([u])
        many.advance(np.array([u, u]))
    assert one.cable.slack_substeps[0] > 40 and one.cable.retightenings[0] >= 1
    np.testing.assert_allclose(one.states[0].copy(), many.states[0], rtol=0, atol=1e-9)
    for name in ('slack_substeps', 'retightenings', 'slack'):
        np.testing.assert_array_equal(getattr(one.cable, name), getattr(many.cable, name)[:1])
    assert one.cable.min_tension_n[0] == pytest.approx(many.cable.min_tension_n[0], abs=1e-9)


@pytest.mark.parametrize('restitution', [0.0, 0.5])
def test_the_one_run_float_path_is_the_batched_cable_through_slack_and_retightening(params, restitution):
    # the UAV pushed down faster than gravity (a negative lift, for the test) leaves the swinging payload
    # behind: the cable goes slack; then a strong lift takes the slack up and the cable re-tightens. Both
    # paths switch on the same substeps and agree to 1e-12
    x0 = [0.0, 0.0, 5.0, 0.0, 0.3, 1.0, 0.0, 0.0]
    weight_n = (params.M + params.m) * params.g
    batched, floats = Cable(restitution, 1), Cable(restitution, 1)
    xb, xf = np.array(x0)[:, None], list(x0)
    for k in range(600):
        u = [-0.5 * weight_n if k < 150 else 2.0 * weight_n, 0.0]
        xb = batched.substep(xb, np.array(u)[:, None], batch(params), 0.001, PHYSICAL, Loads(0.0, 0.0, 0.0, 0.0, 0.0))
        xf = floats.substep_floats(xf, u, params, 0.001, PHYSICAL, Loads(0.0, 0.0, 0.0, 0.0, 0.0))
        np.testing.assert_allclose(xf, xb[:, 0], rtol=1e-12, atol=1e-12)
        assert floats.slack[0] == batched.slack[0]
    assert batched.slack_substeps[0] > 10 and batched.retightenings[0] >= 1
    assert floats.slack_substeps[0] == batched.slack_substeps[0]
    assert floats.retightenings[0] == batched.retightenings[0]
    assert floats.min_tension_n[0] == pytest.approx(batched.min_tension_n[0], rel=1e-12)
