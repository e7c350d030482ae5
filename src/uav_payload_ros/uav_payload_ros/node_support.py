"""The ROS side that every node of the suite shares: parameters declared from the core's specs,
message classes of the contract's topics, message building and checks, loop statistics,
diagnostics and the main() skeleton. Nodes stay thin: they turn messages into arrays, call
the core, and turn the result back."""

from __future__ import annotations

import faulthandler
import gc
import importlib
import math
import os
import signal
import struct
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

import rclpy
import rclpy.executors
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from uav_payload_core import cdr
from uav_payload_core.contract import DIAGNOSTICS, MARKERS, TF, WORLD_FRAME, Topic, diagnostic_name
from uav_payload_core.layout import JOINT_NAMES, N_MEASUREMENTS
from uav_payload_core.parameters import SHARED_PARAMETERS, NodeValues, ParameterError, ParamSpec
from uav_payload_core.visual import MessageTypes, Shape, Transform, tf_message

from .hard_exit import ExitTimer, HardExitUnavailable
from .middleware import MiddlewareError, suite_environment
from .realtime import PriorityError, set_realtime_priority

QOS_DEPTH = 10
#: The history of each step's publishers (state, measurement, applied input, estimate, command,
#: reference, clock), in samples: a reliable reader that falls behind, such as the recorder stalled
#: by the machine (0.3 s seen here: 150 steps of a lockstep run), is repaired from it instead of
#: losing those steps. 10 s at 100 Hz; the loop's best-effort readers never ask for repairs.
STEP_HISTORY_DEPTH = 1000
#: The loop's own subscriptions (measurement, estimate, command): best effort. A lost sample is not
#: worth having later: after a link outage a reliable reader would hold new samples back until the
#: writer has repaired the gap (its next heartbeat, up to seconds), and then deliver stale ones.
#: The publishers stay reliable, so the recorder and every default (reliable) subscriber still match.
LOOP_QOS = QoSProfile(depth=QOS_DEPTH, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)
#: contract.LATCHED_TOPICS, both ends: a reader that joins late gets the last QOS_DEPTH samples.
LATCHED_QOS = QoSProfile(depth=QOS_DEPTH, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
SHUTDOWN_REPORT_S = 5.0  # s: a node still cleaning up after this long dumps its threads' stacks
#: s: after this long in rclpy's teardown (destroying the nodes) a node dumps its stacks, and
#: TEARDOWN_REPORT_S later exits without it. The launcher waits 10 s for a node to stop: before the
#: teardown come the executor's shutdown (up to 2.5 s) and the acknowledgements (up to ACK_WAIT_S).
TEARDOWN_LIMIT_S = 3.0
TEARDOWN_REPORT_S = 0.5
#: s: at a stop, how long the publishers may wait in all for their reliable readers' acknowledgements
ACK_WAIT_S = 1.0
WARN_THROTTLE_S = 1.0

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


class MessageError(ValueError):
    """A received message is malformed; it is dropped and counted."""


def message_class(topic: Topic) -> type:
    """The rclpy message class of a contract topic ('sensor_msgs/msg/JointState' -> JointState);
    ImportError if its package is not installed (tf2_msgs: built in the workspace, importable once sourced)."""
    return _message_class(topic.msgtype)


def _message_class(msgtype: str) -> type:
    package, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def message_available(topic: Topic) -> bool:
    """True if the topic's message package is installed."""
    try:
        message_class(topic)
    except ImportError:
        return False
    return True


ROS_TYPES = MessageTypes(_message_class, bytes)


class MarkerPublisher:
    """A node's markers (and, for the sim, /tf) at marker_rate_hz: published just after the node's
    step has gone out, when a marker period has passed, so they never hold a step back."""

    def __init__(self, node: Node, rate_hz: float, *, with_tf: bool = False) -> None:
        self.node = node
        self.period_s = 1.0 / rate_hz if rate_hz > 0.0 else math.inf
        self.next_due = -math.inf
        self.published = 0
        self.pub = node.create_publisher(message_class(MARKERS), MARKERS.name, QOS_DEPTH)
        self.tf_pub = None
        if with_tf:
            if message_available(TF):
                self.tf_pub = node.create_publisher(message_class(TF), TF.name, QOS_DEPTH)
            else:
                node.get_logger().info('tf2_msgs is not importable (built in ros2_ws: source '
                                       'ros2_ws/install/setup.bash): no /tf, the markers are drawn')

    def set_rate(self, rate_hz: float) -> None:
        period = 1.0 / rate_hz if rate_hz > 0.0 else math.inf
        if period != self.period_s:
            self.period_s, self.next_due = period, -math.inf

    def due(self) -> bool:
        """True (once a period) when the markers are due: on a fixed grid, so that steps every Ts give the
        rate on average (a period counted from each publication would round up to whole steps)."""
        now = time.monotonic()
        if now < self.next_due:
            return False
        self.next_due = max(self.next_due + self.period_s, now - self.period_s) if self.next_due > -math.inf \
            else now + self.period_s
        return True

    def publish(self, shapes: list[Shape], stamp_ns: int, frames: list[Transform] | None = None) -> None:
        # serialized by the project's CDR writer: a twentieth of building the message in rclpy
        self.pub.publish(cdr.marker_array(shapes, stamp_ns, WORLD_FRAME))
        if frames and self.tf_pub is not None:
            self.tf_pub.publish(tf_message(frames, stamp_ns, ROS_TYPES))
        self.published += 1


def steady_clock() -> Clock:
    """A monotonic wall clock for timers that must run whatever ROS time does."""
    return Clock(clock_type=ClockType.STEADY_TIME)


def stamp_ns(msg) -> int:
    """A message header's stamp in ns."""
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def set_stamp_ns(header, t_ns: int) -> None:
    """Set a std_msgs/Header's stamp to t_ns."""
    header.stamp.sec, header.stamp.nanosec = divmod(int(t_ns), 1_000_000_000)


def read_joint_state(data: bytes, *, with_velocity: bool) -> tuple[int, list[float], list[float]]:
    """(stamp_ns, position, velocity) in JOINT_NAMES order from a serialized JointState (a raw
    subscription); MessageError if it does not decode or is malformed.

    Names may come in any order; unknown or missing names, wrong lengths, non-finite values are
    errors. with_velocity: velocity must be present (state) or may be empty."""
    try:
        stamp, names, position, velocity = cdr.read_joint_state(data)
    except (ValueError, struct.error, UnicodeDecodeError, IndexError):
        raise MessageError('not a decodable JointState') from None
    return stamp, *_check_joints(names, position, velocity, with_velocity)


def read_joint_effort(data: bytes) -> list[float] | None:
    """The effort of a serialized JointState of the suite's joints (read_joint_state checked the rest) in
    JOINT_NAMES order, or None if it carries none; MessageError if it is malformed."""
    try:
        _, names, _, _ = cdr.read_joint_state(data)
        effort = cdr.read_joint_effort(data)
    except (ValueError, struct.error, UnicodeDecodeError, IndexError):
        raise MessageError('not a decodable JointState') from None
    if not effort:
        return None
    if len(effort) != len(names):
        raise MessageError(f'{len(effort)} efforts for {len(names)} joints')
    effort = [float(effort[names.index(n)]) for n in JOINT_NAMES]
    if not all(math.isfinite(v) for v in effort):
        raise MessageError('non-finite effort')
    return effort


def read_sample(data: bytes) -> tuple[int, tuple[str, ...], list[float]]:
    """(stamp_ns, channels, values) of a measurement JointState of any channels (a sensor suite's
    sample); MessageError if it does not decode, its lengths differ or a value is not finite. The
    channels' names are checked by the estimator (sensing.check_channels)."""
    try:
        stamp, names, position, _ = cdr.read_joint_state(data)
    except (ValueError, struct.error, UnicodeDecodeError, IndexError):
        raise MessageError('not a decodable JointState') from None
    if len(position) != len(names):
        raise MessageError(f'{len(position)} positions for {len(names)} channels')
    values = [float(v) for v in position]
    if not all(math.isfinite(v) for v in values):
        raise MessageError('non-finite value')
    return stamp, tuple(names), values


def read_wrench_stamped(data: bytes) -> tuple[int, str, tuple[float, ...]]:
    """(stamp_ns, frame_id, (fx, fy, fz, tx, ty, tz)) of a serialized WrenchStamped; MessageError if it
    does not decode."""
    try:
        return cdr.read_wrench_stamped(data)
    except (ValueError, struct.error, UnicodeDecodeError, IndexError):
        raise MessageError('not a decodable WrenchStamped') from None


def _check_joints(names, position, velocity, with_velocity: bool) -> tuple[list[float], list[float]]:
    if names != _JOINTS and (sorted(names) != _SORTED_JOINTS or len(names) != N_MEASUREMENTS):
        raise MessageError(f'joint names {names} are not {list(JOINT_NAMES)}')
    if len(position) != len(names):
        raise MessageError(f'{len(position)} positions for {len(names)} joints')
    if with_velocity and len(velocity) != len(names):
        raise MessageError(f'{len(velocity)} velocities for {len(names)} joints')
    if names == _JOINTS:
        position = [float(v) for v in position]
        velocity = [float(v) for v in velocity] if with_velocity else []
    else:
        order = [names.index(n) for n in JOINT_NAMES]
        position = [float(position[i]) for i in order]
        velocity = [float(velocity[i]) for i in order] if with_velocity else []
    if not all(math.isfinite(v) for v in position + velocity):
        raise MessageError('non-finite value')
    return position, velocity


_JOINTS = list(JOINT_NAMES)
_SORTED_JOINTS = sorted(JOINT_NAMES)


class LoopStats:
    """Achieved rate and deadline misses of a periodic event, over the last diagnostics window."""

    def __init__(self, period_s: float, miss_factor: float = 1.5) -> None:
        self.period_s = period_s
        self.miss_threshold_s = miss_factor * period_s
        self.last = None
        self.window_count = 0
        self.window_start = time.monotonic()
        self.deadline_misses = 0
        self.max_period_s = 0.0

    def tick(self) -> None:
        """Record one event now."""
        now = time.monotonic()
        if self.last is not None:
            dt = now - self.last
            self.max_period_s = max(self.max_period_s, dt)
            if dt > self.miss_threshold_s:
                self.deadline_misses += 1
        self.last = now
        self.window_count += 1

    def rate_hz(self) -> float:
        """Events per second since the last call (and restart the window)."""
        now = time.monotonic()
        span = max(now - self.window_start, 1e-9)
        rate = self.window_count / span
        self.window_start, self.window_count = now, 0
        return rate


class Watchdog:
    """Calls on_silence(on_time) when kick() has not been called for timeout_s, then every period_s
    while the silence lasts: a timer that sleeps while messages flow (no wake-up a step). on_time is
    False when the call came more than late_s after it was due: this process was stalled (the VM here
    stops for ~100 ms now and then), so the silence says nothing about the publisher."""

    def __init__(self, node: Node, timeout_s: float, period_s: float, on_silence: Callable[[bool], None],
                 late_s: float) -> None:
        self.timeout_ns, self.period_ns = int(timeout_s * 1e9), int(period_s * 1e9)
        self.late_s = late_s
        self.on_silence = on_silence
        self.silent = False
        self.due = time.monotonic() + timeout_s
        self.timer = node.create_timer(timeout_s, self._fire, clock=steady_clock())

    def kick(self) -> None:
        """A message came: the silence (if any) is over, and the countdown starts again."""
        if self.silent:
            self.silent = False
            self.timer.timer_period_ns = self.timeout_ns
        self.timer.reset()
        self.due = time.monotonic() + self.timeout_ns * 1e-9

    def set_timeout(self, timeout_s: float) -> None:
        self.timeout_ns = int(timeout_s * 1e9)
        self.kick()

    def _fire(self) -> None:
        now = time.monotonic()
        on_time = now - self.due <= self.late_s
        if not self.silent:
            self.silent = True
            self.timer.timer_period_ns = self.period_ns
        self.due = now + self.period_ns * 1e-9
        self.on_silence(on_time)


class GcPauses:
    """The interpreter's garbage-collection pauses in this process (gc.callbacks): the longest (ms) and
    how many took over LONG_MS, for the nodes' diagnostics. A pause holds every thread of the node."""

    LONG_MS = 10.0

    def __init__(self) -> None:
        self.max_ms = 0.0
        self.long = 0
        self.collections = 0
        self._started = 0.0
        gc.callbacks.append(self._on_gc)

    def _on_gc(self, phase: str, info: dict) -> None:
        if phase == 'start':
            self._started = time.perf_counter()
            return
        pause_ms = 1e3 * (time.perf_counter() - self._started)
        self.collections += 1
        self.max_ms = max(self.max_ms, pause_ms)
        self.long += pause_ms > self.LONG_MS


#: this process's (one for all its nodes)
GC_PAUSES = GcPauses()


class SuiteNode(Node):
    """A node of the suite: parameters declared from specs, diagnostics at 1 Hz, counted rejections."""

    def __init__(self, name: str, specs: tuple[ParamSpec, ...], **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.specs = {s.name: s for s in SHARED_PARAMETERS + specs}
        values: dict[str, Any] = {}
        for spec in self.specs.values():
            try:
                values[spec.name] = self._declare(spec)
            except (ParameterError, InvalidParameterValueException) as exc:
                raise ParameterError(f'{self.get_name()}: {exc}') from None
        self.values = NodeValues(tuple(self.specs.values()), values)
        self.rejected: dict[str, int] = {}
        self._apply_hooks: list[Callable[[dict[str, Any]], None]] = []
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS.name, QOS_DEPTH)
        self.create_timer(1.0, self.publish_diagnostics, clock=steady_clock())

    def _declare(self, spec: ParamSpec) -> Any:
        descriptor = ParameterDescriptor(description=spec.full_description(), read_only=spec.read_only,
                                         dynamic_typing=True)
        # Dynamic typing (`M: 1` in a params file is a valid mass) and no descriptor ranges: the spec
        # checks type and range, so that every bad value gets the same one-line message.
        value = self.declare_parameter(spec.name, spec.default, descriptor).value
        return spec.validate(list(value) if spec.kind == 'float_array' else value)

    def on_parameters_change(self, hook: Callable[[dict[str, Any]], None]) -> None:
        """hook(new_values) applies validated changes; it raises ValueError to reject them."""
        self._apply_hooks.append(hook)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        try:
            changes = {}
            for p in params:
                spec = self.specs.get(p.name)
                if spec is None:
                    continue  # use_sim_time and the other parameters every ROS node has
                if spec.read_only:
                    raise ParameterError(f"parameter '{p.name}' is read-only")
                value = p.value
                changes[p.name] = list(value) if spec.kind == 'float_array' and value is not None else value
            new = self.values.replace(**changes)
            for hook in self._apply_hooks:
                hook(new)
        except (ParameterError, ValueError) as exc:
            self.get_logger().warn(f'rejected parameter change: {exc}')
            return SetParametersResult(successful=False, reason=str(exc))
        self.values = new
        return SetParametersResult(successful=True)

    def log_info(self, text: str) -> None:
        """Info through the ROS logger, or stderr once rclpy has shut down (at exit)."""
        if self.context.ok():
            self.get_logger().info(text)
        else:
            print(f'[{self.get_name()}] {text}', file=sys.stderr)

    def reject(self, topic: str, reason: str) -> None:
        """Count and warn (throttled) about a dropped message."""
        self.rejected[topic] = self.rejected.get(topic, 0) + 1
        self.get_logger().warn(f'dropped a message on {topic}: {reason} ({self.rejected[topic]} so far)',
                               throttle_duration_sec=WARN_THROTTLE_S)

    def diagnostic_status(self) -> tuple[int, str, dict[str, Any]]:
        """(level, message, key-values) of this node; nodes override it."""
        return OK, 'running', {}

    def publish_diagnostics(self) -> None:
        """Publish this node's status now (the 1 Hz timer does it too; nodes call it on a change of mode)."""
        level, message, values = self.diagnostic_status()
        values = dict(values)
        values['rejected_messages'] = sum(self.rejected.values())
        values['gc_max_pause_ms'] = GC_PAUSES.max_ms
        values[f'gc_pauses_over_{GcPauses.LONG_MS:g}_ms'] = GC_PAUSES.long
        for topic, count in sorted(self.rejected.items()):
            values[f'rejected {topic}'] = count
        status = DiagnosticStatus(level=level, name=diagnostic_name(self.get_name()),
                                  message=message, hardware_id=self.get_fully_qualified_name())
        status.values = [KeyValue(key=k, value=f'{v:.6g}' if isinstance(v, float) else str(v))
                         for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_pub.publish(msg)


def make_executor(kind: str = 'events'):
    """The executor of the nodes: 'events', rclpy's EventsExecutor (a callback costs about 85 us of CPU
    against 225 us for the SingleThreadedExecutor here; run() drives it by spin_once, which returns to
    Python, so Ctrl-C stops it: its spin() does not), or 'single', the SingleThreadedExecutor."""
    if kind == 'events':
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    if kind == 'single':
        return rclpy.executors.SingleThreadedExecutor()
    msg = f'unknown executor {kind!r}'
    raise ValueError(msg)


def run(node_factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Init rclpy, build the node, spin until Ctrl-C or shutdown; a bad parameter ends it with one line."""
    return run_nodes([node_factory], args)


class StopRequest:
    """SIGINT and SIGTERM (Ctrl-C, `ros2 launch`, the launcher) ask the spin loop to stop; the callback
    running when the signal came finishes first. rclpy's own handler shuts the context down from C at
    once, under a running callback, whose next publish then fails ("publisher's context is invalid",
    logged as FATAL by the executor). A second SIGINT interrupts a cleanup that hangs."""

    def __init__(self) -> None:
        self.signal: int | None = None
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, self._handle)

    def _handle(self, signum: int, _frame) -> None:
        self.signal = signum
        signal.signal(signal.SIGINT, signal.default_int_handler)


def run_nodes(node_factories: list[Callable[[], Node]], args: list[str] | None = None) -> int:
    """run() for several nodes in one process on one executor (the composed suite)."""
    # the middleware settings before the process joins the graph, however it was started (ros2 run,
    # ros2 launch, the project's launcher, composed): nothing for a user to export
    try:
        os.environ.update(suite_environment(os.environ))
    except MiddlewareError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    rclpy.init(args=args if args is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopRequest()
    # A node that hangs shows where in its log: on SIGUSR1 (`kill -USR1`; the launcher sends it to a
    # node that does not stop), and by itself if cleanup after Ctrl-C takes over SHUTDOWN_REPORT_S.
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    nodes: list[Node] = []
    executor = None
    try:
        for factory in node_factories:
            nodes.append(factory())
        executor = make_executor(getattr(nodes[0], 'values', {}).get('executor', 'events'))
        for node in nodes:
            executor.add_node(node)
        _take_realtime_priority(nodes[0])
        context = nodes[0].context
        while context.ok() and stop.signal is None:
            executor.spin_once(timeout_sec=0.2)
        for node in nodes:
            drain = getattr(node, 'drain', None)
            if drain is not None and context.ok():
                drain(executor)  # a second Ctrl-C ends it (KeyboardInterrupt, below)
    except ParameterError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        held, executor = [executor], None  # _tear_down holds the only reference: it lets go before destroy_node
        _tear_down(nodes, held)
    return 0


def _tear_down(nodes: list[Node], held: list) -> None:
    """Each node's shutdown hook, the executor (held: [it], or [None]) shut down and let go of, the last
    samples delivered, then the nodes destroyed and rclpy shut down, within TEARDOWN_LIMIT_S or the
    process ends (below)."""
    faulthandler.dump_traceback_later(SHUTDOWN_REPORT_S)
    executor = held.pop()
    for node in nodes:
        shutdown_hook = getattr(node, 'shutdown', None)
        if shutdown_hook is not None:
            shutdown_hook()
    if executor is not None:
        # the executor lets go of the nodes' entities before they are destroyed (rclpy's own order)
        for node in nodes:
            executor.remove_node(node)
        executor.shutdown(timeout_sec=SHUTDOWN_REPORT_S / 2)
        del executor
    deliver_published(nodes, ACK_WAIT_S)
    # Even so, rclpy's Node.destroy_node hung in Handle.destroy_when_not_in_use (its own comment names
    # "a possible hang", ros2/build_cop#248) for an estimator about once in 500 stops, with everything
    # of the node's own done: the bag closed, the executor shut down. A teardown that hangs that long
    # ends the process (exit 0, its stacks in the log first) rather than leave it to be killed. It
    # holds the GIL while it hangs, so the exit is a C timer's (hard_exit), not a Python thread's.
    sys.stdout.flush()
    sys.stderr.flush()
    faulthandler.cancel_dump_traceback_later()
    faulthandler.dump_traceback_later(TEARDOWN_LIMIT_S)
    leave = _teardown_exit(TEARDOWN_LIMIT_S + TEARDOWN_REPORT_S, nodes[0].get_name() if nodes else '')
    for node in nodes:
        node.destroy_node()
    rclpy.try_shutdown()
    leave.cancel()
    faulthandler.cancel_dump_traceback_later()


def _take_realtime_priority(node: Node) -> None:
    """The process's threads (the executor's and the middleware's) under SCHED_FIFO at the node's
    realtime_priority (0: left as they are); refused, one warning and the node runs on as it is."""
    priority = getattr(node, 'values', {}).get('realtime_priority', 0)
    if priority <= 0:
        return
    if getattr(node, 'OFF_LOOP', False):
        # below the loop's nodes, which then always preempt it (its bag writes come in bursts), and
        # still above every ordinary process
        priority = max(1, priority // 2)
    try:
        threads = set_realtime_priority(priority)
    except PriorityError as exc:
        node.get_logger().warn(f'{exc}; running under the default scheduler, where CPU load beside the suite '
                               'delays its steps')
        return
    node.get_logger().info(f'SCHED_FIFO priority {priority} for its {threads} threads')


def deliver_published(nodes: list[Node], timeout_s: float) -> bool:
    """Wait, up to timeout_s in all, until every reliable reader has acknowledged what the nodes'
    publishers sent: a reader that lost a datagram (UDP) is repaired before the writer goes, so a
    recorder stopped after the loop's nodes gets their last steps. True if all were acknowledged."""
    deadline = time.monotonic() + timeout_s
    for node in nodes:
        for publisher in node.publishers:
            left = deadline - time.monotonic()
            try:
                acknowledged = left > 0.0 and publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
            except RuntimeError:  # rclpy's InvalidHandle or RCLError: the context is shut down already
                acknowledged = False
            if not acknowledged:
                return False
    return True


def _teardown_exit(seconds: float, name: str):
    """The exit after a hung teardown: hard_exit's C timer; a Python timer where there is none."""
    try:
        return ExitTimer(seconds, status=0)
    except HardExitUnavailable:
        def leave() -> None:
            print(f'[{name}] rclpy did not finish destroying the node within {seconds:g} s (everything of the '
                  "node's own was done): exiting without it", file=sys.stderr, flush=True)
            os._exit(0)

        timer = threading.Timer(seconds, leave)
        timer.daemon = True
        timer.start()
        return timer
