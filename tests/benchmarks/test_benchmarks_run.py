"""make bench keeps working: each benchmark, shrunk, runs and prints its figures (no timing asserted)."""

import os
import subprocess
import sys

import pytest

from ..conftest import REPO


@pytest.mark.parametrize('script, env, expected', [
    ('bench_core.py', {'BENCH_QUICK': '1'}, ['speed-up of the Schur solver', 'x real time', 'controller',
                                             'points (0.2 s apart)', 'wind states']),
    # the observers fly in tests/uav_payload_bringup/test_observers.py: none here
    # 40 s of live suites: make test-full (make bench runs it full size)
    pytest.param('bench_live.py', {'BENCH_LIVE_SECONDS': '3', 'BENCH_OBSERVERS': '0'},
                 ['measurement-to-command latency', 'markers per second', 'without markers', 'composed',
                  'plant: its own failsafe', 'observers: none joined'], marks=pytest.mark.slow),
    ('bench_analysis.py', {'BENCH_ANALYSIS_SECONDS': '10'}, ['metrics + figures + report', 'with the animation']),
    ('bench_campaign.py', {'BENCH_QUICK': '1'}, ['simulated s per CPU s', '2 workers', 'campaign of']),
])
def test_each_benchmark_runs_and_prints_its_figures(ros_domain, script, env, expected):
    result = subprocess.run([sys.executable, str(REPO / 'benchmarks' / script)], capture_output=True, text=True,
                            timeout=300, env={**os.environ, **env})
    assert result.returncode == 0, result.stderr
    for line in expected:
        assert line in result.stdout, result.stdout
