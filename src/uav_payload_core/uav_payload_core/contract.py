"""The interface contract of the suite (docs/interfaces.md and the README's topic table),
defined once: topic names and message types, frames and node names. The nodes, the recorder, the
bag writer and reader, the launcher and the benchmarks are all built from these definitions."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Topic:
    """A topic: name (relative to the node's namespace unless it starts with '/') and its message
    type in rosbag2 form ('sensor_msgs/msg/JointState')."""

    name: str
    msgtype: str

    @property
    def key(self) -> str:
        """The last name component ('state', 'command', ...): how the bag reader finds it in any namespace."""
        return self.name.rsplit('/', 1)[-1]

    def resolved(self, namespace: str = '/') -> str:
        """The absolute name under a namespace ('/' or '' for none)."""
        if self.name.startswith('/'):
            return self.name
        ns = '/' + namespace.strip('/')
        return ns.rstrip('/') + '/' + self.name


JOINT_STATE = 'sensor_msgs/msg/JointState'
WRENCH_STAMPED = 'geometry_msgs/msg/WrenchStamped'
POINT_STAMPED = 'geometry_msgs/msg/PointStamped'

JOINT_TRAJECTORY = 'trajectory_msgs/msg/JointTrajectory'

STATE = Topic('uav_payload/state', JOINT_STATE)
MEASUREMENT = Topic('uav_payload/measurement', JOINT_STATE)
ESTIMATE = Topic('uav_payload/state_estimate', JOINT_STATE)
COMMAND = Topic('uav_payload/command', WRENCH_STAMPED)
#: The input the plant applied over each step (the stamp's), from the sim: the command, or its own
#: failsafe's, or a blend of the two in a handover; the command's frame convention.
APPLIED_COMMAND = Topic('uav_payload/applied_command', WRENCH_STAMPED)
SETPOINT = Topic('uav_payload/setpoint', POINT_STAMPED)
INERTIA_STAMPED = 'geometry_msgs/msg/InertiaStamped'
#: The payload the estimator learns in flight (estimator payload_estimation), stamped with each estimate's
#: step: its mass m (kg) and where it hangs, com = (0, 0, -l) from the link's attachment along the link (l
#: the link's length, m; no tf frame: frame_id empty), and its inertia about the attachment (m l^2).
PAYLOAD_ESTIMATE = Topic('uav_payload/payload_estimate', INERTIA_STAMPED)
#: The world force on the UAV the estimator finds beyond its model (estimator wind_force_noise_n2_s > 0: a
#: wind, a gust), stamped with each estimate's step: force (0, Fy, Fz) in N in the world frame, torque 0.
FORCE_ESTIMATE = Topic('uav_payload/force_estimate', WRENCH_STAMPED)
#: The reference state x_d(t) the controller tracks at each step (the state's layout), from the controller.
REFERENCE = Topic('uav_payload/reference', JOINT_STATE)
#: Trajectories for the controller to follow: joint names y, z; positions at time_from_start (you).
TRAJECTORY = Topic('uav_payload/trajectory', JOINT_TRAJECTORY)
#: What the controller acts on, from the controller: each setpoint it accepted (its initial one at its
#: first estimate too), stamped with the step it takes effect at, and each trajectory it flies (y, z
#: order, the UAV's or the payload's points as sent), stamped with the step it starts at. Reliable and
#: transient local (LATCHED_TOPICS): a recorder or a tool that joins late still gets the latest ones,
#: and a setpoint sent by a publisher that left before the recorder heard it is in the bag all the same.
ACCEPTED_SETPOINT = Topic('uav_payload/accepted_setpoint', POINT_STAMPED)
ACCEPTED_TRAJECTORY = Topic('uav_payload/accepted_trajectory', JOINT_TRAJECTORY)
LATCHED_TOPICS: tuple[Topic, ...] = (ACCEPTED_SETPOINT, ACCEPTED_TRAJECTORY)
DIAGNOSTICS = Topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')
CLOCK = Topic('/clock', 'rosgraph_msgs/msg/Clock')
PARAMETER_EVENTS = Topic('/parameter_events', 'rcl_interfaces/msg/ParameterEvent')

#: What RViz and Foxglove draw: the vehicle (sim), the estimate's ghost (estimator), the setpoint and the
#: reference (controller), each in its own namespaces, at marker_rate_hz.
MARKERS = Topic('uav_payload/markers', 'visualization_msgs/msg/MarkerArray')
#: world -> uav_body -> payload, from the sim where tf2_msgs is installed.
TF = Topic('/tf', 'tf2_msgs/msg/TFMessage')
#: The suite's own data topics: those of interfaces.md, then the applied command, the reference, the trajectories
#: and the markers.
SUITE_TOPICS: tuple[Topic, ...] = (STATE, MEASUREMENT, ESTIMATE, COMMAND, APPLIED_COMMAND, SETPOINT, REFERENCE,
                                   TRAJECTORY, MARKERS, ACCEPTED_SETPOINT, ACCEPTED_TRAJECTORY, PAYLOAD_ESTIMATE,
                                   FORCE_ESTIMATE)
#: The joint names of a trajectory.
TRAJECTORY_JOINTS: tuple[str, ...] = ('y', 'z')
#: The users' requests, which only the controller subscribes to: a one-shot publisher (`ros2 topic pub
#: --once -w 1`) leaves after its first match, so a second subscriber that matched first (a recorder)
#: would take the one message and the controller never hear it. The bag has what the controller
#: accepted instead (ACCEPTED_SETPOINT, ACCEPTED_TRAJECTORY), stamped with the step it acts at.
REQUEST_TOPICS: tuple[Topic, ...] = (SETPOINT, TRAJECTORY)
#: What the recorder writes: the suite's topics but the requests, every node's health, parameter
#: changes and the clock.
RECORDED_TOPICS: tuple[Topic, ...] = tuple(t for t in SUITE_TOPICS if t not in REQUEST_TOPICS) + (
    DIAGNOSTICS, CLOCK, PARAMETER_EVENTS, TF)

#: The world frame (z up, REP 103) and the UAV body frame of a physical command.
def diagnostic_name(node: str) -> str:
    """The name of a node's DiagnosticStatus on /diagnostics (live, and in offline bags)."""
    return f'uav_payload: {node}'


WORLD_FRAME = 'world'
BODY_FRAME = 'uav_body'

SIM_NODE = 'sim_node'
ESTIMATOR_NODE = 'estimator_node'
CONTROLLER_NODE = 'controller_node'
RECORDER_NODE = 'recorder_node'
#: The nodes of the closed loop (each has a section in the params file).
LOOP_NODES: tuple[str, ...] = (SIM_NODE, ESTIMATOR_NODE, CONTROLLER_NODE)
