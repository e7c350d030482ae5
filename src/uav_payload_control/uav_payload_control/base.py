"""What every controller of the suite is: the protocol the node, the offline runner and the tests
use, the status of one step, the form for R runs, and a law's registration (Law)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, NamedTuple, Protocol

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

    def describe(self) -> str:
        """How the log names this law, with its main settings."""

    def reset(self) -> None:
        """Forget the past (last input, gain, integral): after a failsafe."""

    def configure(self, values: dict[str, Any]) -> None:
        """Apply changed validated parameter values, updating only what they change; ValueError
        (with the old configuration kept) if they do not fit."""

    @classmethod
    def from_parameters(cls, values: dict[str, Any]) -> Controller:
        """The law of validated shared + controller parameter values; ValueError if they do not fit."""


class RunsLaw(Protocol):
    """A law for R runs side by side (the offline loop): R controllers of one configuration.

    failures, consecutive_failures: (R,) failed steps in all and in a row.
    """

    failures: np.ndarray
    consecutive_failures: np.ndarray

    def compute(self, xhat: np.ndarray, x_d: np.ndarray, u_d: np.ndarray,
                previews=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u (R, m), saturated (R,) bool, seconds (R,) of compute per run) for the estimates xhat (R, 8),
        desired states x_d (R, 8) and feedforward inputs u_d (R, m). previews: None, or previews(i), run
        i's Controller.compute preview."""

    def keep(self, index: np.ndarray) -> None:
        """Go on with these runs only (indices into the current runs)."""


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


@dataclass(frozen=True)
class Law:
    """A law's registration: the package's entry point in the group LAWS_GROUP names it (setup.py), and
    the node, the factory, compare, the campaign and the offline loop find it there.

    kind: its controller_type. controller: the Controller class (from_parameters; how the log names
    the law is its describe()).
    runs: its form for R runs side by side, runs(controller, R, newton=...) -> RunsLaw, or None: the
    offline loop flies it run by run (RunByRun). compare: the rows `make compare` flies, name ->
    controller parameter changes.
    """

    kind: str
    controller: type
    runs: Callable[..., RunsLaw] | None
    compare: dict[str, dict[str, Any]] = field(default_factory=dict)


class RunByRun:
    """Any Controller as a law for R runs (base.RunsLaw): one controller per run, each stepped on its
    own. The form of the laws with no batched arithmetic (NMPC), and of every law for a single run,
    where it is the node's own code path."""

    def __init__(self, controllers: list) -> None:
        self.controllers = list(controllers)
        self.failures = np.zeros(len(controllers), dtype=int)
        self.consecutive_failures = np.zeros(len(controllers), dtype=int)

    def keep(self, index: np.ndarray) -> None:
        self.controllers = [self.controllers[i] for i in index]
        self.failures, self.consecutive_failures = self.failures[index], self.consecutive_failures[index]

    def compute(self, xhat: np.ndarray, x_d: np.ndarray, u_d: np.ndarray,
                previews=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u (R, m), saturated (R,), seconds (R,): each controller's own solve time)."""
        runs = len(self.controllers)
        u = np.empty((runs, len(u_d[0])))
        saturated = np.zeros(runs, dtype=bool)
        seconds = np.empty(runs)
        for r, controller in enumerate(self.controllers):
            u[r], status = controller.compute(xhat[r], x_d[r], u_d[r], preview=None if previews is None else previews(r))
            saturated[r], seconds[r] = status.saturated, status.solve_time_s
            self.consecutive_failures[r] = 0 if status.riccati_ok else self.consecutive_failures[r] + 1
            self.failures[r] = controller.failures
        return u, saturated, seconds
