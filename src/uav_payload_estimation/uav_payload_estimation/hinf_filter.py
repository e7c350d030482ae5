"""The H-infinity Kalman filter of the seed paper (eqs. 45-46, as corrected in model.md).

Measurement update at step k, with the prior xhat-(k), P-(k):

    D(k)    = [I - theta W P-(k) + C' R^-1 C P-(k)]^-1
    K(k)    = P-(k) D(k) C' R^-1
    xhat(k) = xhat-(k) + K(k) (y(k) - C xhat-(k))

Time update: xhat-(k+1) integrates the nonlinear model from xhat(k) with u(k);
P-(k+1) = A(k) P-(k) D(k) A(k)' + Q with A(k) the discrete-time Jacobian at xhat(k).

P-(k) D(k) = (P-(k)^-1 - theta W + C' R^-1 C)^-1, which must be positive definite at
every step. theta = 0 is the ordinary (extended) Kalman filter; this is the
game-theory H-infinity filter of D. Simon, Optimal State Estimation (2006), ch. 11.

With uav_force_states the filter's state has two more entries, the world force on the UAV (Fy, Fz,
N) that its model lacks (a wind, a wrong mass's weight), a random walk with the last two entries of
Q as its variance per step: x = [the 8 states, Fy, Fz]. The model's dynamics then carry that force,
so a constant wind shows in the force estimate instead of biasing the velocities, and the process
noise of the 8 states can stay small.

With motor_time_constants_s the filter's state ends with the motors' outputs a (m entries, the input
convention's units), each following its command u through a first-order lag of time constant T:
a' = (u - a) / T. Over a step of h s the plant feels the outputs' mean, u + (a0 - u) c with
c = (T / h)(1 - exp(-h / T)), and they end at u + (a0 - u) exp(-h / T) (exact for the lag; T = 0: the
command at once). The measurements correct them through their effect on the motion (and directly
through an accelerometer), so a motor that is slower or weaker than its model shows in its estimate.

With payload_states the filter learns the payload's mass m (kg) and its link's length l (m) too: two
random walks whose values are the model's, so the prediction flies the model with them and the
measurements correct them through what they do (the hover force's acceleration for the mass, the
swing's frequency for the length; at rest the length has no effect, and its covariance grows).

x = [the 8 states, (Fy, Fz), (m, l), (a)].
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

import numba
import numpy as np
import scipy.linalg

from uav_payload_core.checks import as_vector, nonnegative_scalar, positive_scalar, symmetric_psd
from uav_payload_core.layout import MEASURED_INDEX, N_MEASUREMENTS, N_STATES, PHYSICAL, THETA, n_inputs
from uav_payload_core.model import NO_LOADS, BatchParams, Loads, Params, _derivative, check_inputs, jacobians_batch, \
    jacobians_unchecked, rk4_batch, rk4_unchecked, state_derivative_batch, uav_force_jacobian_batch, \
    uav_force_jacobian_unchecked
from uav_payload_core.sensing import MeasurementModel


class FilterConditionError(ArithmeticError):
    """P-^-1 - theta W + C' R^-1 C is not positive definite: theta is too large."""


#: the filter's extra states with uav_force_states: the world force on the UAV, y and z (N)
N_FORCE_STATES = 2
#: with payload_states: the payload's mass (kg) and the link's length (m)
PAYLOAD_PARAMETERS: tuple[str, ...] = ('m', 'l')
#: the least mass and length the model flies (a share of the filter's model values): an estimate driven
#: below it by a burst of bad measurements cannot make the model singular
_PAYLOAD_FLOOR = 0.05


def measurement_matrix(n_states: int = N_STATES) -> np.ndarray:
    """C (4 x n_states): picks y, z, theta, phi out of the state (8, or 10 with the UAV force)."""
    C = np.zeros((N_MEASUREMENTS, n_states))
    for row, index in enumerate(MEASURED_INDEX):
        C[row, index] = 1.0
    return C


def discretise(A: np.ndarray, Ts: float) -> np.ndarray:
    """Third-order Taylor approximation of expm(A Ts): within 1e-5 of it for this model at Ts = 0.01 s,
    at a tenth of the cost of scipy.linalg.expm. A: (n, n), or (R, n, n) for many at once."""
    ATs = A * Ts
    ATs2 = ATs @ ATs
    Ad = ATs + 0.5 * ATs2 + (ATs2 @ ATs) / 6.0
    diagonal = np.arange(A.shape[-1])
    Ad[..., diagonal, diagonal] += 1.0
    return Ad


class FilterStatus(NamedTuple):
    """What an update did, per run (R,): condition_ok: the H-infinity condition held; if not, the update
    fell back to theta = 0 (strict=False) for this step. violations: updates where it did not hold, in
    all. innovation (R, k): the measurement minus its prediction."""

    condition_ok: np.ndarray
    violations: np.ndarray
    innovation: np.ndarray


class ChannelNoise(NamedTuple):
    """A set of channels' noise covariance R (k x k, symmetric positive definite: checked) and its inverse
    (channel_noise): made once a set, so that each of the many updates with it does not check it again."""

    R: np.ndarray
    R_inv: np.ndarray


def channel_noise(R, k: int) -> ChannelNoise:
    """R (k x k) checked (ValueError naming it) with its inverse."""
    R = symmetric_psd('R', R, k, definite=True)
    return ChannelNoise(R, np.linalg.inv(R))


class HinfKalmanFilter:
    """Estimates the 8 states from measurements of y, z, theta, phi, for R runs side by side (R = 1: the
    estimator node's; R > 1: a campaign batch), each with its own estimate, by one model and tuning. One
    run computes on floats and 2-D arrays (the 100 Hz node's path, several times faster), tested equal
    to the R-run arithmetic.

    params: the filter's model. n is the filter's state size: 8, 2 more with uav_force_states, m more
    with motor_time_constants_s (m,) (s, >= 0, one per input; the module's doc). Q (n x n process noise per step, SPD), R (4x4 measurement noise, SPD), theta >= 0
    (0: Kalman filter), W (n x n weight, symmetric PSD; default C'C, the measured states), Ts (s) the
    sampling period, x0 (R, n) and P0 (n x n, or (R, n, n), SPD) the prior of the first measurement.
    strict: raise FilterConditionError on a violated condition instead of falling back to theta = 0.
    """

    def __init__(
        self,
        params: Params,
        *,
        Q,
        R,
        theta: float,
        Ts: float,
        x0,
        P0,
        W=None,
        inputs: str = PHYSICAL,
        substeps: int = 1,
        strict: bool = False,
        uav_force_states: bool = False,
        motor_time_constants_s=None,
        payload_states: bool = False,
    ) -> None:
        self.params = params
        self.inputs = check_inputs(inputs)
        self.Ts = positive_scalar('Ts', Ts)
        self.substeps = int(substeps)
        self.strict = strict
        self.uav_force_states = bool(uav_force_states)
        m = n_inputs(self.inputs)
        if motor_time_constants_s is not None:
            motor_time_constants_s = np.array(motor_time_constants_s, dtype=float)
            if motor_time_constants_s.shape != (m,) or not np.isfinite(motor_time_constants_s).all() or \
                    (motor_time_constants_s < 0.0).any():
                msg = f'motor_time_constants_s must be {m} finite time constants >= 0 (s), got {motor_time_constants_s}'
                raise ValueError(msg)
        self.motor_time_constants_s = motor_time_constants_s
        self.payload_states = bool(payload_states)
        end_of_force = N_STATES + (N_FORCE_STATES if self.uav_force_states else 0)
        self.force_slice = slice(N_STATES, end_of_force)
        end_of_payload = end_of_force + (len(PAYLOAD_PARAMETERS) if self.payload_states else 0)
        self.payload_slice = slice(end_of_force, end_of_payload)
        self.n = end_of_payload + (0 if motor_time_constants_s is None else m)
        self.motor_slice = slice(end_of_payload, self.n)
        self._payload_floor = np.array([_PAYLOAD_FLOOR * getattr(params, k) for k in PAYLOAD_PARAMETERS])
        self._motor_step: tuple[float, list[float], list[float]] | None = None  # (h, c, exp(-h / T)) of the last h
        self.C = measurement_matrix(self.n)
        self.set_noise(Q, R)
        self.set_theta(theta, W)
        self.reset(x0, P0)

    @property
    def runs(self) -> int:
        return len(self.x)

    def set_noise(self, Q, R) -> None:
        """Process (n x n) and measurement (4x4) noise covariances, both SPD."""
        self.Q = symmetric_psd('Q', Q, self.n, definite=True)
        self.R = symmetric_psd('R', R, N_MEASUREMENTS, definite=True)
        self._Ct_Rinv_C = self.C.T @ np.linalg.solve(self.R, self.C)
        self._Ct_Rinv = self.C.T @ np.linalg.inv(self.R)

    def set_theta(self, theta: float, W=None) -> None:
        """The H-infinity level theta >= 0 and the weight W (default C'C)."""
        theta = nonnegative_scalar('theta', theta)
        W = self.C.T @ self.C if W is None else symmetric_psd('W', W, self.n, definite=False)
        self.theta, self.W = theta, W
        self._theta_W = theta * W

    def reset(self, x0, P0) -> None:
        """Restart every run from the prior x0 (R, n), P0 (n x n, or (R, n, n)) for the next measurement;
        the violations count from 0."""
        x0 = np.array(x0, dtype=float)
        if x0.ndim != 2 or x0.shape[1] != self.n or len(x0) == 0 or not np.isfinite(x0).all():
            msg = f'x0 must be finite with shape (runs, {self.n}), got shape {x0.shape}'
            raise ValueError(msg)
        P0 = np.asarray(P0, dtype=float)
        P0 = np.stack([symmetric_psd('P0', P, self.n, definite=True) for P in
                       (P0 if P0.ndim == 3 else [P0] * len(x0))])
        if len(P0) != len(x0):
            msg = f'P0 needs one covariance per run: {len(P0)} for {len(x0)} runs'
            raise ValueError(msg)
        self.x_prior, self.P_prior = x0, P0
        self.x, self.P = x0.copy(), P0.copy()
        self.violations = np.zeros(len(x0), dtype=int)

    def keep(self, index: np.ndarray) -> None:
        """Go on with these runs only (indices into the current runs)."""
        for name in ('x_prior', 'P_prior', 'x', 'P', 'violations'):
            setattr(self, name, getattr(self, name)[index])

    def update(self, y) -> FilterStatus:
        """Measurement update of every run with its y = [y, z, theta, phi] (R, 4) (m, m, rad, rad); sets
        x, P (posterior)."""
        y = np.asarray(y, dtype=float)
        if y.shape != (self.runs, N_MEASUREMENTS) or not np.isfinite(y).all():
            msg = f'measurement must be finite with shape ({self.runs}, {N_MEASUREMENTS}), got {y.shape}'
            raise ValueError(msg)
        return self._update(y - self.x_prior[:, _MEASURED], self._Ct_Rinv_C, self._Ct_Rinv)

    def update_channels(self, y, model: MeasurementModel, R, u=None) -> FilterStatus:
        """Measurement update of the one run with the channels of model (uav_payload_core.sensing): their
        readings y (k,), noise covariance R (k x k, SPD; or a ChannelNoise, checked once for many updates),
        and u the input held over the step before (the accelerometer's channels need it). Nonlinear
        channels update at the prior's linearisation. ValueError for R > 1 runs (the multi-rate suites
        fly run by run)."""
        if self.runs != 1:
            msg = f'a channel update is for one run, the filter has {self.runs}'
            raise ValueError(msg)
        k = len(model.channels)
        yv = as_vector('measurement', y, k)
        noise = R if isinstance(R, ChannelNoise) else channel_noise(R, k)
        if noise.R.shape != (k, k):
            msg = f'R must be {k} x {k} for the channels {list(model.channels)}, got {noise.R.shape}'
            raise ValueError(msg)
        prior = self.x_prior[0]
        x_list, force = prior[:N_STATES].tolist(), prior[self.force_slice].tolist()
        if self.motor_time_constants_s is not None:
            u = prior[self.motor_slice].tolist()  # what the plant feels now: the motors' outputs
        loads = Loads(uav_y_n=force[0], uav_z_n=force[1]) if force else NO_LOADS
        if self.payload_states:
            params = self.payload_params(prior)
            model = type(model)(model.channels, params, self.inputs)  # h and H with the learnt payload
            told = None if u is None else list(u)
            u = None if u is None else self._anchored(told, params)
        C = model.H(x_list, u, loads.uav_y_n, loads.uav_z_n, uav_force_columns=bool(force),
                    input_columns=self.motor_time_constants_s is not None)
        h = model.h(x_list, u, loads)
        if self.payload_states:
            columns = [_difference(lambda q: type(model)(model.channels, q, self.inputs).h(
                x_list, None if told is None else self._anchored(told, q), loads), params, k)
                for k in PAYLOAD_PARAMETERS]
            at = self.payload_slice.start
            C = np.hstack([C[:, :at], np.column_stack(columns), C[:, at:]])
        Ct_Rinv = C.T @ noise.R_inv  # R's inverse is made once a channel set: no solve at each update
        return self._update((yv - h)[None, :], Ct_Rinv @ C, Ct_Rinv)

    def _update(self, innovation, Ct_Rinv_C, Ct_Rinv) -> FilterStatus:
        """innovation (R, k); a run whose H-infinity condition fails falls back to theta = 0 for this step."""
        if self.runs == 1:  # 2-D arrays and LAPACK's Cholesky solve directly
            x, P, ok, _ = _measurement_update(self.x_prior[0], self.P_prior[0], innovation[0], Ct_Rinv_C, Ct_Rinv,
                                              self._theta_W, _spd_inverse)
            x, P, ok = x[None, :], P[None, :, :], np.array([ok])
        else:
            x, P, ok, _ = _measurement_update(self.x_prior, self.P_prior, innovation, Ct_Rinv_C, Ct_Rinv,
                                              self._theta_W, _spd_inverse_batch)
        if not ok.all():
            self.violations = self.violations + ~ok
            if self.strict:
                msg = (f'H-infinity filter condition violated at theta = {self.theta}: '
                       "P-^-1 - theta W + C' R^-1 C is not positive definite")
                raise FilterConditionError(msg)
        self.x, self.P = x, P
        return FilterStatus(ok, self.violations.copy(), innovation)

    def predict(self, u, dt: float | None = None) -> None:
        """Time update of every run over dt (default Ts) with its input u (R, m) held: sets x_prior,
        P_prior from x, P."""
        u = np.asarray(u, dtype=float)
        if u.shape != (self.runs, n_inputs(self.inputs)) or not np.isfinite(u).all():
            msg = f'u must be finite with shape ({self.runs}, {n_inputs(self.inputs)}), got {u.shape}'
            raise ValueError(msg)
        dt = self.Ts if dt is None else positive_scalar('dt', dt)
        if self.runs == 1:
            self._predict_one(u[0].tolist(), dt)
        else:
            self._predict_runs(u, dt)
        # With no measurement the prior is the best estimate. (Every step assigns new arrays and
        # none is changed in place, so x and x_prior may be the same array.)
        self.x, self.P = self.x_prior, self.P_prior

    def _motor_coefficients(self, h: float) -> tuple[list[float], list[float]]:
        """(c, exp(-h / T)) per motor over a step of h s (the module's doc; T = 0: (0, 0))."""
        if self._motor_step is None or self._motor_step[0] != h:
            T = self.motor_time_constants_s.tolist()
            decay = [math.exp(-h / t) if t > 0.0 else 0.0 for t in T]
            c = [t / h * (1.0 - d) if t > 0.0 else 0.0 for t, d in zip(T, decay)]
            self._motor_step = (h, c, decay)
        return self._motor_step[1], self._motor_step[2]

    def _anchored(self, u, params):
        """The input as the learnt model reads it: a virtual input's v2 is the force beyond the configured
        model's hover (the commands are made and told so), not the learnt one's. u: floats (m,) or (R, m)."""
        if self.inputs == PHYSICAL:
            return u
        shift = (self.params.m - params.m) * self.params.g
        if isinstance(u, list):
            return [u[0], u[1] + shift, u[2]]
        u = np.array(u, dtype=float)
        u[:, 1] += shift
        return u

    def payload_params(self, x: np.ndarray) -> Params:
        """The model of one run's state x (n,): the filter's, with the learnt payload mass and length."""
        m, l = np.maximum(x[self.payload_slice], self._payload_floor).tolist()  # noqa: E741 - the paper's name
        return replace(self.params, m=m, l=l)

    def _predict_one(self, u: list[float], dt: float) -> None:
        """predict() of the one run on floats (rk4_unchecked, jacobians_unchecked)."""
        x = self.x[0]
        x_list, force = x[:N_STATES].tolist(), x[self.force_slice].tolist()
        loads = Loads(uav_y_n=force[0], uav_z_n=force[1]) if force else NO_LOADS
        params = self.payload_params(x) if self.payload_states else self.params
        payload = x[self.payload_slice].tolist()
        ends = []
        if self.motor_time_constants_s is not None:
            c, decay = self._motor_coefficients(dt)
            a0 = x[self.motor_slice].tolist()
            ends = [ui + (ai - ui) * di for ui, ai, di in zip(u, a0, decay)]
            u = [ui + (ai - ui) * ci for ui, ai, ci in zip(u, a0, c)]  # the outputs' mean over the step
        told = list(u)
        if payload:
            u = self._anchored(told, params)
        A, B = jacobians_unchecked(x_list, u, params, self.inputs, loads.uav_y_n, loads.uav_z_n)
        if force:
            A = _with_columns(A, uav_force_jacobian_unchecked(x_list[THETA], params))
        if payload:
            inputs = self.inputs
            A = _with_columns(A, np.column_stack([
                _difference(lambda q: np.array(_derivative(x_list, self._anchored(told, q), q, inputs, loads)), params, k)
                for k in PAYLOAD_PARAMETERS]))
        moved = rk4_unchecked(x_list, u, params, dt, self.inputs, self.substeps, loads)
        # the force and the payload are random walks: their best guess is where they are
        self.x_prior = np.array([moved + force + payload + ends])
        Ad = discretise(A, dt)
        if ends:
            Ad = self._with_motor_block(Ad, A, B, dt)
        self.P_prior = _propagate(Ad, self.P[0], self.Q)[None, :, :]

    def _predict_runs(self, u: np.ndarray, dt: float) -> None:
        """predict() of R runs (rk4_batch, jacobians_batch)."""
        x, force, payload = self.x[:, :N_STATES].T, self.x[:, self.force_slice], self.x[:, self.payload_slice]
        loads = Loads(uav_y_n=force[:, 0], uav_z_n=force[:, 1]) if self.uav_force_states else NO_LOADS
        params = self.params
        if self.payload_states:
            m, l = np.maximum(payload, self._payload_floor).T  # noqa: E741 - the paper's name
            runs = len(m)
            params = BatchParams(np.full(runs, params.M), m, l, np.full(runs, params.J), params.g)
        ends = self.x[:, :0]
        if self.motor_time_constants_s is not None:
            c, decay = (np.array(v) for v in self._motor_coefficients(dt))
            a0 = self.x[:, self.motor_slice]
            ends = u + (a0 - u) * decay
            u = u + (a0 - u) * c
        told = u
        if self.payload_states:
            u = self._anchored(told, params)
        A, B = jacobians_batch(x, u.T, params, self.inputs, loads.uav_y_n, loads.uav_z_n)
        if self.uav_force_states:
            A = _with_columns(A, uav_force_jacobian_batch(self.x[:, THETA], params))
        if self.payload_states:
            inputs = self.inputs
            A = _with_columns(A, np.stack([
                _difference(lambda q: state_derivative_batch(x, self._anchored(told, q).T, q, inputs, loads), params, k).T
                for k in PAYLOAD_PARAMETERS], axis=-1))
        moved = rk4_batch(x, u.T, params, dt, self.inputs, self.substeps, loads).T
        self.x_prior = np.column_stack([moved, force, payload, ends])
        Ad = discretise(A, dt)
        if ends.shape[1]:
            Ad = self._with_motor_block(Ad, A, B, dt)
        self.P_prior = _propagate(Ad, self.P, self.Q)

    def _with_motor_block(self, Ad: np.ndarray, A: np.ndarray, B: np.ndarray, h: float) -> np.ndarray:
        """The transition (..., n, n) of the state with the motors from that without them, Ad (..., n0, n0),
        of the continuous Jacobian A (..., n0, n0) and the input's B (..., 8, m): the motors' outputs move
        the state through their mean (B's third-order hold integral times c) and decay towards their
        commands."""
        c, decay = self._motor_coefficients(h)
        n0, m = Ad.shape[-1], B.shape[-1]
        B0 = np.zeros(B.shape[:-2] + (n0, m))
        B0[..., :N_STATES, :] = B
        AB = A @ B0
        gamma = h * B0 + (h * h / 2.0) * AB + (h ** 3 / 6.0) * (A @ AB)
        full = np.zeros(Ad.shape[:-2] + (n0 + m, n0 + m))
        full[..., :n0, :n0] = Ad
        full[..., :n0, n0:] = gamma * np.array(c)
        full[..., range(n0, n0 + m), range(n0, n0 + m)] = decay
        return full

    def step(self, y, u_prev) -> FilterStatus:
        """predict(u_prev) then update(y): one sampling period of the filter, y (R, 4), u_prev (R, m)."""
        self.predict(u_prev)
        return self.update(y)


_dposv = scipy.linalg.lapack.dposv
_MEASURED = np.array(MEASURED_INDEX)
_IDENTITY: dict[int, np.ndarray] = {}


def _identity(n: int) -> np.ndarray:
    """np.eye(n), made once and read-only."""
    eye = _IDENTITY.get(n)
    if eye is None:
        eye = _IDENTITY[n] = np.eye(n)
        eye.setflags(write=False)
    return eye


def _with_columns(A: np.ndarray, G: np.ndarray) -> np.ndarray:
    """The Jacobian (n + k, n + k) of the state with k random walks appended (the UAV force, the payload)
    from A (n, n) and their columns G (8, k) on the 8 states' rates (uav_force_jacobian, or differences in
    the payload): they move the rates, and nothing moves them. Or of R runs: (R, n, n) and (R, 8, k).
    (The motors' block comes after, in the transition: HinfKalmanFilter._with_motor_block.)"""
    n, k = A.shape[-1], G.shape[-1]
    full = np.zeros(A.shape[:-2] + (n + k, n + k))
    full[..., :n, :n] = A
    full[..., :N_STATES, n:] = G
    return full


def _difference(f, params, name: str) -> np.ndarray:
    """df/d(params.name) by central differences, f a function of the model (Params, or BatchParams of R
    runs: then per run, the leading axis of f's result last)."""
    value = getattr(params, name)
    h = 1e-6 * value
    if isinstance(params, BatchParams):
        return (f(params._replace(**{name: value + h})) - f(params._replace(**{name: value - h}))) / (2.0 * h)
    return (f(replace(params, **{name: value + h})) - f(replace(params, **{name: value - h}))) / (2.0 * h)


def _spd_inverse(M: np.ndarray) -> tuple[np.ndarray, bool]:
    """(inverse, positive definite) of a symmetric matrix (n x n); where it is not positive definite the
    inverse is not to be used."""
    # LAPACK's Cholesky solve directly: numpy.linalg's wrappers cost more than the 8x8 work.
    _, X, info = _dposv(M, _identity(len(M)))
    return 0.5 * (X + X.T), bool(info == 0)


def _spd_inverse_batch(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """_spd_inverse of symmetric matrices (R, n, n): (inverses, positive definite (R,) bool)."""
    inverse, ok = np.empty(M.shape), np.empty(len(M), dtype=np.bool_)
    _cholesky_inverses(np.ascontiguousarray(M, dtype=float), inverse, ok)
    return inverse, ok


@numba.njit(cache=True)
def _cholesky_inverses(M, inverse, ok):
    """Each M[r]'s inverse (L L')^-1 = L^-T L^-1 from its Cholesky factor L, symmetric by construction, into
    inverse[r], and ok[r] whether M[r] is positive definite (where not: the identity). Compiled: numpy's
    batched Cholesky and inverse took 151 us for 60 runs' 8 x 8 priors here, this 55 us."""
    n = M.shape[1]
    L, W = np.empty((n, n)), np.empty((n, n))
    for r in range(M.shape[0]):
        ok[r] = True
        for j in range(n):
            s = M[r, j, j]
            for k in range(j):
                s -= L[j, k] * L[j, k]
            if not s > 0.0:  # also NaN
                ok[r] = False
                break
            L[j, j] = np.sqrt(s)
            for i in range(j + 1, n):
                t = M[r, i, j]
                for k in range(j):
                    t -= L[i, k] * L[j, k]
                L[i, j] = t / L[j, j]
        if not ok[r]:
            for i in range(n):
                for j in range(n):
                    inverse[r, i, j] = 1.0 if i == j else 0.0
            continue
        for j in range(n):  # W = L^-1, lower triangular
            W[j, j] = 1.0 / L[j, j]
            for i in range(j + 1, n):
                t = 0.0
                for k in range(j, i):
                    t -= L[i, k] * W[k, j]
                W[i, j] = t / L[i, i]
        for i in range(n):
            for j in range(i, n):
                t = 0.0
                for k in range(j, n):
                    t += W[k, i] * W[k, j]
                inverse[r, i, j] = inverse[r, j, i] = t


def _all(ok) -> bool:
    """ok is a bool (one run) or an (R,) array."""
    return ok if isinstance(ok, bool) else bool(ok.all())


def _measurement_update(x_prior, P_prior, innovation, Ct_Rinv_C, Ct_Rinv, theta_W, spd_inverse):
    """The measurement update (the module's D, K, xhat) for an innovation y - h(x-) with the
    linearisation C = dh/dx, given as C' R^-1 C and C' R^-1; once for one run (x_prior (n,), P_prior
    (n, n), innovation (k,)) and for R runs ((R, n), (R, n, n), (R, k)); spd_inverse is _spd_inverse
    or its batch form. Returns (x, P, condition held (bool or (R,)), innovation). Where the
    H-infinity condition fails, that run's update is the theta = 0 one."""
    prior_inverse, ok = spd_inverse(P_prior)
    if not _all(ok):
        # Cannot happen with Q > 0 unless the numbers are broken: say which matrix.
        msg = 'prior covariance P- is not positive definite'
        raise FilterConditionError(msg)
    info = prior_inverse + Ct_Rinv_C
    PD, ok = spd_inverse(info - theta_W)
    if not _all(ok):
        PD = np.where(np.asarray(ok)[..., None, None], PD, spd_inverse(info)[0])
    K = PD @ Ct_Rinv
    x = x_prior + (K @ innovation if innovation.ndim == 1 else (K @ innovation[..., None])[..., 0])
    return x, PD, ok, innovation


def _propagate(Ad: np.ndarray, P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """P- of the next step, Ad P Ad' + Q (symmetrised): (n, n), or (R, n, n) for R runs."""
    if P.ndim == 2:  # one run: .T is a view without the general transpose's cost
        P = Ad @ P @ Ad.T + Q
        return 0.5 * (P + P.T)
    P = Ad @ P @ np.swapaxes(Ad, -1, -2) + Q
    return 0.5 * (P + np.swapaxes(P, -1, -2))
