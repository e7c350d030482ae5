"""Robust tuning's wall time (make bench): `uav_payload_campaign tune` of config/campaign.yaml's
`hinf+integral` variant on a 2-worker LocalCluster, BENCH_TUNING_TRIALS trials (130) of
BENCH_TUNING_SAMPLES draws (120) each, and the held-out flights of the best and the start.

Prints figures; asserts nothing. BENCH_QUICK=1: 2 trials of 4 draws (a smoke test, not a measurement).
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

from uav_payload_offline.campaign_cli import main as campaign_main

ROOT = Path(__file__).resolve().parent.parent
CAMPAIGN = ROOT / 'config' / 'campaign.yaml'
LAW = 'hinf+integral'


def main() -> int:
    quick = os.environ.get('BENCH_QUICK') == '1'
    trials = 2 if quick else int(os.environ.get('BENCH_TUNING_TRIALS', '130'))
    samples = 4 if quick else int(os.environ.get('BENCH_TUNING_SAMPLES', '120'))
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        code = campaign_main(['tune', str(CAMPAIGN), '--law', LAW, '--trials', str(trials), '--samples', str(samples),
                              '--workers', '2', '--out', str(Path(tmp) / 'tune')])
        wall = time.perf_counter() - t0
    if code != 0:
        raise SystemExit(f'tuning failed with exit code {code}')
    runs = (trials + 2) * samples
    print(f'== tuning {LAW} of {CAMPAIGN.name}: {trials} trials of {samples} draws, and the held-out flights, '
          f'2 workers ==')
    print(f'  {wall / 60:.1f} min wall ({wall / trials:.1f} s a trial, {runs} runs of 20 s; goal <= 15 min for 130 '
          f'trials of 120)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
