"""The command link: it delivers each command late (CommandLink), by a fixed delay and a seeded jitter
in order; no delay by default (the paper's plant: the command acts at once over its step). The motors
after it are core.motors.

The sim node (through stepper.SimLoop), the offline runner and the campaign's batches use these.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np


#: jitter draws made at a time, per link (the same numbers as drawn one by one)
JITTER_CHUNK = 128


class _Jitter:
    """A link's jitter draws, uniform whole ns in [0, jitter_ns], JITTER_CHUNK at a time from its generator."""

    def __init__(self, jitter_ns: int, rng: np.random.Generator | None) -> None:
        self.jitter_ns, self.rng = int(jitter_ns), rng
        self._drawn, self._next = np.zeros(0, dtype=np.int64), 0

    def next(self) -> int:
        if not self.jitter_ns:
            return 0
        if self._next == len(self._drawn):
            self._drawn, self._next = self.rng.integers(0, self.jitter_ns + 1, size=JITTER_CHUNK), 0
        self._next += 1
        return int(self._drawn[self._next - 1])


def _link_settings(values: dict[str, Any]) -> tuple[int, int, np.random.Generator | None]:
    """(delay ns, jitter ns, the jitter's generator) of a run's validated sim values."""
    jitter_ns = int(round(values['command_delay_jitter_s'] * 1e9))
    rng = np.random.default_rng([values['seed'], 1]) if jitter_ns else None
    return int(round(values['command_delay_s'] * 1e9)), jitter_ns, rng


def _check(delay_ns: int, jitter_ns: int, rng) -> None:
    if delay_ns < 0 or jitter_ns < 0:
        msg = f'delay and jitter must be >= 0 ns, got {delay_ns} and {jitter_ns}'
        raise ValueError(msg)
    if jitter_ns and rng is None:
        msg = 'a jittered link needs its generator'
        raise ValueError(msg)


class CommandLink:
    """Commands on their way to one vehicle: a command stamped t (ns) arrives at t + delay (+ a uniform
    jitter in [0, jitter], seeded), never before the one sent before it (the link keeps their order).

    delay_ns, jitter_ns: >= 0; rng: the jitter's generator (its own, so that the plant's noise is the
    same with and without it). RunLinks is the same link for R runs at once.
    """

    def __init__(self, delay_ns: int, jitter_ns: int = 0, rng: np.random.Generator | None = None,
                 capacity: int = 4096) -> None:
        _check(delay_ns, jitter_ns, rng)
        self.delay_ns, self.jitter_ns, self.rng = int(delay_ns), int(jitter_ns), rng
        self._jitter = _Jitter(jitter_ns, rng)
        self._queue: deque[tuple[int, Any]] = deque(maxlen=capacity)
        self._last_arrival_ns = -1

    @classmethod
    def from_parameters(cls, values: dict[str, Any]) -> CommandLink:
        return cls(*_link_settings(values))

    @property
    def delayed(self) -> bool:
        return self.delay_ns > 0 or self.jitter_ns > 0

    def send(self, stamp_ns: int, command) -> int:
        """A command stamped stamp_ns enters the link; returns when it arrives (ns)."""
        arrival = max(self._last_arrival_ns, stamp_ns + self.delay_ns + self._jitter.next())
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
    """The command links of R runs flown without a failsafe (the offline runner), CommandLink's rule for
    R runs at once: each step every run's command enters its link, and each run flies the newest command
    that has arrived, before the first one its hover input (the vehicle holding itself until the link
    delivers). The commands in flight are a ring of slots per run, (R, slots) arrival times and
    (R, slots, m) commands, long enough for the longest delay and jitter."""

    def __init__(self, delays_ns, jitters_ns, rngs: list, start: np.ndarray, Ts_ns: int) -> None:
        for delay, jitter, rng in zip(delays_ns, jitters_ns, rngs):
            _check(int(delay), int(jitter), rng)
        self.delay_ns = np.array(delays_ns, dtype=np.int64)
        self.jitters = [_Jitter(j, rng) for j, rng in zip(jitters_ns, rngs)]
        self.current = np.array(start, dtype=float)
        runs, m = self.current.shape
        slots = int(np.max(self.delay_ns + np.array(jitters_ns, dtype=np.int64))) // Ts_ns + 3
        self.arrival = np.full((runs, slots), np.iinfo(np.int64).min)  # empty: arrived long ago
        self.command = np.repeat(self.current[:, None, :], slots, axis=1)
        self.last_arrival = np.full(runs, -1, dtype=np.int64)
        self.order = np.full(slots, -1)  # the send count of each slot's command (-1: empty)
        self.sent = 0

    @classmethod
    def from_parameters(cls, values: list[dict[str, Any]]) -> RunLinks | None:
        """The links of R runs carrying the command's fields (force_y, force_z, torque_x), hovering before
        the first arrives, from each run's validated shared + sim values; None if no run's link is delayed."""
        settings = [_link_settings(v) for v in values]
        if not any(delay or jitter for delay, jitter, _ in settings):
            return None
        hover = np.array([(v['M'] + v['m']) * v['g'] for v in values])
        delays, jitters, rngs = zip(*settings)
        return cls(delays, jitters, list(rngs), np.column_stack([np.zeros(len(values)), hover, np.zeros(len(values))]),
                   int(round(values[0]['Ts'] * 1e9)))

    def deliver(self, t_ns: int, u: np.ndarray, Ts_ns: int) -> tuple[np.ndarray, tuple | None]:
        """Send each run's command u (R, m) stamped t_ns; returns what each run flies over the step from
        t_ns: the command in force at its start (R, m), and the plant's switch (switch_s (R,), u_after
        (R, m)) to a command that arrives within the step, or None if none does."""
        jitter = np.array([j.next() for j in self.jitters], dtype=np.int64) if any(j.jitter_ns for j in self.jitters) \
            else 0
        arrival = np.maximum(self.last_arrival, t_ns + self.delay_ns + jitter)
        self.last_arrival = arrival
        slot = self.sent % self.arrival.shape[1]
        self.arrival[:, slot], self.command[:, slot], self.order[slot] = arrival, u, self.sent
        self.sent += 1
        rows = np.arange(len(arrival))
        # arrivals grow with the order sent (ties too keep it): the newest sent that arrived by t_ns
        newest = np.where(self.arrival <= t_ns, self.order, -1).argmax(axis=1)
        has = (self.arrival[rows, newest] <= t_ns) & (self.order[newest] >= 0)
        self.current[has] = self.command[rows[has], newest[has]]
        within = (self.arrival > t_ns) & (self.arrival < t_ns + Ts_ns)
        if not within.any():
            return self.current.copy(), None
        last = np.where(within, self.order, -1).argmax(axis=1)
        some = within.any(axis=1)
        switch_s = np.where(some, 1e-9 * (self.arrival[rows, last] - t_ns), 1e-9 * Ts_ns)
        after = np.where(some[:, None], self.command[rows, last], self.current)
        return self.current.copy(), (switch_s, after)

    def keep(self, index: np.ndarray) -> None:
        self.jitters = [self.jitters[i] for i in index]
        for name in ('delay_ns', 'current', 'arrival', 'command', 'last_arrival'):
            setattr(self, name, getattr(self, name)[index])


def step_mean(before: np.ndarray, switch: tuple | None, Ts: float) -> np.ndarray:
    """The mean input over a step that flies before (R, m) until switch_s, then u_after: the one input held
    over the whole step that moves the plant most alike (what applied_command reports, and the filter's
    prediction uses)."""
    if switch is None:
        return before
    switch_s, after = switch
    share = np.reshape(np.asarray(switch_s, dtype=float) / Ts, (-1, 1))
    return share * before + (1.0 - share) * after
