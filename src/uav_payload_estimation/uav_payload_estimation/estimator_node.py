"""The estimator node: H-infinity Kalman filter update on each measurement, predicting with the
latest command; publishes the full state estimate.

    ros2 run uav_payload_estimation estimator_node --ros-args --params-file config/uav_payload.yaml
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from uav_payload_sim.commands import CommandError, input_from_wrench
from uav_payload_sim.config import physical_params
from uav_payload_sim.layout import joint_vectors
from uav_payload_sim.model import equilibrium_input
from uav_payload_sim.node_support import (
    ERROR, OK, QOS_DEPTH, TOPIC_COMMAND, TOPIC_ESTIMATE, TOPIC_MEASUREMENT, WARN, LoopStats, MessageError,
    ParameterError, StallGuard, SuiteNode, joint_state, parse_joint_state, run, stamp_ns, steady_clock,
)

from .hinf_filter import HinfKalmanFilter
from .parameters import ESTIMATOR_PARAMETERS, filter_from_parameters


class EstimatorNode(SuiteNode):
    """Runs the filter on measurements; predicts through gaps up to max_prediction_steps."""

    def __init__(self) -> None:
        super().__init__('estimator_node', ESTIMATOR_PARAMETERS)
        v = self.values
        try:
            self.physical = physical_params(v)
            filter_from_parameters(v, np.zeros(4))  # fail at start-up, not at the first measurement
        except ValueError as exc:
            raise ParameterError(f'estimator_node: {exc}') from None
        self.inputs = v['inputs']
        self.Ts_ns = int(round(v['Ts'] * 1e9))
        self.filter: HinfKalmanFilter | None = None
        self.u = equilibrium_input(self.physical, self.inputs)
        self.filter_stamp_ns = None  # time of the filter's current estimate
        self.last_measurement_stamp_ns = None
        self.last_measurement_wall = None
        self.predicted_without_measurement = 0
        self.gap_steps = 0
        self.restarts = 0
        self.stats = LoopStats(v['Ts'])
        self.pub = self.create_publisher(JointState, TOPIC_ESTIMATE, QOS_DEPTH)
        self.create_subscription(JointState, TOPIC_MEASUREMENT, self._on_measurement, QOS_DEPTH)
        self.create_subscription(WrenchStamped, TOPIC_COMMAND, self._on_command, QOS_DEPTH)
        self.on_parameters_change(self._apply)
        self.sim_time = bool(self.get_parameter('use_sim_time').value)
        self.u_stamp_ns = -1
        self.pending: JointState | None = None
        self.stall_guard = StallGuard(v['Ts'])
        self.create_timer(v['Ts'], self._watch_measurements, clock=steady_clock())
        self.get_logger().info(f"H-infinity Kalman filter, theta = {v['theta']}, {self.inputs} inputs")

    def _apply(self, new: dict) -> None:
        probe = filter_from_parameters(new, np.zeros(4))  # raises ValueError on a bad combination
        if self.filter is not None:
            self.filter.set_noise(probe.Q, probe.R)
            self.filter.set_theta(probe.theta, probe.W)

    def _on_command(self, msg: WrenchStamped) -> None:
        try:
            self.u = input_from_wrench(msg.header.frame_id, msg.wrench.force.y, msg.wrench.force.z,
                                       msg.wrench.torque.x, self.inputs, self.physical)
        except CommandError as exc:
            self.reject(TOPIC_COMMAND, str(exc))
            return
        self.u_stamp_ns = stamp_ns(msg)
        if self.pending is not None and self.u_stamp_ns >= self.last_measurement_stamp_ns:
            pending, self.pending = self.pending, None
            self._on_measurement(pending)

    def _on_measurement(self, msg: JointState) -> None:
        # Under simulated time the sim steps only once the command of the last step exists: wait for it,
        # as it may reach us after the next measurement, so that every run predicts with the same input.
        if (self.sim_time and self.filter is not None and self.last_measurement_stamp_ns is not None
                and self.u_stamp_ns < self.last_measurement_stamp_ns
                and stamp_ns(msg) > self.last_measurement_stamp_ns):
            self.pending = msg
            return
        self._process_measurement(msg)

    def _process_measurement(self, msg: JointState) -> None:
        try:
            y, _ = parse_joint_state(msg, with_velocity=False)
        except MessageError as exc:
            self.reject(TOPIC_MEASUREMENT, str(exc))
            return
        t_ns = stamp_ns(msg)
        if t_ns == self.last_measurement_stamp_ns:
            self._publish()  # a repeated step (lockstep re-send): answer it again, unchanged
            return
        if self.last_measurement_stamp_ns is not None and t_ns < self.last_measurement_stamp_ns:
            self.reject(TOPIC_MEASUREMENT, 'stamp went backwards')
            return
        if self.filter is not None:
            steps = int(round((t_ns - self.last_measurement_stamp_ns) / self.Ts_ns))
            if steps > self.values['max_prediction_steps']:
                self.get_logger().error(f'measurement {steps} steps after the last one: restarting the filter')
                self.filter = None
                self.restarts += 1
        self.last_measurement_stamp_ns = t_ns
        self.last_measurement_wall = self.get_clock().now().nanoseconds
        if self.filter is None:
            self.filter = filter_from_parameters(self.values, y)
            self.filter_stamp_ns = None
        else:
            # redo any prediction the watch timer made from the last update, now that the gap is known
            self.filter.x, self.filter.P = self._posterior
            self.gap_steps += max(0, steps - 1)
            for _ in range(max(1, steps)):
                self.filter.predict(self.u)
        self.filter.update(y)
        self._posterior = (self.filter.x.copy(), self.filter.P.copy())
        if self.filter_stamp_ns is None or t_ns > self.filter_stamp_ns:
            self.filter_stamp_ns = t_ns
            self.predicted_without_measurement = 0
            self._publish()
        else:
            # a late measurement: estimates up to filter_stamp_ns are out already and time never goes back,
            # so carry the corrected estimate forward to it and publish from the next step on
            ahead = int(round((self.filter_stamp_ns - t_ns) / self.Ts_ns))
            for _ in range(ahead):
                self.filter.predict(self.u)
            self.predicted_without_measurement = ahead
        self.stats.tick()

    def _publish(self) -> None:
        position, velocity = joint_vectors(self.filter.x)
        self.pub.publish(joint_state(self.filter_stamp_ns, position, velocity))

    def _watch_measurements(self) -> None:
        # Under simulated time (lockstep) the sim waits for us: a gap there is not a lost measurement.
        on_time = self.stall_guard.on_time()
        if self.filter is None or self.sim_time:
            return
        if not on_time:
            self.last_measurement_wall = self.get_clock().now().nanoseconds
            return
        behind_ns = self.get_clock().now().nanoseconds - self.last_measurement_wall
        if behind_ns < 1.5 * self.Ts_ns * (self.predicted_without_measurement + 1):
            return
        if self.predicted_without_measurement >= self.values['max_prediction_steps']:
            return
        self.filter.predict(self.u)
        self.predicted_without_measurement += 1
        self.filter_stamp_ns += self.Ts_ns
        self._publish()

    def diagnostic_status(self):
        values = {
            'loop_rate_hz': self.stats.rate_hz(), 'target_rate_hz': 1.0 / self.values['Ts'],
            'deadline_misses': self.stats.deadline_misses, 'max_period_ms': 1e3 * self.stats.max_period_s,
            'theta': self.values['theta'], 'missed_measurement_steps': self.gap_steps,
            'predicting_without_measurement': self.predicted_without_measurement, 'filter_restarts': self.restarts,
            'condition_violations': self.filter.violations if self.filter is not None else 0,
        }
        if self.filter is None:
            return WARN, 'waiting for the first measurement', values
        if self.predicted_without_measurement >= self.values['max_prediction_steps']:
            return ERROR, 'no measurements: prediction limit reached, estimate withheld', values
        if self.predicted_without_measurement:
            return WARN, f'predicting without measurements ({self.predicted_without_measurement} steps)', values
        if self.filter.violations:
            return WARN, 'H-infinity condition violated at some steps (fell back to theta = 0)', values
        return OK, 'estimating', values


def main(args=None) -> int:
    """Entry point of `ros2 run uav_payload_estimation estimator_node`."""
    return run(EstimatorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
