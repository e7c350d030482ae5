"""Planar UAV with a payload on a rigid link: dynamics, Jacobians, integration.

Derived from the Euler-Lagrange equations of Rigatos (2021), its eq. 1, not from its
matrix form, which has the wrong (3,3) inertia entry (docs/model.md).
Units: SI. State layout: uav_payload_core.layout. Two input conventions:

- ``physical``: u = [f, tau], lift force f (N) along the body axis, roll torque tau (N m);
  the force on the UAV is (Fy, Fz) = (-f sin phi, f cos phi).
- ``virtual`` (the paper's eq. 11): u = [v1, v2, tau], (Fy, Fz) = (v1, v2 + (M+m) g)
  applied in the world frame whatever the roll angle.

External loads (Loads) act over a step: a world-frame force on the UAV, one on the payload, and
quadratic air drag on the payload.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, NamedTuple

import numpy as np

from .checks import as_vector, nonnegative_scalar, positive_scalar
from .layout import N_STATES, PHYSICAL, VIRTUAL, n_inputs


@dataclass(frozen=True)
class Params:
    """Physical parameters: UAV mass M (kg), payload mass m (kg), link length l (m),
    roll inertia J (kg m^2), gravity g (m/s^2)."""

    M: float
    m: float
    l: float  # noqa: E741 - the paper's name
    J: float
    g: float = 9.81

    def __post_init__(self) -> None:
        for field in fields(self):
            object.__setattr__(self, field.name, positive_scalar(f'Params.{field.name}', getattr(self, field.name)))

    @property
    def total_mass(self) -> float:
        """M + m in kg."""
        return self.M + self.m

    @property
    def hover_force_n(self) -> float:
        """Lift force that holds the system at rest, (M + m) g in N."""
        return (self.M + self.m) * self.g

    @property
    def pendulum_frequency_rad_s(self) -> float:
        """Payload swing frequency at hover with the UAV free (rad/s): sqrt((M+m) g / (M l))."""
        return math.sqrt(self.g * (self.M + self.m) / (self.M * self.l))


class Loads(NamedTuple):
    """External loads held over a step, world frame: the force on the UAV (N), the force on the
    payload (N), and the payload's quadratic drag coefficient k (N s^2/m^2, F = -k |v| v in still air).
    Floats (one run) or (R,) arrays (R runs side by side)."""

    uav_y_n: Any = 0.0
    uav_z_n: Any = 0.0
    payload_y_n: Any = 0.0
    payload_z_n: Any = 0.0
    payload_drag_n_s2_m2: Any = 0.0


NO_LOADS = Loads()


def check_loads(loads: Loads) -> Loads:
    """Loads of floats, each finite and the drag >= 0; ValueError naming the field otherwise."""
    if not isinstance(loads, Loads):
        msg = f'loads must be a Loads, got {type(loads).__name__}'
        raise ValueError(msg)
    for name, value in zip(Loads._fields, loads):
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            msg = f'loads.{name} must be a finite float, got {value!r}'
            raise ValueError(msg)
    nonnegative_scalar('loads.payload_drag_n_s2_m2', loads.payload_drag_n_s2_m2)
    return Loads(*(float(v) for v in loads))


def check_inputs(inputs: str) -> str:
    """Return inputs if it names an input convention, else raise ValueError."""
    n_inputs(inputs)
    return inputs


def equilibrium_input(params: Params, inputs: str = PHYSICAL) -> np.ndarray:
    """The input that holds the system at rest at any position (physical: hover thrust)."""
    if check_inputs(inputs) == PHYSICAL:
        return np.array([params.hover_force_n, 0.0])
    return np.zeros(3)


def world_force(u, x_phi: float, params: Params, inputs: str, sin=math.sin, cos=math.cos):
    """(Fy, Fz, tau): the force on the UAV in the world frame (N) and the roll torque (N m).
    sin, cos: math's for floats, or a symbolic library's (CasADi) for the same equations."""
    if inputs == PHYSICAL:
        f = u[0]
        return -f * sin(x_phi), f * cos(x_phi), u[1]
    return u[0], u[1] + params.hover_force_n, u[2]


def _accelerations(x, fy: float, fz: float, tau: float, p: Params, sin=math.sin, cos=math.cos,
                   py: float = 0.0, pz: float = 0.0):
    """(yddot, zddot, thetaddot, phiddot) for a world force (fy, fz) on the UAV and (py, pz) on the payload."""
    s = sin(x[4])
    c = cos(x[4])
    thd = x[5]
    M, m, l = p.M, p.m, p.l
    sigma = fy * c + fz * s  # thrust component perpendicular to the link
    nu = fz * c - fy * s  # component along the link, payload towards UAV
    # the payload force along the link (away from the UAV) pulls both bodies; across it, it swings the link
    radial = (nu - (py * s - pz * c) - m * l * thd * thd) / (M + m)
    sigma_M = sigma / M
    return (
        sigma_M * c - radial * s,
        sigma_M * s + radial * c - p.g,
        ((py * c + pz * s) / m - sigma_M) / l,
        tau / p.J,
    )


def payload_position(x, p: Params, sin=math.sin, cos=math.cos) -> tuple[float, float]:
    """World position (m) of the payload: l along the link from the UAV, (y + l sin theta, z - l cos theta)."""
    return x[0] + p.l * sin(x[4]), x[2] - p.l * cos(x[4])


def payload_velocity(x, p: Params, sin=math.sin, cos=math.cos) -> tuple[float, float]:
    """World velocity (m/s) of the payload at (y + l sin theta, z - l cos theta)."""
    return x[1] + p.l * x[5] * cos(x[4]), x[3] + p.l * x[5] * sin(x[4])


def _derivative(x, u, p: Params, inputs: str, loads: Loads, sin=math.sin, cos=math.cos) -> list:
    fy, fz, tau = world_force(u, x[6], p, inputs, sin, cos)
    py, pz, drag = loads.payload_y_n, loads.payload_z_n, loads.payload_drag_n_s2_m2
    if drag:
        # quadratic drag on the payload in still air: F = -k |v| v
        vy, vz = payload_velocity(x, p)
        k = drag * math.sqrt(vy * vy + vz * vz)  # as state_derivative_batch: the same bits
        py, pz = py - k * vy, pz - k * vz
    a_y, a_z, a_th, a_phi = _accelerations(x, fy + loads.uav_y_n, fz + loads.uav_z_n, tau, p, sin, cos, py, pz)
    return [x[1], a_y, x[3], a_z, x[5], a_th, x[7], a_phi]


def symbolic_derivative(x, u, params: Params, inputs: str, sin, cos) -> list:
    """dx/dt of symbolic x (8 entries) and u, with the given sin and cos: the same equations as
    state_derivative, for optimisers such as CasADi (nonlinear MPC)."""
    return _derivative(x, u, params, check_inputs(inputs), NO_LOADS, sin, cos)


def state_derivative(x, u, params: Params, inputs: str = PHYSICAL, loads: Loads = NO_LOADS) -> np.ndarray:
    """dx/dt, shape (8,), at state x (8,) and input u (2,) physical or (3,) virtual, under loads."""
    check_inputs(inputs)
    xv = as_vector('x', x, N_STATES)
    uv = as_vector('u', u, n_inputs(inputs))
    return np.array(_derivative(xv.tolist(), uv.tolist(), params, inputs, check_loads(loads)))


def jacobians(x, u, params: Params, inputs: str = PHYSICAL) -> tuple[np.ndarray, np.ndarray]:
    """A = df/dx (8x8) and B = df/du (8x2 physical, 8x3 virtual) at (x, u), no disturbance."""
    check_inputs(inputs)
    xv = as_vector('x', x, N_STATES)
    uv = as_vector('u', u, n_inputs(inputs))
    return jacobians_unchecked(xv.tolist(), uv.tolist(), params, inputs)


#: (row, column) of each value _jacobian_entries gives, per input convention: A, then B.
_A_ENTRIES = ((0, 1), (2, 3), (4, 5), (6, 7), (1, 4), (1, 5), (3, 4), (3, 5), (5, 4))
_JACOBIAN_ENTRIES = {
    PHYSICAL: (_A_ENTRIES + ((1, 6), (3, 6), (5, 6)), ((1, 0), (3, 0), (5, 0), (7, 1))),
    VIRTUAL: (_A_ENTRIES, ((1, 0), (1, 1), (3, 0), (3, 1), (5, 0), (5, 1), (7, 2))),
}
_JACOBIAN_FLAT = {inputs: (np.array([r * N_STATES + c for r, c in a]), np.array([r * n_inputs(inputs) + c for r, c in b]))
                  for inputs, (a, b) in _JACOBIAN_ENTRIES.items()}


def _jacobian_entries(x, u, p: Params, inputs: str, sin, cos, uav_y_n=0.0, uav_z_n=0.0) -> tuple[tuple, tuple]:
    """The nonzero entries of A and B (in _JACOBIAN_ENTRIES order) at (x, u) with the world force
    (uav_y_n, uav_z_n) on the UAV besides the input's: floats, or arrays of runs side by side with
    sin, cos from numpy."""
    th, thd, phi = x[4], x[5], x[6]
    s, c = sin(th), cos(th)
    M, m, l = p.M, p.m, p.l
    mt = M + m
    fy, fz, _ = world_force(u, phi, p, inputs, sin, cos)
    # the rotation of the thrust (the phi column) sees the thrust alone; the link's angle sees every force
    sigma_thrust = fy * c + fz * s
    nu_thrust = fz * c - fy * s
    sigma = sigma_thrust + uav_y_n * c + uav_z_n * s
    nu = nu_thrust + uav_z_n * c - uav_y_n * s
    a = (1.0, 1.0, 1.0, 1.0,
         m * (nu * c - sigma * s) / (M * mt) + m * l * thd * thd * c / mt,
         2.0 * m * l * thd * s / mt,
         m * (nu * s + sigma * c) / (M * mt) + m * l * thd * thd * s / mt,
         -2.0 * m * l * thd * c / mt,
         -nu / (M * l))
    if inputs == PHYSICAL:
        a += (-nu_thrust * c / M - sigma_thrust * s / mt, -nu_thrust * s / M + sigma_thrust * c / mt,
              nu_thrust / (M * l))
        sd, cd = sin(th - phi), cos(th - phi)
        b = (sd * c / M - cd * s / mt, sd * s / M + cd * c / mt, -sd / (M * l), 1.0 / p.J)
    else:
        b = _uav_force_entries(s, c, p) + (1.0 / p.J,)
    return a, b


#: (row, column) of each value _uav_force_entries gives: d(ydot, zdot, thetadot)/d(force on the UAV y, z)
_UAV_FORCE_ENTRIES = ((1, 0), (1, 1), (3, 0), (3, 1), (5, 0), (5, 1))
_UAV_FORCE_FLAT = np.array([r * 2 + c for r, c in _UAV_FORCE_ENTRIES])


def _uav_force_entries(s, c, p: Params) -> tuple:
    """The nonzero entries of d(dx/dt)/d(world force on the UAV) at sin, cos of theta (floats or arrays)."""
    M, m, l = p.M, p.m, p.l
    mt = M + m
    return ((M + m * c * c) / (M * mt), m * s * c / (M * mt), m * s * c / (M * mt), (M + m * s * s) / (M * mt),
            -c / (M * l), -s / (M * l))


def uav_force_jacobian(x, params: Params) -> np.ndarray:
    """d(dx/dt)/d(Fy, Fz) (8x2, 1/kg and 1/(kg m)): how a world force on the UAV (a wind, N) moves the
    state's rates at x (8,). It does not depend on the input or on the force."""
    return uav_force_jacobian_unchecked(float(as_vector('x', x, N_STATES)[4]), params)


def uav_force_jacobian_unchecked(theta: float, p: Params) -> np.ndarray:
    """uav_force_jacobian at the link angle theta (a float), without checks: the filter's step."""
    G = np.zeros(N_STATES * 2)
    G[_UAV_FORCE_FLAT] = _uav_force_entries(math.sin(theta), math.cos(theta), p)
    return G.reshape(N_STATES, 2)


def uav_force_jacobian_batch(theta: np.ndarray, p) -> np.ndarray:
    """uav_force_jacobian of many runs at once from their link angles theta (R,): (R, 8, 2). Unchecked."""
    G = np.zeros((len(theta), N_STATES * 2))
    for column, value in zip(_UAV_FORCE_FLAT, _uav_force_entries(np.sin(theta), np.cos(theta), p)):
        G[:, column] = value
    return G.reshape(len(theta), N_STATES, 2)


def jacobians_unchecked(x, u, p: Params, inputs: str, uav_y_n: float = 0.0,
                        uav_z_n: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """jacobians() without input checks, for the control loop; x, u are float sequences; (uav_y_n,
    uav_z_n) a world force on the UAV (N) besides the input's (Loads' uav_y_n, uav_z_n)."""
    a, b = _jacobian_entries(x, u, p, inputs, math.sin, math.cos, uav_y_n, uav_z_n)
    a_index, b_index = _JACOBIAN_FLAT[inputs]
    A = np.zeros(N_STATES * N_STATES)
    A[a_index] = a
    B = np.zeros(N_STATES * n_inputs(inputs))
    B[b_index] = b
    return A.reshape(N_STATES, N_STATES), B.reshape(N_STATES, -1)


def hover_jacobians(params: Params, inputs: str = PHYSICAL) -> tuple[np.ndarray, np.ndarray]:
    """A (8x8), B (8 x n_inputs) of the model at rest with the equilibrium input."""
    return jacobians_unchecked([0.0] * N_STATES, equilibrium_input(params, inputs).tolist(), params, check_inputs(inputs))


def jacobians_batch(x: np.ndarray, u: np.ndarray, p: Params, inputs: str, uav_y_n=0.0,
                    uav_z_n=0.0) -> tuple[np.ndarray, np.ndarray]:
    """The Jacobians of many runs at once: x (8, R), u (m, R), the force on the UAV (R,) or floats ->
    A (R, 8, 8), B (R, 8, m). Unchecked."""
    a, b = _jacobian_entries(x, u, p, inputs, np.sin, np.cos, uav_y_n, uav_z_n)
    a_index, b_index = _JACOBIAN_FLAT[inputs]
    runs = x.shape[1]
    A = np.zeros((runs, N_STATES * N_STATES))
    for column, value in zip(a_index, a):  # entry by entry: a third quicker than stacking them broadcast
        A[:, column] = value
    B = np.zeros((runs, N_STATES * n_inputs(inputs)))
    for column, value in zip(b_index, b):
        B[:, column] = value
    return A.reshape(runs, N_STATES, N_STATES), B.reshape(runs, N_STATES, -1)


def step(x, u, params: Params, dt: float, inputs: str = PHYSICAL, substeps: int = 1,
         loads: Loads = NO_LOADS) -> np.ndarray:
    """Advance x by dt (s) with u and the loads held constant: fixed-step RK4 in substeps."""
    check_inputs(inputs)
    xv = as_vector('x', x, N_STATES)
    uv = as_vector('u', u, n_inputs(inputs))
    if not (math.isfinite(dt) and dt > 0.0):
        msg = f'dt must be finite and > 0, got {dt}'
        raise ValueError(msg)
    if int(substeps) != substeps or substeps < 1:
        msg = f'substeps must be a whole number >= 1, got {substeps}'
        raise ValueError(msg)
    return np.array(rk4_unchecked(xv.tolist(), uv.tolist(), params, dt, inputs, int(substeps), check_loads(loads)))


def rk4_unchecked(x, u, p: Params, dt: float, inputs: str, substeps: int, loads: Loads = NO_LOADS) -> list[float]:
    """RK4 on float lists, for the simulation loop; loads of floats."""
    h = dt / substeps
    for _ in range(substeps):
        x = rk4_step_floats(lambda x_: _derivative(x_, u, p, inputs, loads), x, h)
    return x


def rk4_step_floats(f, x: list, h: float) -> list[float]:
    """rk4_step on a list of floats (one run at float speed)."""
    half, sixth = 0.5 * h, h / 6.0
    k1 = f(x)
    k2 = f([a + half * b for a, b in zip(x, k1)])
    k3 = f([a + half * b for a, b in zip(x, k2)])
    k4 = f([a + h * b for a, b in zip(x, k3)])
    return [a + sixth * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]


class BatchParams(NamedTuple):
    """Physical parameters of many runs side by side: M, m, l, J arrays (R,), g a float. For
    state_derivative_batch and rk4_batch; the same attribute names as Params."""

    M: np.ndarray
    m: np.ndarray
    l: np.ndarray  # noqa: E741 - the paper's name
    J: np.ndarray
    g: float

    @property
    def hover_force_n(self) -> np.ndarray:
        return (self.M + self.m) * self.g

    def run(self, r: int) -> Params:
        """Run r's Params."""
        return Params(float(self.M[r]), float(self.m[r]), float(self.l[r]), float(self.J[r]), self.g)


def state_derivative_batch(x: np.ndarray, u: np.ndarray, p, inputs: str, loads: Loads = NO_LOADS) -> np.ndarray:
    """dx/dt of many runs at once, by the same equations as state_derivative: x (8, R), u (m, R),
    p a Params (one model) or BatchParams (one per run), loads of floats or (R,) arrays. Unchecked."""
    fy, fz, tau = world_force(u, x[6], p, inputs, np.sin, np.cos)
    py, pz = loads.payload_y_n, loads.payload_z_n
    if np.any(loads.payload_drag_n_s2_m2):  # the drag's terms cost a fifth of the derivative: skipped at 0
        vy, vz = payload_velocity(x, p, np.sin, np.cos)
        k = loads.payload_drag_n_s2_m2 * np.sqrt(vy * vy + vz * vz)
        py, pz = py - k * vy, pz - k * vz
    xdot = np.empty(np.shape(x))
    xdot[0::2] = x[1::2]
    xdot[1::2] = _accelerations(x, fy + loads.uav_y_n, fz + loads.uav_z_n, tau, p, np.sin, np.cos, py, pz)
    return xdot


def rk4_batch(x: np.ndarray, u: np.ndarray, p, dt: float, inputs: str, substeps: int,
              loads: Loads = NO_LOADS) -> np.ndarray:
    """rk4_unchecked for many runs at once (x (8, R)), by state_derivative_batch."""
    h = dt / substeps
    for _ in range(substeps):
        x = rk4_step(lambda x_: state_derivative_batch(x_, u, p, inputs, loads), x, h)
    return x


def rk4_step(f, x: np.ndarray, h):
    """One classical Runge-Kutta step of dx/dt = f(x) over h (a float, or (R,) for runs side by side)."""
    k1 = f(x)
    k2 = f(x + 0.5 * h * k1)
    k3 = f(x + 0.5 * h * k2)
    k4 = f(x + h * k3)
    return x + h / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)


def energy(x, params: Params) -> float:
    """Total mechanical energy (J): kinetic of UAV, payload and roll, plus potential."""
    xv = as_vector('x', x, N_STATES)
    yd, zd, th, thd, phid = xv[1], xv[3], xv[4], xv[5], xv[7]
    p = params
    kinetic = (
        0.5 * p.total_mass * (yd * yd + zd * zd)
        + p.m * p.l * thd * (yd * math.cos(th) + zd * math.sin(th))
        + 0.5 * p.m * p.l * p.l * thd * thd
        + 0.5 * p.J * phid * phid
    )
    potential = p.total_mass * p.g * xv[2] - p.m * p.g * p.l * math.cos(th)
    return float(kinetic + potential)


def mass_matrix(theta: float, params: Params) -> np.ndarray:
    """The 3x3 inertia matrix of (y, z, theta) from the Lagrangian (for tests and docs)."""
    s, c = math.sin(theta), math.cos(theta)
    p = params
    return np.array(
        [
            [p.total_mass, 0.0, p.m * p.l * c],
            [0.0, p.total_mass, p.m * p.l * s],
            [p.m * p.l * c, p.m * p.l * s, p.m * p.l * p.l],
        ]
    )


__all__ = [
    'PHYSICAL',
    'VIRTUAL',
    'Params',
    'energy',
    'equilibrium_input',
    'jacobians',
    'mass_matrix',
    'state_derivative',
    'step',
]
