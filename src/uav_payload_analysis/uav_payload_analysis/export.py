"""Export of a run's topics as tidy CSV files (and Parquet on request), aligned on header stamps."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from uav_payload_core.bagread import CommandSeries, JointSeries, SetpointSeries
from uav_payload_core.layout import STATE_NAMES

from .analysis import setpoints_in_force, state_matrix


def topic_tables(topics: dict) -> dict[str, tuple[list[str], np.ndarray]]:
    """Per topic: (column names, rows) with stamp_s and log_s first."""
    tables = {}
    for key, series in topics.items():
        if isinstance(series, JointSeries):
            names = [f'{j}' for j in ('y', 'z', 'theta', 'phi')]
            cols = ['stamp_s', 'log_s'] + [f'{n}_pos' for n in names]
            data = [series.stamp_s, series.log_s, *series.position.T]
            if series.velocity.shape[1]:
                cols += [f'{n}_vel' for n in names]
                data += list(series.velocity.T)
            tables[key] = (cols, np.column_stack(data))
        elif isinstance(series, CommandSeries):
            frames = np.array([{'uav_body': 0, 'world': 1}.get(f, -1) for f in series.frame_id], dtype=float)
            tables[key] = (['stamp_s', 'log_s', 'frame_world', 'force_y_n', 'force_z_n', 'torque_x_nm'],
                           np.column_stack([series.stamp_s, series.log_s, frames, series.wrench]))
        elif isinstance(series, SetpointSeries):
            tables[key] = (['stamp_s', 'log_s', 'y_m', 'z_m'],
                           np.column_stack([series.stamp_s, series.log_s, series.yz]))
    return tables


def aligned_table(topics: dict) -> tuple[list[str], np.ndarray] | None:
    """One row per state stamp: true state, estimate, measurement and command of that step
    (NaN where a topic has no message with that stamp), and the setpoint in force."""
    state = topics.get('state')
    if state is None:
        return None
    stamps = np.round(state.stamp_s * 1e9).astype(np.int64)
    cols = ['stamp_s'] + [f'true_{n}' for n in STATE_NAMES]
    data = [state.stamp_s, *state_matrix(state).T]

    def by_stamp(series, values, names):
        out = np.full((len(stamps), values.shape[1]), np.nan)
        keys = np.round(series.stamp_s * 1e9).astype(np.int64)
        _, i_a, i_b = np.intersect1d(stamps, keys, return_indices=True)
        out[i_a] = values[i_b]
        cols.extend(names)
        data.extend(out.T)

    est = topics.get('state_estimate')
    if est is not None:
        by_stamp(est, state_matrix(est), [f'est_{n}' for n in STATE_NAMES])
    meas = topics.get('measurement')
    if meas is not None:
        by_stamp(meas, meas.position, ['meas_y', 'meas_z', 'meas_theta', 'meas_phi'])
    cmd = topics.get('command')
    if cmd is not None:
        by_stamp(cmd, cmd.wrench, ['cmd_force_y_n', 'cmd_force_z_n', 'cmd_torque_x_nm'])
    sp = setpoints_in_force(topics)
    if sp is not None and len(sp.log_s):
        idx = np.searchsorted(sp.log_s, state.log_s, side='right') - 1
        yz = np.where(idx[:, None] >= 0, sp.yz[np.clip(idx, 0, None)], np.nan)
        cols.extend(['setpoint_y_m', 'setpoint_z_m'])
        data.extend(yz.T)
    return cols, np.column_stack(data)


def write_csv(path: Path, cols: list[str], rows: np.ndarray) -> Path:
    with path.open('w', newline='') as f:
        writer = csv.writer(f)
        writer.writerow(cols)
        writer.writerows(rows.tolist())
    return path


def export(topics: dict, out: Path, parquet: bool = False) -> list[Path]:
    """<topic>.csv per topic and aligned.csv into out/; also .parquet files when parquet is True."""
    out.mkdir(parents=True, exist_ok=True)
    tables = topic_tables(topics)
    aligned = aligned_table(topics)
    if aligned is not None:
        tables['aligned'] = aligned
    paths = [write_csv(out / f'{name}.csv', cols, rows) for name, (cols, rows) in tables.items()]
    if parquet:
        import pyarrow as pa  # here: the import costs a quarter of a second, and only Parquet needs it
        import pyarrow.parquet as pq
        for name, (cols, rows) in tables.items():
            table = pa.table({c: rows[:, k] for k, c in enumerate(cols)})
            pq.write_table(table, out / f'{name}.parquet')
            paths.append(out / f'{name}.parquet')
    return paths
