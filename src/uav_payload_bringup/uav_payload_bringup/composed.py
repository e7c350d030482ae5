"""The composed suite: the sim, the estimator and the controller in one process on one executor, as
a component container would run them (the recorder stays a process of its own, so that a stall of
the loop never loses the bag).

    ros2 run uav_payload_bringup composed_suite --ros-args --params-file config/uav_payload.yaml
    launch_suite --composed ...

One process instead of three: one executor and one interpreter, and the messages between the three
stay inside the process (the middleware delivers them without a network hop); the price is that the
three share one thread: a slow step of one delays the others, and a crash stops all three.
"""

from __future__ import annotations

from uav_payload_control.controller_node import ControllerNode
from uav_payload_estimation.estimator_node import EstimatorNode
from uav_payload_ros.node_support import run_nodes
from uav_payload_sim.sim_node import SimNode

#: The nodes of the composed process, in creation order (the sim last: it waits for the others).
COMPOSED = (EstimatorNode, ControllerNode, SimNode)


def main(args=None) -> int:
    """Entry point of `ros2 run uav_payload_bringup composed_suite`."""
    return run_nodes(list(COMPOSED), args)


if __name__ == '__main__':
    raise SystemExit(main())
