"""The runs table of a campaign: its columns, Parquet parts written as tasks finish, and the whole
table at the end (runs.parquet)."""

from __future__ import annotations

import json
import os
from importlib import metadata
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from .campaign_spec import Campaign, CampaignError

RUNS_DIR = 'runs'
TABLE = 'runs.parquet'
#: The metrics of a run, with their types: the table's columns after the run's identity and inputs.
METRIC_COLUMNS: dict[str, pa.DataType] = {
    'success': pa.bool_(), 'failure_reason': pa.string(), 'flown_s': pa.float64(),
    'settling_time_s': pa.float64(), 'overshoot_percent': pa.float64(), 'steady_error_m': pa.float64(),
    'peak_swing_rad': pa.float64(), 'final_swing_rad': pa.float64(), 'peak_lift_force_n': pa.float64(),
    'peak_roll_torque_nm': pa.float64(), 'final_lift_std_n': pa.float64(), 'final_torque_std_nm': pa.float64(),
    'final_saturated_fraction': pa.float64(), 'theta_estimate_rms_rad': pa.float64(),
    'min_tension_n': pa.float64(), 'slack_fraction': pa.float64(), 'retightenings': pa.int64(), 'time_saturated_s': pa.float64(), 'failed_solves': pa.int64(),
    'filter_violations': pa.int64(), 'compute_ms_per_step': pa.float64(), 'traceback': pa.string(),
}
#: What in a run's row depends on the machine, not on the campaign: left out when two tables or rows are
#: compared. cpu_s (the task's CPU seconds a run) is a row's only, for the progress line, not a column.
TIMING_COLUMNS = ('compute_ms_per_step', 'cpu_s')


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


def write_table(out: Path, schema: pa.Schema) -> Path:
    """runs.parquet: every part, one row a run, sorted by variant, scenario and sample."""
    table = pq.read_table(out / RUNS_DIR, schema=schema)
    table = table.sort_by([('variant', 'ascending'), ('scenario', 'ascending'), ('sample', 'ascending')])
    path = out / TABLE
    tmp = path.with_suffix('.tmp')
    pq.write_table(table.replace_schema_metadata(schema.metadata), tmp)
    os.replace(tmp, path)
    return path
