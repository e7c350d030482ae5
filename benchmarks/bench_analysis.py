"""Analysis of a one-hour bag at 100 Hz (make bench): wall time and peak memory of
`uav_payload_analyze` on a bag of about 2 million messages, written here with the suite's writer.

BENCH_ANALYSIS_SECONDS sets the bag's length (default 3600)."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from uav_payload_core import cdr
from uav_payload_core.bag import SuiteBagWriter
from uav_payload_core.config import DEFAULT_PARAMS_FILE
from uav_payload_core.contract import BODY_FRAME, CLOCK, COMMAND, ESTIMATE, MEASUREMENT, SETPOINT, STATE, \
    WORLD_FRAME




def write_bag(path: Path, seconds: float) -> int:
    """A bag like the live recorder's: state, measurement, estimate, command, /clock at 100 Hz,
    setpoints every 20 s. Returns the number of messages."""
    topics = {t.resolved(): t.msgtype for t in (STATE, MEASUREMENT, ESTIMATE, COMMAND, SETPOINT, CLOCK)}
    n = int(seconds * 100)
    rng = np.random.default_rng(3)
    count = 0
    with SuiteBagWriter(path, topics=topics, params_file_text=DEFAULT_PARAMS_FILE.read_text()) as bag:
        for k in range(n):
            t_ns = k * 10_000_000
            if k % 2000 == 0:
                bag.write_raw(SETPOINT.resolved(), t_ns, cdr.point_stamped(t_ns, WORLD_FRAME, 0.0,
                                                                                float(rng.uniform(-2, 2)), 2.0))
                count += 1
            pos = [0.1 * np.sin(k * 1e-3), 2.0, 0.01 * np.sin(k * 0.04), 0.0]
            vel = [1e-4 * np.cos(k * 1e-3), 0.0, 0.0, 0.0]
            clock = b'\x00\x01\x00\x00' + int(t_ns // 10**9).to_bytes(4, 'little') + \
                int(t_ns % 10**9).to_bytes(4, 'little')
            bag.write_raw(CLOCK.resolved(), t_ns, clock)
            bag.write_raw(STATE.resolved(), t_ns + 200_000, cdr.joint_state(t_ns, pos, vel))
            bag.write_raw(MEASUREMENT.resolved(), t_ns + 300_000, cdr.joint_state(t_ns, pos))
            bag.write_raw(ESTIMATE.resolved(), t_ns + 1_000_000, cdr.joint_state(t_ns, pos, vel))
            bag.write_raw(COMMAND.resolved(), t_ns + 3_000_000,
                          cdr.wrench_stamped(t_ns, BODY_FRAME, 0.0, 12.75, 0.0))
            count += 5
    return count


def main() -> int:
    seconds = float(os.environ.get('BENCH_ANALYSIS_SECONDS', '3600'))
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / 'hour'
        t0 = time.perf_counter()
        count = write_bag(bag, seconds)
        write_s = time.perf_counter() - t0
        size_mb = sum(f.stat().st_size for f in bag.iterdir()) / 1e6
        print(f'== analysis of a {seconds / 3600:.2g} h bag at 100 Hz: {count} messages, {size_mb:.0f} MB '
              f'(written in {write_s:.1f} s) ==')
        for label, extra in (('metrics + figures + report', ['--no-animation']),
                             ('everything, with the animation', [])):
            before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
            t0 = time.perf_counter()
            proc = subprocess.run([sys.executable, '-m', 'uav_payload_analysis.cli', str(bag), '--out',
                                   str(Path(tmp) / 'out'), *extra], capture_output=True, text=True)
            wall = time.perf_counter() - t0
            peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
            if proc.returncode != 0:
                print(proc.stderr, file=sys.stderr)
                return 1
            print(f'  {label:32s}: {wall:6.1f} s, peak memory {max(peak, before) / 1024:.0f} MB '
                  f'(target: under 60 s and 2048 MB)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
