"""Campaign throughput (make bench): simulated seconds per CPU second of a batched campaign run
against the offline runner, 2 workers against 1, and a 1,000-run campaign of 20 s runs.

Prints figures; asserts nothing. BENCH_QUICK=1: a tiny version (a smoke test, not a measurement).
"""

from __future__ import annotations

import os
import resource
import sys
import tempfile
import time
from pathlib import Path

from uav_payload_offline.campaign import build_tasks, fly_task
from uav_payload_offline.campaign_cli import main as campaign_main
from uav_payload_offline.campaign_spec import load_campaign
from uav_payload_offline.closed_loop import FailureLimits, fly_batch, run_closed_loop, write_run_bag

CAMPAIGN = """\
scenarios:
  - {{number: 1, name: lateral_20s, duration_s: {duration}, initial_state: [0, 0, 2, 0, 0, 0, 0, 0],
     setpoints: [{{t: 0, y: 1.0, z: 2.0}}, {{t: {half}, y: -0.5, z: 2.5}}]}}
samples: {samples}
seed: 11
sampler: sobol
batch_size: {batch}
variants:
  hinf: {{controller_type: hinf}}
uncertain:
  payload_mass_ratio: {{uniform: [0.5, 1.5]}}
  link_length_ratio: {{uniform: [0.8, 1.2]}}
  wind_y_n: {{uniform: [0.0, 1.0]}}
"""


def cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def write_campaign(folder: Path, samples: int, duration: float, batch: int) -> Path:
    path = folder / f'campaign_{samples}.yaml'
    path.write_text(CAMPAIGN.format(samples=samples, duration=duration, half=duration / 2, batch=batch))
    return path


def timed_campaign(path: Path, out: Path, workers: int) -> float:
    t0 = time.perf_counter()
    code = campaign_main([str(path), '--out', str(out), '--workers', str(workers)])
    if code != 0:
        raise SystemExit(f'campaign failed with exit code {code}')
    return time.perf_counter() - t0


def main() -> int:
    quick = os.environ.get('BENCH_QUICK') == '1'
    duration = 2.0 if quick else 20.0
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        one_core(tmp, quick, duration)
        workers(tmp, quick, duration)
    return 0


def one_core(tmp: Path, quick: bool, duration: float) -> None:
    """A batch of campaign runs against the offline runner (with its bag), same runs, on one core: the
    campaign's default batch (200 runs a task) and a quarter of it."""
    samples = 8 if quick else 200
    campaign = load_campaign(write_campaign(tmp, samples, duration, samples))
    (task,) = build_tasks(campaign)
    runs = [(r.suite, r.scenario) for r in task.runs]
    fly_batch(runs[:2], FailureLimits())  # the compiled Riccati steps loaded (a worker's first task does it once)
    c0, t0 = cpu_s(), time.perf_counter()
    fly_task(task)
    batch_cpu, batch_wall = cpu_s() - c0, time.perf_counter() - t0
    simulated = samples * duration
    quarter = runs[:max(1, samples // 4)]
    c0 = cpu_s()
    fly_batch(quarter, FailureLimits())
    quarter_rate = len(quarter) * duration / (cpu_s() - c0)
    plain_runs = runs[:2 if quick else 8]
    c0 = cpu_s()
    for k, (suite, scenario) in enumerate(plain_runs):
        write_run_bag(run_closed_loop(suite, scenario), tmp / f'bag{k}')
    plain_cpu = cpu_s() - c0
    plain_rate = len(plain_runs) * duration / plain_cpu
    c0 = cpu_s()
    fly_batch(quarter, FailureLimits(), newton=False)
    schur_rate = len(quarter) * duration / (cpu_s() - c0)
    # the same batch through real vehicles' extras: a 15 ms command link (a switch within every step)
    # with 5 ms of jitter, and 30 ms motors
    extras = {'command_delay_s': 0.015, 'command_delay_jitter_s': 0.005, 'lift_time_constant_s': 0.03,
              'torque_time_constant_s': 0.03}
    runs = [(suite.replace(sim=extras), scenario) for suite, scenario in runs]
    c0 = cpu_s()
    fly_batch(runs, FailureLimits())
    extras_cpu = cpu_s() - c0
    print(f'== campaign runs, hinf physical, {samples} runs of {duration:g} s in one batch, one core ==')
    print(f'  batched (chord + Newton):   {simulated / batch_cpu:6.1f} simulated s per CPU s '
          f'({1e6 * batch_cpu / (simulated / 0.01):.0f} us a run-step; wall {batch_wall:.1f} s; goal >= 300)')
    print(f'  {len(quarter)} runs a batch:          {quarter_rate:6.1f} simulated s per CPU s')
    print(f'  batched, Schur every step: {schur_rate:6.1f} simulated s per CPU s ({len(quarter)} runs)')
    print(f'  batched, delayed link and motors: {simulated / extras_cpu:6.1f} simulated s per CPU s '
          f'({extras_cpu / batch_cpu:.2f}x the CPU of the paper\'s plant; target <= 1.2x)')
    print(f'  offline runner with bag:   {plain_rate:6.1f} simulated s per CPU s ({len(plain_runs)} runs)')
    print(f'  campaign / offline runner: {simulated / batch_cpu / plain_rate:.1f}x (target >= 3x)')


def workers(tmp: Path, quick: bool, duration: float) -> None:
    """2 workers against 1 on the same campaign, and a 1,000-run campaign on both cores."""
    samples = 8 if quick else 240
    path = write_campaign(tmp, samples, duration, 4 if quick else 30)
    one = timed_campaign(path, tmp / 'one', 1)
    two = timed_campaign(path, tmp / 'two', 2)
    print(f'== {samples}-run campaign of {duration:g} s runs on a LocalCluster ==')
    print(f'  1 worker {one:.1f} s, 2 workers {two:.1f} s: {one / two:.2f}x (target >= 1.8x on 2 cores)')

    # 3. a 1,000-run campaign of 20 s runs on both cores
    samples = 16 if quick else 1000
    path = write_campaign(tmp, samples, duration, 4 if quick else 125)
    wall = timed_campaign(path, tmp / 'big', 2)
    print(f'== {samples}-run campaign of {duration:g} s runs (hinf, physical), 2 workers ==')
    print(f'  {wall:.1f} s wall ({samples * duration / wall:.0f} simulated s per s; target under 300 s)')


if __name__ == '__main__':
    sys.exit(main())
