"""The H-infinity Riccati solver: residuals, agreement with scipy, the attenuation level rho*."""

import numpy as np
import pytest
import scipy.linalg

from uav_payload_core.feedback import RiccatiError
from uav_payload_control.riccati import min_attenuation, riccati_residual, solve_hinf_riccati
from uav_payload_core.layout import PHYSICAL, VIRTUAL
from uav_payload_core.model import equilibrium_input, jacobians

from ..conftest import Q_DEFAULT

R_DEFAULT = 0.1


def linearisation(params, inputs, rng=None):
    if rng is None:
        return jacobians(np.zeros(8), equilibrium_input(params, inputs), params, inputs)
    x = rng.normal(scale=0.2, size=8)
    u = equilibrium_input(params, inputs) + rng.normal(scale=0.5, size=len(equilibrium_input(params, inputs)))
    return jacobians(x, u, params, inputs)


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
@pytest.mark.parametrize('method', ['schur', 'scipy'])
def test_solution_has_small_residual_and_is_spd(params, rng, inputs, method):
    for k in range(10):
        A, B = linearisation(params, inputs, rng if k else None)
        P = solve_hinf_riccati(A, B, Q_DEFAULT, R_DEFAULT, 10.0, method=method)
        assert riccati_residual(P, A, B, Q_DEFAULT, R_DEFAULT, 10.0) < 1e-8
        np.testing.assert_allclose(P, P.T, atol=0)
        assert np.linalg.eigvalsh(P).min() > 0
        closed_loop = A - B @ B.T @ P / R_DEFAULT
        assert np.linalg.eigvals(closed_loop).real.max() < 0


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_schur_agrees_with_scipy_on_the_extended_system(params, rng, inputs):
    for k in range(10):
        A, B = linearisation(params, inputs, rng if k else None)
        P = solve_hinf_riccati(A, B, Q_DEFAULT, R_DEFAULT, 5.0)
        B_ext = np.hstack([B, np.eye(8)])
        R_ext = np.diag([R_DEFAULT / 2] * B.shape[1] + [-25.0] * 8)
        P_scipy = scipy.linalg.solve_continuous_are(A, B_ext, Q_DEFAULT, R_ext)
        np.testing.assert_allclose(P, P_scipy, rtol=1e-9, atol=1e-9 * np.abs(P).max())


@pytest.mark.parametrize('inputs', [PHYSICAL, VIRTUAL])
def test_named_error_below_rho_star(params, inputs):
    A, B = linearisation(params, inputs)
    rho_star = min_attenuation(A, B, Q_DEFAULT, R_DEFAULT)
    for method in ('schur', 'scipy'):
        P = solve_hinf_riccati(A, B, Q_DEFAULT, R_DEFAULT, 1.01 * rho_star, method=method)
        assert riccati_residual(P, A, B, Q_DEFAULT, R_DEFAULT, 1.01 * rho_star) < 1e-6
        with pytest.raises(RiccatiError):
            solve_hinf_riccati(A, B, Q_DEFAULT, R_DEFAULT, 0.99 * rho_star, method=method)
    # scipy itself does not raise below rho*: it returns a matrix that is no solution we can use
    B_ext = np.hstack([B, np.eye(8)])
    rho = 0.9 * rho_star
    R_ext = np.diag([R_DEFAULT / 2] * B.shape[1] + [-rho**2] * 8)
    try:
        P_bad = scipy.linalg.solve_continuous_are(A, B_ext, Q_DEFAULT, R_ext)
    except (np.linalg.LinAlgError, ValueError):
        return
    indefinite = np.linalg.eigvalsh(0.5 * (P_bad + P_bad.T)).min() <= 0
    unstable = np.linalg.eigvals(A - B @ B.T @ P_bad / R_DEFAULT).real.max() >= 0
    assert indefinite or unstable


def test_rho_star_at_hover_matches_the_independent_implementation(params):
    # shared/design/model.md: 2.185 (virtual), 2.505 (physical) for the default gains
    for inputs, expected in ((VIRTUAL, 2.185), (PHYSICAL, 2.505)):
        A, B = linearisation(params, inputs)
        assert min_attenuation(A, B, Q_DEFAULT, R_DEFAULT) == pytest.approx(expected, abs=2e-3)


def test_uncontrollable_linearisation_raises(params):
    # no lift force: the roll no longer steers anything and y, z cannot be stabilised
    A, B = jacobians(np.zeros(8), [0.0, 0.0], params, PHYSICAL)
    with pytest.raises(RiccatiError):
        solve_hinf_riccati(A, B, Q_DEFAULT, R_DEFAULT, 10.0)


@pytest.mark.parametrize('kwargs, match', [
    ({'A': np.zeros((8, 7))}, 'A must be a square'),
    ({'B': np.zeros((7, 2))}, 'B must have 8 rows'),
    ({'Q': -np.eye(8)}, 'Q must be positive semidefinite'),
    ({'Q': np.triu(np.ones((8, 8)))}, 'Q must be symmetric'),
    ({'r': 0.0}, 'r must be finite and > 0'),
    ({'rho': float('nan')}, 'rho must be finite'),
    ({'L': np.eye(7)}, 'L must have 8 rows'),
    ({'A': np.full((8, 8), np.nan)}, 'A must be finite'),
])
def test_bad_input_names_the_matrix(params, kwargs, match):
    A, B = linearisation(params, PHYSICAL)
    args = {'A': A, 'B': B, 'Q': Q_DEFAULT, 'r': R_DEFAULT, 'rho': 10.0, 'L': None, **kwargs}
    with pytest.raises(ValueError, match=match):
        solve_hinf_riccati(**args)
    with pytest.raises(ValueError, match="method must be"):
        solve_hinf_riccati(A, B, Q_DEFAULT, R_DEFAULT, 10.0, method='newton')


def test_the_lyapunov_operators_system_is_acl_t_x_plus_x_acl_on_the_upper_triangle(rng):
    """The m x m system Newton's compiled steps invert: applied to a symmetric X's upper triangle it gives
    the upper triangle of Acl'X + X Acl, for the 8 states and the design model's 12."""
    from uav_payload_control.riccati import LyapunovOperator

    for n in (8, 12):
        operator = LyapunovOperator(n)
        Acl = rng.standard_normal((n, n))
        X = rng.standard_normal((n, n))
        X = X + X.T
        upper = X[operator.rows, operator.cols]
        expected = (Acl.T @ X + X @ Acl)[operator.rows, operator.cols]
        np.testing.assert_allclose(operator.system(Acl) @ upper, expected, rtol=0, atol=1e-12)
        assert operator.size == n * (n + 1) // 2
        np.testing.assert_array_equal(operator.position, operator.position.T)
