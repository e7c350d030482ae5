"""Filter consistency from a bag: NEES and NIS by replaying the filter's covariance recursion.

The bag has no covariance, but the recursion P-(k+1) = A(k) P(k) A(k)' + Q,
P(k) = (P-(k)^-1 - theta W + C'R^-1 C)^-1 depends only on the linearisation points (the
recorded estimates), the commands and the estimator's parameters (kept with the bag). The
replay runs the estimator's own loop (EstimatorLoop: the same sequencing and filter) from the
recorded estimate at every step, so it also shows whether the bag is what the filter did: the
replayed posterior must equal the recorded estimate (replay_max_abs_diff).

NEES(k) = e' P(k)^-1 e with e = xhat(k) - x(k) (8 dof); NIS(k) = nu' S^-1 nu with
nu = y(k) - C xhat-(k), S = C P-(k) C' + R (4 dof). For a consistent Kalman filter their means
are 8 and 4 and about 95 % of the steps fall within the chi-square 95 % interval.
"""

from __future__ import annotations

import numpy as np
import scipy.stats

from uav_payload_core.bagread import CommandSeries, JointSeries
from uav_payload_core.commands import CommandError, input_from_wrench
from uav_payload_core.config import physical_params
from uav_payload_core.layout import N_MEASUREMENTS, N_STATES
from uav_payload_estimation.loop import EstimatorLoop

DEFAULT_WINDOW_S = 600.0  # the statistics settle long before; this keeps an hour-long bag quick
REPLAY_TOLERANCE = 1e-9  # m, rad (and rates): above it the estimator did not do what the replay did


def _ns(stamps_s: np.ndarray) -> np.ndarray:
    return np.round(np.asarray(stamps_s) * 1e9).astype(np.int64)


def _by_stamp(stamps_s: np.ndarray, rows: np.ndarray, last_ns: int) -> dict:
    """stamp (ns) -> row, for the stamps up to last_ns (the replayed window) only."""
    ns = _ns(stamps_s)
    within = ns <= last_ns
    return dict(zip(ns[within].tolist(), rows[within]))


def _interval_fraction(values: np.ndarray, dof: int) -> tuple[float, float, float]:
    lo, hi = scipy.stats.chi2.ppf([0.025, 0.975], dof)
    return float(lo), float(hi), float(np.mean((values >= lo) & (values <= hi)))


def _summary(values: np.ndarray, dof: int) -> dict:
    lo, hi, inside = _interval_fraction(values, dof)
    return {'dof': dof, 'mean': float(values.mean()), 'median': float(np.median(values)),
            'p95': float(np.percentile(values, 95)), 'interval_95': [lo, hi], 'fraction_in_interval': inside}


def filter_consistency(
    state: JointSeries,
    measurement: JointSeries,
    estimate: JointSeries,
    command: CommandSeries,
    estimator_values: dict,
    *,
    window_s: float = DEFAULT_WINDOW_S,
    warmup_steps: int = 100,
) -> dict | None:
    """NEES, NIS and the replay check over the first window_s seconds of estimates, leaving out the
    first warmup_steps while the replayed covariance forgets its start (it starts as the estimator
    does, which is only exact when the bag holds the estimator's first step). None if the bag has too
    few steps with state, measurement, estimate and command."""
    aligned = _aligned(state, measurement, estimate, command, window_s)
    if aligned is None:
        return None
    est_ns = aligned[0]
    nees, nis, replay_diff, skipped = _replay(aligned, command, estimator_values, warmup_steps)
    if not nees or not nis:
        return None
    replay_diff = np.array(replay_diff)
    return {
        'window_s': float((est_ns[-1] - est_ns[0]) * 1e-9),
        'warmup_steps': warmup_steps,
        'steps': len(nis),
        'skipped_steps': skipped,
        'replay_mismatch_steps': int(np.count_nonzero(replay_diff > REPLAY_TOLERANCE)),
        'nees': _summary(np.array(nees), N_STATES),
        'nis': _summary(np.array(nis), N_MEASUREMENTS),
        'replay_max_abs_diff': float(max(replay_diff)),
        'replay_p99_abs_diff': float(np.percentile(replay_diff, 99)),
    }


def _aligned(state, measurement, estimate, command, window_s: float):
    """The estimates within window_s of the first, in stamp order, with the measurements and true
    states by stamp and the commands' stamps in order: (est_ns, est_x, meas, true, cmd_ns, cmd_order),
    or None if there is too little to replay."""
    est_ns = _ns(estimate.stamp_s)
    order = np.argsort(est_ns, kind='stable')
    est_ns = est_ns[order]
    est_x = estimate.states()[order]
    if len(est_ns) < 2 or not state.velocity.shape[1]:
        return None
    keep = est_ns <= est_ns[0] + int(window_s * 1e9)
    est_ns, est_x = est_ns[keep], est_x[keep]
    meas = _by_stamp(measurement.stamp_s, measurement.position, est_ns[-1])
    true = _by_stamp(state.stamp_s, state.states(), est_ns[-1])
    cmd_ns = _ns(command.stamp_s)
    cmd_order = np.argsort(cmd_ns, kind='stable')
    cmd_ns = cmd_ns[cmd_order]
    if len(cmd_ns) == 0 or est_ns[0] not in meas:
        return None
    return est_ns, est_x, meas, true, cmd_ns, cmd_order


def _replay(aligned, command, estimator_values: dict, warmup_steps: int):
    """The filter replayed from each recorded estimate with the command it predicted with and the next
    measurement: (NEES, NIS, the replayed posterior's largest difference from the recorded one, steps
    skipped), the lists from warmup_steps on."""
    est_ns, est_x, meas, true, cmd_ns, cmd_order = aligned
    Ts_ns = int(round(estimator_values['Ts'] * 1e9))
    inputs = estimator_values['inputs']
    params = physical_params(estimator_values)
    # as the estimator starts: prior at the first measurement, then its update
    loop = EstimatorLoop(estimator_values, wait_for_command=False)
    loop.on_measurement([meas[int(est_ns[0])]], int(est_ns[0]))  # the loop of one run
    C, R = loop.filter.C, loop.filter.R
    nees, nis, replay_diff = [], [], []
    skipped = 0
    for k in range(1, len(est_ns)):
        t_prev, t = int(est_ns[k - 1]), int(est_ns[k])
        steps = int(round((t - t_prev) / Ts_ns))
        y = meas.get(t)
        # the input the estimator predicted with: the latest command for an estimate up to t_prev
        j = int(np.searchsorted(cmd_ns, t_prev, side='right')) - 1
        if steps < 1 or y is None or j < 0:
            skipped += 1
            continue
        row = cmd_order[j]
        try:
            u = input_from_wrench(command.frame_id[row], *command.wrench[row], inputs, params)
        except CommandError:
            skipped += 1
            continue
        loop.resync([est_x[k - 1]], t_prev)
        loop.on_command([u], int(cmd_ns[j]))
        loop.on_measurement([y], t)
        filt = loop.filter
        innovation = loop.last_status.innovation[0]
        S = C @ filt.P_prior[0] @ C.T + R
        P = filt.P[0, :N_STATES, :N_STATES]  # of the published 8 states (the filter may carry the wind too)
        if k <= warmup_steps:
            continue
        nis.append(float(innovation @ np.linalg.solve(S, innovation)))
        replay_diff.append(float(np.abs(filt.x[0, :N_STATES] - est_x[k]).max()))
        x_true = true.get(t)
        if x_true is not None:
            e = est_x[k] - x_true
            nees.append(float(e @ np.linalg.solve(P, e)))
    return nees, nis, replay_diff, skipped
