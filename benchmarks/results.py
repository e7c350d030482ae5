"""make bench and make results: every benchmark in its own process, one after another, their figures
printed as they come; with --out, written to that Markdown file as well (make results: docs/results.md),
under a header that names the commit, the cores and the time, each benchmark with its wall time.

    python benchmarks/results.py [--out docs/results.md] [--only bench_core ...] [--quick]

A benchmark that fails is written with its exit code and the end of its error output, and the script
exits 1 after the others have run. --quick shrinks each benchmark as make test's smoke runs do: a run of
the script, not a measurement (the file says so).
"""

from __future__ import annotations

import argparse
import datetime
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HERE = Path(__file__).resolve().parent


@dataclass(frozen=True)
class Benchmark:
    """name: its script in benchmarks/ (without .py). what: what it measures, the file's sentence.
    quick_env, quick_args: what shrinks it to a smoke run."""

    name: str
    what: str
    quick_env: tuple[tuple[str, str], ...] = (('BENCH_QUICK', '1'),)
    quick_args: tuple[str, ...] = ()


#: make bench's benchmarks, in the order it runs them
BENCHMARKS = (
    Benchmark('bench_core', 'the numerical core: the controller step, the offline loop, a trajectory fit, the '
                            "plant's and the filter's steps"),
    Benchmark('bench_live', 'the live suite in real time: step latency at the plant, rates, CPU per node, the '
                            'failsafe', (('BENCH_LIVE_SECONDS', '3'), ('BENCH_OBSERVERS', '0'))),
    Benchmark('bench_analysis', 'the analysis of a long bag: time and peak memory', (('BENCH_ANALYSIS_SECONDS', '10'),)),
    Benchmark('bench_campaign', 'campaign throughput: simulated seconds per CPU second, workers, 1,000 runs'),
    Benchmark('bench_tuning', "robust tuning's wall time: 130 trials of 120 draws on 2 workers"),
    Benchmark('bench_user', 'the suite as a user starts it, with the real ros2cli, quiet and beside CPU hogs',
              (), ('--quick',)),
)


@dataclass(frozen=True)
class Outcome:
    benchmark: Benchmark
    returncode: int
    seconds: float
    output: str
    errors: str


def run(benchmark: Benchmark, quick: bool) -> Outcome:
    """One benchmark in its own process, its output echoed line by line as it prints it."""
    command = [sys.executable, '-u', str(HERE / f'{benchmark.name}.py'), *(benchmark.quick_args if quick else ())]
    env = dict(os.environ, **(dict(benchmark.quick_env) if quick else {}))
    start = time.monotonic()
    proc = subprocess.Popen(command, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    for line in proc.stdout:
        print(line, end='', flush=True)
        lines.append(line)
    errors = proc.stderr.read()
    proc.wait()
    return Outcome(benchmark, proc.returncode, time.monotonic() - start, ''.join(lines), errors)


def commit() -> str:
    try:
        found = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=ROOT, capture_output=True, text=True,
                               check=True)
    except (OSError, subprocess.CalledProcessError):
        return 'unknown'
    return found.stdout.strip()


def header(quick: bool) -> str:
    now = datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')
    return f'commit {commit()}, {os.cpu_count()} cores, {now}' + (' (--quick: smoke runs, not measurements)' if quick else '')


def markdown(outcomes: list[Outcome], quick: bool) -> str:
    """The results file: the header, then each benchmark's figures as it printed them."""
    parts = ['# Measured figures', '',
             f'Written by `make results` ({header(quick)}): each benchmark of `make bench` in its own process, '
             'one after another, on this machine. It is shared and noisy: quote ratios from one run, not across '
             'runs. Each benchmark prints its goals beside its figures.', '']
    for o in outcomes:
        b = o.benchmark
        status = '' if o.returncode == 0 else f', **failed with exit code {o.returncode}**'
        parts += [f'## {b.name}', '', f'{b.what[0].upper()}{b.what[1:]} (`python benchmarks/{b.name}.py`, '
                                      f'{o.seconds:.0f} s{status}).', '', '```text', o.output.rstrip()]
        if o.returncode:
            parts += ['--- the end of its error output ---', *o.errors.strip().splitlines()[-15:]]
        parts += ['```', '']
    return '\n'.join(parts)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=Path, help='the Markdown file to write (make results: docs/results.md)')
    names = [b.name for b in BENCHMARKS]
    parser.add_argument('--only', nargs='+', choices=names, help='these benchmarks only')
    parser.add_argument('--quick', action='store_true', help='smoke runs (BENCH_QUICK=1, --quick)')
    args = parser.parse_args(argv)
    print(f'== make bench: {header(args.quick)} ==', flush=True)
    outcomes = [run(b, args.quick) for b in BENCHMARKS if args.only is None or b.name in args.only]
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(markdown(outcomes, args.quick))
        print(f'== wrote {args.out} ==')
    failed = [o.benchmark.name for o in outcomes if o.returncode]
    if failed:
        print(f"== failed: {', '.join(failed)} ==", file=sys.stderr)
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
