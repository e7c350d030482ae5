"""The progress line of a campaign: runs done, failures so far, the ETA and the throughput."""

from __future__ import annotations

import math
import sys
import time


class Progress:
    """Runs done, failures so far, the ETA and the simulated seconds flown per CPU second of the workers
    (each row's flown_s and cpu_s): one line, redrawn on a terminal, every 5 s otherwise."""

    def __init__(self, total: int, done: int, stream=None) -> None:
        self.total, self.done, self.failures, self.start_done = total, done, 0, done
        self.t0 = time.monotonic()
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty()
        self.last = 0.0
        self.simulated_s = self.cpu_s = 0.0

    def add(self, rows: list[dict]) -> None:
        self.done += len(rows)
        self.failures += sum(1 for r in rows if r['failure_reason'])
        self.simulated_s += sum(r['flown_s'] for r in rows)
        self.cpu_s += sum(r.get('cpu_s', 0.0) for r in rows)
        self.show()

    def show(self, final: bool = False) -> None:
        now = time.monotonic()
        if not (final or self.tty or now - self.last >= 5.0):
            return
        self.last = now
        rate = (self.done - self.start_done) / max(now - self.t0, 1e-9)
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        width = 30
        filled = int(width * self.done / max(self.total, 1))
        line = (f'[{"#" * filled}{"." * (width - filled)}] {self.done}/{self.total} runs, {self.failures} failures, '
                f'{rate:.1f} runs/s, ETA {_duration(eta)}')
        if self.cpu_s > 0:
            line += f', {self.simulated_s / self.cpu_s:.0f} simulated s per CPU s'
        self.stream.write(('\r' + line) if self.tty else line + '\n')
        if final and self.tty:
            self.stream.write('\n')
        self.stream.flush()


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return '?'
    minutes, secs = divmod(int(round(seconds)), 60)
    return f'{minutes}m{secs:02d}s' if minutes else f'{secs}s'
