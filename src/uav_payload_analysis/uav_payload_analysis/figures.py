"""Paper-style figures of a run (PNG, matplotlib): states against setpoint (red), true (blue) and
estimate (green), inputs, payload angle, estimation error, loop timing; overlays of several runs."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use('Agg')  # files only: no display on a server or in CI
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from uav_payload_core.layout import STATE_NAMES, STATE_UNITS  # noqa: E402

from .analysis import command_inputs, lift_force, setpoints_in_force, state_matrix  # noqa: E402
from .metrics import SWING_THRESHOLD_RAD  # noqa: E402

LABELS = {'y': 'y (x1)', 'ydot': 'dy/dt (x2)', 'z': 'z (x3)', 'zdot': 'dz/dt (x4)', 'theta': 'theta (x5)',
          'thetadot': 'dtheta/dt (x6)', 'phi': 'phi (x7)', 'phidot': 'dphi/dt (x8)'}
INPUT_LABELS = {'lift_force_n': 'lift force f [N]', 'roll_torque_nm': 'roll torque tau [N m]',
                'v1_n': 'u1 = v1 [N]', 'v2_n': 'u2 = v2 [N]', 'force_y_n': 'world force Fy [N]',
                'force_z_n': 'world force Fz [N]'}
DPI = 100
#: A line with more samples than this is drawn as its min/max envelope (an hour at 100 Hz is
#: 360,000 samples on 800 pixels): the same picture, a fraction of the time.
MAX_LINE_POINTS = 8000


def _plot(ax, t, y, *args, **kwargs):
    """ax.plot of (t, y), reduced to a per-bin min/max envelope when long."""
    t, y = np.asarray(t), np.asarray(y)
    if len(t) > MAX_LINE_POINTS:
        bins = MAX_LINE_POINTS // 2
        k = len(t) // bins
        m = bins * k
        tb, yb = t[:m].reshape(bins, k), y[:m].reshape(bins, k)
        lo, hi = yb.min(axis=1), yb.max(axis=1)
        t = np.column_stack([tb[:, 0], tb[:, k // 2]]).ravel()
        y = np.column_stack([lo, hi]).ravel()
    return ax.plot(t, y, *args, **kwargs)


def _setpoint_at(topics: dict, t: np.ndarray) -> np.ndarray | None:
    sp = setpoints_in_force(topics)
    if sp is None or not len(sp.log_s):
        return None
    idx = np.searchsorted(sp.log_s, t, side='right') - 1
    out = np.full((len(t), 2), np.nan)
    ok = idx >= 0
    out[ok] = sp.yz[idx[ok]]
    return out


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def state_figures(topics: dict, out: Path, t0: float, window=None, prefix: str = '') -> list[Path]:
    """(a) x1..x4 and (b) x5..x8 against time: setpoint red, reference (what the controller tracked)
    orange dashed, true blue, estimate green."""
    state, est = topics.get('state'), topics.get('state_estimate')
    ref = topics.get('reference')
    xr = state_matrix(ref) if ref is not None else None
    tr = ref.log_s if ref is not None else None
    rmask = None if ref is None else (np.ones(len(tr), bool) if window is None else (tr >= window[0]) & (tr < window[1]))
    if state is None:
        return []
    x = state_matrix(state)
    t = state.log_s
    mask = np.ones(len(t), bool) if window is None else (t >= window[0]) & (t < window[1])
    sp = _setpoint_at(topics, t)
    xe = state_matrix(est) if est is not None else None
    te = est.log_s if est is not None else None
    emask = None if est is None else (np.ones(len(te), bool) if window is None else
                                      (te >= window[0]) & (te < window[1]))
    paths = []
    for part, names in (('a', STATE_NAMES[:4]), ('b', STATE_NAMES[4:])):
        fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
        for ax, name in zip(axes, names):
            k = STATE_NAMES.index(name)
            unit = STATE_UNITS[k]
            if name in ('y', 'z') and sp is not None:
                _plot(ax, t[mask] - t0, sp[mask, 0 if name == 'y' else 1], 'r-', lw=1.2, label='setpoint')
            else:
                ax.axhline(0.0, color='r', lw=1.2, label='setpoint')
            if xr is not None:
                _plot(ax, tr[rmask] - t0, xr[rmask, k], '--', color='tab:orange', lw=1.1, label='reference')
            _plot(ax, t[mask] - t0, x[mask, k], 'b-', lw=1.0, label='true')
            if xe is not None:
                _plot(ax, te[emask] - t0, xe[emask, k], 'g--', lw=0.9, label='estimate')
            ax.set_ylabel(f'{LABELS[name]} [{unit}]')
            ax.grid(alpha=0.3)
        axes[0].legend(loc='best', fontsize=8)
        axes[-1].set_xlabel('time [s]')
        fig.suptitle(f'({part}) state variables x{1 if part == "a" else 5}..x{4 if part == "a" else 8}')
        paths.append(_save(fig, out / f'{prefix}states_{part}.png'))
    return paths


def input_figures(topics: dict, out: Path, t0: float, hover_force_n=None, prefix: str = '') -> list[Path]:
    """(a) the inputs (u1..u3 virtual, or f and tau) and (b) lift force f and torque tau."""
    cmd = topics.get('command')
    if cmd is None:
        return []
    u, names = command_inputs(cmd, hover_force_n)
    t = cmd.log_s - t0
    panels = [('a', names, u)]
    if names[0] != 'lift_force_n':
        panels.append(('b', ('lift_force_n', 'roll_torque_nm'), np.column_stack([lift_force(cmd), cmd.wrench[:, 2]])))
    paths = []
    for part, cols, values in panels:
        fig, axes = plt.subplots(len(cols), 1, figsize=(8, 2.3 * len(cols) + 0.6), sharex=True)
        for k, (ax, name) in enumerate(zip(np.atleast_1d(axes), cols)):
            _plot(ax, t, values[:, k], 'b-', lw=0.9, label=name)
            ax.set_ylabel(INPUT_LABELS.get(name, name))
            ax.grid(alpha=0.3)
        np.atleast_1d(axes)[-1].set_xlabel('time [s]')
        fig.suptitle(f'({part}) control inputs')
        paths.append(_save(fig, out / f'{prefix}inputs_{part}.png'))
    return paths


def payload_figure(topics: dict, out: Path, t0: float) -> list[Path]:
    """The payload angle with the swing threshold of the decay metric."""
    state = topics.get('state')
    if state is None:
        return []
    fig, ax = plt.subplots(figsize=(8, 3.2))
    _plot(ax, state.log_s - t0, state.position[:, 2], 'b-', lw=0.9, label='theta (true)')
    for sign in (1, -1):
        ax.axhline(sign * SWING_THRESHOLD_RAD, color='grey', ls=':', lw=1,
                   label='swing threshold' if sign > 0 else None)
    ax.set_xlabel('time [s]')
    ax.set_ylabel('payload angle theta [rad]')
    ax.set_title('payload swing')
    ax.grid(alpha=0.3)
    ax.legend(loc='best', fontsize=8)
    return [_save(fig, out / 'payload_angle.png')]


def estimation_error_figure(topics: dict, out: Path, t0: float) -> list[Path]:
    """Estimate minus true state for each of the 8 states (matched by stamp)."""
    state, est = topics.get('state'), topics.get('state_estimate')
    if state is None or est is None:
        return []
    _, i_s, i_e = np.intersect1d(np.round(state.stamp_s * 1e9).astype(np.int64),
                                 np.round(est.stamp_s * 1e9).astype(np.int64), return_indices=True)
    if not len(i_s):
        return []
    err = state_matrix(est)[i_e] - state_matrix(state)[i_s]
    t = state.log_s[i_s] - t0
    fig, axes = plt.subplots(4, 2, figsize=(10, 8), sharex=True)
    for k, ax in enumerate(axes.T.ravel()):
        _plot(ax, t, err[:, k], 'g-', lw=0.7)
        ax.set_ylabel(f'{STATE_NAMES[k]} [{STATE_UNITS[k]}]')
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel('time [s]')
    fig.suptitle('estimation error (estimate - true)')
    return [_save(fig, out / 'estimation_error.png')]


def timing_figure(topics: dict, out: Path, period_s: float) -> list[Path]:
    """Histograms of the receive periods of each topic and of the measurement-to-command latency."""
    keys = [k for k in ('state', 'measurement', 'state_estimate', 'command') if k in topics]
    if not keys:
        return []
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for k in keys:
        periods = 1e3 * np.diff(topics[k].log_s)
        if len(periods):
            axes[0].hist(np.clip(periods, 0, 5e3 * period_s), bins=80, histtype='step', label=k)
    axes[0].axvline(1e3 * period_s, color='r', lw=1, label='Ts')
    axes[0].set_xlabel('period between messages [ms]')
    axes[0].set_ylabel('count')
    axes[0].set_yscale('log')
    axes[0].legend(fontsize=8)
    cmd = topics.get('command')
    if cmd is not None:
        axes[1].hist(1e3 * (cmd.log_s - cmd.stamp_s), bins=80, color='tab:purple')
    axes[1].set_xlabel('measurement-to-command latency [ms]')
    axes[1].set_ylabel('count')
    axes[1].set_yscale('log')
    fig.suptitle('loop timing')
    return [_save(fig, out / 'loop_timing.png')]


def comparison_figure(runs: list[tuple[str, dict]], out: Path) -> list[Path]:
    """y, z, theta and lift force of several runs overlaid, each against its own start time."""
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    for label, topics in runs:
        state = topics.get('state')
        if state is None:
            continue
        t0 = state.log_s[0]
        for ax, k in zip(axes[:3], (0, 1, 2)):
            _plot(ax, state.log_s - t0, state.position[:, k], lw=0.9, label=label)
        cmd = topics.get('command')
        if cmd is not None:
            _plot(axes[3], cmd.log_s - t0, lift_force(cmd), lw=0.8, label=label)
    for ax, ylabel in zip(axes, ('y [m]', 'z [m]', 'theta [rad]', 'lift force f [N]')):
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc='best')
    axes[-1].set_xlabel('time from the start of each run [s]')
    fig.suptitle('comparison of runs')
    return [_save(fig, out / 'comparison.png')]


def run_figures(topics: dict, out: Path, period_s: float, hover_force_n=None, segments=None) -> list[Path]:
    """All the figures of one run into out/; with segments, the state figures of each as well."""
    out.mkdir(parents=True, exist_ok=True)
    state = topics.get('state')
    t0 = state.log_s[0] if state is not None else 0.0
    paths = state_figures(topics, out, t0) + input_figures(topics, out, t0, hover_force_n)
    paths += payload_figure(topics, out, t0) + estimation_error_figure(topics, out, t0)
    paths += timing_figure(topics, out, period_s)
    for i, seg in enumerate(segments or []):
        window = (seg['start_s'], seg['start_s'] + seg['duration_s'])
        paths += state_figures(topics, out, window[0], window, prefix=f'segment{i + 1}_')
    return paths
