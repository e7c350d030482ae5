"""The controller node: a command of the configured law (controller_type) for each state estimate,
towards the latest valid setpoint; when the estimates stop, no more commands (the vehicle's own failsafe
takes over) or a blind hover (estimate_loss_action).

    ros2 run uav_payload_control controller_node --ros-args --params-file config/uav_payload.yaml
"""

from __future__ import annotations

import functools
import math
import multiprocessing
import os
import signal
import struct
import threading
import time
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool

import numpy as np

from geometry_msgs.msg import InertiaStamped, PointStamped, WrenchStamped
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from uav_payload_core.commands import CommandError, input_from_efforts, wrench_from_input
from uav_payload_core.config import physical_params
from uav_payload_core.contract import ACCEPTED_SETPOINT, ACCEPTED_TRAJECTORY, COMMAND, CONTROLLER_NODE, ESTIMATE, \
    FORCE_ESTIMATE, PAYLOAD_ESTIMATE, REFERENCE, SETPOINT, TRAJECTORY, TRAJECTORY_JOINTS, WORLD_FRAME
from uav_payload_core.layout import PHI, Y, Z, joint_vectors, state_from_joints
from uav_payload_core.model import equilibrium_input
from uav_payload_core.parameters import CONTROLLER_PARAMETERS
from uav_payload_core import cdr, visual
from uav_payload_ros.node_support import (
    ERROR, LATCHED_QOS, LOOP_QOS, OK, QOS_DEPTH, STEP_HISTORY_DEPTH, WARN, LoopStats, MarkerPublisher, MessageError,
    ParameterError, SuiteNode, Watchdog, read_joint_effort, read_joint_state, read_wrench_stamped, run,
    set_stamp_ns,
)
from uav_payload_ros.realtime import realtime_priority, set_realtime_priority

from .base import ControlStatus, Controller
from .factory import controller_from_parameters, load_laws, move_limits, reconfigure, reference_from_parameters, \
    setpoint_in_envelope
from .adaptation import PayloadAdaptation
from .force_compensation import COMPENSATED_LAWS, ForcePrediction, bounded_force, check_law, law_inputs
from .prediction import DelayCompensation
from .reference import TrajectoryError, TrajectoryPlan

#: the niceness of the fitting process: the loop's processes come first when the cores are busy
FIT_PROCESS_NICENESS = 10
#: s between the fitting process's looks at whether its node is still alive
ORPHAN_POLL_S = 0.5
#: The controller's subscriptions to the setpoint topic, and how soon after a message its twin on the
#: other one comes (s): the two are read from the same writer's sample, microseconds apart
SETPOINT_SUBSCRIPTIONS = 2
SETPOINT_TWIN_S = 0.5


class ControllerNode(SuiteNode):
    """Computes and publishes the command; on stale estimates its failsafe (estimate_loss_action)."""

    def __init__(self) -> None:
        super().__init__(CONTROLLER_NODE, CONTROLLER_PARAMETERS)
        v = self.values
        load_laws()  # before the loop: a law switched to later is built without importing anything
        try:
            self.controller: Controller = controller_from_parameters(v)
            self.reference = reference_from_parameters(v)
            # the adaptive option: the law's model follows the learnt payload (payload_estimate)
            self.adaptation = PayloadAdaptation(self.controller, physical_params(v)) if v['adaptive_payload'] else None
            if v['force_compensation']:
                check_law(self.controller)
            self.force_prediction = ForcePrediction.from_parameters(v)
        except ValueError as exc:
            raise ParameterError(f'{CONTROLLER_NODE}: {exc}') from None
        if not setpoint_in_envelope(v, v['initial_setpoint']):
            raise ParameterError(f"{CONTROLLER_NODE}: parameter 'initial_setpoint' is outside the setpoint envelope")
        self.compensation = DelayCompensation.from_parameters(v)  # None: off
        self.compensation_lead_ns = int(round(v['delay_compensation_s'] * 1e9))
        self.setpoint = tuple(v['initial_setpoint'])
        self.inputs = v['inputs']
        self.hover = equilibrium_input(self.controller.params, self.inputs)
        self.Ts_ns = int(round(v['Ts'] * 1e9))
        self._connect()
        self.trajectories_accepted = 0
        # a trajectory is fitted off the loop's process (24 ms for 1,150 points here), the running reference
        # kept meanwhile. A thread of this process was not enough: on two busy cores a fitting thread
        # descheduled while it held the GIL kept the loop's thread waiting, and a command went 20-25 ms
        # late (2 live runs in 9). Under simulated time in line, so that a lockstep run does not depend
        # on the fit's timing. The process starts now (spawn: nothing of rclpy's state is forked).
        self.fitter = _fitting_pool()
        self.fit_inline = bool(self.get_parameter('use_sim_time').value)
        if not self.fit_inline:
            self.fitter.submit(os.getpid)  # the process up and its imports done before the first trajectory
        self.pending_fit: tuple[int, Future] | None = None
        self.reference_generation = 0  # a setpoint or a newer trajectory makes a pending fit obsolete
        # the setpoint and the reference: drawn here, where they are, on the suite's marker topic
        self.markers = MarkerPublisher(self, v['marker_rate_hz'])
        # the values the running law was built or configured with, and a law being built off the loop
        self.law_values = dict(v)
        self.law_builder = ThreadPoolExecutor(max_workers=1, thread_name_prefix='law-build',
                                              initializer=_below_the_loop)
        self.pending_law: tuple[dict, Future] | None = None
        self.law_build_failures = 0
        self.on_parameters_change(self._apply)
        self.stats = LoopStats(v['Ts'])
        self.last_estimate_stamp_ns = None
        self.last_estimate_time_ns = None  # node clock: wall, or simulated under use_sim_time
        self.last_command = None
        self.last_status = None
        self.failsafe_commands = 0
        self.failsafe_entries = 0
        self.estimates_without_motors = 0  # a law with the design motors told no motors' outputs
        self.failsafe_active = False
        self.saturated_steps = 0
        self.steps = 0
        # asleep while estimates come; after estimate_timeout_s without one, the failsafe every Ts
        self.watchdog = Watchdog(self, v['estimate_timeout_s'], v['Ts'], self._watch_estimates, late_s=3.0 * v['Ts'])
        self.get_logger().info(f"{self.controller.describe()}, {self.inputs} inputs, "
                               f"{v['reference_mode']} references of the {v['reference_target']}, setpoint {self.setpoint}")

    def _connect(self) -> None:
        """The node's publishers and subscriptions."""
        self.pub = self.create_publisher(WrenchStamped, COMMAND.name, STEP_HISTORY_DEPTH)
        self.reference_pub = self.create_publisher(JointState, REFERENCE.name, STEP_HISTORY_DEPTH)
        # raw: decoded by the project's CDR reader, not into a Python message
        self.create_subscription(JointState, ESTIMATE.name, self._on_estimate, LOOP_QOS, raw=True)
        self.learnt_payload: tuple[float, float] | None = None  # (mass kg, length m), the adaptive option's
        if self.values['adaptive_payload']:
            self.create_subscription(InertiaStamped, PAYLOAD_ESTIMATE.name, self._on_payload, LOOP_QOS, raw=True)
        # (Fy, Fz) N: the force compensation's latest estimate, and the force it takes (predicted force_lead_s ahead)
        self.force_estimate_n: tuple[float, float] | None = None
        self.force_taken_n: tuple[float, float] | None = None
        if self.values['force_compensation']:
            self.create_subscription(WrenchStamped, FORCE_ESTIMATE.name, self._on_force, LOOP_QOS, raw=True)
        self._subscribe_setpoints()
        # raw: a trajectory of 1,000 points takes rclpy 7 ms to build as Python objects, on the loop's
        # thread; the project's reader runs in the fitting process instead
        self.create_subscription(JointTrajectory, TRAJECTORY.name, self._on_trajectory, QOS_DEPTH, raw=True)
        # what it acts on, for the recorder and anyone joining late (contract.ACCEPTED_SETPOINT)
        self.accepted_setpoint_pub = self.create_publisher(PointStamped, ACCEPTED_SETPOINT.name, LATCHED_QOS)
        self.accepted_trajectory_pub = self.create_publisher(JointTrajectory, ACCEPTED_TRAJECTORY.name, LATCHED_QOS)

    def _subscribe_setpoints(self) -> None:
        """The setpoint topic's only subscriber, twice: `ros2 topic pub --once -w 1` (which waits for one
        match, then publishes and leaves) then matches the controller whichever it sees first, and `-w 2`,
        what earlier versions advised while the recorder subscribed too, still finds two matches. Each
        message comes on both; the twin is dropped (_on_setpoint)."""
        self.setpoint_twins: dict[tuple, tuple[int, float]] = {}
        for copy in range(SETPOINT_SUBSCRIPTIONS):
            self.create_subscription(PointStamped, SETPOINT.name, functools.partial(self._on_setpoint, copy=copy),
                                     QOS_DEPTH)

    def _apply(self, new: dict) -> None:
        if not setpoint_in_envelope(new, self.setpoint):
            raise ValueError('the current setpoint would be outside the new envelope')
        limits = move_limits(new)  # ValueError rejects the change before anything changed
        if self.pending_law is not None or self._rebuilds(new):
            # another law, or NMPC's problem compiled anew (0.1-0.2 s): built off the loop's thread and
            # swapped in whole at the step after it is ready; the running law flies meanwhile. A newer
            # change while one builds builds again, from all the values.
            self.pending_law = (dict(new), self.law_builder.submit(controller_from_parameters, dict(new)))
        else:
            self.controller = reconfigure(self.controller, new)  # ValueError (e.g. rho < rho*) rejects the change
            self.law_values = dict(new)
        self.reference.configure(limits, new['reference_mode'], new['reference_target'])
        self.markers.set_rate(new['marker_rate_hz'])
        if new['estimate_timeout_s'] != self.values['estimate_timeout_s']:
            self.watchdog.set_timeout(new['estimate_timeout_s'])

    def _rebuilds(self, new: dict) -> bool:
        """True if new values need a new law object: another controller_type, or a value the running law
        names as rebuilding it (REBUILT_BY, e.g. NMPC's horizon)."""
        return (new['controller_type'] != self.controller.kind
                or any(new[k] != self.law_values[k] for k in getattr(self.controller, 'REBUILT_BY', ())))

    def _swap_in_built_law(self) -> None:
        """At a step: the law built off the loop replaces the running one once it is ready. One that could
        not be built is refused after the fact: the parameters go back to the running law's values."""
        if self.pending_law is None or not self.pending_law[1].done():
            return
        values, future = self.pending_law
        self.pending_law = None
        try:
            self.controller = future.result()
        except ValueError as exc:
            self.law_build_failures += 1
            self.get_logger().error(f'the new law could not be built ({exc}); flying {self.controller.describe()} '
                                    'on, its parameters set back')
            back = [Parameter(k, value=self.law_values[k]) for k in values if values[k] != self.law_values[k]
                    and k in self.law_values]
            self.set_parameters(back)
            return
        self.law_values = values
        self.get_logger().info(f'now {self.controller.describe()}')

    def _on_setpoint(self, msg: PointStamped, copy: int = 0) -> None:
        # by text: a NaN is unequal to itself, and a bad message's twin must be known too (counted once)
        key = (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id, repr(msg.point.y),
               repr(msg.point.z))
        now = time.monotonic()
        twin = self.setpoint_twins.pop(key, None)
        if twin is not None and twin[0] != copy and now - twin[1] < SETPOINT_TWIN_S:
            return  # the same message through the other subscription
        self.setpoint_twins = {k: v for k, v in self.setpoint_twins.items() if now - v[1] < SETPOINT_TWIN_S}
        self.setpoint_twins[key] = (copy, now)
        sp = (msg.point.y, msg.point.z)
        if not setpoint_in_envelope(self.values, sp):
            self.reject(SETPOINT.name, f'setpoint {sp} is not finite or outside the envelope '
                                        f"y {self.values['setpoint_y_range_m']}, z {self.values['setpoint_z_range_m']}")
            return
        if sp == self.setpoint:
            return
        self.get_logger().info(f'new setpoint y = {sp[0]:g} m, z = {sp[1]:g} m')
        self.setpoint = sp
        if self.reference.started:
            self._go_to_setpoint(self._next_step_ns())

    def _go_to_setpoint(self, t_ns: int) -> None:
        """The reference goes to the setpoint from the step t_ns; said on the accepted topic."""
        self.reference_generation += 1
        self.reference.set_setpoint(self.setpoint, t_ns)
        msg = PointStamped()
        set_stamp_ns(msg.header, t_ns)
        msg.header.frame_id = WORLD_FRAME
        msg.point.y, msg.point.z = (float(v) for v in self.setpoint)
        self.accepted_setpoint_pub.publish(msg)

    def _next_step_ns(self) -> int:
        """The step the reference changes at: the one after the last estimate."""
        return self.last_estimate_stamp_ns + self.Ts_ns

    def _on_trajectory(self, data: bytes) -> None:
        if not self.reference.started:
            self.reject(TRAJECTORY.name, 'trajectory refused: no state estimate yet')
            return
        # what the fit continues, taken now: the reference at the next step
        start = self._next_step_ns()
        current = self.reference.payload_derivatives(start).copy()
        envelope = (self.values['setpoint_y_range_m'], self.values['setpoint_z_range_m'])
        job = (self.reference.without_table(), data, start, self.Ts_ns, current, envelope)
        self.reference_generation += 1
        if self.fit_inline:
            future: Future = Future()
            try:
                future.set_result(fit_trajectory(*job))
            except (MessageError, TrajectoryError, ValueError) as exc:
                future.set_exception(exc)
        else:
            try:
                future = self.fitter.submit(fit_trajectory, *job)
            except BrokenProcessPool:  # the fitting process died since the last fit: a new one
                self._replace_fitter()
                future = self.fitter.submit(fit_trajectory, *job)
        self.pending_fit = (self.reference_generation, future)
        self._install_fitted()

    def _install_fitted(self) -> None:
        """Fly a fitted trajectory once it is ready (from the step it was planned at), unless a setpoint
        or a newer trajectory came meanwhile; a refused one is reported here."""
        if self.pending_fit is None or not self.pending_fit[1].done():
            return
        generation, future = self.pending_fit
        self.pending_fit = None
        if generation != self.reference_generation:
            return
        try:
            plan, accepted = future.result()
        except (MessageError, TrajectoryError, ValueError) as exc:  # ValueError: CDR that does not decode
            self.reject(TRAJECTORY.name, f'trajectory refused: {exc}')
            return
        except Exception as exc:  # noqa: BLE001 - a fault in the fit must not stop the loop: refused, logged
            self.get_logger().error(f'the trajectory fit failed: {type(exc).__name__}: {exc}')
            if isinstance(exc, BrokenProcessPool):  # the fitting process died: a new one for the next
                self._replace_fitter()
            self.reject(TRAJECTORY.name, f'trajectory refused: the fit failed ({type(exc).__name__})')
            return
        self.reference.install(plan)
        self.trajectories_accepted += 1
        self.accepted_trajectory_pub.publish(accepted)
        self.get_logger().info(f'following a trajectory of {len(plan.times)} points over {plan.times[-1]:g} s '
                               f'(the fit within {1e3 * plan.fit_miss_m:.2g} mm of every point)')

    def shutdown(self) -> None:
        """Stop the fitting process (a fit under way is dropped) and the law builder."""
        self.fitter.shutdown(wait=False, cancel_futures=True)
        self.law_builder.shutdown(wait=False, cancel_futures=True)

    def _replace_fitter(self) -> None:
        """A new fitting process for one that died (the broken pool's threads let go first)."""
        self.fitter.shutdown(wait=False, cancel_futures=True)
        self.fitter = _fitting_pool()

    def _on_estimate(self, data: bytes) -> None:
        try:
            t_ns, position, velocity = read_joint_state(data, with_velocity=True)
            actuators = self._actuators(data, position[3]) if self.controller.shaping.n_motors else None
        except (MessageError, CommandError) as exc:
            self.reject(ESTIMATE.name, str(exc))
            return
        self.watchdog.kick()
        if t_ns == self.last_estimate_stamp_ns and self.last_command is not None:
            self.pub.publish(self.last_command)  # a repeated step (lockstep re-send): same answer
            return
        if self.last_estimate_stamp_ns is not None and t_ns < self.last_estimate_stamp_ns:
            self.reject(ESTIMATE.name, 'stamp went backwards')
            return
        self.last_estimate_stamp_ns = t_ns
        self.last_estimate_time_ns = self.get_clock().now().nanoseconds
        xhat = state_from_joints(position, velocity)
        if not self.reference.started or self.failsafe_active:
            # from where the vehicle is (at the start, and after a failsafe) to the setpoint
            self.reference.start((xhat[Y], xhat[Z]), t_ns)
            self._go_to_setpoint(t_ns)
        elif self.pending_fit is not None:
            self._install_fitted()
        if self.pending_law is not None:
            self._swap_in_built_law()
        self.failsafe_active = False
        acts_ns = t_ns + self.compensation_lead_ns
        xhat, actuators, x_d, u_d = self._law_inputs(xhat, actuators, acts_ns)
        u, status = self.controller.compute([xhat], [x_d], [u_d],
                                            previews=lambda _: lambda offsets: self.reference.preview(acts_ns, offsets),
                                            actuators=actuators)
        u, status = u[0], _one_run(status)
        # the command first: the plant waits for it; each publish sends to every subscriber before it returns
        self.last_command = self._command(t_ns, u)
        self.pub.publish(self.last_command)
        if self.compensation is not None:
            self.compensation.sent(np.asarray(u, dtype=float)[None, :])
        ref_position, ref_velocity = joint_vectors(x_d)
        self.reference_pub.publish(cdr.joint_state(t_ns, ref_position, ref_velocity))
        self.last_status = status
        self.saturated_steps += status.saturated
        self.steps += 1
        if not status.riccati_ok:
            self.get_logger().warn(f'Riccati solve failed, keeping the last good gain: {status.error}',
                                   throttle_duration_sec=1.0)
        self.stats.tick()
        if self.markers.due():  # the command is out: the drawing does not hold it back
            self.markers.publish([visual.setpoint(self.setpoint)] + visual.reference(x_d, self.controller.params),
                                 t_ns)

    def _law_inputs(self, xhat, actuators, acts_ns: int):
        """(estimate, motors' outputs, reference state, feedforward) for the law: the estimate predicted over
        the link's delay (the law acts where the vehicle will be when this command arrives, at acts_ns),
        the reference there, with the learnt payload's hover and the force compensation's force."""
        compensating = self.force_estimate_n is not None and self.controller.kind in COMPENSATED_LAWS
        x_d, u_d = self.reference.sample(acts_ns)
        if self.adaptation is not None:
            u_d = self._adapted(u_d)
        xhat, actuators, x_d, u_d = law_inputs(
            self.compensation, np.asarray(xhat, dtype=float)[None, :], actuators, x_d[None, :], u_d[None, :],
            [self.force_estimate_n] if compensating else None, [self.force_taken_n] if compensating else None,
            self.controller.params, self.inputs)
        return xhat[0], actuators, x_d[0], u_d[0]

    def _on_payload(self, data: bytes) -> None:
        try:
            _, _, values = cdr.read_inertia_stamped(data)
        except (ValueError, struct.error):
            self.reject(PAYLOAD_ESTIMATE.name, 'not a decodable InertiaStamped')
            return
        mass_kg, length_m = values[0], -values[3]
        if not (math.isfinite(mass_kg) and math.isfinite(length_m) and mass_kg > 0.0 and length_m > 0.0):
            self.reject(PAYLOAD_ESTIMATE.name, f'a payload of {mass_kg} kg on {length_m} m')
            return
        self.learnt_payload = (mass_kg, length_m)

    def _on_force(self, data: bytes) -> None:
        try:
            t_ns, frame, (_, fy, fz, _, _, _) = read_wrench_stamped(data)
        except MessageError as exc:
            self.reject(FORCE_ESTIMATE.name, str(exc))
            return
        if frame != WORLD_FRAME or not (math.isfinite(fy) and math.isfinite(fz)):
            self.reject(FORCE_ESTIMATE.name, f'a force ({fy}, {fz}) N in frame {frame!r} (needs finite, {WORLD_FRAME!r})')
            return
        self.force_estimate_n = (fy, fz)
        self.force_taken_n = tuple(self.force_prediction.update([(fy, fz)], t_ns)[0].tolist())

    def _adapted(self, u_d: np.ndarray) -> np.ndarray:
        """The feedforward with the law's model on the learnt payload (a law swapped in adapts too)."""
        if self.adaptation.law is not self.controller:
            self.adaptation = PayloadAdaptation(self.controller, physical_params(self.values))
        if self.learnt_payload is not None:
            self.adaptation.update(*self.learnt_payload)
        return self.adaptation.feedforward(u_d)

    def _actuators(self, data: bytes, phi: float) -> np.ndarray | None:
        """The motors' outputs (1, m) of an estimate (its effort), for a law with the design motors; None
        (the law takes its last command) if the estimate carries none: counted, and a throttled warning."""
        effort = read_joint_effort(data)
        if effort is None:
            self.estimates_without_motors += 1
            self.get_logger().warn("the law models the motors but the estimate carries no motors' outputs: give the "
                                   "estimator's filter_lift_time_constant_s and filter_torque_time_constant_s",
                                   throttle_duration_sec=5.0)
            return None
        return input_from_efforts(effort, phi, self.inputs, self.controller.params)[None, :]

    def _command(self, t_ns: int, u) -> bytes:
        """The serialized WrenchStamped of an input (the project's CDR)."""
        return cdr.wrench_stamped(t_ns, *wrench_from_input(u, self.inputs, self.controller.params))

    def _watch_estimates(self, on_time: bool) -> None:
        if self.last_estimate_time_ns is None:
            return  # nothing to hold yet; the plant starts at rest
        now_ns = self.get_clock().now().nanoseconds
        if not on_time and not self.failsafe_active:
            self.last_estimate_time_ns = now_ns  # we were stalled ourselves: give the estimator a period
            return
        if now_ns - self.last_estimate_time_ns <= self.values['estimate_timeout_s'] * 1e9:
            return
        hover = self.values['estimate_loss_action'] == 'hover'
        if not self.failsafe_active:
            self.failsafe_entries += 1
            self.controller.reset()
            self.get_logger().error(f"no state estimate for {self.values['estimate_timeout_s']} s: "
                                    + ('commanding a safe hover' if hover else
                                       "no more commands: the vehicle's own failsafe takes over"))
        self.failsafe_active = True
        if hover:
            self.failsafe_commands += 1
            self.pub.publish(self._command(now_ns, self.hover))
            if self.compensation is not None:
                self.compensation.sent(self.hover[None, :])

    def diagnostic_status(self):
        st = self.last_status
        values = {
            'loop_rate_hz': self.stats.rate_hz(), 'target_rate_hz': 1.0 / self.values['Ts'],
            'deadline_misses': self.stats.deadline_misses, 'max_period_ms': 1e3 * self.stats.max_period_s,
            'controller_type': self.controller.kind, 'rho': self.values['rho'], 'riccati_ok': st.riccati_ok if st else 'n/a',
            'riccati_failures': int(self.controller.failures[0]), 'law_build_failures': self.law_build_failures,
            'law_building': self.pending_law is not None,
            'last_solve_ms': 1e3 * st.solve_time_s if st else math.nan,
            'saturated_steps': self.saturated_steps, 'steps': self.steps,
            'failsafe_commands': self.failsafe_commands, 'failsafe_entries': self.failsafe_entries,
            'estimate_loss_action': self.values['estimate_loss_action'],
            'setpoint_y_m': self.setpoint[0], 'setpoint_z_m': self.setpoint[1],
            'reference_mode': self.values['reference_mode'], 'trajectories_accepted': self.trajectories_accepted,
            'reference_moving': (self.reference.moving(self.last_estimate_stamp_ns)
                                 if self.reference.started and self.last_estimate_stamp_ns is not None else False),
        }
        shaping = self.controller.shaping
        if shaping.n_motors:
            values['estimates_without_motors'] = self.estimates_without_motors
        if self.adaptation is not None:
            model = self.adaptation.model
            values['model_payload_mass_kg'], values['model_cable_length_m'] = model.m, model.l
            values['payload_updates'] = self.adaptation.updates
        if self.values['force_compensation'] and self.force_estimate_n is not None:
            values['compensated_force_y_n'], values['compensated_force_z_n'] = map(
                float, bounded_force([self.force_taken_n], self.controller.params)[0])
        if shaping.integral_weights is not None:
            values['integral_y_m_s'], values['integral_z_m_s'] = map(float, self.controller.integral[0])
        if self.failsafe_active:
            return ERROR, ('no state estimate: failsafe hover' if self.values['estimate_loss_action'] == 'hover'
                           else "no state estimate: commands stopped, the vehicle's failsafe flies it"), values
        if st is None:
            return WARN, 'waiting for the first estimate', values
        if not st.riccati_ok:
            return WARN, f'Riccati solve failed, last good gain in use: {st.error}', values
        if self.values['force_compensation'] and self.force_estimate_n is None:
            return WARN, (f'force_compensation without a force estimate on {FORCE_ESTIMATE.name} (give the '
                          'estimator wind_force_noise_n2_s > 0)'), values
        return OK, 'controlling', values


def _one_run(status: ControlStatus) -> ControlStatus:
    """The status of a law of one run (the node's) as Python scalars."""
    return ControlStatus(bool(status.riccati_ok[0]), bool(status.using_fallback_gain[0]), int(status.failures[0]),
                         float(status.solve_time_s[0]), bool(status.saturated[0]), status.error[0])


def fit_trajectory(generator, data: bytes, start_ns: int, Ts_ns: int, current: np.ndarray,
                   envelope) -> tuple[TrajectoryPlan, bytes]:
    """A JointTrajectory's CDR to (the computed TrajectoryPlan, the accepted trajectory's CDR), planned on
    generator (the node's ReferenceGenerator.without_table(), pickled to the fitting process) from start_ns
    with the running reference's derivatives `current`. MessageError, TrajectoryError or ValueError
    (CDR that does not decode) with the reason it is refused."""
    t_ns, names, raw_points = cdr.read_joint_trajectory(data)
    times, points, velocities, accelerations = _parse_trajectory(names, raw_points)
    if t_ns > start_ns + Ts_ns:
        raise TrajectoryError('a start in the future is not supported: send it when it should start')
    plan = generator.plan_trajectory(times, points, start_ns, current=current, envelope=envelope,
                                     velocities=velocities, accelerations=accelerations)
    # what the loop will say it flies, serialised here too: building 1,000 rclpy points in the loop
    # held it for about 10 ms
    return plan.compute(), _accepted_trajectory(times, points, plan.t0_ns)


def _below_the_loop() -> None:
    """The calling thread (the law builder) at SCHED_FIFO priority 1, below the loop's: at the same FIFO
    priority a thread compiling NMPC's problem held the loop's thread off for over 50 ms (its failsafe).
    Not under the default scheduler either: there, on a busy machine, another process descheduled it
    while it held the GIL, and the loop's thread, waiting for the GIL, skipped a step."""
    loop = realtime_priority()
    if loop > 1:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
    elif loop == 1:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def _fitting_pool() -> ProcessPoolExecutor:
    return ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context('spawn'),
                               initializer=_fitting_process_setup, initargs=(os.getpid(),))


def _fitting_process_setup(node_pid: int) -> None:
    """The fitting process: below the loop in the scheduler (out of the node's SCHED_FIFO, which a
    process started from its threads inherits); Ctrl-C (SIGINT to the whole group) is the node's to
    handle, which then shuts the process down; it ends itself when the node dies, also when the node
    died before this ran (its pid is given: the parent of an orphan is 1 already)."""
    set_realtime_priority(0)
    os.nice(FIT_PROCESS_NICENESS)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_when_orphaned, args=(node_pid,), name='parent-watch', daemon=True).start()


def _exit_when_orphaned(parent_pid: int) -> None:
    # a node that dies without shutting its pool down (SIGKILL, the hard exit of a hung teardown)
    # never sends the worker its sentinel, and the worker holds its queue's write end itself, so it
    # would wait on it for ever: it was found orphaned after live test runs
    while os.getppid() == parent_pid:
        time.sleep(ORPHAN_POLL_S)
    os._exit(0)


def _parse_trajectory(joint_names: list[str], raw_points: list[tuple]):
    """(times (n,), points (n, 2), velocities or None, accelerations or None) in (y, z) order from
    cdr.read_joint_trajectory's names and points; MessageError if the joints are not y and z or a
    point's lengths do not fit."""
    names = list(joint_names)
    if sorted(names) != sorted(TRAJECTORY_JOINTS) or len(names) != len(TRAJECTORY_JOINTS):
        raise MessageError(f'joint names {names} are not {list(TRAJECTORY_JOINTS)}')
    if not raw_points:
        raise MessageError('no points')
    order = [names.index(n) for n in TRAJECTORY_JOINTS]
    times, points, velocities, accelerations = [], [], [], []
    for k, (t_ns, positions, given_v, given_a) in enumerate(raw_points):
        if len(positions) != 2:
            raise MessageError(f'point {k} has {len(positions)} positions for 2 joints')
        times.append(1e-9 * t_ns)
        points.append([positions[i] for i in order])
        for given, store in ((given_v, velocities), (given_a, accelerations)):
            if len(given) not in (0, 2):
                raise MessageError(f'point {k}: velocities and accelerations need 2 values or none')
            store.append([given[i] for i in order] if len(given) else None)
    full = [None if any(v is None for v in store) else store for store in (velocities, accelerations)]
    return times, points, full[0], full[1]


def _accepted_trajectory(times, points, start_ns: int) -> bytes:
    """The trajectory as flown (CDR): stamped with its start step, joints in (y, z) order, positions only."""
    return cdr.joint_trajectory(start_ns, WORLD_FRAME, TRAJECTORY_JOINTS,
                                [(int(round(t * 1e9)), (float(y), float(z))) for t, (y, z) in zip(times, points)])


def main(args=None) -> int:
    """Entry point of `ros2 run uav_payload_control controller_node`."""
    return run(ControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
