"""The controller's trajectory-fitting process ends itself when its node dies without shutting it down."""

import os
import signal
import subprocess
import sys
import time

NODE = """
import os, signal, sys
from uav_payload_control.controller_node import _fitting_pool
pool = _fitting_pool()
print(pool.submit(os.getpid).result(timeout=60), flush=True)
sys.stdin.readline()  # the test says when
os.kill(os.getpid(), signal.SIGKILL)  # no shutdown: the pool never hears of it
"""


def _alive(pid: int) -> bool:
    try:
        with open(f'/proc/{pid}/stat') as stat:
            return stat.read().split(')')[-1].split()[0] != 'Z'
    except FileNotFoundError:
        return False


def test_a_killed_node_leaves_no_fitting_process_behind():
    node = subprocess.Popen([sys.executable, '-c', NODE], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    worker = None
    try:
        worker = int(node.stdout.readline())
        assert worker != node.pid
        time.sleep(1.0)  # two of the worker's looks at its parent
        assert _alive(worker), 'the fitting process ended while its node was alive'
        node.stdin.write('now\n')
        node.stdin.flush()
        assert node.wait(timeout=30) == -signal.SIGKILL
        deadline = time.monotonic() + 5.0
        while _alive(worker) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(worker), 'the fitting process outlived its killed node'
    finally:
        node.kill()
        if worker is not None and _alive(worker):
            os.kill(worker, signal.SIGKILL)
