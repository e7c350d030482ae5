"""Robustness campaigns, thousands of seeded closed-loop runs on Dask (the command line:
campaign_cli.py).

Every sample of the campaign file (campaign_spec) is flown by every variant through every scenario:
one run of the offline closed loop each, batched (uav_payload_offline.batch) where the law allows.
Tasks of batch_size runs go to the Dask workers; each finished task is written at once as a Parquet
part in DIR/runs/, and DIR/runs.parquet holds the whole table at the end, one row a run. Ctrl-C, then
the same command, resumes: the tasks already written are skipped. A run that diverges ends early and
is a failure with its reason; an exception inside a run is recorded with its traceback and the run's
inputs (`refly` flies it alone); a worker lost mid-task is retried by Dask.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import traceback
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import yaml

from uav_payload_analysis import metrics
from uav_payload_core.config import SuiteParameters, physical_params
from uav_payload_core.layout import PHYSICAL, THETA, Y, Z
from uav_payload_core.scenarios import Scenario, scenario_document

from .batch import batchable, fly_batch
from .campaign_spec import Campaign, CampaignError, Variant, load_campaign
from .closed_loop import FailureLimits, RunResult, run_closed_loop

RUNS_DIR = 'runs'
TABLE = 'runs.parquet'
#: In the results folder: the campaign as given, and a copy that needs nothing outside the folder
#: (its params file beside it, its scenarios inline) for the report and refly.
CAMPAIGN_SOURCE = 'campaign_source.yaml'
CAMPAIGN_COPY = 'campaign.yaml'
PARAMS_COPY = 'params.yaml'
#: The metrics of a run, with their types: the table's columns after the run's identity and inputs.
METRIC_COLUMNS: dict[str, pa.DataType] = {
    'success': pa.bool_(), 'failure_reason': pa.string(), 'flown_s': pa.float64(),
    'settling_time_s': pa.float64(), 'overshoot_percent': pa.float64(), 'steady_error_m': pa.float64(),
    'peak_swing_rad': pa.float64(), 'final_swing_rad': pa.float64(), 'peak_lift_force_n': pa.float64(),
    'peak_roll_torque_nm': pa.float64(), 'time_saturated_s': pa.float64(), 'failed_solves': pa.int64(),
    'filter_violations': pa.int64(), 'compute_ms_per_step': pa.float64(), 'traceback': pa.string(),
}
#: Columns that depend on the machine, not on the campaign: left out when two tables are compared.
TIMING_COLUMNS = ('compute_ms_per_step',)


@dataclass(frozen=True)
class RunSpec:
    """One run: its identity, the drawn values, and what the closed loop needs."""

    run_id: str
    variant: str
    sample: int
    values: dict[str, float]
    suite: SuiteParameters
    scenario: Scenario


@dataclass(frozen=True)
class Task:
    """Runs of one variant and one scenario that a worker flies together. key: stable across
    invocations of the same campaign (the name of its part file)."""

    key: str
    runs: tuple[RunSpec, ...]
    limits: FailureLimits
    max_steady_error_m: float
    max_final_swing_rad: float
    batched: bool


def build_tasks(campaign: Campaign) -> list[Task]:
    """Every run of the campaign, grouped into tasks of batch_size runs."""
    draws = campaign.draws()
    names = list(campaign.uncertain)
    tasks = []
    for variant in campaign.variants:
        for scenario in campaign.scenarios:
            specs = []
            for sample in range(variant.samples):
                values = dict(zip(names, map(float, draws[sample])))
                suite, sc = campaign.run(variant, scenario, sample, values)
                specs.append(RunSpec(run_id(variant, scenario, sample), variant.name, sample, values, suite, sc))
            batched = batchable(specs[0].suite)
            size = campaign.batch_size if batched else max(1, min(campaign.batch_size, 4))
            for start in range(0, len(specs), size):
                key = f'{_slug(variant.name)}-s{scenario.number}-{start // size:05d}'
                tasks.append(Task(key, tuple(specs[start:start + size]), campaign.limits,
                                  campaign.max_steady_error_m, campaign.max_final_swing_rad, batched))
    return tasks


def run_id(variant: Variant, scenario: Scenario, sample: int) -> str:
    """The name of a run: variant/scenario/sample."""
    return f'{variant.name}/{scenario.number}/{sample}'


def _slug(name: str) -> str:
    return ''.join(c if c.isalnum() else '_' for c in name)


def fly_task(task: Task) -> list[dict]:
    """A worker's job: fly the task's runs and return one row a run. Never raises for a run's sake:
    an exception is recorded in the run's row with its traceback."""
    results: list[RunResult | str] = []
    if task.batched:
        try:
            results = fly_batch([(r.suite, r.scenario) for r in task.runs], task.limits)
        except Exception:  # noqa: BLE001 - the runs are flown one by one below, each recording its own
            results = []
    if not results:
        for r in task.runs:
            try:
                results.append(run_closed_loop(r.suite, r.scenario, task.limits))
            except Exception:  # noqa: BLE001 - recorded with the run
                results.append(traceback.format_exc())
    return [run_row(r, result, task) for r, result in zip(task.runs, results)]


def run_row(run: RunSpec, result: RunResult | str, task: Task) -> dict:
    """The table row of a run: identity, drawn values, metrics (or the traceback of its exception)."""
    row = {'run_id': run.run_id, 'variant': run.variant, 'scenario': run.scenario.number, 'sample': run.sample,
           'seed': run.suite.sim['seed'], **run.values}
    if isinstance(result, str):
        last = result.strip().splitlines()[-1]
        row.update(dict.fromkeys(METRIC_COLUMNS, math.nan), success=False, failure_reason=f'exception: {last}',
                   flown_s=0.0, failed_solves=0, filter_violations=0, traceback=result)
        return row
    row.update(run_metrics(result, run.suite, task.max_steady_error_m, task.max_final_swing_rad), traceback='')
    return row


def run_metrics(result: RunResult, suite: SuiteParameters, max_steady_error_m: float,
                max_final_swing_rad: float) -> dict:
    """The metrics of a run from its true states and commands, by the analysis' metrics module.

    settling_time_s and overshoot_percent: the worst over the setpoint segments (nan if a segment
    never settles); steady_error_m: the worst segment's mean distance over its last second;
    peak_swing_rad: max |theta|; final_swing_rad: max |theta| over the last second. success: flown
    to the end, every segment settled, steady error and final swing within the campaign's bounds.
    """
    t, x = result.t, result.state
    rows = [row for _, _, row in result.segment_metrics()]

    def worst(key):
        values = [r[key] for r in rows]
        return math.nan if not values or any(math.isnan(v) for v in values) else float(max(values))

    theta = np.abs(x[:, THETA]) if len(t) else np.array([math.nan])
    if result.inputs == PHYSICAL:
        lift = result.command[:, 0]
    else:
        lift = np.hypot(result.command[:, 0], result.command[:, 1] + physical_params(suite.controller).hover_force_n)
    steady = worst('steady_state_error_m')
    final_swing = float(theta[t >= t[-1] - 1.0].max()) if len(t) else math.nan
    settling = worst('settling_time_s')
    ok = (not result.failure_reason and math.isfinite(settling) and steady <= max_steady_error_m
          and final_swing <= max_final_swing_rad)
    return {
        'success': bool(ok), 'failure_reason': result.failure_reason,
        'flown_s': float(len(t) * result.Ts), 'settling_time_s': settling,
        'overshoot_percent': worst('overshoot_percent'), 'steady_error_m': steady,
        'peak_swing_rad': float(np.nanmax(theta)), 'final_swing_rad': final_swing,
        'peak_lift_force_n': float(lift.max()) if len(lift) else math.nan,
        'peak_roll_torque_nm': float(np.abs(result.command[:, -1]).max()) if len(t) else math.nan,
        'time_saturated_s': result.saturated_steps * result.Ts, 'failed_solves': int(result.riccati_failures),
        'filter_violations': int(result.filter_violations),
        'compute_ms_per_step': float(np.mean(result.solve_time_s)) * 1e3 if len(t) else math.nan,
    }


def table_schema(campaign: Campaign) -> pa.Schema:
    """The columns of the runs table, with the campaign file and the versions it ran with as metadata."""
    fields = [pa.field('run_id', pa.string()), pa.field('variant', pa.string()), pa.field('scenario', pa.int64()),
              pa.field('sample', pa.int64()), pa.field('seed', pa.int64())]
    fields += [pa.field(name, pa.float64()) for name in campaign.uncertain]
    fields += [pa.field(name, kind) for name, kind in METRIC_COLUMNS.items()]
    return pa.schema(fields, metadata={'campaign': campaign.text, 'campaign_digest': campaign.digest,
                                       'versions': json.dumps(versions())})


def versions() -> dict[str, str]:
    """The versions a campaign runs with: the project's packages and the numerical stack."""
    out = {}
    for name in ('uav_payload_offline', 'uav_payload_core', 'uav_payload_control', 'numpy', 'scipy', 'dask',
                 'distributed'):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = 'not installed as a distribution'
    return out


def write_part(rows: list[dict], schema: pa.Schema, path: Path) -> None:
    """A Parquet part, written whole or not at all (a Ctrl-C leaves no half part)."""
    columns = {f.name: [row.get(f.name) for row in rows] for f in schema}
    table = pa.Table.from_pydict(columns, schema=schema)
    tmp = path.with_suffix('.tmp')
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def read_table(out: Path) -> pa.Table:
    """The runs table of a results folder (runs.parquet, else the parts written so far)."""
    table = out / TABLE
    source = table if table.exists() else out / RUNS_DIR
    if not source.exists():
        msg = f'{out} holds no campaign results ({TABLE} or {RUNS_DIR}/)'
        raise CampaignError(msg)
    return pq.read_table(source)


class Progress:
    """Runs done, failures so far and the ETA: one line, redrawn on a terminal, every 5 s otherwise."""

    def __init__(self, total: int, done: int, stream=None) -> None:
        self.total, self.done, self.failures, self.start_done = total, done, 0, done
        self.t0 = time.monotonic()
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty()
        self.last = 0.0

    def add(self, rows: list[dict]) -> None:
        self.done += len(rows)
        self.failures += sum(1 for r in rows if r['failure_reason'])
        self.show()

    def show(self, final: bool = False) -> None:
        now = time.monotonic()
        if not (final or self.tty or now - self.last >= 5.0):
            return
        self.last = now
        rate = (self.done - self.start_done) / max(now - self.t0, 1e-9)
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        width = 30
        filled = int(width * self.done / max(self.total, 1))
        line = (f'[{"#" * filled}{"." * (width - filled)}] {self.done}/{self.total} runs, {self.failures} failures, '
                f'{rate:.1f} runs/s, ETA {_duration(eta)}')
        self.stream.write(('\r' + line) if self.tty else line + '\n')
        if final and self.tty:
            self.stream.write('\n')
        self.stream.flush()


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return '?'
    minutes, secs = divmod(int(round(seconds)), 60)
    return f'{minutes}m{secs:02d}s' if minutes else f'{secs}s'


def prepare_out(campaign: Campaign, out: Path) -> set[str]:
    """Create the results folder (or check that it holds this campaign); the keys of the tasks done."""
    out.mkdir(parents=True, exist_ok=True)
    source = out / CAMPAIGN_SOURCE
    if source.exists() and source.read_text() != campaign.text:
        msg = f'{out} holds the results of another campaign file; give a new --out'
        raise CampaignError(msg)
    source.write_text(campaign.text)
    (out / PARAMS_COPY).write_text(campaign.params_file.read_text())
    document = yaml.safe_load(campaign.text)
    document.pop('scenarios_file', None)
    document['params_file'] = PARAMS_COPY
    document['scenarios'] = [scenario_document(sc) for sc in campaign.scenarios]
    (out / CAMPAIGN_COPY).write_text(f'# {campaign.path}, self-contained (made by uav_payload_campaign)\n'
                                     + yaml.safe_dump(document, sort_keys=False))
    (out / RUNS_DIR).mkdir(exist_ok=True)
    return {p.stem for p in (out / RUNS_DIR).glob('*.parquet')}


def run_campaign(campaign: Campaign, out: Path, client, *, progress_stream=None) -> int:
    """Fly every task not yet in out/ on the Dask client, writing each as it finishes; then the table.
    Returns the number of runs flown now. KeyboardInterrupt is left to the caller (what was written
    stays: the same command resumes)."""
    from distributed import as_completed

    done = prepare_out(campaign, out)
    tasks = build_tasks(campaign)
    schema = table_schema(campaign)
    todo = [t for t in tasks if t.key not in done]
    progress = Progress(sum(len(t.runs) for t in tasks), sum(len(t.runs) for t in tasks if t.key in done),
                        progress_stream)
    progress.show(final=True)
    futures = [client.submit(fly_task, task, key=f'uav-payload-{campaign.digest}-{task.key}', pure=False)
               for task in todo]
    by_key = {f.key: task for f, task in zip(futures, todo)}
    flown = 0
    try:
        for future in as_completed(futures):
            rows = future.result()
            write_part(rows, schema, out / RUNS_DIR / f'{by_key[future.key].key}.parquet')
            flown += len(rows)
            progress.add(rows)
    except BaseException:
        client.cancel(futures)
        raise
    progress.show(final=True)
    write_table(out, schema)
    return flown


def write_table(out: Path, schema: pa.Schema) -> Path:
    """runs.parquet: every part, one row a run, sorted by variant, scenario and sample."""
    table = pq.read_table(out / RUNS_DIR, schema=schema)
    table = table.sort_by([('variant', 'ascending'), ('scenario', 'ascending'), ('sample', 'ascending')])
    path = out / TABLE
    tmp = path.with_suffix('.tmp')
    pq.write_table(table.replace_schema_metadata(schema.metadata), tmp)
    os.replace(tmp, path)
    return path


def connect(args):
    """(client, cluster or None): an existing Dask cluster by address or scheduler file, or a
    LocalCluster of one single-threaded worker process per core (or --workers)."""
    from distributed import Client, LocalCluster

    if args.scheduler:
        return Client(args.scheduler, timeout='30s'), None
    if args.scheduler_file:
        return Client(scheduler_file=str(args.scheduler_file), timeout='30s'), None
    n = args.workers or os.cpu_count() or 1
    # one thread a process: the loop is Python and numpy on small matrices, held by the GIL
    single = {'OMP_NUM_THREADS': '1', 'OPENBLAS_NUM_THREADS': '1', 'MKL_NUM_THREADS': '1'}
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None, env=single)
    return Client(cluster), cluster


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `uav_payload_campaign [run] CAMPAIGN.yaml --out DIR`."""
    parser.add_argument('campaign', type=Path, help='the campaign file (YAML)')
    parser.add_argument('--out', type=Path, required=True, help='results folder (resumed if it exists)')
    where = parser.add_mutually_exclusive_group()
    where.add_argument('--scheduler', default=None, help='address of a Dask scheduler, e.g. tcp://host:8786')
    where.add_argument('--scheduler-file', type=Path, default=None, help="a Dask scheduler file ('dask scheduler --scheduler-file')")
    parser.add_argument('--workers', type=int, default=None, help='worker processes of the local cluster (default: one a core)')


def run_command(args: argparse.Namespace) -> int:
    """Fly a campaign (or resume it); exit code."""
    try:
        campaign = load_campaign(args.campaign)
    except CampaignError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    n_runs = sum(v.samples for v in campaign.variants) * len(campaign.scenarios)
    print(f'campaign {args.campaign}: {campaign.samples} samples ({campaign.sampler}, seed {campaign.seed}), '
          f'{len(campaign.variants)} variants, {len(campaign.scenarios)} scenario(s): {n_runs} runs -> {args.out}',
          flush=True)
    try:
        client, cluster = connect(args)
    except (OSError, TimeoutError, ValueError) as exc:
        print(f'error: cannot reach the Dask cluster: {exc}', file=sys.stderr)
        return 2
    try:
        flown = run_campaign(campaign, args.out, client)
    except KeyboardInterrupt:
        print(f'\ninterrupted: the runs written so far are in {args.out / RUNS_DIR}; the same command resumes',
              file=sys.stderr)
        return 130
    except CampaignError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    print(f'{flown} runs flown now; table: {args.out / TABLE}')
    return 0
