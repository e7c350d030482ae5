"""Metrics of a run from its arrays (no ROS): setpoint segments, tracking, control effort, loop timing.

Times in s, positions in m, angles in rad, forces in N, torques in N m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Settling band: 2 % of the step, but never tighter than this (tiny steps, sensor noise).
SETTLING_FLOOR_M = 0.01
SETTLING_FRACTION = 0.02
#: The payload swing has decayed when |theta| stays below this.
SWING_THRESHOLD_RAD = 0.02


@dataclass(frozen=True)
class Segment:
    """A span [start_s, end_s) with one setpoint (y, z), and the setpoint before it."""

    start_s: float
    end_s: float
    target: tuple[float, float]
    previous: tuple[float, float]


def segments(setpoint_t: np.ndarray, setpoint_yz: np.ndarray, end_s: float, start_yz=None) -> list[Segment]:
    """Segments from setpoint messages (times, (N, 2)); a segment starts where the setpoint changes.

    start_yz: the position before the first setpoint (default: the first setpoint itself).
    """
    out: list[Segment] = []
    previous = tuple(start_yz) if start_yz is not None else None
    for t, yz in zip(setpoint_t, setpoint_yz):
        target = (float(yz[0]), float(yz[1]))
        if out and target == out[-1].target:
            continue
        if out:
            out[-1] = Segment(out[-1].start_s, float(t), out[-1].target, out[-1].previous)
        out.append(Segment(float(t), end_s, target, previous if previous is not None else target))
        previous = target
    return [s for s in out if s.end_s > s.start_s]


#: s: a sample this close to a segment's boundary belongs to the later segment (stamps carry rounding)
BOUNDARY_S = 1e-9


def segment_metrics(t: np.ndarray, y: np.ndarray, z: np.ndarray, theta: np.ndarray, setpoint_t: np.ndarray,
                    setpoint_yz: np.ndarray, period_s: float, start_yz=None) -> list[tuple[Segment, np.ndarray, dict]]:
    """The one segment cutter of the offline summary, the campaign's table and the report: (segment,
    mask of its samples, step_metrics) of each setpoint segment that has samples. t (s) and y, z, theta
    the samples; the last segment ends half a period after the last sample."""
    out = []
    if len(t) == 0:
        return out
    for seg in segments(setpoint_t, setpoint_yz, float(t[-1]) + period_s / 2, start_yz):
        mask = (t >= seg.start_s - BOUNDARY_S) & (t < seg.end_s - BOUNDARY_S)
        if mask.any():
            out.append((seg, mask, step_metrics(t[mask] - seg.start_s, y[mask], z[mask], theta[mask], seg)))
    return out


def _first_time_staying_within(t: np.ndarray, inside: np.ndarray) -> float:
    """Time from which `inside` holds to the end (nan if it never settles)."""
    if len(t) == 0 or not inside[-1]:
        return math.nan
    outside = np.nonzero(~inside)[0]
    return float(t[0] if len(outside) == 0 else t[outside[-1] + 1])


def step_metrics(t: np.ndarray, y: np.ndarray, z: np.ndarray, theta: np.ndarray, seg: Segment) -> dict:
    """Tracking metrics of one segment; t (s) from the segment start, y, z (m), theta (rad) samples."""
    target = np.array(seg.target)
    err = np.hypot(y - target[0], z - target[1])
    step = float(np.hypot(*(target - np.array(seg.previous))))
    band = max(SETTLING_FRACTION * step, SETTLING_FLOOR_M)
    result = {
        'start_s': seg.start_s, 'duration_s': seg.end_s - seg.start_s,
        'setpoint_y_m': seg.target[0], 'setpoint_z_m': seg.target[1], 'step_m': step,
        'settling_band_m': band,
        'settling_time_s': _first_time_staying_within(t, err <= band),
        'final_error_m': float(err[-1]) if len(err) else math.nan,
        'steady_state_error_m': float(np.mean(err[t >= t[-1] - 1.0])) if len(err) else math.nan,
        'rms_error_y_m': float(np.sqrt(np.mean((y - target[0]) ** 2))) if len(y) else math.nan,
        'rms_error_z_m': float(np.sqrt(np.mean((z - target[1]) ** 2))) if len(z) else math.nan,
        'peak_theta_rad': float(np.abs(theta).max()) if len(theta) else math.nan,
        'rms_theta_rad': float(np.sqrt(np.mean(theta**2))) if len(theta) else math.nan,
        'swing_decay_time_s': _first_time_staying_within(t, np.abs(theta) < SWING_THRESHOLD_RAD),
    }
    # rise time and overshoot along the direction of the step
    if step > 1e-9:
        direction = (target - np.array(seg.previous)) / step
        progress = ((np.column_stack([y, z]) - np.array(seg.previous)) @ direction) / step
        t10 = np.nonzero(progress >= 0.1)[0]
        t90 = np.nonzero(progress >= 0.9)[0]
        result['rise_time_s'] = float(t[t90[0]] - t[t10[0]]) if len(t10) and len(t90) else math.nan
        result['overshoot_percent'] = float(max(0.0, 100.0 * (progress.max() - 1.0)))
    else:
        result['rise_time_s'] = math.nan
        result['overshoot_percent'] = math.nan
    return result


def percentiles(values: np.ndarray, qs=(50, 99)) -> dict[str, float]:
    """{'p50': ..., 'p99': ..., 'max': ...} of values (nan when empty)."""
    values = np.asarray(values, dtype=float)
    if len(values) == 0:
        return {**{f'p{q}': math.nan for q in qs}, 'max': math.nan}
    return {**{f'p{q}': float(np.percentile(values, q)) for q in qs}, 'max': float(values.max())}


def rate_metrics(log_s: np.ndarray, period_s: float) -> dict:
    """Achieved rate (Hz), period jitter (|period - Ts| p50/p99/max, ms) and gaps (> 1.5 Ts) of a topic."""
    log_s = np.asarray(log_s, dtype=float)
    if len(log_s) < 2:
        return {'count': int(len(log_s)), 'rate_hz': math.nan, 'jitter_ms': percentiles([]), 'gaps': 0}
    periods = np.diff(log_s)
    span = log_s[-1] - log_s[0]
    return {
        'count': int(len(log_s)),
        'rate_hz': float((len(log_s) - 1) / span) if span > 0 else math.nan,
        'period_ms': percentiles(1e3 * periods),
        'jitter_ms': percentiles(1e3 * np.abs(periods - period_s)),
        'gaps': int(np.count_nonzero(periods > 1.5 * period_s)),
    }


def missed_steps(stamp_s: np.ndarray, period_s: float) -> int:
    """Steps missing from a stamp sequence that should advance by period_s."""
    stamp_s = np.asarray(stamp_s, dtype=float)
    if len(stamp_s) < 2:
        return 0
    steps = np.round(np.diff(stamp_s) / period_s).astype(int)
    return int(np.sum(np.clip(steps - 1, 0, None)))


#: N, N m: an input this close to an actuator limit is at it (the laws clip to the limit exactly; the
#: virtual convention's lift is a norm, which rounds)
AT_LIMIT_TOLERANCE = 1e-6


def at_limit(lift_n: np.ndarray, torque_nm: np.ndarray, limits: dict) -> np.ndarray:
    """Which inputs are at an actuator limit (bool, per row): the lift force at the bottom or the top of
    its range (limits' lift_force_min_n, lift_force_max_n) or the roll torque at roll_torque_max_nm."""
    tol = AT_LIMIT_TOLERANCE
    return ((lift_n <= limits['lift_force_min_n'] + tol) | (lift_n >= limits['lift_force_max_n'] - tol)
            | (np.abs(torque_nm) >= limits['roll_torque_max_nm'] - tol))


def signal_metrics(values: np.ndarray) -> dict[str, float]:
    """Peak |value|, max, min, RMS and total variation of a signal (N,) (N >= 1), in its unit."""
    values = np.asarray(values, dtype=float)
    return {'peak': float(np.abs(values).max()), 'max': float(values.max()), 'min': float(values.min()),
            'rms': float(np.sqrt(np.mean(values**2))), 'total_variation': float(np.abs(np.diff(values)).sum())}


def control_metrics(t: np.ndarray, u: np.ndarray, names: tuple[str, ...], saturated: np.ndarray | None = None) -> dict:
    """signal_metrics of each input column, control energy (integral u'u dt)."""
    out: dict = {}
    if len(t) < 2:
        return out
    dt = np.diff(t)
    for k, name in enumerate(names):
        out[name] = signal_metrics(u[:, k])
    out['control_energy'] = float(np.sum(np.sum(u[:-1] ** 2, axis=1) * dt))
    if saturated is not None:
        out['time_saturated_s'] = float(np.sum(dt[saturated[:-1]]))
    return out


#: The reference is moving while its UAV speed is above this (m/s) or its payload angle above this (rad).
MOVING_SPEED_M_S = 1e-4
MOVING_THETA_RAD = 1e-4
#: Rests shorter than this (s) do not end a move (a trajectory's end, where the spline hands over to the
#: filter, is at rest for an instant).
MOVE_GAP_S = 0.2
#: Arrival: within this of where the move ends (m), and the swing within this (rad), from then on.
ARRIVAL_BAND_M = 0.02
ARRIVAL_SWING_RAD = 0.02


def payload_positions(x: np.ndarray, link_m: float) -> np.ndarray:
    """(N, 2) payload positions of states (N, 8): l along the link from the UAV."""
    return np.column_stack([x[:, 0] + link_m * np.sin(x[:, 4]), x[:, 2] - link_m * np.cos(x[:, 4])])


def payload_errors_m(x: np.ndarray, x_ref: np.ndarray, plant_link_m: float, model_link_m: float) -> np.ndarray:
    """(N,) distance (m) of the payload (true states x (N, 8), the plant's link) from the reference's (x_ref
    (N, 8), the controller's model of the link)."""
    return np.linalg.norm(payload_positions(x, plant_link_m) - payload_positions(x_ref, model_link_m), axis=1)


def arrival_time_s(t: np.ndarray, x: np.ndarray, end_yz) -> float:
    """The time (t (N,) s, states x (N, 8)) from which the UAV stays within ARRIVAL_BAND_M of end_yz (m)
    with |theta| <= ARRIVAL_SWING_RAD to the end; nan if it is not there at the end."""
    inside = (np.hypot(x[:, 0] - end_yz[0], x[:, 2] - end_yz[1]) <= ARRIVAL_BAND_M) & \
        (np.abs(x[:, 4]) <= ARRIVAL_SWING_RAD)
    return _first_time_staying_within(t, inside)


def move_metrics(t: np.ndarray, x: np.ndarray, x_ref: np.ndarray, plant_link_m: float, model_link_m: float) -> list[dict]:
    """Per move of the reference (t (N,) s, true states x (N, 8) and reference states x_ref (N, 8) on the
    same steps): start_s, duration_s, end_yz_m (where the UAV reference ends), arrival_s (from the move's
    start until the UAV stays within 2 cm of end_yz_m with |theta| <= 0.02 rad; nan if it never does),
    peak_swing_rad (max |theta| during the move), residual_swing_rad (max |theta| after it, until the
    next move), tracking_rms_uav_m and tracking_rms_payload_m (RMS distance to the reference during
    the move: the UAV's, and the payload's at l along the link)."""
    moving = (np.hypot(x_ref[:, 1], x_ref[:, 3]) > MOVING_SPEED_M_S) | (np.abs(x_ref[:, 4]) > MOVING_THETA_RAD)
    # fill short rests between moving steps
    index = np.flatnonzero(moving)
    for a, b in zip(index[:-1], index[1:]):
        if b - a > 1 and t[b] - t[a] < MOVE_GAP_S:
            moving[a:b] = True
    edges = np.flatnonzero(np.diff(moving.astype(int)))
    starts = list(edges[moving[edges + 1]] + 1) if len(edges) else []
    if moving[0]:
        starts = [0] + starts
    out = []
    uav_err = np.hypot(x[:, 0] - x_ref[:, 0], x[:, 2] - x_ref[:, 2])
    pay_err = payload_errors_m(x, x_ref, plant_link_m, model_link_m)
    for i, s in enumerate(starts):
        rest = np.flatnonzero(~moving[s:])
        e = s + (rest[0] if len(rest) else len(t) - s)  # first step at rest
        nxt = starts[i + 1] if i + 1 < len(starts) else len(t)
        end = x_ref[min(e, len(t) - 1)]
        during = slice(s, e)
        window = slice(s, nxt)
        arrived = arrival_time_s(t[window], x[window], (end[0], end[2]))
        out.append({
            'start_s': float(t[s]), 'duration_s': float(t[min(e, len(t) - 1)] - t[s]),
            'end_yz_m': [float(end[0]), float(end[2])],
            'arrival_s': float(arrived - t[s]) if not math.isnan(arrived) else math.nan,
            'peak_swing_rad': float(np.abs(x[during, 4]).max()) if e > s else math.nan,
            'residual_swing_rad': float(np.abs(x[e:nxt, 4]).max()) if nxt > e else math.nan,
            'tracking_rms_uav_m': float(np.sqrt(np.mean(uav_err[during] ** 2))) if e > s else math.nan,
            'tracking_rms_payload_m': float(np.sqrt(np.mean(pay_err[during] ** 2))) if e > s else math.nan,
        })
    return out
