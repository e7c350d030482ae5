"""An exit that needs no Python to run: a POSIX timer whose thread calls _exit(status).

rclpy holds the GIL through its C++ teardown (pybind11 releases it nowhere there), so while that
teardown hangs no Python thread runs: a threading.Timer set to end the process waits with
everything else. Seen here: Node.destroy_node stuck in destroy_when_not_in_use for 10 s, the
timer thread waiting beside it, the launcher ending the process with SIGKILL. The thread of a
SIGEV_THREAD timer is glibc's; it calls _exit directly and takes no lock of the interpreter's.

Linux (glibc) only; elsewhere ExitTimer raises HardExitUnavailable and the caller keeps a Python timer.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

SIGEV_THREAD = 2
CLOCK_MONOTONIC = 1


class HardExitUnavailable(OSError):
    """This platform has no timer_create with SIGEV_THREAD (not Linux, or no glibc)."""


class _SigEvent(ctypes.Structure):
    # struct sigevent on Linux (64 bytes): the union's thread member is the function and its attributes
    _fields_ = [('value', ctypes.c_void_p), ('signo', ctypes.c_int), ('notify', ctypes.c_int),
                ('function', ctypes.c_void_p), ('attributes', ctypes.c_void_p), ('_pad', ctypes.c_int * 8)]


class _TimeSpec(ctypes.Structure):
    _fields_ = [('sec', ctypes.c_long), ('nsec', ctypes.c_long)]


class _ITimerSpec(ctypes.Structure):
    _fields_ = [('interval', _TimeSpec), ('value', _TimeSpec)]


def _libc() -> ctypes.CDLL:
    if not sys.platform.startswith('linux'):
        raise HardExitUnavailable(f'no SIGEV_THREAD timers on {sys.platform}')
    libc = ctypes.CDLL(None, use_errno=True)
    if not hasattr(libc, 'timer_create'):  # glibc before 2.34 keeps the timers in librt
        name = ctypes.util.find_library('rt')
        if name is None:
            raise HardExitUnavailable('timer_create is in neither libc nor librt')
        libc = ctypes.CDLL(name, use_errno=True)
    return libc


class ExitTimer:
    """_exit(status) after seconds (monotonic clock) unless cancel() comes first; one shot.

    status: 0-255. Nothing of the process's own is flushed at that exit: flush before arming."""

    def __init__(self, seconds: float, status: int = 0) -> None:
        if not 0.0 < seconds < 1e6:
            raise ValueError(f'ExitTimer: seconds must be in (0, 1e6), not {seconds!r}')
        if not 0 <= status <= 255:
            raise ValueError(f'ExitTimer: status must be in 0-255, not {status!r}')
        libc = _libc()
        self._libc = libc
        self._timer = ctypes.c_void_p()
        exit_function = ctypes.cast(libc._exit, ctypes.c_void_p).value
        # the union sigval is passed in the integer register _exit reads its int from (x86-64, aarch64)
        self._event = _SigEvent(value=status or None, notify=SIGEV_THREAD, function=exit_function)
        if libc.timer_create(CLOCK_MONOTONIC, ctypes.byref(self._event), ctypes.byref(self._timer)) != 0:
            raise HardExitUnavailable(ctypes.get_errno(), f'timer_create: {os.strerror(ctypes.get_errno())}')
        whole = int(seconds)
        spec = _ITimerSpec(value=_TimeSpec(whole, int(round((seconds - whole) * 1e9))))
        if libc.timer_settime(self._timer, 0, ctypes.byref(spec), None) != 0:
            error = ctypes.get_errno()
            libc.timer_delete(self._timer)
            raise HardExitUnavailable(error, f'timer_settime: {os.strerror(error)}')
        self.armed = True

    def cancel(self) -> None:
        """Disarm and free the timer (idempotent)."""
        if self.armed:
            self.armed = False
            self._libc.timer_delete(self._timer)
