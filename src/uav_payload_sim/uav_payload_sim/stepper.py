"""The sim node's stepping without ROS: the plant, the failsafe's flight modes, the commands queued
until their step, and the two schedules that say when a step is due (real time: the wall clock;
lockstep: the command for the last step). The node turns messages into calls of these and the
results back into messages; tests drive them with stamps and clocks of their own.

Times are integer nanoseconds (message stamps) or float seconds (monotonic clocks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .link import CommandLink, step_mean
from .failsafe import FlightModes, Mode
from .plant import Plant

#: commands kept until their step comes (a stall of 0.64 s at 100 Hz)
PENDING_COMMANDS_KEPT = 64
#: real time: behind by more than this many steps, the plant simulates through without publishing
MAX_CATCH_UP_STEPS = 10
#: lockstep: the same step is sent again after this long without its command (s)
LOCKSTEP_RESEND_S = 0.25


class SimLoop:
    """One plant stepped at Ts from t0_ns, with commands that fly from the step their stamp names (plus
    the link's delay).

    plant: Plant; modes: the FlightModes that pick each step's input (the command, or the failsafe's);
    Ts_ns: the step (ns); command_timeout_s: a command further behind the plant than this is stale;
    link: the command link's delay (None: none), which the onboard failsafe does not see.
    """

    def __init__(self, plant: Plant, modes: FlightModes, Ts_ns: int, command_timeout_s: float,
                 link: CommandLink | None = None) -> None:
        self.plant, self.modes, self.Ts_ns = plant, modes, Ts_ns
        self.command_timeout_s = command_timeout_s
        self.t0_ns = 0
        self.started = False
        # after a stall of the process the link holds several commands, and each must fly from its own
        # step, not the newest from the oldest step
        link = CommandLink(0) if link is None else link
        self.link = CommandLink(link.delay_ns, link.jitter_ns, link.rng,
                                capacity=PENDING_COMMANDS_KEPT + (link.delay_ns + link.jitter_ns) // Ts_ns)
        self.last_command_stamp_ns = -1
        self.commands_received = 0
        self.stale_commands = 0

    @property
    def step_stamp_ns(self) -> int:
        """The current step's stamp (ns): t0_ns + k Ts_ns."""
        return self.t0_ns + self.plant.k * self.Ts_ns

    @property
    def now_s(self) -> float:
        """The failsafe's clock (s): the plant's own time, its step stamp. A command counts at its stamp,
        so the silence is the plant's time since the step a command answered: a stall of the process
        that the plant is simulated through flies the failsafe after command_timeout_s of plant time,
        not the last command open-loop."""
        return 1e-9 * self.step_stamp_ns

    def start(self, t0_ns: int) -> None:
        """Step 0 is stamped t0_ns; the failsafe's clock starts."""
        self.t0_ns, self.started = t0_ns, True
        self.modes.start(self.now_s, self.plant.states[0].tolist())

    def command(self, t_ns: int, u: np.ndarray) -> str | None:
        """Queue input u, stamped t_ns, to fly from the step of that stamp on. Returns why it was refused
        (a stamp gone backwards, a stale command), or None."""
        if t_ns < self.last_command_stamp_ns:
            return 'stamp went backwards'
        behind_s = 1e-9 * (self.step_stamp_ns - t_ns)
        if self.started and behind_s > self.command_timeout_s:
            # e.g. what a reliable writer re-sends after a link outage: too old to fly
            self.stale_commands += 1
            return f'stale command, {behind_s:.2f} s behind the plant'
        self.last_command_stamp_ns = t_ns
        self.link.send(t_ns, u)
        self.commands_received += 1
        return None

    def advance(self) -> np.ndarray:
        """One step with the input of the current mode (commands due by now first); returns the input
        applied over it (its mean over the step where a command arrives within it). FloatingPointError if the plant's state became non-finite."""
        for arrival_ns, command in self.link.arrived(self.step_stamp_ns):
            # the vehicle's silence counts from when a command reached it
            self.modes.command(command, 1e-9 * arrival_ns)
        u = self.modes.input(self.plant.states[0].tolist(), self.now_s)
        within = self.link.next_within(self.step_stamp_ns, self.Ts_ns) if self.link.delayed else None
        if within is not None and self.modes.mode == Mode.EXTERNAL:
            # a command that reaches the vehicle within the step acts from its arrival; the step's mean
            # input is what it applied
            switch = (1e-9 * (within[0] - self.step_stamp_ns), within[1])
            switch = (np.array([switch[0]]), np.asarray(switch[1], dtype=float)[None, :])
            self._advance_plant(u, switch)
            return step_mean(u[None, :], switch, self.plant.Ts)[0]
        self._advance_plant(u)
        touchdown = self.plant.touchdown_of(0)
        if touchdown is not None and not self.modes.mode.on_ground:
            self.modes.touchdown(touchdown.crashed, self.now_s, touchdown.describe())
        return u

    def _advance_plant(self, u: np.ndarray, switch=None) -> None:
        """The plant's one run one step with u (m,); FloatingPointError if its state became non-finite."""
        if self.plant.advance(np.asarray(u, dtype=float)[None, :], switch)[0]:
            msg = f'plant state became non-finite at t = {self.plant.t - self.plant.Ts:.2f} s'
            raise FloatingPointError(msg)


@dataclass(frozen=True)
class CatchUp:
    """What a real-time tick does: advance `silent` steps without publishing (a stall simulated through),
    then `published` steps each published."""

    silent: int
    published: int


#: real time: the steps' stamps run this far behind the sim's timer ticks, which the executor serves
#: 0.35-0.5 ms late here (a tick served sooner waits out the rest): each step goes out at its stamp,
#: never before it, and not a tick's lateness after it
TICK_ALLOWANCE_NS = 500_000


def scheduled_tick_ns(now_ns: int, until_next_ns: int | None, Ts_ns: int) -> int:
    """The time (ns, now_ns's clock) the timer tick served at now_ns was due: a loaded machine runs a
    tick's callback late, and a step grid started at the late now would have every later tick, on the
    timer's own schedule, come that much before its step's stamp, each measurement out before its time.
    until_next_ns: the timer's time to its next tick (rclpy Timer.time_until_next_call; None: unknown)."""
    if until_next_ns is None or not 0 <= until_next_ns <= Ts_ns:
        return now_ns
    return now_ns - (Ts_ns - until_next_ns)


def realtime_due(loop: SimLoop, now_ns: int) -> CatchUp:
    """The steps due at wall-clock now_ns: the plant keeps k = round((now - t0) / Ts)."""
    behind = int(round((now_ns - loop.t0_ns) / loop.Ts_ns)) - loop.plant.k
    if behind > MAX_CATCH_UP_STEPS:
        return CatchUp(behind - 1, 1)
    return CatchUp(0, max(behind, 0))


class LockstepPacer:
    """Lockstep's watchdog: the step goes out again while its command has not come (LOCKSTEP_RESEND_S), and
    the plant steps with the last command after timeout_s without one (never at step 0, which waits for
    its first command however long discovery takes)."""

    RESEND, TIMEOUT = 'resend', 'timeout'

    def __init__(self, timeout_s: float) -> None:
        self.timeout_s = timeout_s
        self.published_at = self.last_send = 0.0
        self.resends = 0
        self.timeouts = 0

    def sent(self, now_s: float) -> None:
        """A new step went out at now_s (monotonic s)."""
        self.published_at = self.last_send = now_s

    def due(self, now_s: float, any_command: bool) -> str | None:
        """TIMEOUT (step with the last command), RESEND (send the same step again) or None, at now_s."""
        if any_command and now_s - self.published_at > self.timeout_s:
            self.timeouts += 1
            return self.TIMEOUT
        if now_s - self.last_send > LOCKSTEP_RESEND_S:
            # same step again: estimator and controller answer a repeated stamp idempotently
            self.resends += 1
            self.last_send = now_s
            return self.RESEND
        return None


class TensionWatch:
    """The link's tension as the sim publishes it, against threshold_n (0.1 m g): below it, the rigid link
    the controller and the filter assume is no longer true (a cable near slack or slack). Counts the steps
    below it over the whole run and reports the lowest tension of the last diagnostics window."""

    def __init__(self, threshold_n: float) -> None:
        self.threshold_n = threshold_n
        self.low_steps = 0
        self.min_n = math.inf
        self._window_min = math.inf

    def observe(self, tension_n: float) -> None:
        if tension_n < self.threshold_n:
            self.low_steps += 1
        self.min_n = min(self.min_n, tension_n)
        self._window_min = min(self._window_min, tension_n)

    def window_low(self) -> float | None:
        """The lowest tension of the window if it went below the threshold, else None; starts a new window."""
        low, self._window_min = self._window_min, math.inf
        return low if low < self.threshold_n else None

    def values(self, cable) -> dict:
        """The diagnostics' values: the lowest tension, the steps below the threshold, and a cable's slack
        time and re-tightenings."""
        out = {'min_tension_n': self.min_n, 'low_tension_steps': self.low_steps}
        if cable is not None:
            out.update(slack_substeps=int(cable.slack_substeps[0]), retightenings=int(cable.retightenings[0]))
        return out
