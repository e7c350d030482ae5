"""Each law's margins from the hover linearisation, beside the simulation's: how late a command may
act, and how slowly the motors may follow it, before the loop goes unstable.

Two views of one loop, the law's hover gain on the controller's model:

- continuous: the loop transfer at the plant input L(s) = K (sI - A)^-1 B (m x m). A common delay tau
  on every input destabilises the loop first where an eigenvalue of L(jw) crosses the unit circle
  (the characteristic loci, exact for a delay that is the same on every input): there its phase
  margin PM and crossover w give the delay margin PM / w.
- sampled, as the suite flies it: the plant's exact discretisation at Ts with a zero-order hold, the
  command acting tau after its sample (tau = d Ts + a fraction of a step: the modified z-transform),
  the law's discrete integral states, and optionally first-order motors. A law whose design model has
  the motors acts on their estimate too: the filter's model of them, the design lag fed the applied
  command (what the filter's motor states are with position sensors, whose correction of them is nil).
  The loop is stable while the spectral radius of its transition matrix is below 1; the margins are
  where it reaches 1.

Times in s, frequencies in rad/s. No ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from uav_payload_control.factory import controller_from_parameters
from uav_payload_core.config import physical_params
from uav_payload_core.layout import N_STATES, Y, Z, n_inputs
from uav_payload_core.model import equilibrium_input, hover_jacobians


@dataclass(frozen=True)
class HoverLoop:
    """A law at hover: A (8, 8), B (8, m) of its model, K_x (m, 8) on the state error and K_xi (m, 2) on
    the integral states (None: no integral action), Ts (s); with the design motors, K_a (m, m) on their
    outputs' estimate and their time constants design_time_constants_s (m,) (s; None without)."""

    A: np.ndarray
    B: np.ndarray
    K_x: np.ndarray
    K_xi: np.ndarray | None
    Ts: float
    K_a: np.ndarray | None = None
    design_time_constants_s: np.ndarray | None = None

    @property
    def m(self) -> int:
        return self.B.shape[1]


def hover_loop(values: dict[str, Any], step_m: float = 1e-6) -> HoverLoop:
    """The hover loop of the law of validated shared + controller values. The state gain is the law's own
    response: -du/dx by central differences at hover, from a reset law (exact for a fixed gain, and for
    a law that re-linearises or optimises, its gain at hover); the integral gain is the hover gain's
    columns on the integral states."""
    controller = controller_from_parameters(values)
    params, inputs = physical_params(values), values['inputs']
    u_eq = equilibrium_input(params, inputs)
    m = n_inputs(inputs)
    motors = controller.shaping.n_motors
    hover = np.zeros((1, N_STATES)), [u_eq], None

    def response(x, a) -> np.ndarray:
        controller.reset()
        u, _ = controller.compute([x], hover[0], hover[1], actuators=None if a is None else [a])
        return u[0]

    K = np.zeros((m, N_STATES + (m if motors else 0)))
    for i in range(K.shape[1]):
        z = np.zeros(K.shape[1])
        outputs = []
        for sign in (1.0, -1.0):
            z[i] = sign * step_m
            outputs.append(response(z[:N_STATES], u_eq + z[N_STATES:] if motors else None))
        K[:, i] = -(outputs[0] - outputs[1]) / (2.0 * step_m)
    controller.reset()
    integral = values.get('integral_action') and controller.hover_gain.shape[1] > N_STATES + motors
    K_xi = np.array(controller.hover_gain[:, N_STATES + motors:N_STATES + motors + 2]) if integral else None
    A, B = hover_jacobians(params, inputs)
    return HoverLoop(A, B, K[:, :N_STATES], K_xi, values['Ts'], K[:, N_STATES:] if motors else None,
                     controller.shaping.motor_time_constants_s)


def _with_motors(A: np.ndarray, B: np.ndarray, time_constant_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The plant with first-order motors of time constant T on every input: state [x; a], a' = (u - a) / T."""
    if time_constant_s <= 0.0:
        return A, B
    n, m = B.shape
    A_m = np.zeros((n + m, n + m))
    A_m[:n, :n], A_m[:n, n:] = A, B
    A_m[n:, n:] = -np.eye(m) / time_constant_s
    B_m = np.vstack([np.zeros((n, m)), np.eye(m) / time_constant_s])
    return A_m, B_m


def _held(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(e^{Ah}, the integral of e^{As} ds B over [0, h]): an input held for h s."""
    n, m = B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = A, B
    E = scipy.linalg.expm(block * h)
    return E[:n, :n], E[:n, n:]


def sampled_loop(loop: HoverLoop, delay_s: float = 0.0, time_constant_s: float = 0.0) -> np.ndarray:
    """The transition matrix of the sampled closed loop: plant (and motors), integral states, and the
    d + 1 last inputs a delay of d Ts + a fraction needs."""
    A, B = _with_motors(loop.A, loop.B, time_constant_s)
    n, m, Ts = A.shape[0], loop.m, loop.Ts
    d = int(math.floor(delay_s / Ts + 1e-12))
    fraction = delay_s - d * Ts  # the older command acts over the first `fraction` s of each step
    Phi_late, gamma_late = _held(A, B, Ts - fraction)  # the newer command over the rest of the step
    Phi_early, gamma_early = _held(A, B, fraction)
    Phi = Phi_early @ Phi_late
    gamma_old = Phi_late @ gamma_early
    n_xi = 0 if loop.K_xi is None else 2
    n_a = 0 if loop.K_a is None else m
    size = n + n_xi + n_a + (d + 1) * m
    # u_k = F z_k, z = [x (n), xi (n_xi), the filter's motors (n_a), u_{k-1}, ..., u_{k-d-1}]
    F = np.zeros((m, size))
    F[:, :loop.K_x.shape[1]] = -loop.K_x  # the law sees the plant's states and its own model of the motors
    if n_xi:
        F[:, n:n + n_xi] = -loop.K_xi
    motors = n + n_xi
    if n_a:
        F[:, motors:motors + n_a] = -loop.K_a
    past = motors + n_a

    def u_lag(j: int) -> np.ndarray:
        """The row map of u_{k-j} (j = 0: this step's)."""
        if j == 0:
            return F
        row = np.zeros((m, size))
        row[:, past + (j - 1) * m:past + j * m] = np.eye(m)
        return row

    M = np.zeros((size, size))
    M[:n, :n] = Phi
    M[:n] += gamma_late @ u_lag(d) + gamma_old @ u_lag(d + 1)
    if n_xi:
        M[n:n + 2, n:n + 2] = np.eye(2)
        M[n, Y] += Ts
        M[n + 1, Z] += Ts
    if n_a:  # the filter's motors: the design lag, fed the command the plant applies over the step
        decay = np.exp(-Ts / loop.design_time_constants_s)
        M[motors:motors + n_a] = (1.0 - decay)[:, None] * u_lag(d)
        M[motors:motors + n_a, motors:motors + n_a] += np.diag(decay)
    M[past:past + m] = F  # u_k becomes u_{(k+1)-1}
    for j in range(1, d + 1):
        M[past + j * m:past + (j + 1) * m] = u_lag(j)
    return M


def spectral_radius(loop: HoverLoop, delay_s: float = 0.0, time_constant_s: float = 0.0) -> float:
    """The sampled loop's spectral radius (< 1: stable)."""
    return float(np.max(np.abs(np.linalg.eigvals(sampled_loop(loop, delay_s, time_constant_s)))))


def _first_unstable(radius, high: float, coarse: float, resolution: float) -> float:
    """The smallest value in [0, high] where radius(value) >= 1, to resolution (high if none)."""
    if radius(0.0) >= 1.0:
        return 0.0
    value = 0.0
    while value < high:
        nxt = min(high, value + coarse)
        if radius(nxt) >= 1.0:
            lo, hi = value, nxt
            while hi - lo > resolution:
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if radius(mid) >= 1.0 else (mid, hi)
            return hi
        value = nxt
    return high


def sampled_delay_margin(loop: HoverLoop, time_constant_s: float = 0.0, high_s: float = 0.2) -> float:
    """The largest command delay (s) the sampled loop stays stable at, to 0.05 ms (high_s if beyond)."""
    return _first_unstable(lambda tau: spectral_radius(loop, tau, time_constant_s), high_s, 5e-4, 5e-5)


def sampled_lag_margin(loop: HoverLoop, delay_s: float = 0.0, high_s: float = 0.15) -> float:
    """The largest motor time constant (s, the same on every input) the sampled loop stays stable at."""
    return _first_unstable(lambda T: spectral_radius(loop, delay_s, T), high_s, 1e-3, 5e-5)


def matched_lag_margin(values: dict[str, Any], delay_s: float = 0.0, high_s: float = 0.15) -> float:
    """The largest motor time constant (s, every input alike) up to which the law designed for that lag
    (design_*_time_constant_s, and the filter's, equal to the plant's) keeps the sampled loop stable; to
    0.5 ms (high_s if beyond)."""

    def radius(T: float) -> float:
        designed = dict(values, design_lift_time_constant_s=T, design_torque_time_constant_s=T)
        return spectral_radius(hover_loop(designed), delay_s, T)

    return _first_unstable(radius, high_s, 5e-3, 5e-4)


@dataclass(frozen=True)
class Crossing:
    """Where an eigenvalue of L(jw) crosses the unit circle: w (rad/s), its phase margin (rad), PM / w (s)."""

    crossover_rad_s: float
    phase_margin_rad: float
    delay_margin_s: float


def loop_transfer(loop: HoverLoop, w: np.ndarray) -> np.ndarray:
    """L(jw) = K (jw I - A)^-1 B at the plant input, (len(w), m, m); with the integral states appended
    to the plant (xi' = (y, z))."""
    A, B, K = loop.A, loop.B, loop.K_x
    if loop.K_xi is not None:
        n = A.shape[0]
        A = np.block([[A, np.zeros((n, 2))], [np.zeros((2, n + 2))]])
        A[n, Y] = A[n + 1, Z] = 1.0
        B = np.vstack([B, np.zeros((2, loop.m))])
        K = np.hstack([K, loop.K_xi])
    eye = np.eye(A.shape[0])
    return np.array([K @ np.linalg.solve(1j * wk * eye - A, B) for wk in w])


def continuous_crossings(loop: HoverLoop, w_low: float = 1e-2, w_high: float = 1e4,
                         points: int = 4000) -> list[Crossing]:
    """Every crossing of the unit circle by an eigenvalue of L(jw), lowest frequency first."""
    w = np.logspace(math.log10(w_low), math.log10(w_high), points)
    loci = np.sort(np.abs(np.linalg.eigvals(loop_transfer(loop, w))), axis=1)  # magnitudes, each curve continuous
    crossings = []
    for i in range(loop.m):
        g = np.log(loci[:, i])
        for k in np.flatnonzero(np.sign(g[:-1]) != np.sign(g[1:])):
            lo, hi = w[k], w[k + 1]
            for _ in range(60):  # bisection on the sorted magnitude's log
                mid = math.sqrt(lo * hi)
                mag = np.sort(np.abs(np.linalg.eigvals(loop_transfer(loop, np.array([mid]))[0])))[i]
                lo, hi = (mid, hi) if np.sign(math.log(mag)) == np.sign(g[k]) else (lo, mid)
            wc = math.sqrt(lo * hi)
            eigenvalues = np.linalg.eigvals(loop_transfer(loop, np.array([wc]))[0])
            lam = eigenvalues[np.argmin(np.abs(np.abs(eigenvalues) - 1.0))]
            pm = (math.pi + math.atan2(lam.imag, lam.real)) % (2.0 * math.pi)
            crossings.append(Crossing(wc, pm, pm / wc))
    return sorted(crossings, key=lambda c: c.crossover_rad_s)


def continuous_delay_margin(loop: HoverLoop) -> float:
    """The smallest delay margin (s) over the crossings (inf if L never crosses the unit circle)."""
    crossings = continuous_crossings(loop)
    return min((c.delay_margin_s for c in crossings), default=math.inf)
