"""The stall watcher: a process that stops is noted as one late wake of about the stop's length, at its
time; the windows and the steal are counted where they fall."""

import os
import signal
import time

import pytest

from uav_payload_ros.stalls import StallWatch, StallWatchError, Stalls


def test_a_stopped_watcher_notes_one_late_wake_as_long_as_the_stop():
    watch = StallWatch().start()
    time.sleep(0.3)
    stopped_s = time.time()
    os.kill(watch._process.pid, signal.SIGSTOP)
    time.sleep(0.15)
    os.kill(watch._process.pid, signal.SIGCONT)
    time.sleep(0.3)
    stalls = watch.stop()
    assert stalls.realtime  # root here: SCHED_FIFO above the nodes
    assert 140.0 <= stalls.longest_ms() < 1000.0, stalls.late
    (at_s,) = [t for t, ms in stalls.late if ms >= 140.0]
    assert stopped_s < at_s < stopped_s + 1.0
    assert stalls.stalled(stopped_s, at_s) and not stalls.stalled(at_s + 0.05, at_s + 0.1, min_steal_ms=1e9)
    assert stalls.start_s < stopped_s < stalls.end_s
    assert 'longest stall' in stalls.describe()


def test_the_windows_count_only_what_falls_in_them():
    stalls = Stalls(late=[(10.0, 30.0), (20.0, 8.0)], steal=[(15.05, 40.0)], steal_ms=40.0, realtime=True,
                    start_s=0.0, end_s=30.0)
    assert stalls.longest_ms() == 30.0 and stalls.longest_ms(11.0, 30.0) == 8.0
    assert stalls.stalled(9.5, 10.5) and not stalls.stalled(19.0, 21.0)
    assert stalls.explains(10.3, 11.0) and not stalls.explains(10.6, 11.0)  # from 0.5 s before
    assert stalls.steal_within_ms(14.9, 15.0) == 40.0 and stalls.stalled(14.9, 15.0)
    assert not Stalls(late=[(10.0, 30.0)], realtime=False).stalled()  # late wakes without the priority


def test_stop_before_start_is_a_named_error():
    with pytest.raises(StallWatchError, match='not started'):
        StallWatch().stop()
