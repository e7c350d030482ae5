"""The plant simulator node: steps the plant every Ts, publishes state and measurement,
applies the latest command at its next step, or its own failsafe's when commands stop (failsafe.py),
and stops on the ground.

    ros2 run uav_payload_sim sim_node --ros-args --params-file config/uav_payload.yaml
"""

from __future__ import annotations

import math
import time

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
from .link import CommandLink
from .disturbances import Disturbance
from .plant import Plant
from .stepper import TICK_ALLOWANCE_NS, LockstepPacer, SimLoop, TensionWatch, realtime_due, scheduled_tick_ns


class SimNode(SuiteNode):
    """Plant simulator: realtime (wall clock) or lockstep (simulated time, /clock)."""

    def __init__(self) -> None:
        super().__init__(SIM_NODE, SIM_PARAMETERS)
        v = self.values
        try:
            self.physical = physical_params(v)
            self.plant = Plant.from_parameters([v])  # one run: the float path
            settings = FailsafeSettings.from_parameters(v)
        except ValueError as exc:
            raise ParameterError(f'{SIM_NODE}: {exc}') from None
        self.inputs = v['inputs']
        self.lockstep = v['time_mode'] == 'lockstep'
        self.modes = FlightModes(self.physical, self.inputs, settings, 0.0)
        self.loop = SimLoop(self.plant, self.modes, int(round(v['Ts'] * 1e9)), v['command_timeout_s'],
                            CommandLink.from_parameters(v))
        self.transitions_reported = 0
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
        self.skipped_steps = 0
        self.ready_since = None
        # real time: the plant has stepped on the command of its step, and that step goes out at its time
        self.stepped_ahead = False
        self.cable_watch = TensionWatch(0.1 * self.physical.m * self.physical.g)
        if self.lockstep:
            self.clock_pub = self.create_publisher(Clock, CLOCK.name, STEP_HISTORY_DEPTH)
            self.pacer = LockstepPacer(v['lockstep_timeout_s'])
            self.create_timer(0.005, self._lockstep_watch, clock=steady_clock())
        else:
            self.loop.t0_ns = self.get_clock().now().nanoseconds
            self.tick_timer = self.create_timer(v['Ts'], self._realtime_tick, clock=steady_clock())
        extras = [f"{name} {v[key]:g} s" for name, key in (('lift lag', 'lift_time_constant_s'),
                                                            ('torque lag', 'torque_time_constant_s'),
                                                            ('command delay', 'command_delay_s'),
                                                            ('jitter', 'command_delay_jitter_s')) if v[key]]
        if v['sensor_suite'] != 'paper':
            extras.append(f"sensors {v['sensor_suite']}")
        self.get_logger().info(f"{self.inputs} plant, {v['time_mode']} at Ts = {v['Ts']} s"
                               + (f" ({', '.join(extras)})" if extras else ''))

    def _apply(self, new: dict) -> None:
        settings = FailsafeSettings.from_parameters(new)  # ValueError rejects the change
        self.modes.configure(settings)
        self.markers.set_rate(new['marker_rate_hz'])
        self.plant.set_sensor_errors(new['sensor_noise_std'], new['sensor_bias'])
        self.plant.set_disturbances([Disturbance.from_parameters(new)])
        old = self.values
        if (new['payload_mass_step_kg'], new['payload_mass_step_time_s']) != (old['payload_mass_step_kg'],
                                                                               old['payload_mass_step_time_s']):
            self.plant.set_mass_step(new['payload_mass_step_time_s'], new['payload_mass_step_kg'])
            self.get_logger().info(f"payload mass {new['payload_mass_step_kg']} kg from "
                                   f"t = {new['payload_mass_step_time_s']} s on")
        self.loop.command_timeout_s = new['command_timeout_s']
        if self.lockstep:
            self.pacer.timeout_s = new['lockstep_timeout_s']

    def _publish_step(self) -> None:
        t_ns = self.loop.step_stamp_ns
        if self.lockstep:
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(t_ns, 1_000_000_000)
            self.clock_pub.publish(msg)
        # the measurement first: it starts the loop (estimator, controller); the middleware sends each
        # message to its readers before publish returns. Serialized by the project's CDR.
        if self.plant.sampler is None:
            self.meas_pub.publish(cdr.joint_state(t_ns, self.plant.measure()[0].tolist()))
        else:
            # a suite's samples as they arrive, stamped when taken, named by their channels: late ones
            # first, the step's own last (its channels may be none: the step's tick)
            for arrival in self.plant.arrivals():
                self.meas_pub.publish(cdr.joint_state(self.loop.t0_ns + arrival.taken * self.loop.Ts_ns,
                                                      arrival.values[0].tolist(), names=arrival.channels))
        position, velocity = joint_vectors(self.plant.states[0].tolist())
        tension = float(self.plant.link_tension_n()[0])
        self.cable_watch.observe(tension)
        self.state_pub.publish(cdr.joint_state(t_ns, position, velocity, effort=(0.0, 0.0, tension, 0.0)))
        self.stats.tick()
        if self.markers.due():  # the step is out: the drawing does not hold it back
            self._draw(t_ns)

    def _draw(self, t_ns: int) -> None:
        x, params = self.plant.states[0].tolist(), self.plant.params.run(0)
        self.trail.add(payload_position(x, params))
        shapes = visual.vehicle(x, params) + [visual.trail(self.trail.points),
                                              visual.label(x, self.plant.t, self._command_status())]
        self.markers.publish(shapes, t_ns, visual.transforms(x, params))

    def _command_status(self) -> str:
        mode = self.modes.mode
        if mode.on_ground:
            return self.plant.touchdown_of(0).describe()
        if not self.modes.commands:
            return f'{mode.value}: no command yet'
        silent = self.loop.now_s - self.modes.last_command_s  # the failsafe's own count, in plant time
        state = 'commands ok' if silent <= self.values['command_timeout_s'] else f'no command for {silent:.1f} s'
        return state if mode == Mode.EXTERNAL else f'FAILSAFE {mode.value}: {state}' if mode.failsafe \
            else f'{mode.value}: {state}'

    def _advance(self) -> None:
        """One step with the input of the current mode; the applied input is published with the step's stamp."""
        t_ns = self.loop.step_stamp_ns
        try:
            u = self.loop.advance()
        except FloatingPointError as exc:
            self.get_logger().error(f'{exc}; stopping the simulation', throttle_duration_sec=5.0)
            raise SystemExit(1) from None
        self.applied_pub.publish(cdr.wrench_stamped(t_ns, *wrench_from_input(u, self.inputs, self.physical)))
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
        refused = self.loop.command(t_ns, u)
        if refused is not None:
            self.reject(COMMAND.name, refused)
            return
        if not self.lockstep:
            latency_ms = 1e-6 * (self.get_clock().now().nanoseconds - t_ns)
            self.latency.add(latency_ms)
            self.latency_window.add(latency_ms)
            if self.loop.started and not self.stepped_ahead and t_ns == self.loop.step_stamp_ns:
                # the step's command is here: step now, publish at the step's time (the tick then only
                # publishes, and the measurement leaves sooner after its stamp); a second command for
                # this step flies from the next
                self._advance()
                self.stepped_ahead = True
        elif self.loop.started and t_ns == self.loop.step_stamp_ns:
            self._advance()
            self._lockstep_send()

    def _lockstep_send(self) -> None:
        self._publish_step()
        self.pacer.sent(time.monotonic())

    def _lockstep_watch(self) -> None:
        if not self.loop.started:
            # step 0 goes out once the estimator listens and the controller can answer
            if self._suite_ready():
                self.loop.start(0)
                self._lockstep_send()
            return
        due = self.pacer.due(time.monotonic(), bool(self.modes.commands))
        if due == LockstepPacer.TIMEOUT:
            self.get_logger().warn(f'no command for step {self.plant.k} within '
                                   f"{self.values['lockstep_timeout_s']} s; stepping with the last one",
                                   throttle_duration_sec=1.0)
            self._advance()
            self._lockstep_send()
        elif due == LockstepPacer.RESEND:
            self._publish_step()
            if not self.modes.commands:
                self.get_logger().info(f'step 0 sent {self.pacer.resends + 1} times: waiting for the first command',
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
        if not self.loop.started:
            if not self._suite_ready():
                return  # the plant waits at its initial state until estimator and controller are there
            # the steps' stamps on the timer's schedule (from this tick's due time, not its late now)
            self.loop.start(scheduled_tick_ns(self.get_clock().now().nanoseconds,
                                              self.tick_timer.time_until_next_call(), self.loop.Ts_ns)
                            + TICK_ALLOWANCE_NS)
            self._publish_at_stamp()
            return
        now_ns = self.get_clock().now().nanoseconds
        if self.stepped_ahead:
            if now_ns < self.loop.step_stamp_ns - self.loop.Ts_ns // 2:
                return  # a tick early for the step stepped ahead: it goes out at its time
            self.stepped_ahead = False
            self._publish_at_stamp()
        due = realtime_due(self.loop, now_ns)
        if due.silent:
            # a long stall: the plant moves on through it, but only the last step is published
            self.skipped_steps += due.silent
            self.get_logger().warn(f'the plant process stalled for {(due.silent + 1) * self.values["Ts"]:.2f} s: '
                                   f'simulated through, {due.silent} steps not published', throttle_duration_sec=1.0)
            for _ in range(due.silent):
                self._advance()
        for _ in range(due.published):
            self._advance()
            self._publish_at_stamp()

    def _publish_at_stamp(self) -> None:
        """Real time: the step goes out at its stamp, the tick served before it waiting (at most Ts / 2)."""
        wait_ns = self.loop.step_stamp_ns - self.get_clock().now().nanoseconds
        if wait_ns > 0:
            time.sleep(1e-9 * min(wait_ns, self.loop.Ts_ns // 2))
        self._publish_step()

    def diagnostic_status(self):
        rate = self.stats.rate_hz()
        values = {
            'loop_rate_hz': rate, 'target_rate_hz': 1.0 / self.values['Ts'], 'step': self.plant.k,
            'sim_time_s': self.plant.t, 'deadline_misses': self.stats.deadline_misses,
            'max_period_ms': 1e3 * self.stats.max_period_s, 'commands_received': self.loop.commands_received,
            'time_mode': self.values['time_mode'], 'markers_published': self.markers.published,
            'mode': self.modes.mode.value, 'failsafe_entries': self.modes.failsafe_entries,
            'stale_commands': self.loop.stale_commands,
            'command_timeout_s': self.values['command_timeout_s'], 'loss_action': self.values['command_loss_action'],
        }
        if self.lockstep:
            values.update(lockstep_resends=self.pacer.resends, lockstep_timeouts=self.pacer.timeouts)
        else:
            values.update(command_latency_p50_ms=self.latency.percentile(50),
                          command_latency_p99_ms=self.latency.percentile(99), command_latency_max_ms=self.latency.max_ms,
                          command_latency_count=self.latency.count,
                          command_latency_p99_window_ms=self.latency_window.percentile(99))
            self.latency_window.reset()
        values.update(self.cable_watch.values(self.plant.cable))
        touchdown = self.plant.touchdown_of(0)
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
        low = self.cable_watch.window_low()
        if low is not None:
            return WARN, (f'the rigid-link model the controller relies on is violated: link tension down to {low:.2f} N '
                          f'(below 0.1 m g = {self.cable_watch.threshold_n:.2f} N)'), values
        if self.lockstep:
            level = WARN if self.pacer.timeouts else OK
            return level, 'waiting for the suite' if not self.loop.started else 'stepping', values
        values['skipped_steps'] = self.skipped_steps
        if not self.loop.started:
            return WARN, 'waiting for estimator and controller', values
        if self.loop.commands_received == 0:
            return WARN, 'no command received yet', values
        if rate < 0.9 / self.values['Ts']:
            return ERROR if rate < 0.5 / self.values['Ts'] else WARN, f'loop rate {rate:.1f} Hz', values
        return OK, 'stepping', values


def main(args=None) -> int:
    """Entry point of `ros2 run uav_payload_sim sim_node`."""
    return run(SimNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
