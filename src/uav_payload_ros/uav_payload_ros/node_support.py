"""The ROS side that every node of the suite shares: parameters declared from the core's specs,
message classes of the contract's topics, message building and checks, loop statistics,
diagnostics and the main() skeleton. Nodes stay thin: they turn messages into arrays, call
the core, and turn the result back."""

from __future__ import annotations

import faulthandler
import importlib
import math
import signal
import sys
import time
from collections.abc import Callable, Iterable
from typing import Any

import rclpy
import rclpy.executors
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from uav_payload_core.contract import DIAGNOSTICS, MARKERS, TF, Topic
from uav_payload_core.layout import JOINT_NAMES, N_MEASUREMENTS
from uav_payload_core.parameters import SHARED_PARAMETERS, ParameterError, ParamSpec
from uav_payload_core.visual import MessageTypes, Shape, Transform, marker_array, tf_message

QOS_DEPTH = 10
SHUTDOWN_REPORT_S = 5.0  # s: a node still cleaning up after this long dumps its threads' stacks
WARN_THROTTLE_S = 1.0

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


class MessageError(ValueError):
    """A received message is malformed; it is dropped and counted."""


def message_class(topic: Topic) -> type:
    """The rclpy message class of a contract topic ('sensor_msgs/msg/JointState' -> JointState);
    ImportError if its package is not installed (tf2_msgs has no wheel on PyPI)."""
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
                node.get_logger().info('tf2_msgs is not installed (no wheel on PyPI): no /tf, the markers are drawn')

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
        self.pub.publish(marker_array(shapes, stamp_ns, ROS_TYPES))
        if frames and self.tf_pub is not None:
            self.tf_pub.publish(tf_message(frames, stamp_ns, ROS_TYPES))
        self.published += 1


def steady_clock() -> Clock:
    """A monotonic wall clock for timers that must run whatever ROS time does."""
    return Clock(clock_type=ClockType.STEADY_TIME)


def stamp_ns(msg) -> int:
    """A message header's stamp in ns."""
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def set_stamp(header, t_ns: int) -> None:
    """Write t_ns into a header's stamp."""
    header.stamp.sec, header.stamp.nanosec = divmod(int(t_ns), 1_000_000_000)


def joint_state(t_ns: int, position: Iterable[float], velocity: Iterable[float] = ()) -> JointState:
    """A JointState in the suite's layout (name = y, z, theta, phi)."""
    msg = JointState()
    set_stamp(msg.header, t_ns)
    msg.name = list(JOINT_NAMES)
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    return msg


def parse_joint_state(msg: JointState, *, with_velocity: bool) -> tuple[list[float], list[float]]:
    """(position, velocity) in JOINT_NAMES order from a JointState; MessageError if malformed.

    Names may come in any order; unknown or missing names, wrong lengths, non-finite
    values are errors. with_velocity: velocity must be present (state) or may be empty.
    """
    names = list(msg.name)
    if sorted(names) != sorted(JOINT_NAMES) or len(names) != N_MEASUREMENTS:
        raise MessageError(f'joint names {names} are not {list(JOINT_NAMES)}')
    if len(msg.position) != len(names):
        raise MessageError(f'{len(msg.position)} positions for {len(names)} joints')
    if with_velocity and len(msg.velocity) != len(names):
        raise MessageError(f'{len(msg.velocity)} velocities for {len(names)} joints')
    order = [names.index(n) for n in JOINT_NAMES]
    position = [float(msg.position[i]) for i in order]
    velocity = [float(msg.velocity[i]) for i in order] if with_velocity else []
    if not all(math.isfinite(v) for v in position + velocity):
        raise MessageError('non-finite value')
    return position, velocity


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


class StallGuard:
    """Tells whether a periodic watchdog tick came on time. After a stall of this process (the VM
    here stops for ~100 ms now and then) silence on a topic says nothing about its publisher."""

    def __init__(self, period_s: float, factor: float = 3.0) -> None:
        self.limit_s = factor * period_s
        self.last = None

    def on_time(self) -> bool:
        """Call once per tick; False if this tick came late."""
        now = time.monotonic()
        late = self.last is not None and now - self.last > self.limit_s
        self.last = now
        return not late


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
        self.values = values
        self.rejected: dict[str, int] = {}
        self._apply_hooks: list[Callable[[dict[str, Any]], None]] = []
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS.name, QOS_DEPTH)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady_clock())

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
        new = dict(self.values)
        try:
            for p in params:
                spec = self.specs.get(p.name)
                if spec is None:
                    continue  # use_sim_time and the other parameters every ROS node has
                if spec.read_only:
                    raise ParameterError(f"parameter '{p.name}' is read-only")
                value = p.value
                new[p.name] = spec.validate(list(value) if spec.kind == 'float_array' and value is not None
                                            else value)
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

    def _publish_diagnostics(self) -> None:
        level, message, values = self.diagnostic_status()
        values = dict(values)
        values['rejected_messages'] = sum(self.rejected.values())
        for topic, count in sorted(self.rejected.items()):
            values[f'rejected {topic}'] = count
        status = DiagnosticStatus(level=level, name=f'uav_payload: {self.get_name()}',
                                  message=message, hardware_id=self.get_fully_qualified_name())
        status.values = [KeyValue(key=k, value=f'{v:.6g}' if isinstance(v, float) else str(v))
                         for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_pub.publish(msg)


def make_executor():
    """The executor of every node: the SingleThreadedExecutor. (rclpy's experimental EventsExecutor
    would cost less CPU at 100 Hz, but in these wheels it spins a core and ignores Ctrl-C.)"""
    return rclpy.executors.SingleThreadedExecutor()


def run(node_factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Init rclpy, build the node, spin until Ctrl-C or shutdown; a bad parameter ends it with one line."""
    rclpy.init(args=args if args is not None else sys.argv)
    # A node that hangs shows where in its log: on SIGUSR1 (`kill -USR1`; the launcher sends it to a
    # node that does not stop), and by itself if cleanup after Ctrl-C takes over SHUTDOWN_REPORT_S.
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    node = None
    try:
        node = node_factory()
        executor = make_executor()
        executor.add_node(node)
        executor.spin()
    except ParameterError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # Ctrl-C shuts the context down under the executor, which may then fail to take a message
        # ("Unable to convert call argument"): a clean shutdown all the same. Otherwise a real error.
        if node is None or node.context.ok():
            raise
    finally:
        faulthandler.dump_traceback_later(SHUTDOWN_REPORT_S)
        if node is not None:
            shutdown_hook = getattr(node, 'shutdown', None)
            if shutdown_hook is not None:
                shutdown_hook()
            node.destroy_node()
        if rclpy.ok():
            rclpy.try_shutdown()
        faulthandler.cancel_dump_traceback_later()
    return 0
