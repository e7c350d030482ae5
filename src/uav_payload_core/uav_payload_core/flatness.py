"""Differential flatness of the UAV with a payload on a rigid link: the whole state and the inputs
from the payload's position p = (yp, zp) and its derivatives. The derivation is in docs/flatness.md.

The link force acts along the link, so the payload's acceleration says where the link points:

    a = p'' + g e_z                        (must not vanish)
    theta = atan2(-a_y, a_z)               the link, from the downward vertical
    r = p + l a / |a|                      the UAV position
    F = M (r'' + g e_z) + m (p'' + g e_z)  the world force on the UAV
    physical: f = |F|, phi = atan2(-F_y, F_z), tau = J phi''
    virtual:  v1 = F_y, v2 = F_z - (M+m) g, phi = 0, tau = 0

theta and r need p''; their rates p'''; F, f and phi need p''''; phi' needs p^(5); tau needs p^(6).
The derivatives are carried exactly by truncated Taylor arithmetic ("jets"): a jet holds the Taylor
coefficients c_k = x^(k)(t) / k! of a quantity, k = 0..ORDER, for many instants at once.
"""

from __future__ import annotations

import math

import numpy as np

from .layout import N_STATES, PHI, PHIDOT, PHYSICAL, THETA, THETADOT, Y, YDOT, Z, ZDOT, n_inputs
from .model import Params, check_inputs

#: The highest derivative of p the map uses (tau needs p^(6)).
ORDER = 6


def jet(derivatives: np.ndarray) -> np.ndarray:
    """The jet (Taylor coefficients) of a quantity from its derivatives (K, ...): c_k = d_k / k!."""
    d = np.asarray(derivatives, dtype=float)
    factorials = np.array([math.factorial(k) for k in range(len(d))], dtype=float)
    return d / factorials.reshape((-1,) + (1,) * (d.ndim - 1))


def derivatives(c: np.ndarray) -> np.ndarray:
    """The derivatives of a jet: d_k = k! c_k."""
    factorials = np.array([math.factorial(k) for k in range(len(c))], dtype=float)
    return c * factorials.reshape((-1,) + (1,) * (c.ndim - 1))


def mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The jet of a b (Cauchy product, truncated to the shorter jet)."""
    K = min(len(a), len(b))
    out = np.zeros((K,) + np.broadcast_shapes(a.shape[1:], b.shape[1:]))
    for k in range(K):
        for i in range(k + 1):
            out[k] += a[i] * b[k - i]
    return out


def div(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The jet of a / b (b[0] nonzero)."""
    K = min(len(a), len(b))
    q = np.zeros((K,) + np.broadcast_shapes(a.shape[1:], b.shape[1:]))
    for k in range(K):
        s = a[k].copy() if np.ndim(a[k]) else np.array(a[k], dtype=float)
        for i in range(1, k + 1):
            s = s - b[i] * q[k - i]
        q[k] = s / b[0]
    return q


def sqrt(a: np.ndarray) -> np.ndarray:
    """The jet of sqrt(a) (a[0] > 0)."""
    s = np.zeros_like(a, dtype=float)
    s[0] = np.sqrt(a[0])
    for k in range(1, len(a)):
        acc = a[k].copy()
        for i in range(1, k):
            acc = acc - s[i] * s[k - i]
        s[k] = acc / (2.0 * s[0])
    return s


def differentiate(c: np.ndarray) -> np.ndarray:
    """The jet of x' from the jet of x (one order shorter)."""
    k = np.arange(1, len(c), dtype=float).reshape((-1,) + (1,) * (c.ndim - 1))
    return c[1:] * k


def integrate(d: np.ndarray, value0) -> np.ndarray:
    """The jet of x from the jet of x' and x(t) (one order longer)."""
    k = np.arange(1, len(d) + 1, dtype=float).reshape((-1,) + (1,) * (d.ndim - 1))
    return np.concatenate([np.asarray(value0, dtype=float)[None], d / k])


def atan2(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The jet of atan2(y, x): angle' = (x y' - y x') / (x^2 + y^2), integrated."""
    angle_rate = div(mul(x, differentiate(y)) - mul(y, differentiate(x)), (mul(x, x) + mul(y, y))[:-1])
    return integrate(angle_rate, np.arctan2(y[0], x[0]))


def flat_state_and_input(p: np.ndarray, params: Params, inputs: str = PHYSICAL) -> tuple[np.ndarray, np.ndarray]:
    """(x (N, 8), u (N, m)) from the payload position's derivatives p (ORDER + 1, N, 2): p[k, :, 0] is
    the k-th derivative of yp (m/s^k), p[k, :, 1] of zp. Unchecked beyond shapes; the payload must not
    fall freely (|p'' + g e_z| > 0)."""
    check_inputs(inputs)
    p = np.asarray(p, dtype=float)
    if p.ndim != 3 or p.shape[0] != ORDER + 1 or p.shape[2] != 2:
        msg = f'p must have shape ({ORDER + 1}, N, 2), got {p.shape}'
        raise ValueError(msg)
    M, m, l, J, g = params.M, params.m, params.l, params.J, params.g
    py, pz = jet(p[:, :, 0]), jet(p[:, :, 1])
    ay = differentiate(differentiate(py))  # orders 0..4
    az = differentiate(differentiate(pz))
    az[0] = az[0] + g
    norm = sqrt(mul(ay, ay) + mul(az, az))
    theta = atan2(-ay, az)  # orders 0..4
    ry = py[:5] + l * div(ay, norm)
    rz = pz[:5] + l * div(az, norm)
    ry2, rz2 = differentiate(differentiate(ry)), differentiate(differentiate(rz))  # orders 0..2
    Fy = M * ry2 + m * ay[:3]
    Fz = M * (rz2 + np.array([g, 0.0, 0.0])[:, None]) + m * az[:3]
    n = p.shape[1]
    x = np.zeros((n, N_STATES))
    x[:, Y], x[:, YDOT] = ry[0], ry[1]
    x[:, Z], x[:, ZDOT] = rz[0], rz[1]
    x[:, THETA], x[:, THETADOT] = theta[0], theta[1]
    u = np.zeros((n, n_inputs(inputs)))
    if inputs == PHYSICAL:
        phi = atan2(-Fy, Fz)  # orders 0..2
        x[:, PHI], x[:, PHIDOT] = phi[0], phi[1]
        u[:, 0] = np.hypot(Fy[0], Fz[0])
        u[:, 1] = J * 2.0 * phi[2]
    else:
        u[:, 0] = Fy[0]
        u[:, 1] = Fz[0] - (M + m) * g
    return x, u
