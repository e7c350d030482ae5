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
from .ops import ARRAY, SCALAR, Ops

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

    def lowest(self, z, zdot, theta, thetadot, l, ops: Ops, ldot=0.0):
        """(touched, downward speed m/s, the payload is the lowest point) of the UAV at height z (m) with
        vertical speed zdot and the link at theta, thetadot, length l (changing at ldot: a slack cable):
        floats (ops SCALAR) or (R,) arrays (ops ARRAY)."""
        payload_z = z - l * ops.cos(theta)
        payload_lower = payload_z <= z
        height = ops.where(payload_lower, payload_z, z)
        rate = ops.where(payload_lower, zdot + l * ops.sin(theta) * thetadot - ldot * ops.cos(theta), zdot)
        return height <= self.height_m, ops.maximum(0.0, -rate), payload_lower

    def _touchdown(self, t_s: float, payload_lower, speed) -> Touchdown:
        return Touchdown(t_s, PAYLOAD if payload_lower else UAV, float(speed), bool(speed > self.crash_speed_m_s))

    def touchdowns(self, x, l, t_s: float, ldot=0.0) -> list[Touchdown | None]:
        """The touch-down of each of R states x (8, R) with link lengths l (R,) (m; a slack cable's
        distance, changing at ldot m/s) at time t_s, or None where the lowest point is above the ground."""
        x = np.asarray(x, dtype=float)
        touched, speed, payload_lower = self.lowest(x[Z], x[ZDOT], x[THETA], x[THETADOT], np.asarray(l, dtype=float),
                                                    ARRAY, ldot)
        return [self._touchdown(t_s, payload_lower[r], speed[r]) if touched[r] else None for r in range(x.shape[1])]

    def contact(self, x, params: Params, t_s: float) -> Touchdown | None:
        """The touch-down of one state x (8 floats) at time t_s, or None while the lowest point is above
        the ground: touchdowns for one run, on floats."""
        touched, speed, payload_lower = self.lowest(x[Z], x[ZDOT], x[THETA], x[THETADOT], params.l, SCALAR)
        return self._touchdown(t_s, payload_lower, speed) if touched else None

    def rest(self, x, l: float) -> np.ndarray:
        """x (8,) at rest on the ground: velocities zero, lifted so that the lowest point (link length
        l m) is on it."""
        rested = np.array(x, dtype=float)
        rested[Z] += self.height_m - min(rested[Z], rested[Z] - l * math.cos(rested[THETA]))
        rested[list(VELOCITY_INDEX)] = 0.0
        return rested
