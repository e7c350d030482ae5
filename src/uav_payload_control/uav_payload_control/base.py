"""What every controller of the suite is: the one protocol (for R runs) the node, the offline runner
and the tests use, the status of one step, and a law's registration (Law)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

import numpy as np

from uav_payload_core.layout import N_STATES, Y, Z
from uav_payload_core.model import Params

if TYPE_CHECKING:
    from .shaping import ErrorShaping


class ControlStatus(NamedTuple):
    """What one controller step did, for each of its R runs ((R,) arrays; error a tuple of R strings).

    riccati_ok: this step's gain (or optimisation) succeeded. using_fallback_gain: the input applied
    comes from the last good gain (or the hover law), not this step's. failures: failed steps since
    construction. solve_time_s: linearise + solve + gain (or the optimisation), the step's time shared
    out over the runs. saturated: an input hit a limit. error: why this step failed ('' if it did not).
    """

    riccati_ok: np.ndarray
    using_fallback_gain: np.ndarray
    failures: np.ndarray
    solve_time_s: np.ndarray
    saturated: np.ndarray
    error: tuple[str, ...]


class Controller(Protocol):
    """A control law of the suite, for R runs side by side (R = 1: the controller node's; more: the
    offline batches): R controllers of one configuration, each with its own past (last input, gain,
    integral, warm start).

    kind: the controller_type it implements. params: its model of the plant. inputs: the input
    convention. shaping: its clamp, integral states and saturation. runs: R. failures,
    consecutive_failures: (R,) failed steps in all and in a row.
    """

    kind: str
    params: Params
    inputs: str
    shaping: ErrorShaping
    runs: int
    failures: np.ndarray
    consecutive_failures: np.ndarray

    def compute(self, xhat, x_d, u_d=None, previews=None, actuators=None) -> tuple[np.ndarray, ControlStatus]:
        """Each run's input (R, m) for its estimate xhat (R, 8), towards its desired state x_d (R, 8) with
        the feedforward input u_d (R, m) (None: the equilibrium input), and the step's status. previews:
        None, or previews(r), run r's reference ahead for laws that look ahead: a function of time offsets
        (K,) (s) giving (x_d (K, 8), u_d (K, m)). actuators: None, or the motors' outputs (R, m) as the
        filter estimates them, for a law whose design model has the motors (shaping.n_motors; None there:
        its own last command, as if the motors had caught up); other laws ignore them."""

    def describe(self) -> str:
        """How the log names this law, with its main settings."""

    def reset(self) -> None:
        """Forget the past of every run (last input, gain, integral): after a failsafe."""

    def configure(self, values: dict[str, Any]) -> None:
        """Apply changed validated parameter values, updating only what they change; ValueError
        (with the old configuration kept) if they do not fit."""

    def keep(self, index: np.ndarray) -> None:
        """Go on with these runs only (indices into the current runs)."""

    @classmethod
    def from_parameters(cls, values: dict[str, Any], runs: int = 1, *, newton: bool = True) -> Controller:
        """The law of validated shared + controller parameter values for R runs; newton: the H-infinity
        law's warm-started chord and Newton solve of R > 1 runs (False: the Schur solve every step).
        ValueError if they do not fit."""


def hover_target(setpoint_yz) -> np.ndarray:
    """x_d for a UAV position setpoint (y, z) in m: at rest there, payload hanging."""
    x_d = np.zeros(N_STATES)
    x_d[Y], x_d[Z] = float(setpoint_yz[0]), float(setpoint_yz[1])
    return x_d


def check_runs(runs) -> int:
    """runs as a whole number >= 1; ValueError otherwise."""
    if int(runs) != runs or runs < 1:
        msg = f'runs must be a whole number >= 1, got {runs}'
        raise ValueError(msg)
    return int(runs)


def _rows(name: str, value, runs: int, width: int) -> np.ndarray:
    value = np.array(value, dtype=float)
    if value.shape != (runs, width) or not np.isfinite(value).all():
        msg = f'{name} must be finite with shape ({runs}, {width}), got shape {value.shape}'
        raise ValueError(msg)
    return value


def step_arguments(xhat, x_d, u_d, u_ref: np.ndarray, runs: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """compute()'s arguments checked, as new arrays: (xhat (R, 8), x_d (R, 8), u_d (R, m), each run's
    u_ref (m,) where u_d is None)."""
    xv = _rows('xhat', xhat, runs, N_STATES)
    xd = _rows('x_d', x_d, runs, N_STATES)
    ud = np.tile(u_ref, (runs, 1)) if u_d is None else _rows('u_d', u_d, runs, len(u_ref))
    return xv, xd, ud


def actuator_rows(actuators, shaping: ErrorShaping, u_prev: np.ndarray) -> np.ndarray | None:
    """compute()'s actuators for a law with this shaping: None if its design model has no motors; else
    checked (R, m), or the last commands u_prev (R, m) where None."""
    if not shaping.n_motors:
        return None
    if actuators is None:
        return u_prev
    return _rows('actuators', actuators, *u_prev.shape)


class RunCounts:
    """Each run's failed steps, in all and in a row: what every law keeps of its runs' failures."""

    def _start_counts(self, runs: int) -> None:
        self.runs = check_runs(runs)
        self.failures = np.zeros(self.runs, dtype=int)
        self.consecutive_failures = np.zeros(self.runs, dtype=int)

    def _count(self, solved: np.ndarray) -> None:
        self.failures = self.failures + ~solved
        self.consecutive_failures = np.where(solved, 0, self.consecutive_failures + 1)

    def _keep_counts(self, index: np.ndarray) -> None:
        self.runs = len(index)
        self.failures, self.consecutive_failures = self.failures[index], self.consecutive_failures[index]

    def _status(self, solved: np.ndarray, seconds: np.ndarray, saturated: np.ndarray,
                errors: tuple[str, ...]) -> ControlStatus:
        """The step's status after counting solved (R,)."""
        self._count(solved)
        return ControlStatus(solved, ~solved, self.failures.copy(), seconds, saturated, errors)


class EachRun(RunCounts):
    """A law whose arithmetic is one run's (NMPC's optimisation, the cascades' scalar loops): compute()
    steps each run in turn through _step(r, xhat (8,), x_d (8,), u_d (m,), preview) -> (u (m,),
    solved, error, seconds, saturated); _keep_runs(index) keeps any per-run memory."""

    def compute(self, xhat, x_d, u_d=None, previews=None, actuators=None) -> tuple[np.ndarray, ControlStatus]:
        xv, xd, ud = step_arguments(xhat, x_d, u_d, self.u_ref, self.runs)
        u = np.empty_like(ud)
        solved, saturated = np.ones(self.runs, dtype=bool), np.zeros(self.runs, dtype=bool)
        seconds, errors = np.zeros(self.runs), []
        for r in range(self.runs):
            u[r], solved[r], error, seconds[r], saturated[r] = self._step(
                r, xv[r], xd[r], ud[r], None if previews is None else previews(r))
            errors.append(error)
        return u, self._status(solved, seconds, saturated, tuple(errors))

    def keep(self, index: np.ndarray) -> None:
        self._keep_counts(index)
        self._keep_runs(index)

    def _keep_runs(self, index: np.ndarray) -> None:
        """Nothing per run beyond the counts."""


@dataclass(frozen=True)
class Law:
    """A law's registration: the package's entry point in the group LAWS_GROUP names it (setup.py), and
    the node, the factory, compare, the campaign and the offline loop find it there.

    kind: its controller_type. controller: the Controller class (from_parameters(values, runs); how the
    log names the law is its describe()). compare: the rows `make compare` flies, name -> controller
    parameter changes.
    """

    kind: str
    controller: type
    compare: dict[str, dict[str, Any]] = field(default_factory=dict)

    @property
    def batched(self) -> bool:
        """Its arithmetic is for R runs at once (else EachRun: one run after another)."""
        return not issubclass(self.controller, EachRun)
