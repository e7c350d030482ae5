"""The estimator node: the H-infinity Kalman filter (through EstimatorLoop) on each measurement,
predicting with the input the plant applied (or the latest command); publishes the full state estimate
(and, where the filter models the motors, their outputs as the estimate's effort).

    ros2 run uav_payload_estimation estimator_node --ros-args --params-file config/uav_payload.yaml
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import InertiaStamped, WrenchStamped
from sensor_msgs.msg import JointState

from uav_payload_core.commands import CommandError, actuator_efforts, input_from_wrench
from uav_payload_core.config import physical_params
from uav_payload_core.contract import APPLIED_COMMAND, COMMAND, ESTIMATE, ESTIMATOR_NODE, FORCE_ESTIMATE, MEASUREMENT, \
    PAYLOAD_ESTIMATE, WORLD_FRAME
from uav_payload_core.layout import N_MEASUREMENTS, PHI, joint_vectors
from uav_payload_core.parameters import ESTIMATOR_PARAMETERS
from uav_payload_core import cdr, visual
from uav_payload_ros.node_support import (
    ERROR, LOOP_QOS, OK, STEP_HISTORY_DEPTH, WARN, LoopStats, MarkerPublisher, MessageError, ParameterError, SuiteNode,
    Watchdog, read_joint_state, read_sample, read_wrench_stamped, run,
)

from .factory import filter_from_parameters
from .loop import Estimate, EstimatorLoop, StampError, payload_diagnostics
from uav_payload_core.sensing import ChannelError


class EstimatorNode(SuiteNode):
    """Runs the filter on measurements; predicts through gaps up to max_prediction_steps."""

    def __init__(self) -> None:
        super().__init__(ESTIMATOR_NODE, ESTIMATOR_PARAMETERS)
        v = self.values
        try:
            self.physical = physical_params(v)
            filter_from_parameters(v, np.zeros((1, N_MEASUREMENTS)))  # fail at start-up, not at the first measurement
        except ValueError as exc:
            raise ParameterError(f'{ESTIMATOR_NODE}: {exc}') from None
        self.inputs = v['inputs']
        # Under simulated time (lockstep) the sim waits for the command of each step before the next.
        self.loop = EstimatorLoop(v, wait_for_command=bool(self.get_parameter('use_sim_time').value))
        self.stats = LoopStats(v['Ts'])
        self.pub = self.create_publisher(JointState, ESTIMATE.name, STEP_HISTORY_DEPTH)
        # the payload learnt in flight, each step (raw: the project's CDR)
        self.payload_pub = (self.create_publisher(InertiaStamped, PAYLOAD_ESTIMATE.name, STEP_HISTORY_DEPTH)
                            if v['payload_estimation'] else None)
        self.last_payload = None
        # the force on the UAV beyond the model (the wind states), each step, for a law that compensates it
        self.force_pub = (self.create_publisher(WrenchStamped, FORCE_ESTIMATE.name, STEP_HISTORY_DEPTH)
                          if v['wind_force_noise_n2_s'] > 0.0 else None)
        # raw: decoded by the project's CDR reader, not into Python messages
        self.create_subscription(JointState, MEASUREMENT.name, self._on_measurement, LOOP_QOS, raw=True)
        # the input the plant applied (its failsafe's too, so the filter stays true through one), or the commands
        self.input_topic = APPLIED_COMMAND if v['input_source'] == 'applied' else COMMAND
        self.create_subscription(WrenchStamped, self.input_topic.name, self._on_command, LOOP_QOS, raw=True)
        if self.input_topic is APPLIED_COMMAND:
            # the commands too: predictions through missing measurements fly them (EstimatorLoop.on_command_sent)
            self.create_subscription(WrenchStamped, COMMAND.name, self._on_command_sent, LOOP_QOS, raw=True)
        self.on_parameters_change(self._apply)
        # the estimate's ghost: drawn here, where the estimate is, on the suite's marker topic
        self.markers = MarkerPublisher(self, v['marker_rate_hz'])
        # asleep while measurements come; after 1.5 Ts without one, predicts through the gap every Ts
        self.watchdog = Watchdog(self, 1.5 * v['Ts'], v['Ts'], self._watch_measurements, late_s=3.0 * v['Ts'])
        self.get_logger().info(f"H-infinity Kalman filter, theta = {v['theta']}, {self.inputs} inputs from "
                               f"{self.input_topic.name}, sensors {v['sensor_suite']}")

    def _apply(self, new: dict) -> None:
        self.loop.configure(new)
        self.markers.set_rate(new['marker_rate_hz'])

    def _read_input(self, data: bytes, topic: str) -> tuple[int, np.ndarray] | None:
        """(stamp ns, input) of a WrenchStamped on topic, or None (rejected and counted)."""
        try:
            t_ns, frame, (_, fy, fz, tx, _, _) = read_wrench_stamped(data)
            return t_ns, input_from_wrench(frame, fy, fz, tx, self.inputs, self.physical)
        except (CommandError, MessageError) as exc:
            self.reject(topic, str(exc))
            return None

    def _on_command_sent(self, data: bytes) -> None:
        command = self._read_input(data, COMMAND.name)
        if command is not None:
            self.loop.on_command_sent(command[1][None, :], command[0])

    def _on_command(self, data: bytes) -> None:
        applied = self._read_input(data, self.input_topic.name)
        if applied is None:
            return
        t_ns, u = applied
        released = self.loop.on_command(u[None, :], t_ns)  # the loop of one run
        if released:
            self.stats.tick()  # a measurement that waited for this command is processed now
        self._publish(released)

    def _on_measurement(self, data: bytes) -> None:
        self.watchdog.kick()
        restarts = self.loop.restarts
        try:
            if self.loop.multirate:
                t_ns, channels, values = read_sample(data)
                estimates = self.loop.on_sample(channels, values, t_ns, self.get_clock().now().nanoseconds)
            else:
                t_ns, y, _ = read_joint_state(data, with_velocity=False)
                estimates = self.loop.on_measurement([y], t_ns, self.get_clock().now().nanoseconds)
        except (MessageError, StampError, ChannelError) as exc:
            self.reject(MEASUREMENT.name, str(exc))
            return
        if self.loop.restarts != restarts:
            self.get_logger().error('measurement too long after the last one: restarted the filter')
        if not self.loop.waiting:
            self.stats.tick()
        self._publish(estimates)

    def _publish(self, estimates: list[Estimate]) -> None:
        for estimate in estimates:
            x = estimate.x[0]
            position, velocity = joint_vectors(x)
            # the motors' outputs, where the filter models them: the generalised forces on the joints
            effort = () if estimate.actuators is None else actuator_efforts(estimate.actuators[0], x[PHI],
                                                                            self.inputs, self.physical)
            if estimate.uav_force_n is not None:
                # before the estimate: a compensating law acts on the estimate with this step's force
                fy, fz = estimate.uav_force_n[0].tolist()
                self.force_pub.publish(cdr.wrench_stamped(estimate.stamp_ns, WORLD_FRAME, fy, fz, 0.0))
            self.pub.publish(cdr.joint_state(estimate.stamp_ns, position, velocity, effort=effort))
            if estimate.payload is not None:
                self.last_payload = estimate.payload
                mass_kg, length_m = estimate.payload.value[0].tolist()
                self.payload_pub.publish(cdr.payload_inertia(estimate.stamp_ns, '', mass_kg, length_m))
        if estimates and self.markers.due():
            last = estimates[-1]
            self.markers.publish(visual.vehicle(last.x[0], self.physical, ns='estimate/', alpha=0.3), last.stamp_ns)

    def _watch_measurements(self, on_time: bool) -> None:
        estimate = self.loop.tick(self.get_clock().now().nanoseconds, on_time)
        if estimate is not None:
            self._publish([estimate])

    def diagnostic_status(self):
        loop = self.loop
        values = {
            'loop_rate_hz': self.stats.rate_hz(), 'target_rate_hz': 1.0 / self.values['Ts'],
            'deadline_misses': self.stats.deadline_misses, 'max_period_ms': 1e3 * self.stats.max_period_s,
            'theta': self.values['theta'], 'missed_measurement_steps': loop.gap_steps,
            'predicting_without_measurement': loop.predicted_without_measurement, 'filter_restarts': loop.restarts,
            'condition_violations': int(loop.filter.violations[0]) if loop.filter is not None else 0,
            'warmup_left': loop.warmup_left, 'sensor_suite': self.values['sensor_suite'],
        }
        if loop.multirate:
            values['refused_samples'] = loop.refused_samples
            values['samples_before_position'] = loop.samples_before_position
        if self.last_payload is not None:
            p = self.last_payload
            values.update(payload_diagnostics(p.value[0], p.std[0], p.observed[0]))
        force = loop.wind_force_estimate_n
        if force is not None:
            values['wind_force_estimate_y_n'], values['wind_force_estimate_z_n'] = float(force[0, 0]), float(force[0, 1])
        if loop.filter is None:
            return WARN, 'waiting for the first measurement', values
        if loop.warmup_left:
            return WARN, f'filter warming up ({loop.warmup_left} measurements to go)', values
        if loop.withheld:
            return ERROR, 'no measurements: prediction limit reached, estimate withheld', values
        if loop.predicted_without_measurement:
            return WARN, f'predicting without measurements ({loop.predicted_without_measurement} steps)', values
        if loop.filter.violations[0]:
            return WARN, 'H-infinity condition violated at some steps (fell back to theta = 0)', values
        return OK, 'estimating', values


def main(args=None) -> int:
    """Entry point of `ros2 run uav_payload_estimation estimator_node`."""
    return run(EstimatorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
