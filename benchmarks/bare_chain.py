"""The middleware's floor for the live loop: the same chain of processes and hops as the suite
(a 100 Hz source, two relays, a subscriber of the last topic) with no work in the callbacks.

    python benchmarks/bare_chain.py [SECONDS]

The source publishes a stamped JointState every 10 ms (as the sim its measurement), relay 1
republishes the bytes on a second topic (as the estimator its estimate), relay 2 on a third
(as the controller its command), and a probe takes the receive time of the third minus the stamp:
the same three hops as the suite's measurement-to-command latency at a subscriber. All raw bytes on
the suite's executor, so that what is left is rclpy, rmw and the operating system.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np

TOPICS = ('bare/measurement', 'bare/estimate', 'bare/command')


def role(name: str, seconds: float) -> int:
    import rclpy
    from sensor_msgs.msg import JointState

    from uav_payload_core import cdr
    from uav_payload_ros.node_support import QOS_DEPTH, make_executor, steady_clock

    rclpy.init()
    node = rclpy.create_node(f'bare_{name}')
    latencies: list[float] = []
    if name == 'source':
        pub = node.create_publisher(JointState, TOPICS[0], QOS_DEPTH)

        def tick():
            t_ns = node.get_clock().now().nanoseconds
            pub.publish(cdr.joint_state(t_ns, [0.0, 1.0, 0.0, 0.0]))

        node.create_timer(0.01, tick, clock=steady_clock())
    elif name.startswith('relay'):
        k = int(name[-1])
        pub = node.create_publisher(JointState, TOPICS[k], QOS_DEPTH)
        node.create_subscription(JointState, TOPICS[k - 1], pub.publish, QOS_DEPTH, raw=True)
    else:
        def on_last(data: bytes) -> None:
            latencies.append(1e-6 * (node.get_clock().now().nanoseconds - cdr.read_joint_state(data)[0]))

        node.create_subscription(JointState, TOPICS[-1], on_last, QOS_DEPTH, raw=True)
    executor = make_executor('events')
    executor.add_node(node)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.2)
    if latencies:
        lat = np.array(latencies[100:])  # after discovery
        print(f'{len(lat)} {np.percentile(lat, 50):.3f} {np.percentile(lat, 99):.3f} {lat.max():.2f}')
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def measure(seconds: float = 20.0) -> tuple[int, float, float, float]:
    """(messages, p50 ms, p99 ms, max ms) of the three-hop chain, each role in its own process."""
    from uav_payload_ros.middleware import suite_environment

    here = os.path.abspath(__file__)
    env = {**os.environ, **suite_environment(os.environ)}  # the suite's transport, as the launcher sets it
    procs = [subprocess.Popen([sys.executable, here, '--role', name, str(seconds + 3.0 - k)],
                              stdout=subprocess.PIPE, text=True, env=env)
             for k, name in enumerate(('probe', 'relay2', 'relay1', 'source'))]
    out = procs[0].communicate(timeout=seconds + 60)[0]
    for p in procs[1:]:
        p.wait(timeout=60)
    n, p50, p99, worst = out.split()
    return int(n), float(p50), float(p99), float(worst)


if __name__ == '__main__':
    if len(sys.argv) > 1 and sys.argv[1] == '--role':
        sys.exit(role(sys.argv[2], float(sys.argv[3])))
    n, p50, p99, worst = measure(float(sys.argv[1]) if len(sys.argv) > 1 else 20.0)
    print(f'bare three-hop chain: p50 {p50:.2f} ms, p99 {p99:.2f} ms, max {worst:.1f} ms ({n} messages)')
