"""The field's cascaded baselines, on one attitude loop (docs/baselines.md derives them):

- ``geometric``: a planar form of the geometric controller for a quadrotor with a cable-suspended
  load (Sreenath, Lee and Kumar, CDC 2013): the payload's position loop asks for a force A on the
  system, which sets the link's desired direction; the link's loop asks for the force across the link
  that turns it there; their sum is the force the UAV must make, which sets its roll and thrust; the
  attitude loop gives the torque. Feedforward: the reference's own payload acceleration (the flat
  map's, through the model at (x_d, u_d)).
- ``swing_damper``: the practitioner's: a PD on the UAV's position treating the payload as mass, its
  horizontal velocity target corrected by the payload's velocity relative to the vehicle times a gain
  (ArduPilot's copter-slung-payload script), on the same attitude loop.

Gains are bandwidths (rad/s) and damping ratios of second-order loops, the loops separated in time
scale (position slowest, attitude fastest). Both clamp the position error (position_error_clamp_m)
and saturate as every law does (ErrorShaping, without integral states).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from uav_payload_core.config import physical_params
from uav_payload_core.layout import PHI, PHIDOT, PHYSICAL, THETA, THETADOT, Y, YDOT, Z, ZDOT
from uav_payload_core.model import NO_LOADS, Params, _derivative, check_inputs, equilibrium_input
from uav_payload_core.ops import SCALAR

from .base import EachRun, Law
from .shaping import ErrorShaping


class Gains:
    """Second-order loop gains: (k_p, k_d) = (w^2, 2 zeta w) of bandwidth w (rad/s) and damping zeta."""

    def __init__(self, bandwidth_rad_s: float, damping: float) -> None:
        if not (math.isfinite(bandwidth_rad_s) and bandwidth_rad_s > 0 and math.isfinite(damping) and damping > 0):
            msg = f'a loop needs a bandwidth and a damping > 0, got {bandwidth_rad_s} and {damping}'
            raise ValueError(msg)
        self.kp, self.kd = bandwidth_rad_s ** 2, 2.0 * damping * bandwidth_rad_s


class AttitudeLoop:
    """A world force (Fy, Fz) (N) on the UAV to the input: the roll that points the thrust along it,
    phi_c = atan2(-Fy, Fz), reached by tau = J (k_p (phi_c - phi) - k_d phidot); physical: the thrust
    f = F . b3 on the current body axis; virtual: (Fy, Fz - (M + m) g, tau)."""

    def __init__(self, params: Params, inputs: str, gains: Gains) -> None:
        self.params, self.inputs, self.gains = params, check_inputs(inputs), gains

    def input(self, force_y: float, force_z: float, x) -> list[float]:
        p, g = self.params, self.gains
        phi = x[PHI]
        phi_c = math.atan2(-force_y, force_z)
        tau = p.J * (g.kp * _wrap(phi_c - phi) - g.kd * x[PHIDOT])
        if self.inputs == PHYSICAL:
            return [-force_y * math.sin(phi) + force_z * math.cos(phi), tau]
        return [force_y, force_z - p.hover_force_n, tau]


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _accelerations(x_d, u_d, params: Params, inputs: str) -> tuple[float, float, float]:
    """The reference's (yddot, zddot, thetaddot): the model at (x_d, u_d), the flat map's feedforward."""
    xdot = _derivative(list(x_d), list(u_d), params, inputs, NO_LOADS)
    return xdot[YDOT], xdot[ZDOT], xdot[THETADOT]


class _Cascade(EachRun):
    """What both baselines share: the model, the shaping (clamp and saturation), the attitude loop; R runs
    side by side, stepped one after another (nothing is remembered from step to step)."""

    kind = ''

    def __init__(self, params: Params, inputs: str, shaping: ErrorShaping, attitude: Gains, runs: int = 1) -> None:
        self._start_counts(runs)
        self.params = params
        self.inputs = check_inputs(inputs)
        self.shaping = shaping
        self.attitude = AttitudeLoop(params, inputs, attitude)
        self.u_ref = equilibrium_input(params, inputs)

    @staticmethod
    def _attitude_gains(values: dict[str, Any]) -> Gains:
        return Gains(values['attitude_bandwidth_rad_s'], values['attitude_damping'])

    def reset(self) -> None:
        """Nothing is remembered from step to step."""

    def _clamped(self, e_y: float, e_z: float) -> tuple[float, float]:
        e_y, e_z, _ = self.shaping.clamp_columns(e_y, e_z, SCALAR)
        return e_y, e_z

    def _finish(self, force_y: float, force_z: float, x, t0: float):
        """EachRun._step's answer for the world force (force_y, force_z) (N) the outer loops want."""
        u, saturated = self.shaping.saturate(np.array(self.attitude.input(force_y, force_z, x)))
        return u, True, '', time.perf_counter() - t0, saturated


class GeometricController(_Cascade):
    """The payload's position, the link's direction, the attitude, the torque (module docstring).

    position, link, attitude: Gains of the three loops."""

    kind = 'geometric'

    def __init__(self, params: Params, inputs: str, shaping: ErrorShaping, position: Gains, link: Gains,
                 attitude: Gains, runs: int = 1) -> None:
        super().__init__(params, inputs, shaping, attitude, runs)
        self.position, self.link = position, link

    @classmethod
    def from_parameters(cls, values: dict[str, Any], runs: int = 1, *, newton: bool = True) -> GeometricController:
        params = physical_params(values)
        return cls(params, values['inputs'], ErrorShaping.from_parameters(values, params, augmented=False),
                   Gains(values['position_bandwidth_rad_s'], values['position_damping']),
                   Gains(values['link_bandwidth_rad_s'], values['link_damping']), cls._attitude_gains(values), runs)

    def configure(self, values: dict[str, Any]) -> None:
        new = GeometricController.from_parameters(values)  # ValueError: unchanged
        self.shaping, self.position, self.link, self.attitude = new.shaping, new.position, new.link, new.attitude

    def describe(self) -> str:
        return (f'geometric payload controller (payload, link, attitude loops at '
                f'{math.sqrt(self.position.kp):g}, {math.sqrt(self.link.kp):g}, '
                f'{math.sqrt(self.attitude.gains.kp):g} rad/s)')

    def _step(self, run: int, xv: np.ndarray, xd: np.ndarray, ud: np.ndarray, preview):
        """The input for xv (8,) towards xd (8,) with the reference's feedforward ud."""
        t0 = time.perf_counter()
        p = self.params
        x, r = xv.tolist(), xd.tolist()
        s, c = math.sin(x[THETA]), math.cos(x[THETA])
        sd, cd = math.sin(r[THETA]), math.cos(r[THETA])
        # the payload: where it is and where the reference has it, with the reference's acceleration
        e_y, e_z = self._clamped(x[Y] + p.l * s - (r[Y] + p.l * sd), x[Z] - p.l * c - (r[Z] - p.l * cd))
        ev_y = x[YDOT] + p.l * x[THETADOT] * c - (r[YDOT] + p.l * r[THETADOT] * cd)
        ev_z = x[ZDOT] + p.l * x[THETADOT] * s - (r[ZDOT] + p.l * r[THETADOT] * sd)
        ydd, zdd, thdd = _accelerations(r, ud.tolist(), p, self.inputs)
        a_y = ydd + p.l * (cd * thdd - sd * r[THETADOT] ** 2)
        a_z = zdd + p.l * (sd * thdd + cd * r[THETADOT] ** 2)
        total = p.M + p.m
        k = self.position
        # the force the system needs (A), with the centripetal term of the UAV about the payload
        A_y = -total * (k.kp * e_y + k.kd * ev_y) + total * a_y + p.M * p.l * x[THETADOT] ** 2 * s
        A_z = -total * (k.kp * e_z + k.kd * ev_z) + total * (a_z + p.g) - p.M * p.l * x[THETADOT] ** 2 * c
        # the link (from the UAV to the payload, (sin theta, -cos theta)) should point along -A
        theta_c = math.atan2(-A_y, A_z)
        # the part of A along the link, and the force across it that turns the link to theta_c
        q_y, q_z = s, -c
        along = A_y * q_y + A_z * q_z
        g = self.link
        across = p.M * p.l * (g.kp * _wrap(x[THETA] - theta_c) + g.kd * x[THETADOT])
        force_y = along * q_y + across * c
        force_z = along * q_z + across * s
        return self._finish(force_y, force_z, x, t0)


class SwingDamperController(_Cascade):
    """A PD on the UAV's position with the payload as mass, its horizontal velocity target corrected by
    swing_gain times the payload's horizontal velocity relative to the vehicle (module docstring)."""

    kind = 'swing_damper'

    def __init__(self, params: Params, inputs: str, shaping: ErrorShaping, position: Gains, swing_gain: float,
                 attitude: Gains, runs: int = 1) -> None:
        if not (math.isfinite(swing_gain) and swing_gain >= 0):
            msg = f'swing_gain must be finite and >= 0, got {swing_gain}'
            raise ValueError(msg)
        super().__init__(params, inputs, shaping, attitude, runs)
        self.position, self.swing_gain = position, float(swing_gain)

    @classmethod
    def from_parameters(cls, values: dict[str, Any], runs: int = 1, *, newton: bool = True) -> SwingDamperController:
        params = physical_params(values)
        return cls(params, values['inputs'], ErrorShaping.from_parameters(values, params, augmented=False),
                   Gains(values['position_bandwidth_rad_s'], values['position_damping']),
                   values['swing_damping_gain'], cls._attitude_gains(values), runs)

    def configure(self, values: dict[str, Any]) -> None:
        new = SwingDamperController.from_parameters(values)  # ValueError: unchanged
        self.shaping, self.position, self.swing_gain, self.attitude = (new.shaping, new.position, new.swing_gain,
                                                                       new.attitude)

    def describe(self) -> str:
        return (f'swing damper (position loop {math.sqrt(self.position.kp):g} rad/s, swing gain '
                f'{self.swing_gain:g}, attitude loop {math.sqrt(self.attitude.gains.kp):g} rad/s)')

    def _step(self, run: int, xv: np.ndarray, xd: np.ndarray, ud: np.ndarray, preview):
        """The input for xv (8,) towards xd (8,) with the reference's feedforward ud."""
        t0 = time.perf_counter()
        p = self.params
        x, r = xv.tolist(), xd.tolist()
        e_y, e_z = self._clamped(x[Y] - r[Y], x[Z] - r[Z])
        ydd, zdd, _ = _accelerations(r, ud.tolist(), p, self.inputs)
        # the payload's horizontal velocity relative to the vehicle: the swing, damped by moving with it
        swing = p.l * x[THETADOT] * math.cos(x[THETA])
        k, total = self.position, p.M + p.m
        force_y = total * (ydd - k.kp * e_y - k.kd * (x[YDOT] - r[YDOT] - self.swing_gain * swing))
        force_z = total * (zdd + p.g - k.kp * e_z - k.kd * (x[ZDOT] - r[ZDOT]))
        return self._finish(force_y, force_z, x, t0)


GEOMETRIC = Law(GeometricController.kind, GeometricController, {'geometric': {'controller_type': 'geometric'}})
SWING_DAMPER = Law(SwingDamperController.kind, SwingDamperController, {'swing damper': {'controller_type': 'swing_damper'}})
