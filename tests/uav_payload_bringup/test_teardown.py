"""A node's stop is bounded: when rclpy's own teardown hangs, the process still ends, with the reason."""

import signal
import subprocess
import sys
import time

HANGING_NODE = r'''
import time
import rclpy.node
from uav_payload_ros import node_support

class Hangs(rclpy.node.Node):
    def __init__(self):
        super().__init__('hangs')
        print('up', flush=True)

    def shutdown(self):
        print('own cleanup done', flush=True)

    def destroy_node(self):
        time.sleep(60)  # as rclpy's Handle.destroy_when_not_in_use did, once

raise SystemExit(node_support.run(Hangs))
'''


def test_a_hung_teardown_ends_the_process_after_its_limit_with_the_reason():
    from uav_payload_ros.node_support import TEARDOWN_LIMIT_S
    proc = subprocess.Popen([sys.executable, '-c', HANGING_NODE], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    assert proc.stdout.readline().strip() == 'up'
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    sent = time.monotonic()
    out, err = proc.communicate(timeout=30)
    waited = time.monotonic() - sent
    assert proc.returncode == 0, err
    assert 'own cleanup done' in out and 'did not finish destroying the node' in err
    assert TEARDOWN_LIMIT_S <= waited < TEARDOWN_LIMIT_S + 4.0, waited
