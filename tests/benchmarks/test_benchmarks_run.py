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
    # a study of 2 trials on a LocalCluster (make test's tuning test flies one already): make test-full
    pytest.param('bench_tuning.py', {'BENCH_QUICK': '1'}, ['trials of 4 draws', 'min wall'], marks=pytest.mark.slow),
])
def test_each_benchmark_runs_and_prints_its_figures(ros_domain, script, env, expected):
    result = subprocess.run([sys.executable, str(REPO / 'benchmarks' / script)], capture_output=True, text=True,
                            timeout=300, env={**os.environ, **env})
    assert result.returncode == 0, result.stderr
    for line in expected:
        assert line in result.stdout, result.stdout


def test_make_results_writes_each_benchmarks_figures_and_says_which_failed(ros_domain, tmp_path):
    # make results' script with one benchmark shrunk (--quick), then the same benchmark given a duration it
    # cannot read: the file names the commit and the failure, and the script exits 1
    out = tmp_path / 'results.md'
    script = [sys.executable, str(REPO / 'benchmarks' / 'results.py'), '--only', 'bench_analysis', '--out', str(out)]
    result = subprocess.run([*script, '--quick'], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    text = out.read_text()
    assert text.startswith('# Measured figures') and 'cores' in text and 'smoke runs, not measurements' in text
    assert '## bench_analysis' in text and 'metrics + figures + report' in text and 'failed' not in text
    assert 'metrics + figures + report' in result.stdout  # make bench: the figures as they come
    broken = subprocess.run(script, capture_output=True, text=True, timeout=300,
                            env={**os.environ, 'BENCH_ANALYSIS_SECONDS': 'an hour'})
    assert broken.returncode == 1 and 'failed: bench_analysis' in broken.stderr
    text = out.read_text()
    assert 'failed with exit code 1' in text and 'could not convert string to float' in text
