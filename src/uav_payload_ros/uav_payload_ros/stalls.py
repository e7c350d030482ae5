"""The machine's own stalls, watched from outside the suite: a process at a SCHED_FIFO priority above
every node's wakes every few milliseconds and notes each wake that came late, with the CPU the
hypervisor took from the VM meanwhile (/proc/stat's steal).

Why: on a VM the hypervisor can stop all of the guest's cores at once, for tens of milliseconds to
seconds. No scheduling inside the guest helps then, and the loop's failsafes may trip. A wake of the
watcher late by more than the suite's own work can explain (it outranks every node, and sleeps between
wakes) is such a stall: a failure of the loop within one is the machine's, not the suite's.

    python -m uav_payload_ros.stalls --out stalls.json     # until SIGINT or SIGTERM

or, from Python, `with StallWatch() as watch: ...` then `watch.stalls`.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from .realtime import PriorityError, set_realtime_priority

#: above the nodes' realtime_priority (20) and the recorder's (10), below the kernel's own threads (50)
WATCH_PRIORITY = 40
WAKE_PERIOD_S = 0.005
#: a wake later than this is noted (ms)
NOTE_LATE_MS = 5.0
STEAL_PERIOD_S = 0.1
#: s: how long before a failure a stall of the machine may have begun and still explain it
FAILURE_LEAD_S = 0.5


class StallWatchError(RuntimeError):
    """The watcher could not start or did not report."""


def steal_ms() -> float:
    """CPU time the hypervisor took from this VM since boot, all cores (ms; /proc/stat's steal)."""
    fields = Path('/proc/stat').read_text().split('\n', 1)[0].split()
    return 1e3 * int(fields[8]) / os.sysconf('SC_CLK_TCK')


@dataclass
class Stalls:
    """What a watch saw: each late wake as (wall time s, late by ms), the steal over the watch (ms) and in
    each STEAL_PERIOD_S that had some as (wall time s at its end, ms), and whether the watcher held its
    real-time priority (without it, a late wake may be the suite's doing)."""
    late: list[tuple[float, float]] = field(default_factory=list)
    steal: list[tuple[float, float]] = field(default_factory=list)
    steal_ms: float = 0.0
    realtime: bool = False
    start_s: float = 0.0
    end_s: float = 0.0

    def longest_ms(self, start_s: float = -float('inf'), end_s: float = float('inf')) -> float:
        """The latest wake within [start_s, end_s] (wall time s), late by ms; 0 if none was noted."""
        return max((ms for t, ms in self.late if start_s <= t <= end_s), default=0.0)

    def steal_within_ms(self, start_s: float = -float('inf'), end_s: float = float('inf')) -> float:
        """The CPU the hypervisor took in the periods that ended within [start_s, end_s] (ms)."""
        return sum(ms for t, ms in self.steal if start_s <= t <= end_s + STEAL_PERIOD_S)

    def stalled(self, start_s: float = -float('inf'), end_s: float = float('inf'), min_ms: float = 20.0,
                min_steal_ms: float = 20.0) -> bool:
        """Whether the machine stalled within [start_s, end_s] (wall time s): a wake late by min_ms or more
        (counted only with the priority held), or the hypervisor took min_steal_ms of CPU."""
        return ((self.realtime and self.longest_ms(start_s, end_s) >= min_ms)
                or self.steal_within_ms(start_s, end_s) >= min_steal_ms)

    def explains(self, start_s: float, end_s: float) -> bool:
        """Whether a failure of the loop seen within [start_s, end_s] (wall time s) is the machine's: it
        stalled from FAILURE_LEAD_S before start_s (the failsafes trip 0.05-0.1 s after the last message,
        and a node catches up for longer) to end_s."""
        return self.stalled(start_s - FAILURE_LEAD_S, end_s)

    def describe(self) -> str:
        return (f'machine: longest stall {self.longest_ms():.1f} ms, {len(self.late)} wakes late by '
                f'{NOTE_LATE_MS:g} ms or more, steal {self.steal_ms:.0f} ms over {self.end_s - self.start_s:.1f} s'
                + ('' if self.realtime else ' (watcher without real-time priority)'))


class StallWatch:
    """Runs the watcher process over a `with` block (or start() to stop()); stalls then holds what it saw."""

    def __init__(self, priority: int = WATCH_PRIORITY):
        self.priority = priority
        self.stalls: Stalls | None = None
        self._process: subprocess.Popen | None = None
        self._out = Path(tempfile.mkstemp(prefix='stalls-', suffix='.json')[1])

    def start(self) -> StallWatch:
        ready = Path(f'{self._out}.ready')
        self._process = subprocess.Popen([sys.executable, '-m', __name__, '--out', str(self._out),
                                          '--priority', str(self.priority), '--ready', str(ready)],
                                         stdin=subprocess.DEVNULL)
        deadline = time.monotonic() + 30.0
        while not ready.exists():
            if self._process.poll() is not None or time.monotonic() > deadline:
                self._process.kill()
                msg = f'the stall watcher did not start (exit code {self._process.wait()})'
                raise StallWatchError(msg)
            time.sleep(0.02)
        ready.unlink()
        return self

    def stop(self) -> Stalls:
        if self._process is None:
            msg = 'the stall watcher was not started'
            raise StallWatchError(msg)
        self._process.send_signal(signal.SIGTERM)
        try:
            code = self._process.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait()
            msg = 'the stall watcher did not stop on SIGTERM'
            raise StallWatchError(msg) from None
        try:
            data = json.loads(self._out.read_text())
        except (OSError, ValueError):
            msg = f'the stall watcher left no report (exit code {code})'
            raise StallWatchError(msg) from None
        finally:
            self._out.unlink(missing_ok=True)
        self.stalls = Stalls(late=[tuple(x) for x in data['late']], steal=[tuple(x) for x in data['steal']],
                             steal_ms=data['steal_ms'],
                             realtime=data['realtime'], start_s=data['start_s'], end_s=data['end_s'])
        return self.stalls

    def __enter__(self) -> StallWatch:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def watch(out: Path, priority: int, ready: Path | None = None) -> None:
    """Wake every WAKE_PERIOD_S until SIGTERM or SIGINT, then write the report to out (JSON)."""
    stopping = []
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stopping.append(True))
    try:
        set_realtime_priority(priority)
        realtime = priority > 0
    except PriorityError as exc:
        print(f'stall watcher: {exc}; watching without it', file=sys.stderr)
        realtime = False
    late: list[tuple[float, float]] = []
    steal: list[tuple[float, float]] = []
    period_ns = int(WAKE_PERIOD_S * 1e9)
    start_s, steal_start = time.time(), steal_ms()
    steal_due_s, steal_last = start_s + STEAL_PERIOD_S, steal_start
    if ready is not None:
        ready.touch()
    due_ns = time.monotonic_ns() + period_ns
    while not stopping:
        time.sleep(max(0, due_ns - time.monotonic_ns()) * 1e-9)
        now_ns = time.monotonic_ns()
        late_ms = (now_ns - due_ns) * 1e-6
        if late_ms >= NOTE_LATE_MS:
            late.append((time.time(), round(late_ms, 2)))
        if time.time() >= steal_due_s:
            stolen = steal_ms()
            if stolen > steal_last:
                steal.append((time.time(), stolen - steal_last))
            steal_due_s, steal_last = time.time() + STEAL_PERIOD_S, stolen
        due_ns += period_ns
        if due_ns <= now_ns:  # after a stall, from now on: one late wake per stall
            due_ns = now_ns + period_ns
    report = {'late': late, 'steal': steal, 'steal_ms': steal_ms() - steal_start, 'realtime': realtime,
              'start_s': start_s, 'end_s': time.time()}
    out.write_text(json.dumps(report))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='python -m uav_payload_ros.stalls', description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=Path, required=True, help='the report (JSON), written on SIGINT or SIGTERM')
    parser.add_argument('--priority', type=int, default=WATCH_PRIORITY, help='SCHED_FIFO priority (0: none)')
    parser.add_argument('--ready', type=Path, help='a file touched once the watch is under way')
    args = parser.parse_args(argv)
    watch(args.out, args.priority, args.ready)
    return 0


if __name__ == '__main__':
    sys.exit(main())
