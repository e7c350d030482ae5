"""Real-time scheduling of a node process's threads (Linux SCHED_FIFO), as ros2_control's controller
manager does for its update loop.

Why: on two cores, every Python process that starts beside the suite (a `ros2 topic echo`, `ros2 param
set`, the ros2 daemon) burns 0.3-1 s of CPU importing rclpy, and a CPU hog takes a core for good. Under
the default scheduler the loop's nodes then share the cores with them and a step waits its turn (gaps
of 30-60 ms, failsafe entries). Under SCHED_FIFO a node's threads run as soon as they are ready, ahead
of every ordinary process; they sleep between steps, so the others still get the CPU the suite does
not use (and the kernel keeps 5 % for them in any case: sched_rt_runtime_us).
"""

from __future__ import annotations

import os
from pathlib import Path

#: SCHED_FIFO priorities are 1 (lowest) to 99; the kernel's own threads that matter run at 50 and up.
MAX_PRIORITY = 99


class PriorityError(RuntimeError):
    """The process may not take the real-time priority asked for (not root, no rtprio limit)."""


def thread_ids() -> list[int]:
    """The ids of this process's threads (Linux: /proc/self/task)."""
    return sorted(int(p.name) for p in Path('/proc/self/task').iterdir())


def set_realtime_priority(priority: int) -> int:
    """Every thread of this process under SCHED_FIFO at priority (1-99), so that threads created later
    inherit it; 0 puts them back under the default scheduler. Returns the threads changed; PriorityError
    if the system refuses (nothing is then changed), ValueError for a priority out of range."""
    if not 0 <= priority <= MAX_PRIORITY:
        msg = f'priority {priority} is not within 0 to {MAX_PRIORITY}'
        raise ValueError(msg)
    policy = os.SCHED_FIFO if priority > 0 else os.SCHED_OTHER
    param = os.sched_param(priority)
    changed = 0
    for tid in thread_ids():
        try:
            os.sched_setscheduler(tid, policy, param)
        except ProcessLookupError:  # the thread ended meanwhile
            continue
        except PermissionError:
            if changed:
                set_realtime_priority(0)
            msg = (f'SCHED_FIFO priority {priority} refused: run as root, or allow it '
                   f'(`ulimit -r {priority}`, or rtprio in /etc/security/limits.conf)')
            raise PriorityError(msg) from None
        changed += 1
    return changed


def realtime_priority() -> int:
    """The calling thread's SCHED_FIFO priority; 0 under another policy."""
    return os.sched_getparam(0).sched_priority if os.sched_getscheduler(0) == os.SCHED_FIFO else 0
