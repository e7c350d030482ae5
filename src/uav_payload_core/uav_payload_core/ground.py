"""The ground: a horizontal plane at height_m that the vehicle's lowest point (the payload, hanging
below the UAV, or the UAV if the link is above it) touches down on.

A touch-down faster than crash_speed_m_s is a crash; slower, the vehicle has landed. Either way the
rigid-link model ends there (it has no slack cable and no contact forces), so the plant stops
at the touch-down, at rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .checks import positive_scalar
from .layout import THETA, THETADOT, VELOCITY_INDEX, Z, ZDOT
from .model import Params

UAV = 'uav'
PAYLOAD = 'payload'


class Touchdown(NamedTuple):
    """A contact with the ground: simulated time (s), which body (UAV or PAYLOAD), its downward
    speed (m/s) and whether that made it a crash."""

    t_s: float
    body: str
    speed_m_s: float
    crashed: bool

    def describe(self) -> str:
        """One line for logs and diagnostics."""
        what = 'crashed' if self.crashed else 'landed'
        return f'{what}: the {self.body} touched the ground at {self.speed_m_s:.2f} m/s at t = {self.t_s:.2f} s'


@dataclass(frozen=True)
class Ground:
    """The ground plane at height_m (m, world z); touch-downs above crash_speed_m_s (m/s) are crashes."""

    height_m: float = 0.0
    crash_speed_m_s: float = 1.0

    def __post_init__(self) -> None:
        if not math.isfinite(self.height_m):
            msg = f'Ground.height_m must be finite, got {self.height_m!r}'
            raise ValueError(msg)
        object.__setattr__(self, 'crash_speed_m_s', positive_scalar('Ground.crash_speed_m_s', self.crash_speed_m_s))

    def contact(self, x, params: Params, t_s: float) -> Touchdown | None:
        """The touch-down of state x (8,) at time t_s, or None while the lowest point is above the ground."""
        c = math.cos(x[THETA])
        payload_z = x[Z] - params.l * c
        if payload_z <= x[Z]:
            body, height, rate = PAYLOAD, payload_z, x[ZDOT] + params.l * math.sin(x[THETA]) * x[THETADOT]
        else:
            body, height, rate = UAV, x[Z], x[ZDOT]
        if height > self.height_m:
            return None
        speed = max(0.0, -rate)
        return Touchdown(t_s, body, speed, speed > self.crash_speed_m_s)

    def rest(self, x, params: Params) -> list[float]:
        """x (8,) at rest on the ground: velocities zero, lifted so that the lowest point is on it."""
        lowest = min(x[Z], x[Z] - params.l * math.cos(x[THETA]))
        rested = [float(v) for v in x]
        rested[Z] += self.height_m - lowest
        for i in VELOCITY_INDEX:
            rested[i] = 0.0
        return rested

    def below(self, x: np.ndarray, l: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Batch contact test: x (8, R), link lengths l (R,) -> (touched (R,) bool, downward speed (R,) m/s,
        the payload is the lowest point (R,) bool)."""
        c = np.cos(x[THETA])
        payload_z = x[Z] - l * c
        payload_lower = payload_z <= x[Z]
        height = np.where(payload_lower, payload_z, x[Z])
        rate = np.where(payload_lower, x[ZDOT] + l * np.sin(x[THETA]) * x[THETADOT], x[ZDOT])
        return height <= self.height_m, np.maximum(0.0, -rate), payload_lower
