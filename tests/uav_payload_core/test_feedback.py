"""The pieces every law and the failsafe share: the single-run fast paths against the batched
definitions, and the LQR gain against its Riccati equation."""

import math

import numpy as np
import pytest

from uav_payload_core.feedback import ActuatorLimits, RiccatiError, check_solution, lqr_gain, saturate, \
    saturate_runs, solution_failures
from uav_payload_core.layout import INPUT_CONVENTIONS, PHYSICAL, n_inputs
from uav_payload_core.model import hover_jacobians


def test_one_run_is_judged_as_the_batch_judges_it(params, rng):
    A, B = hover_jacobians(params)
    _, K = lqr_gain(A, B, np.eye(8), 0.1)
    cases = []
    for k in range(60):
        M = rng.normal(size=(8, 8))
        P = M @ M.T + 0.1 * np.eye(8) if k % 3 else M + M.T  # definite, or most likely not
        if k % 10 == 0:
            P[0, 0] = np.nan
        Ak = A if k % 2 else A + 5.0 * np.eye(8)  # unstable open loop: the gain of P may not stabilise
        cases.append((P, Ak))
    P = np.array([c[0] for c in cases])
    As = np.array([c[1] for c in cases])
    Bs = np.tile(B, (len(cases), 1, 1))
    for hurwitz in (True, False):
        batch = solution_failures(P, As, Bs, 0.1, hurwitz=hurwitz)
        assert len(set(batch)) >= (4 if hurwitz else 3)  # every reason, and ''
        for (Pk, Ak), why in zip(cases, batch):
            try:
                check_solution(Pk, Ak, B, 0.1, hurwitz=hurwitz)
                assert why == ''
            except RiccatiError as exc:
                assert str(exc) == why


@pytest.mark.parametrize('inputs', INPUT_CONVENTIONS)
def test_one_input_is_saturated_as_the_batch_saturates_it(params, rng, inputs):
    limits = ActuatorLimits(4.0, 20.0, 0.5)
    m = n_inputs(inputs)
    u = rng.normal(scale=8.0, size=(400, m)) + ([12.0, 0.0] if inputs == PHYSICAL else 0.0)
    u[0] = 0.0  # virtual: the world force (0, hover) itself
    many, saturated = saturate_runs(u, limits, inputs, params.hover_force_n)
    assert saturated.any() and not saturated.all()
    for row, out, sat in zip(u, many, saturated):
        one, one_sat = saturate(row, limits, inputs, params.hover_force_n)
        np.testing.assert_array_equal(one, out)
        assert one_sat == sat
        assert abs(out[-1]) <= 0.5
        force = out[0] if inputs == PHYSICAL else math.hypot(out[0], out[1] + params.hover_force_n)
        assert 4.0 - 1e-9 <= force <= 20.0 + 1e-9
        if inputs != PHYSICAL and sat and abs(row[-1]) <= 0.5:
            # only the magnitude changed: the world force keeps its direction
            assert math.atan2(out[0], out[1] + params.hover_force_n) == pytest.approx(
                math.atan2(row[0], row[1] + params.hover_force_n))


def test_the_lqr_gain_solves_its_riccati_equation_and_stabilises(params):
    A, B = hover_jacobians(params)
    Q, r = np.diag([10.0, 1.0, 10.0, 1.0, 1.0, 1.0, 1.0, 1.0]), 0.1
    P, K = lqr_gain(A, B, Q, r, where='at hover')
    residual = A.T @ P + P @ A - P @ B @ B.T @ P / r + Q
    assert np.abs(residual).max() < 1e-8 * np.abs(P).max()
    assert np.linalg.eigvals(A - B @ K).real.max() < 0.0
    with pytest.raises(ValueError, match='no stabilising LQR gain at hover'):
        lqr_gain(A, np.zeros_like(B), Q, r, where='at hover')
