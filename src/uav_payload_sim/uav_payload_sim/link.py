"""The command link: it delivers each command late (CommandLink), by a fixed delay and a seeded jitter
in order; no delay by default (the paper's plant: the command acts at once over its step). The motors
after it are core.motors.

The sim node (through stepper.SimLoop), the offline runner and the campaign's batches use these.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np



class CommandLink:
    """Commands on their way to one vehicle: a command stamped t (ns) arrives at t + delay (+ a uniform
    jitter in [0, jitter], seeded), never before the one sent before it (the link keeps their order).

    delay_ns, jitter_ns: >= 0; rng: the jitter's generator (its own, so that the plant's noise is the
    same with and without it).
    """

    def __init__(self, delay_ns: int, jitter_ns: int = 0, rng: np.random.Generator | None = None,
                 capacity: int = 4096) -> None:
        if delay_ns < 0 or jitter_ns < 0:
            msg = f'delay and jitter must be >= 0 ns, got {delay_ns} and {jitter_ns}'
            raise ValueError(msg)
        if jitter_ns and rng is None:
            msg = 'a jittered link needs its generator'
            raise ValueError(msg)
        self.delay_ns, self.jitter_ns, self.rng = int(delay_ns), int(jitter_ns), rng
        self._queue: deque[tuple[int, Any]] = deque(maxlen=capacity)
        self._last_arrival_ns = -1

    @classmethod
    def from_parameters(cls, values: dict[str, Any]) -> CommandLink:
        jitter_ns = int(round(values['command_delay_jitter_s'] * 1e9))
        rng = np.random.default_rng([values['seed'], 1]) if jitter_ns else None
        return cls(int(round(values['command_delay_s'] * 1e9)), jitter_ns, rng)

    @property
    def delayed(self) -> bool:
        return self.delay_ns > 0 or self.jitter_ns > 0

    def send(self, stamp_ns: int, command) -> int:
        """A command stamped stamp_ns enters the link; returns when it arrives (ns)."""
        jitter = int(self.rng.integers(0, self.jitter_ns + 1)) if self.jitter_ns else 0
        arrival = max(self._last_arrival_ns, stamp_ns + self.delay_ns + jitter)
        self._last_arrival_ns = arrival
        self._queue.append((arrival, command))
        return arrival

    def arrived(self, now_ns: int) -> list[tuple[int, Any]]:
        """The commands that have arrived by now_ns, (arrival ns, command), oldest first."""
        out = []
        while self._queue and self._queue[0][0] <= now_ns:
            out.append(self._queue.popleft())
        return out

    def next_within(self, now_ns: int, Ts_ns: int) -> tuple[int, Any] | None:
        """The newest command that arrives after now_ns and before the step ends, (arrival ns, command),
        or None; it stays in the link (the next step takes it)."""
        found = None
        for arrival, command in self._queue:
            if arrival >= now_ns + Ts_ns:
                break
            found = (arrival, command)
        return found

    def __len__(self) -> int:
        return len(self._queue)


class RunLinks:
    """The command links of R runs flown without a failsafe (the offline runner): each step every run's
    command enters its link, and each run flies the newest command that has arrived, before the first
    one its hover input (the vehicle holding itself until the link delivers)."""

    def __init__(self, links: list[CommandLink], start: np.ndarray) -> None:
        self.links = list(links)
        self.current = np.array(start, dtype=float)

    @classmethod
    def from_parameters(cls, values: list[dict[str, Any]]) -> RunLinks | None:
        """The links of R runs carrying the command's fields (force_y, force_z, torque_x), hovering before
        the first arrives, from each run's validated shared + sim values; None if no run's link is delayed."""
        links = [CommandLink.from_parameters(v) for v in values]
        if not any(link.delayed for link in links):
            return None
        hover = np.array([(v['M'] + v['m']) * v['g'] for v in values])
        return cls(links, np.column_stack([np.zeros(len(values)), hover, np.zeros(len(values))]))

    def deliver(self, t_ns: int, u: np.ndarray, Ts_ns: int) -> tuple[np.ndarray, tuple | None]:
        """Send each run's command u (R, m) stamped t_ns; returns what each run flies over the step from
        t_ns: the command in force at its start (R, m), and the plant's switch (switch_s (R,), u_after
        (R, m)) to a command that arrives within the step, or None if none does."""
        runs = len(self.links)
        switch_s, after = np.full(runs, 1e-9 * Ts_ns), None
        for r, link in enumerate(self.links):
            link.send(t_ns, u[r])
            arrived = link.arrived(t_ns)
            if arrived:
                self.current[r] = arrived[-1][1]
            within = link.next_within(t_ns, Ts_ns)
            if within is not None:
                if after is None:
                    after = self.current.copy()
                switch_s[r], after[r] = 1e-9 * (within[0] - t_ns), within[1]
        return self.current.copy(), None if after is None else (switch_s, after)

    def keep(self, index: np.ndarray) -> None:
        self.links = [self.links[i] for i in index]
        self.current = self.current[index]


def step_mean(before: np.ndarray, switch: tuple | None, Ts: float) -> np.ndarray:
    """The mean input over a step that flies before (R, m) until switch_s, then u_after: the one input held
    over the whole step that moves the plant most alike (what applied_command reports, and the filter's
    prediction uses)."""
    if switch is None:
        return before
    switch_s, after = switch
    share = np.reshape(np.asarray(switch_s, dtype=float) / Ts, (-1, 1))
    return share * before + (1.0 - share) * after
