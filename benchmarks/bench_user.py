"""make bench: the suite as a user starts and watches it, with the real ros2cli (ros2cli_user.py), and the
demo quiet and beside a CPU hog. Prints one line a case; a figure outside its goal is printed, not raised.

    python benchmarks/bench_user.py [--runs 20] [--moves 5] [--quick]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import ros2cli_user

ROOT = Path(__file__).resolve().parents[1]


def demo(out: Path, hogs: int, duration_s: float) -> None:
    """The demo as `make demo` runs it, hogs CPU hogs beside it: its loop line, exit code and p99 latency."""
    workers = [multiprocessing.Process(target=ros2cli_user._hog, daemon=True) for _ in range(hogs)]
    for worker in workers:
        worker.start()
    try:
        start = time.monotonic()
        proc = subprocess.run([sys.executable, '-m', 'uav_payload_bringup.demo', '--params-file',
                               str(ROOT / 'config' / 'uav_payload.yaml'), '--bag-directory', str(out / 'bags'),
                               '--out', str(out), '--duration', str(duration_s)],
                              capture_output=True, text=True, cwd=ROOT)
        seconds = time.monotonic() - start
    finally:
        for worker in workers:
            worker.terminate()
    loop = next((line for line in proc.stdout.splitlines() if line.startswith('loop:')), 'loop: (none)')
    machine = next((line for line in proc.stdout.splitlines() if line.startswith('machine:')), 'machine: (none)')
    p99 = float('nan')
    if (out / 'metrics.json').exists():
        last = json.loads((out / 'metrics.json').read_text())['loop']['diagnostics_last']
        sim = next((d for name, d in last.items() if name.endswith('sim_node')), {})
        p99 = float(sim.get('command_latency_p99_ms', 'nan'))
    print(f"== make demo, {hogs} CPU hog(s): exit {proc.returncode} in {seconds:.0f} s; {loop[6:]}; p99 step latency "
          f"{p99:.2f} ms (goals: exit 0, 0 failsafe entries, every setpoint reached, p99 <= 10 ms); {machine} ==",
          flush=True)
    if proc.returncode:
        print('   ' + '\n   '.join(proc.stderr.strip().splitlines()[-5:]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=20, help='runs of the ten calls, per condition')
    parser.add_argument('--moves', type=int, default=5, help='runs of the 1 m move and of the lemniscate')
    parser.add_argument('--quick', action='store_true', help='2 runs of each, the demo cut to 60 s')
    args = parser.parse_args(argv)
    runs, moves, demo_s = (2, 1, 60.0) if args.quick else (args.runs, args.moves, 0.0)
    if ros2cli_user.ros2_command() is None:
        print('== ros2cli: the real `ros2` is not on PATH (nor in $ROS2_TOOLS_VENV/bin): the ros2cli cases are '
              'skipped; ../shared/tools/setup_ros2_tools.sh builds it ==')
    else:
        for extra in ([], ['--daemon'], ['--hogs', '2']):
            ros2cli_user.main(['--case', 'calls', '--runs', str(runs), *extra])
        for case in ('move', 'figure'):
            ros2cli_user.main(['--case', case, '--runs', str(moves)])
        ros2cli_user.main(['--case', 'oneshot', '--runs', str(runs)])
    with tempfile.TemporaryDirectory(prefix='uav_payload_bench_demo_') as tmp:
        for hogs in (0, 1):
            demo(Path(tmp) / f'demo{hogs}', hogs, demo_s)
    print(f'   ({os.cpu_count()} cores)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
