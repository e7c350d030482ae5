"""A node's stop is bounded: when rclpy's own teardown hangs, the process still ends, with its stacks."""

import signal
import subprocess
import sys
import time

HANGING_NODE = r'''
import ctypes
import rclpy.node
from uav_payload_ros import node_support

class Hangs(rclpy.node.Node):
    def __init__(self):
        super().__init__('hangs')
        print('up', flush=True)

    def shutdown(self):
        print('own cleanup done', flush=True)

    def destroy_node(self):
        # as rclpy's Handle.destroy_when_not_in_use did, once: in C, holding the GIL (PyDLL keeps it)
        ctypes.PyDLL(None).sleep(60)

raise SystemExit(node_support.run(Hangs))
'''


def test_a_hung_teardown_ends_the_process_after_its_limit_with_the_reason():
    from uav_payload_ros.node_support import TEARDOWN_LIMIT_S, TEARDOWN_REPORT_S
    proc = subprocess.Popen([sys.executable, '-c', HANGING_NODE], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    assert proc.stdout.readline().strip() == 'up'
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    sent = time.monotonic()
    out, err = proc.communicate(timeout=30)
    waited = time.monotonic() - sent
    assert proc.returncode == 0, err
    # the stacks say where it hung, then the C timer ends it (no Python thread runs while the GIL is held)
    assert 'own cleanup done' in out and 'Timeout' in err and 'in destroy_node' in err
    assert TEARDOWN_LIMIT_S + TEARDOWN_REPORT_S <= waited < TEARDOWN_LIMIT_S + 4.0, waited


def test_the_hard_exit_ends_a_process_whose_gil_is_held_and_a_cancelled_one_does_not():
    from uav_payload_ros.hard_exit import ExitTimer
    script = r'''
import ctypes, sys, threading, time
from uav_payload_ros.hard_exit import ExitTimer
timer = ExitTimer(0.3, status=int(sys.argv[1]))
threading.Timer(0.1, lambda: print('python timer', flush=True)).start()
if sys.argv[2] == 'cancel':
    timer.cancel()
    time.sleep(0.6)
    raise SystemExit(9)
ctypes.PyDLL(None).sleep(20)
'''
    held = subprocess.run([sys.executable, '-c', script, '3', 'hold'], capture_output=True, text=True, timeout=15)
    # exit status 3 from the C timer; the Python timer, due first, never ran: the GIL was held
    assert held.returncode == 3 and 'python timer' not in held.stdout
    cancelled = subprocess.run([sys.executable, '-c', script, '0', 'cancel'], capture_output=True, text=True,
                               timeout=15)
    assert cancelled.returncode == 9 and 'python timer' in cancelled.stdout
    for bad in ({'seconds': 0.0}, {'seconds': 1.0, 'status': 256}):
        try:
            ExitTimer(**bad)
        except ValueError as exc:
            assert 'ExitTimer' in str(exc)
        else:
            raise AssertionError(bad)
