"""Force compensation (controller force_compensation): the law's reference takes the world force on the
UAV that the estimator finds beyond its model (its wind states, uav_payload/force_estimate: a wind, a
gust). One implementation for the controller node and the offline loop.

The reference is a motion of the payload and the UAV the model can fly; a force w on the UAV alone
changes what the vehicle must push to fly it and nothing else (the link's pull and the payload's
motion are the reference's own): the UAV's world force is the reference's less w. The feedforward and
the roll angle are remade from that force (physical inputs: the lift along the body axis, so the roll
tilts it against w), so at rest in a steady wind the law's error is zero where the vehicle holds the
setpoint, where an uncompensated law must be pushed off it (or wait for its integral action) to lean.

A force that changes (a gust) is answered late: the roll that leans against it comes the link's delay
and the motors' lag after the command, and the filter's estimate of the force lags the force. So the
force taken may be the estimate predicted ahead through its rate (force_lead_s, ForcePrediction).
"""

from __future__ import annotations

import math

import numpy as np

from uav_payload_core.layout import PHI, PHYSICAL
from uav_payload_core.model import Params

from .base import Controller

#: the force taken is bounded to this share of the hover weight (M + m) g: a filter diverging, or a first
#: estimate from a bad start, must not tip the reference over
FORCE_SHARE_LIMIT = 0.5
#: the laws whose feedforward and reference state are their operating point (the ones compensated)
COMPENSATED_LAWS = ('hinf', 'lqr')


def check_law(law: Controller) -> None:
    """ValueError unless the law flies the reference's state and feedforward (hinf, lqr)."""
    if law.kind not in COMPENSATED_LAWS:
        msg = f'the {law.kind} law does not take a force estimate (force_compensation is for hinf and lqr)'
        raise ValueError(msg)


def bounded_force(force_n, params: Params) -> np.ndarray:
    """The estimated force (R, 2) N (world y, z), its magnitude bounded to FORCE_SHARE_LIMIT of the hover
    weight; non-finite rows are taken as no force."""
    w = np.array(force_n, dtype=float, ndmin=2)
    w[~np.isfinite(w).all(axis=1)] = 0.0
    limit = FORCE_SHARE_LIMIT * params.hover_force_n
    norm = np.hypot(w[:, 0], w[:, 1])
    return w * np.minimum(1.0, limit / np.maximum(norm, 1e-300))[:, None]


def compensate_force(x_d, u_d, force_n, params: Params, inputs: str) -> tuple[np.ndarray, np.ndarray]:
    """The reference state (R, 8) and feedforward (R, m) that fly the same motion with a world force
    force_n (R, 2) N on the UAV (bounded_force): the UAV's world force is the reference's less it.

    physical: u = [f, tau]: the world force (-f sin phi, f cos phi) less w gives the lift f and the roll
    phi (its rates are the reference's: the force is taken as steady); virtual: u = [Fy, Fz - (M+m) g,
    tau] less w."""
    x_d, u_d = np.array(x_d, dtype=float, ndmin=2), np.array(u_d, dtype=float, ndmin=2)
    w = bounded_force(force_n, params)
    if inputs == PHYSICAL:
        f, phi = u_d[:, 0], x_d[:, PHI]
        fy, fz = -f * np.sin(phi) - w[:, 0], f * np.cos(phi) - w[:, 1]
        x_d[:, PHI] = np.arctan2(-fy, fz)
        u_d[:, 0] = np.hypot(fy, fz)
    else:
        u_d[:, :2] -= w
    return x_d, u_d


def law_inputs(compensation, xhat, actuators, x_d, u_d, force_n, taken_n, params: Params, inputs: str):
    """What the law acts on, for the controller node and the offline loop alike: (estimate (R, 8), motors'
    outputs (R, m) or None, reference state (R, 8), feedforward (R, m)). compensation: the
    DelayCompensation or None; the estimate (and the motors' outputs) predicted over the link's delay
    in the force force_n (R, 2) N the filter estimates, or None; the reference compensated for taken_n,
    the force the compensation takes (ForcePrediction's), or None for none."""
    force = None if force_n is None else bounded_force(force_n, params)
    if compensation is not None:
        if actuators is not None:
            xhat, actuators = compensation.predict(xhat, actuators, force)
        else:
            xhat = compensation.predict(xhat, uav_force_n=force)
    if taken_n is not None:
        x_d, u_d = compensate_force(x_d, u_d, taken_n, params, inputs)
    return xhat, actuators, x_d, u_d


class ForcePrediction:
    """The force estimate predicted lead_s ahead through its rate: w + lead_s dw/dt, the rate the
    difference of successive estimates low-passed over rate_time_constant_s (s). R runs ((R, 2) N); the
    rate starts at zero. lead_s 0: the estimate itself."""

    def __init__(self, lead_s: float, rate_time_constant_s: float, runs: int = 1) -> None:
        if not (math.isfinite(lead_s) and lead_s >= 0.0):
            msg = f'lead_s must be finite and >= 0, got {lead_s}'
            raise ValueError(msg)
        if not (math.isfinite(rate_time_constant_s) and rate_time_constant_s > 0.0):
            msg = f'rate_time_constant_s must be finite and > 0, got {rate_time_constant_s}'
            raise ValueError(msg)
        self.lead_s, self.rate_time_constant_s = lead_s, rate_time_constant_s
        self.rate = np.zeros((runs, 2))  # N/s
        self.last: np.ndarray | None = None
        self.last_stamp_ns: int | None = None

    @classmethod
    def from_parameters(cls, values: dict, runs: int = 1) -> ForcePrediction:
        return cls(values['force_lead_s'], values['force_rate_time_constant_s'], runs)

    def update(self, force_n, stamp_ns: int) -> np.ndarray:
        """Take the estimate (R, 2) N of the step stamp_ns; returns the force predicted lead_s ahead. A
        stamp not after the last one keeps the rate (a repeated step)."""
        w = np.array(force_n, dtype=float, ndmin=2)
        if self.last is not None and self.last_stamp_ns is not None and stamp_ns > self.last_stamp_ns:
            dt = (stamp_ns - self.last_stamp_ns) * 1e-9
            share = min(1.0, dt / self.rate_time_constant_s)
            self.rate += share * ((w - self.last) / dt - self.rate)
        self.last, self.last_stamp_ns = w.copy(), int(stamp_ns)
        return w + self.lead_s * self.rate

    def keep(self, index: np.ndarray) -> None:
        """Go on with these runs only."""
        self.rate = self.rate[index]
        if self.last is not None:
            self.last = self.last[index]
