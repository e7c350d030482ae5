"""The plant simulator node: steps the plant every Ts, publishes state and measurement,
applies the latest command at its next step, or its own failsafe's when commands stop (failsafe.py),
and stops on the ground.

    ros2 run uav_payload_sim sim_node --ros-args --params-file config/uav_payload.yaml
"""

from __future__ import annotations

import math
import time
from collections import deque

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rosgraph_msgs.msg import Clock

from sensor_msgs.msg import JointState

from uav_payload_core import cdr, visual
from uav_payload_core.commands import CommandError, input_from_wrench, wrench_from_input
from uav_payload_core.config import physical_params
from uav_payload_core.contract import APPLIED_COMMAND, CLOCK, COMMAND, MEASUREMENT, SIM_NODE, STATE
from uav_payload_core.latency import LatencyHistogram
from uav_payload_core.layout import joint_vectors
from uav_payload_core.model import payload_position
from uav_payload_core.parameters import SIM_PARAMETERS
from uav_payload_ros.node_support import (
    ERROR, LOOP_QOS, OK, STEP_HISTORY_DEPTH, WARN, LoopStats, MarkerPublisher, MessageError, ParameterError, SuiteNode,
    read_wrench_stamped, run, steady_clock,
)

from .failsafe import FailsafeSettings, FlightModes, Mode
from .disturbances import Disturbance
from .plant import plant_from_parameters

MAX_CATCH_UP_STEPS = 10
#: commands kept until their step comes (a stall of 0.64 s at 100 Hz)
PENDING_COMMANDS_KEPT = 64
LOCKSTEP_RESEND_S = 0.25


class SimNode(SuiteNode):
    """Plant simulator: realtime (wall clock) or lockstep (simulated time, /clock)."""

    def __init__(self) -> None:
        super().__init__(SIM_NODE, SIM_PARAMETERS)
        v = self.values
        try:
            self.physical = physical_params(v)
            self.plant = plant_from_parameters(v, self.physical)
            settings = FailsafeSettings.from_parameters(v)
        except ValueError as exc:
            raise ParameterError(f'{SIM_NODE}: {exc}') from None
        self.inputs = v['inputs']
        self.Ts_ns = int(round(v['Ts'] * 1e9))
        self.lockstep = v['time_mode'] == 'lockstep'
        self.modes = FlightModes(self.physical, self.inputs, settings, 0.0)
        self.transitions_reported = 0
        self.stale_commands = 0
        # commands not yet due, (stamp ns, input): after a stall of this process the queue holds
        # several, and each must fly from its own step, not the newest from the oldest step
        self.pending_commands: deque[tuple[int, np.ndarray]] = deque(maxlen=PENDING_COMMANDS_KEPT)
        # step to command arrival, here where it matters (real time only): the whole run and the last second
        self.latency = LatencyHistogram()
        self.latency_window = LatencyHistogram()
        self.state_pub = self.create_publisher(JointState, STATE.name, STEP_HISTORY_DEPTH)
        self.meas_pub = self.create_publisher(JointState, MEASUREMENT.name, STEP_HISTORY_DEPTH)
        self.applied_pub = self.create_publisher(WrenchStamped, APPLIED_COMMAND.name, STEP_HISTORY_DEPTH)
        # raw: the command is decoded by the project's CDR reader, not into a Python message
        self.create_subscription(WrenchStamped, COMMAND.name, self._on_command, LOOP_QOS, raw=True)
        self.on_parameters_change(self._apply)
        self.stats = LoopStats(v['Ts'])
        self.markers = MarkerPublisher(self, v['marker_rate_hz'], with_tf=True)
        self.trail = visual.TrailBuffer()
        self.commands_received = 0
        self.last_command_stamp_ns = -1
        self.lockstep_resends = 0
        self.lockstep_timeouts = 0
        self.skipped_steps = 0
        self.started = False
        self.ready_since = None
        if self.lockstep:
            self.clock_pub = self.create_publisher(Clock, CLOCK.name, STEP_HISTORY_DEPTH)
            self.t0_ns = 0
            self.published_at = 0.0
            self.last_send = 0.0
            self.create_timer(0.005, self._lockstep_watch, clock=steady_clock())
        else:
            self.t0_ns = self.get_clock().now().nanoseconds
            self.create_timer(v['Ts'], self._realtime_tick, clock=steady_clock())
        self.get_logger().info(f"{self.inputs} plant, {v['time_mode']} at Ts = {v['Ts']} s")

    def _now_s(self) -> float:
        """The failsafe's clock (s): the plant's own time, its step stamp (wall clock in real time,
        simulated time in lockstep). A command counts at its stamp, so the silence is the plant's time
        since the step a command answered: a stall of this process that the plant is simulated through
        flies the failsafe after command_timeout_s of plant time, not the last command open-loop."""
        return 1e-9 * self._step_stamp_ns()

    def _apply(self, new: dict) -> None:
        settings = FailsafeSettings.from_parameters(new)  # ValueError rejects the change
        self.modes.configure(settings)
        self.markers.set_rate(new['marker_rate_hz'])
        self.plant.sensor_noise_std = np.asarray(new['sensor_noise_std'], dtype=float)
        self.plant.sensor_bias = np.asarray(new['sensor_bias'], dtype=float)
        self.plant.disturbance = Disturbance.from_parameters(new)

    def _step_stamp_ns(self) -> int:
        return self.t0_ns + self.plant.k * self.Ts_ns

    def _publish_step(self) -> None:
        t_ns = self._step_stamp_ns()
        if self.lockstep:
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(t_ns, 1_000_000_000)
            self.clock_pub.publish(msg)
        # the measurement first: it starts the loop (estimator, controller); the middleware sends each
        # message to its readers before publish returns. Serialized by the project's CDR.
        self.meas_pub.publish(cdr.joint_state(t_ns, self.plant.measure().tolist()))
        position, velocity = joint_vectors(self.plant.x)
        self.state_pub.publish(cdr.joint_state(t_ns, position, velocity))
        self.stats.tick()
        if self.markers.due():  # the step is out: the drawing does not hold it back
            self._draw(t_ns)

    def _draw(self, t_ns: int) -> None:
        x, params = self.plant.x, self.plant.params
        self.trail.add(payload_position(x, params))
        shapes = visual.vehicle(x, params) + [visual.trail(self.trail.points),
                                              visual.label(x, self.plant.t, self._command_status())]
        self.markers.publish(shapes, t_ns, visual.transforms(x, params))

    def _command_status(self) -> str:
        mode = self.modes.mode
        if mode.on_ground:
            return self.plant.touchdown.describe()
        if not self.modes.commands:
            return f'{mode.value}: no command yet'
        silent = self._now_s() - self.modes.last_command_s  # the failsafe's own count, in plant time
        state = 'commands ok' if silent <= self.values['command_timeout_s'] else f'no command for {silent:.1f} s'
        return state if mode == Mode.EXTERNAL else f'FAILSAFE {mode.value}: {state}' if mode.failsafe \
            else f'{mode.value}: {state}'

    def _advance(self) -> None:
        """One step with the input of the current mode; the applied input is published with the step's stamp."""
        t_ns = self._step_stamp_ns()
        while self.pending_commands and self.pending_commands[0][0] <= t_ns:
            stamp_ns, command = self.pending_commands.popleft()
            self.modes.command(command, 1e-9 * stamp_ns)
        u = self.modes.input(self.plant.x, self._now_s())
        try:
            self.plant.advance(u)
        except FloatingPointError as exc:
            self.get_logger().error(f'{exc}; stopping the simulation', throttle_duration_sec=5.0)
            raise SystemExit(1) from None
        self.applied_pub.publish(cdr.wrench_stamped(t_ns, *wrench_from_input(u, self.inputs, self.physical)))
        touchdown = self.plant.touchdown
        if touchdown is not None and not self.modes.mode.on_ground:
            self.modes.touchdown(touchdown.crashed, self._now_s(), touchdown.describe())
        self._report_transitions()

    def _report_transitions(self) -> None:
        """Log each change of mode and publish the diagnostics at once, so the bag has every one."""
        new = self.modes.transitions_total - self.transitions_reported
        if new <= 0:
            return
        for t_s, old, mode, why in list(self.modes.transitions)[-new:]:
            text = f'{old.value} -> {mode.value} at t = {self.plant.t:.2f} s: {why}'
            if mode == Mode.CRASHED or mode.failsafe:
                self.get_logger().error(text)
            else:
                self.get_logger().info(text)
        self.transitions_reported = self.modes.transitions_total
        self.publish_diagnostics()

    def _on_command(self, data: bytes) -> None:
        try:
            t_ns, frame, (fx, fy, fz, tx, ty, tz) = read_wrench_stamped(data)
            u = input_from_wrench(frame, fy, fz, tx, self.inputs, self.physical)
            if not all(math.isfinite(v) for v in (fx, ty, tz)):
                raise CommandError('non-finite values')
        except (CommandError, MessageError) as exc:
            self.reject(COMMAND.name, str(exc))
            return
        if t_ns < self.last_command_stamp_ns:
            self.reject(COMMAND.name, 'stamp went backwards')
            return
        behind_s = 1e-9 * (self._step_stamp_ns() - t_ns)
        if self.started and behind_s > self.values['command_timeout_s']:
            # e.g. what a reliable writer re-sends after a link outage: too old to fly
            self.stale_commands += 1
            self.reject(COMMAND.name, f'stale command, {behind_s:.2f} s behind the plant')
            return
        self.last_command_stamp_ns = t_ns
        if not self.lockstep:
            latency_ms = 1e-6 * (self.get_clock().now().nanoseconds - t_ns)
            self.latency.add(latency_ms)
            self.latency_window.add(latency_ms)
        self.pending_commands.append((t_ns, u))
        self.commands_received += 1
        if self.lockstep and self.started and t_ns == self._step_stamp_ns():
            self._advance()
            self._lockstep_send()

    def _lockstep_send(self) -> None:
        self._publish_step()
        self.published_at = self.last_send = time.monotonic()

    def _lockstep_watch(self) -> None:
        now = time.monotonic()
        if not self.started:
            # step 0 goes out once the estimator listens and the controller can answer
            if self._suite_ready():
                self.started = True
                self.modes.start(self._now_s(), self.plant.x)
                self._lockstep_send()
            return
        # step 0 waits for its command however long discovery takes: the plant has not started, and
        # stepping it without one would make the run depend on how fast the suite found itself
        if self.modes.commands and now - self.published_at > self.values['lockstep_timeout_s']:
            self.lockstep_timeouts += 1
            self.get_logger().warn(f'no command for step {self.plant.k} within '
                                   f"{self.values['lockstep_timeout_s']} s; stepping with the last one",
                                   throttle_duration_sec=1.0)
            self._advance()
            self._lockstep_send()
        elif now - self.last_send > LOCKSTEP_RESEND_S:
            # same step again: estimator and controller answer a repeated stamp idempotently
            self.lockstep_resends += 1
            self._publish_step()
            self.last_send = now
            if not self.modes.commands:
                self.get_logger().info(f'step 0 sent {self.lockstep_resends + 1} times: waiting for the first command',
                                       throttle_duration_sec=5.0)

    def _suite_ready(self) -> bool:
        now = time.monotonic()
        if self.ready_since is None:
            if (self.meas_pub.get_subscription_count() >= self.values['start_subscribers']
                    and self.count_publishers(COMMAND.name) > 0):
                self.ready_since = now
            return False
        return now - self.ready_since >= self.values['start_delay_s']

    def _realtime_tick(self) -> None:
        if not self.started:
            if not self._suite_ready():
                return  # the plant waits at its initial state until estimator and controller are there
            self.started = True
            self.t0_ns = self.get_clock().now().nanoseconds
            self.modes.start(self._now_s(), self.plant.x)
            self._publish_step()
            return
        elapsed_ns = self.get_clock().now().nanoseconds - self.t0_ns
        behind = int(round(elapsed_ns / self.Ts_ns)) - self.plant.k
        if behind > MAX_CATCH_UP_STEPS:
            # a long stall: the plant moves on through it, but only the last step is published
            self.skipped_steps += behind - 1
            self.get_logger().warn(f'the plant process stalled for {behind * self.values["Ts"]:.2f} s: simulated '
                                   f'through, {behind - 1} steps not published', throttle_duration_sec=1.0)
            for _ in range(behind - 1):
                self._advance()
            behind = 1
        for _ in range(behind):
            self._advance()
            self._publish_step()

    def diagnostic_status(self):
        rate = self.stats.rate_hz()
        values = {
            'loop_rate_hz': rate, 'target_rate_hz': 1.0 / self.values['Ts'], 'step': self.plant.k,
            'sim_time_s': self.plant.t, 'deadline_misses': self.stats.deadline_misses,
            'max_period_ms': 1e3 * self.stats.max_period_s, 'commands_received': self.commands_received,
            'time_mode': self.values['time_mode'], 'markers_published': self.markers.published,
            'mode': self.modes.mode.value, 'failsafe_entries': self.modes.failsafe_entries,
            'stale_commands': self.stale_commands,
            'command_timeout_s': self.values['command_timeout_s'], 'loss_action': self.values['command_loss_action'],
        }
        if self.lockstep:
            values.update(lockstep_resends=self.lockstep_resends, lockstep_timeouts=self.lockstep_timeouts)
        else:
            values.update(command_latency_p50_ms=self.latency.percentile(50),
                          command_latency_p99_ms=self.latency.percentile(99), command_latency_max_ms=self.latency.max_ms,
                          command_latency_count=self.latency.count,
                          command_latency_p99_window_ms=self.latency_window.percentile(99))
            self.latency_window.reset()
        touchdown = self.plant.touchdown
        if touchdown is not None:
            values.update(touchdown_speed_m_s=touchdown.speed_m_s, touchdown_time_s=touchdown.t_s,
                          touchdown_body=touchdown.body)
            return (ERROR if touchdown.crashed else OK), touchdown.describe(), values
        mode = self.modes.mode
        if self.modes.awaiting_first_command:
            return WARN, 'waiting for the first command (onboard hold)', values
        if mode.failsafe:
            return ERROR, f'FAILSAFE {mode.value}: no command for over {self.values["command_timeout_s"]} s', values
        if mode == Mode.HANDOVER:
            return WARN, 'commands are back: handing over from the failsafe', values
        if self.lockstep:
            level = WARN if self.lockstep_timeouts else OK
            return level, 'waiting for the suite' if not self.started else 'stepping', values
        values['skipped_steps'] = self.skipped_steps
        if not self.started:
            return WARN, 'waiting for estimator and controller', values
        if self.commands_received == 0:
            return WARN, 'no command received yet', values
        if rate < 0.9 / self.values['Ts']:
            return ERROR if rate < 0.5 / self.values['Ts'] else WARN, f'loop rate {rate:.1f} Hz', values
        return OK, 'stepping', values


def main(args=None) -> int:
    """Entry point of `ros2 run uav_payload_sim sim_node`."""
    return run(SimNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
