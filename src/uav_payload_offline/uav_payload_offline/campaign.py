"""Robustness campaigns: the tasks and the runs' metrics, and flying a campaign on a Dask client
(the table: campaign_table.py; the progress line: campaign_progress.py; the command line and the
cluster: campaign_cli.py).

Every sample of the campaign file (campaign_spec) is flown by every variant through every scenario:
one run of the offline closed loop each, flown side by side by a task (closed_loop.fly_runs), batched
where the law has a batched form.
Tasks of batch_size runs go to the Dask workers; each finished task is written at once as a Parquet
part in DIR/runs/, and DIR/runs.parquet holds the whole table at the end, one row a run. Ctrl-C, then
the same command, resumes: the tasks already written are skipped. A run that diverges ends early and
is a failure with its reason; an exception inside a run is recorded with its traceback and the run's
inputs (`refly` flies it alone); a worker lost mid-task is retried by Dask.
"""

from __future__ import annotations

import json
import math
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import yaml

from uav_payload_analysis import metrics
from uav_payload_control.factory import law
from uav_payload_core.config import SuiteParameters, physical_params
from uav_payload_core.layout import PHYSICAL, THETA
from uav_payload_core.scenarios import Scenario, scenario_document

from .campaign_progress import Progress
from .campaign_spec import Campaign, CampaignError, SuccessBounds, Variant
from .campaign_table import METRIC_COLUMNS, RUNS_DIR, table_schema, write_part, write_table
from .closed_loop import FailureLimits, RunResult, fly_runs, run_closed_loop

#: In the results folder: the campaign as given, and a copy that needs nothing outside the folder
#: (its params file beside it, its scenarios inline) for the report and refly.
CAMPAIGN_SOURCE = 'campaign_source.yaml'
CAMPAIGN_COPY = 'campaign.yaml'
PARAMS_COPY = 'params.yaml'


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
    success: SuccessBounds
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
            # a law flown run by run gets small tasks, so that the workers share its slow runs evenly
            batched = law(specs[0].suite.controller['controller_type']).batched
            size = campaign.batch_size if batched else max(1, min(campaign.batch_size, 4))
            groups = _by_node_settings(specs)
            for number, group in enumerate(groups):
                # one group (a variant's nodes alike in every run) keeps the plain key: old folders resume
                prefix = f'{_slug(variant.name)}-s{scenario.number}' + ('' if len(groups) == 1 else f'-g{number:03d}')
                for start in range(0, len(group), size):
                    tasks.append(Task(f'{prefix}-{start // size:05d}', tuple(group[start:start + size]),
                                      campaign.limits, campaign.success, batched))
    return tasks


def _by_node_settings(specs: list[RunSpec]) -> list[list[RunSpec]]:
    """The runs grouped by their estimator's and controller's values (a batch shares them: fly_runs),
    in the order of their first run; a variant with compensate_delay has a group for each delay."""
    groups: dict[str, list[RunSpec]] = {}
    for spec in specs:
        key = json.dumps([spec.suite.estimator.as_dict(), spec.suite.controller.as_dict()], sort_keys=True)
        groups.setdefault(key, []).append(spec)
    return list(groups.values())


def run_id(variant: Variant, scenario: Scenario, sample: int) -> str:
    """The name of a run: variant/scenario/sample."""
    return f'{variant.name}/{scenario.number}/{sample}'


def _slug(name: str) -> str:
    return ''.join(c if c.isalnum() else '_' for c in name)


def fly_task(task: Task) -> list[dict]:
    """A worker's job: fly the task's runs and return one row a run. Never raises for a run's sake:
    an exception is recorded in the run's row with its traceback."""
    cpu_start_s = time.thread_time()  # the worker's thread: the CPU this task costs, for the throughput
    results: list[RunResult | str] = []
    try:
        results = fly_runs([(r.suite, r.scenario) for r in task.runs], task.limits)
    except Exception:  # noqa: BLE001 - the runs are flown one by one below, each recording its own
        results = []
    if not results:
        for r in task.runs:
            try:
                results.append(run_closed_loop(r.suite, r.scenario, task.limits))
            except Exception:  # noqa: BLE001 - recorded with the run
                results.append(traceback.format_exc())
    rows = [run_row(r, result, task) for r, result in zip(task.runs, results)]
    cpu_s = (time.thread_time() - cpu_start_s) / max(len(rows), 1)
    for row in rows:
        row['cpu_s'] = cpu_s  # not a column of the table: the progress line's throughput
    return rows


def run_row(run: RunSpec, result: RunResult | str, task: Task) -> dict:
    """The table row of a run: identity, drawn values, metrics (or the traceback of its exception)."""
    row = {'run_id': run.run_id, 'variant': run.variant, 'scenario': run.scenario.number, 'sample': run.sample,
           'seed': run.suite.sim['seed'], **run.values}
    if isinstance(result, str):
        last = result.strip().splitlines()[-1]
        row.update(dict.fromkeys(METRIC_COLUMNS, math.nan), success=False, failure_reason=f'exception: {last}',
                   flown_s=0.0, traceback=result)
        row.update({name: 0 for name, kind in METRIC_COLUMNS.items() if pa.types.is_integer(kind)})  # counts
        return row
    row.update(run_metrics(result, run.suite, task.success), traceback='')
    return row


def run_metrics(result: RunResult, suite: SuiteParameters, bounds: SuccessBounds) -> dict:
    """The metrics of a run from its true states and commands, by the analysis' metrics module.

    settling_time_s and overshoot_percent: the worst over the setpoint segments (nan if a segment
    never settles); steady_error_m: the worst segment's mean distance over its last second;
    peak_swing_rad: max |theta|; final_swing_rad: max |theta| over the last second; final_lift_std_n,
    final_torque_std_nm: each input's std over the last second (the command noise at rest);
    final_saturated_fraction: the share of the last second's steps with an input at a limit;
    theta_estimate_rms_rad: the RMS error of the swing's estimate over the run (what the sensor suite
    lets the filter see); min_tension_n: the link's lowest tension (the rigid link's may be negative,
    where it would push), slack_fraction: the share of the steps a cable was slack, retightenings. success:
    flown to the end, every segment settled, and within the campaign's bounds (SuccessBounds).
    """
    t, x = result.t, result.state
    rows = [row for _, _, row in result.segment_metrics()]

    def worst(key):
        values = [r[key] for r in rows]
        return math.nan if not values or any(math.isnan(v) for v in values) else float(max(values))

    theta = np.abs(x[:, THETA]) if len(t) else np.array([math.nan])
    hover = physical_params(suite.controller).hover_force_n
    if result.inputs == PHYSICAL:
        lift = result.command[:, 0]
    else:
        lift = np.hypot(result.command[:, 0], result.command[:, 1] + hover)
    last = t >= t[-1] - 1.0 if len(t) else np.zeros(0, dtype=bool)
    torque = result.command[:, -1]
    at_limit = metrics.at_limit(lift, torque, suite.controller)
    steady = worst('steady_state_error_m')
    final_swing = float(theta[last].max()) if len(t) else math.nan
    saturated = float(at_limit[last].mean()) if last.any() else math.nan
    settling = worst('settling_time_s')
    ok = (not result.failure_reason and (math.isfinite(settling) or not bounds.require_settled)
          and steady <= bounds.max_steady_error_m
          and final_swing <= bounds.max_final_swing_rad and saturated <= bounds.max_final_saturated_fraction)
    return {
        'success': bool(ok), 'failure_reason': result.failure_reason,
        'flown_s': float(len(t) * result.Ts), 'settling_time_s': settling,
        'overshoot_percent': worst('overshoot_percent'), 'steady_error_m': steady,
        'peak_swing_rad': float(np.nanmax(theta)), 'final_swing_rad': final_swing,
        'peak_lift_force_n': float(lift.max()) if len(lift) else math.nan,
        'peak_roll_torque_nm': float(np.abs(torque).max()) if len(t) else math.nan,
        'final_lift_std_n': float(lift[last].std()) if last.any() else math.nan,
        'final_torque_std_nm': float(torque[last].std()) if last.any() else math.nan,
        'final_saturated_fraction': saturated,
        'min_tension_n': float(np.min(result.tension_n)) if len(t) else math.nan,
        'slack_fraction': float(np.mean(result.slack)) if result.slack is not None and len(t) else 0.0,
        'retightenings': int(result.retightenings),
        'theta_estimate_rms_rad': float(np.sqrt(np.mean((result.estimate[:, THETA] - x[:, THETA]) ** 2)))
        if len(t) else math.nan,
        'time_saturated_s': result.saturated_steps * result.Ts, 'failed_solves': int(result.riccati_failures),
        'filter_violations': int(result.filter_violations),
        'compute_ms_per_step': float(np.mean(result.solve_time_s)) * 1e3 if len(t) else math.nan,
    }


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
