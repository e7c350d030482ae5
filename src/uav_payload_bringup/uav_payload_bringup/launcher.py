"""The project's launcher: the suite as separate processes, the way `ros2 launch` would start it,
for machines without ros2cli. Shows progress, forwards Ctrl-C so that every node shuts down
cleanly and the bag is closed, and exits non-zero if a node dies.

    ros2 run uav_payload_bringup launch_suite --params-file config/uav_payload.yaml --namespace /drone1
    python -m uav_payload_bringup.launcher --lockstep --duration 30
    launch_suite --nodes sim_node,recorder_node       # one host's share of a suite split across hosts
"""

from __future__ import annotations

import argparse
import datetime
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from ament_index_python.packages import PackageNotFoundError, get_package_prefix

from uav_payload_core.config import DEFAULT_PARAMS_FILE, merge_node_overrides
from uav_payload_core.contract import ACCEPTED_SETPOINT, CONTROLLER_NODE, ESTIMATOR_NODE, RECORDER_NODE, SIM_NODE, STATE

from uav_payload_ros.middleware import PROFILES_VARIABLE, RANGE_VARIABLE, suite_environment
from .overrides import SUITE_NODES, node_overrides, parse_settings, selected_nodes

NODES = SUITE_NODES
#: The executable of the composed suite (sim, estimator and controller in one process).
COMPOSED_PROCESS = 'composed_suite'
STOP_TIMEOUT_S = 10.0


class _QuotingDumper(yaml.SafeDumper):
    """Quotes every string: rcl's parser reads a bare `n` or `y` (a bag name, say) as a boolean."""


_QuotingDumper.add_representer(str, lambda dumper, value: dumper.represent_scalar('tag:yaml.org,2002:str', value,
                                                                                  style="'"))


class LaunchError(RuntimeError):
    """A node cannot be found or started."""


def executable_path(package: str, executable: str) -> Path:
    """What `ros2 run package executable` runs: <prefix>/lib/<package>/<executable> from the ament index;
    in an unsourced shell, the same entry point installed beside this Python (the project's venv)."""
    try:
        prefix = Path(get_package_prefix(package))
    except (PackageNotFoundError, OSError):  # OSError: AMENT_PREFIX_PATH is not set at all
        beside = Path(sys.executable).parent / executable
        if os.access(beside, os.X_OK):
            return beside
        raise LaunchError(f"package '{package}' is not in the ament index and {beside} does not exist: "
                          'source ros2_ws/install/setup.bash') from None
    path = prefix / 'lib' / package / executable
    if not os.access(path, os.X_OK):
        raise LaunchError(f'{path} is not an executable: rebuild the workspace')
    return path


@dataclass
class SuiteConfig:
    """How to start the suite."""

    params_file: Path
    namespace: str = ''
    lockstep: bool = False
    record: bool = True
    bag_directory: Path = Path('bags')
    bag_name: str = ''
    overrides: dict[str, dict] = field(default_factory=dict)  # node name -> parameters to set
    composed: bool = False  # the sim, the estimator and the controller in one process (composed_suite)
    nodes: tuple[str, ...] | None = None  # start only these (a host's share of a split suite); None: all
    prefix: tuple[str, ...] = ()  # run each node under this command (e.g. ip netns exec NAME)

    def __post_init__(self) -> None:
        if self.nodes is not None:
            try:
                if selected_nodes(','.join(self.nodes)) is None:
                    raise LaunchError('no node to start')
            except ValueError as exc:
                raise LaunchError(str(exc)) from None
            if self.composed:
                raise LaunchError('--composed starts the sim, the estimator and the controller together: '
                                  'not with --nodes')

    def node_overrides(self) -> dict[str, dict]:
        """What the launcher sets per node, on top of the params file: the suite's settings
        (overrides.node_overrides, as the launch file) and this config's `overrides`."""
        out = node_overrides(lockstep=self.lockstep, record=self.record, bag_directory=self.bag_directory,
                             bag_name=self.bag_name, params_file=self.params_file)
        for name, values in self.overrides.items():
            out.setdefault(name, {}).update(values)
        return out

    def effective_params(self, node_overrides: dict[str, dict]) -> dict:
        """The params file as the nodes see it, overrides merged in: what the bag should keep."""
        return merge_node_overrides(yaml.safe_load(self.params_file.read_text()),
                                    {name: v for name, v in node_overrides.items() if name != RECORDER_NODE})

    def ros_args(self, executable: str, overrides_file: Path | None) -> list[str]:
        # A second params file, not -p: rcl lets a node's own section of the first file win over -p.
        args = ['--ros-args', '--params-file', str(self.params_file)]
        if overrides_file is not None:
            args += ['--params-file', str(overrides_file)]
        if self.namespace:
            args += ['-r', f'__ns:=/{self.namespace.strip("/")}']
        return args


class Suite:
    """The running processes. Use as a context manager: leaving it stops everything."""

    def __init__(self, config: SuiteConfig, log_dir: Path | None = None) -> None:
        self.config = config
        if config.record and not config.bag_name:
            config.bag_name = datetime.datetime.now().strftime('uav_payload_%Y%m%d_%H%M%S')
        self.log_dir = log_dir
        self.processes: dict[str, subprocess.Popen] = {}
        self.stopping = False
        env = dict(os.environ)
        env.update(suite_environment(os.environ))
        env.setdefault('PYTHONUNBUFFERED', '1')
        self.env = env

    @property
    def bag_path(self) -> Path | None:
        """The bag this run records (None without recording)."""
        return self.config.bag_directory / self.config.bag_name if self.config.record else None

    def start(self) -> None:
        """Start every node; LaunchError if one cannot be started."""
        self._tmp = tempfile.TemporaryDirectory(prefix='uav_payload_launch_')
        node_overrides = self.config.node_overrides()
        if self.config.record:
            effective_file = Path(self._tmp.name) / 'params.yaml'
            effective_file.write_text(f'# {self.config.params_file} with the launcher\'s overrides\n'
                                      + yaml.safe_dump(self.config.effective_params(node_overrides), sort_keys=False))
            node_overrides[RECORDER_NODE]['params_file'] = str(effective_file)
        overrides_file = Path(self._tmp.name) / 'overrides.yaml'
        overrides_file.write_text(yaml.dump(
            {f'/**/{name}': {'ros__parameters': values} for name, values in node_overrides.items()},
            Dumper=_QuotingDumper))
        commands = []
        for package, executable in NODES:
            if executable == RECORDER_NODE and not self.config.record:
                continue
            if self.config.nodes is not None and executable not in self.config.nodes:
                continue
            if self.config.composed and executable != RECORDER_NODE:
                continue
            commands.append((executable, [str(executable_path(package, executable)),
                                          *self.config.ros_args(executable, overrides_file)]))
        if self.config.composed:
            commands.append((COMPOSED_PROCESS, [str(executable_path('uav_payload_bringup', COMPOSED_PROCESS)),
                                                *self.config.ros_args(COMPOSED_PROCESS, overrides_file)]))
        self.commands = dict(commands)
        for executable, _ in commands:
            self._spawn(executable, 'w')

    def _spawn(self, executable: str, log_mode: str) -> None:
        out = None
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            out = (self.log_dir / f'{executable}.log').open(log_mode)
        # own session: Ctrl-C reaches the launcher only, which stops the nodes in order
        self.processes[executable] = subprocess.Popen([*self.config.prefix, *self.commands[executable]], env=self.env,
                                                      stdout=out, stderr=subprocess.STDOUT if out else None,
                                                      start_new_session=True)

    def restart(self, executable: str) -> None:
        """Start a node that died (or was killed) again, with the same arguments; its log goes on."""
        if self.processes[executable].poll() is None:
            raise LaunchError(f'{executable} is still running')
        self._spawn(executable, 'a')

    def dead(self) -> dict[str, int]:
        """Nodes that exited, with their exit codes."""
        return {name: p.returncode for name, p in self.processes.items() if p.poll() is not None}

    def stop(self) -> dict[str, int]:
        """SIGINT to every node and wait: the sim first (no step without its command), the recorder
        last (the bag gets everything); returns exit codes."""
        self.stopping = True
        order = [n for n in (SIM_NODE, COMPOSED_PROCESS, CONTROLLER_NODE, ESTIMATOR_NODE, RECORDER_NODE)
                 if n in self.processes]
        codes = {}
        for group in (order[:1], order[1:-1], order[-1:]) if len(order) > 2 else ([n] for n in order):
            for name in group:
                if self.processes[name].poll() is None:
                    self.processes[name].send_signal(signal.SIGINT)
            for name in group:
                codes[name] = self._wait(self.processes[name])
        return codes

    @staticmethod
    def _wait(proc: subprocess.Popen) -> int:
        try:
            return proc.wait(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            name = Path(proc.args[0]).name if isinstance(proc.args, list) else proc.args
            print(f'launcher: {name} did not stop within {STOP_TIMEOUT_S:g} s; its stacks are in its log',
                  file=sys.stderr)
            proc.send_signal(signal.SIGUSR1)  # the node dumps its threads' stacks (faulthandler)
            time.sleep(0.5)
            proc.terminate()
            try:
                return proc.wait(timeout=3.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                return proc.wait()

    def __enter__(self) -> Suite:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


class SideNode:
    """An rclpy node in a context of its own, for the launcher's and the demo's helpers, spun on
    demand: the launcher process must not share a context with anything it starts or tests."""

    def __init__(self, name: str, namespace: str = '') -> None:
        import rclpy
        import rclpy.executors

        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        ns = '/' + namespace.strip('/') if namespace.strip('/') else None
        self.node = rclpy.create_node(name, namespace=ns, context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_for(self, seconds: float) -> None:
        """Process callbacks for this long."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=max(0.0, min(0.05, end - time.monotonic())))

    def close(self) -> None:
        """Destroy the node and shut its context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


class Progress(SideNode):
    """Shows the suite's state once a second."""

    def __init__(self, namespace: str) -> None:
        from geometry_msgs.msg import PointStamped
        from sensor_msgs.msg import JointState

        from uav_payload_ros.node_support import LATCHED_QOS

        super().__init__('suite_progress', namespace)
        self.state = None
        self.setpoint = None
        self.count = 0
        self.node.create_subscription(JointState, STATE.name, self._on_state, 10)
        # what the controller accepted: the setpoint topic is the controller's alone (contract.REQUEST_TOPICS)
        self.node.create_subscription(PointStamped, ACCEPTED_SETPOINT.name, self._on_setpoint, LATCHED_QOS)

    def _on_state(self, msg) -> None:
        self.state = msg
        self.count += 1

    def _on_setpoint(self, msg) -> None:
        self.setpoint = (msg.point.y, msg.point.z)

    def line(self, elapsed: float) -> str:
        if self.state is None:
            return f'[{elapsed:6.1f} s] waiting for {STATE.name}'
        s = self.state
        t = s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec
        pos = dict(zip(s.name, s.position))
        sp = '' if self.setpoint is None else f'  setpoint ({self.setpoint[0]:g}, {self.setpoint[1]:g})'
        return (f"[{elapsed:6.1f} s] stamp {t:.2f}  y {pos.get('y', 0):+.3f} m  z {pos.get('z', 0):+.3f} m  "
                f"theta {pos.get('theta', 0):+.3f} rad  {self.count} states{sp}")


def add_settings_argument(parser: argparse.ArgumentParser) -> None:
    """--set NODE.PARAM=VALUE (repeatable): parameters on top of the params file (overrides.parse_settings)."""
    parser.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                        help='a parameter on top of the params file, e.g. --set sim_node.command_delay_s=0.02 '
                             '(repeatable; the value in YAML)')


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='launch_suite', description=__doc__.split('\n\n')[0])
    parser.add_argument('--params-file', type=Path, default=DEFAULT_PARAMS_FILE)
    parser.add_argument('--namespace', default='', help='namespace of every node, e.g. /drone1')
    parser.add_argument('--lockstep', action='store_true', help='simulated time, lockstep stepping')
    parser.add_argument('--no-record', action='store_true', help='do not record a bag')
    parser.add_argument('--bag-directory', type=Path, default=Path('bags'))
    parser.add_argument('--bag-name', default='')
    parser.add_argument('--duration', type=float, default=0.0, help='stop after this many seconds (0: Ctrl-C)')
    parser.add_argument('--log-dir', type=Path, default=None, help="write each node's output to a file here")
    parser.add_argument('--composed', action='store_true',
                        help='the sim, the estimator and the controller in one process on one executor')
    parser.add_argument('--nodes', default='',
                        help='comma-separated: start only these, e.g. estimator_node,controller_node on the vehicle '
                             'and sim_node,recorder_node on the ground (README: several hosts)')
    add_settings_argument(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Command line entry point: 0 stopped cleanly, 1 a node died or failed, 2 bad arguments."""
    args = _parser().parse_args(argv)
    if not args.params_file.is_file():
        print(f'error: no parameters file {args.params_file}', file=sys.stderr)
        return 2
    try:
        nodes = selected_nodes(args.nodes)
        config = SuiteConfig(args.params_file.resolve(), args.namespace, args.lockstep,
                             not args.no_record and (nodes is None or RECORDER_NODE in nodes),
                             args.bag_directory, args.bag_name, composed=args.composed, nodes=nodes,
                             overrides=parse_settings(args.set))
        suite = Suite(config, args.log_dir)
    except (LaunchError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    profile = suite.env.get(PROFILES_VARIABLE)
    print(f"middleware: discovery {suite.env[RANGE_VARIABLE]}, "
          + (f'Fast DDS profile {profile}' if profile else 'the middleware defaults'), flush=True)
    interrupted = False

    def on_signal(signum, frame):
        nonlocal interrupted
        interrupted = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        suite.start()
    except LaunchError as exc:
        print(f'error: {exc}', file=sys.stderr)
        suite.stop()
        return 2
    try:
        failed = _watch(suite, args.namespace, args.duration, lambda: interrupted)
    finally:
        codes = suite.stop()
    if suite.bag_path is not None:
        print(f'bag: {suite.bag_path}')
    bad = {n: c for n, c in codes.items() if c not in (0, -signal.SIGINT)}
    if failed or bad:
        print(f'error: exit codes {codes}', file=sys.stderr)
        return 1
    return 0


def _watch(suite: Suite, namespace: str, duration_s: float, interrupted) -> dict[str, int]:
    """The progress line every second until interrupted(), duration_s (0: no end) or a node dies; the
    nodes that died, with their exit codes."""
    progress = Progress(namespace)
    t0 = time.monotonic()
    failed: dict[str, int] = {}
    try:
        while not interrupted():
            progress.spin_for(1.0)
            elapsed = time.monotonic() - t0
            print(progress.line(elapsed), flush=True)
            failed = suite.dead()
            if failed:
                print(f'error: node(s) died: {failed}', file=sys.stderr)
                break
            if duration_s and elapsed >= duration_s:
                break
    finally:
        progress.close()
    return failed


if __name__ == '__main__':
    sys.exit(main())
