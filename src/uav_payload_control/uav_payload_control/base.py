"""What every controller of the suite is: the protocol the node, the offline runner and the tests
use, and the status of one step (the actuator limits are the error shaping's: shaping.py)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

import numpy as np

from uav_payload_core.checks import as_vector
from uav_payload_core.layout import N_STATES, Y, Z
from uav_payload_core.model import Params

if TYPE_CHECKING:
    from .shaping import ErrorShaping


class ControlStatus(NamedTuple):
    """What one controller step did.

    riccati_ok: this step's gain (or optimisation) succeeded. using_fallback_gain: the input applied
    comes from the last good gain (or the hover law), not this step's. failures: failed steps since
    construction. solve_time_s: linearise + solve + gain (or the optimisation). saturated: an input
    hit a limit. error: why this step failed ('' if it did not).
    """

    riccati_ok: bool
    using_fallback_gain: bool
    failures: int
    solve_time_s: float
    saturated: bool
    error: str


class Controller(Protocol):
    """A control law of the suite.

    kind: the controller_type it implements. params: its model of the plant. inputs: the input
    convention. shaping: its clamp, integral states and saturation. failures: failed steps since
    construction.
    """

    kind: str
    params: Params
    inputs: str
    shaping: ErrorShaping
    failures: int

    def compute(self, xhat, x_d, u_d=None, preview=None) -> tuple[np.ndarray, ControlStatus]:
        """The input for the estimate xhat (8,), towards the desired state x_d (8,) with the
        feedforward input u_d (None: the equilibrium input). preview: None, or a function of time
        offsets (K,) (s) giving the reference ahead, (x_d (K, 8), u_d (K, m)), for laws that look ahead."""

    def reset(self) -> None:
        """Forget the past (last input, gain, integral): after a failsafe."""

    def configure(self, values: dict[str, Any]) -> None:
        """Apply changed validated parameter values, updating only what they change; ValueError
        (with the old configuration kept) if they do not fit."""


def hover_target(setpoint_yz) -> np.ndarray:
    """x_d for a UAV position setpoint (y, z) in m: at rest there, payload hanging."""
    x_d = np.zeros(N_STATES)
    x_d[Y], x_d[Z] = float(setpoint_yz[0]), float(setpoint_yz[1])
    return x_d


def step_arguments(xhat, x_d, u_d, u_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """compute()'s arguments checked: (xhat (8,), x_d (8,), u_d (m,), u_ref where u_d is None)."""
    xv = as_vector('xhat', xhat, N_STATES)
    xd = as_vector('x_d', x_d, N_STATES)
    ud = u_ref if u_d is None else as_vector('u_d', u_d, len(u_ref))
    return xv, xd, ud
