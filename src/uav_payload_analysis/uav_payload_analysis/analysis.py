"""Analysis of a recorded run (no ROS): what the demo prints and the analysis tool reports.

analyse_bag(path) -> a JSON-ready dict:
- segments: one entry per setpoint segment (metrics.step_metrics plus peak inputs);
- control: peak/RMS/total variation of each command input, control energy;
- estimation: RMS error of each estimated state against the true state (matched by stamp);
- loop: rate, period jitter and gaps of each topic (log time), measurement-to-command latency
  (command receive time minus its stamp, which is the measurement's), missed steps, diagnostics.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from uav_payload_core.bag import PARAMS_FILE_NAME
from uav_payload_core.bagread import CommandSeries, JointSeries, SetpointSeries, read_suite_topics
from uav_payload_core.config import ConfigError, load_suite_parameters, physical_params
from uav_payload_core.contract import BODY_FRAME, CONTROLLER_NODE, ESTIMATOR_NODE, SIM_NODE
from uav_payload_core.layout import JOINT_NAMES, STATE_NAMES, STATE_UNITS
from uav_payload_core.model import Params

from . import metrics
from .consistency import filter_consistency


def command_inputs(cmd: CommandSeries, hover_force_n: float | None = None) -> tuple[np.ndarray, tuple[str, ...]]:
    """Command columns and their names: (f, tau) in the physical frame (uav_body); in the world frame
    the paper's (v1, v2, tau) when the controller's (M+m) g is known, else the world force (Fy, Fz, tau)."""
    if cmd.frame_id and all(f == BODY_FRAME for f in cmd.frame_id):
        return cmd.wrench[:, 1:], ('lift_force_n', 'roll_torque_nm')
    if hover_force_n is not None:
        u = cmd.wrench.copy()
        u[:, 1] -= hover_force_n
        return u, ('v1_n', 'v2_n', 'roll_torque_nm')
    return cmd.wrench, ('force_y_n', 'force_z_n', 'roll_torque_nm')


def lift_force(cmd: CommandSeries) -> np.ndarray:
    """The lift force f (N) of every command: force.z (physical) or |(Fy, Fz)| (virtual)."""
    physical = np.array([f == BODY_FRAME for f in cmd.frame_id])
    return np.where(physical, cmd.wrench[:, 1], np.hypot(cmd.wrench[:, 0], cmd.wrench[:, 1]))


def bag_parameters(path: str | Path):
    """The suite parameters kept with a bag (params.yaml in its folder), or (None, why not)."""
    params_file = Path(path) / PARAMS_FILE_NAME
    if not params_file.is_file():
        return None, f'no {PARAMS_FILE_NAME} in the bag folder'
    try:
        return load_suite_parameters(params_file), ''
    except ConfigError as exc:
        return None, f'{PARAMS_FILE_NAME} unusable: {exc}'


def controller_hover_force_n(suite) -> float | None:
    """(M+m) g of the controller's model (what a virtual command adds to v2), None without parameters."""
    if suite is None:
        return None
    c = suite.controller
    return Params(c['M'], c['m'], c['l'], c['J'], c['g']).hover_force_n


def saturated_mask(cmd: CommandSeries, limits: dict) -> np.ndarray:
    """Commands at an actuator limit (metrics.at_limit)."""
    return metrics.at_limit(lift_force(cmd), cmd.wrench[:, 2], limits)


def state_matrix(series: JointSeries) -> np.ndarray:
    """(N, 8) in the state layout from a JointState series (zero velocities where it has none)."""
    return series.states()


def _finite_rows(series):
    """(series without its rows that hold a non-finite value, how many rows were dropped)."""
    values = series.wrench if isinstance(series, CommandSeries) else (
        series.yz if isinstance(series, SetpointSeries) else np.hstack([series.position, series.velocity]))
    keep = np.all(np.isfinite(values), axis=1)
    if keep.all():
        return series, 0
    if isinstance(series, CommandSeries):
        kept = CommandSeries(series.stamp_s[keep], series.log_s[keep],
                             [f for f, k in zip(series.frame_id, keep) if k], series.wrench[keep])
    elif isinstance(series, SetpointSeries):
        kept = SetpointSeries(series.stamp_s[keep], series.log_s[keep], series.yz[keep])
    else:
        kept = JointSeries(series.stamp_s[keep], series.log_s[keep], series.position[keep], series.velocity[keep],
                           None if series.tension_n is None else series.tension_n[keep])
    return kept, int(np.count_nonzero(~keep))


def _stamps_on_log_time(stamps_s: np.ndarray, state) -> np.ndarray:
    """The log time of the state step each stamp names (the first step at or after it)."""
    k = np.searchsorted(state.stamp_s, np.asarray(stamps_s) - 1e-6)
    return state.log_s[np.minimum(k, len(state.log_s) - 1)]


def setpoints_in_force(topics: dict) -> SetpointSeries | None:
    """The setpoints the controller flew to, on the bag's log time: accepted_setpoint at the log time of
    the step each took effect at, else (an older bag) the setpoint messages as received; None if neither."""
    accepted, state = topics.get('accepted_setpoint'), topics.get('state')
    if accepted is not None and state is not None and len(accepted.stamp_s) and len(state.log_s):
        return SetpointSeries(accepted.stamp_s, _stamps_on_log_time(accepted.stamp_s, state), accepted.yz)
    return topics.get('setpoint')


def analyse_topics(topics: dict, period_s: float = 0.01, suite=None) -> dict:
    """The analysis of read_suite_topics() output; suite: the run's SuiteParameters if known (for the
    time saturated, the virtual inputs and the filter's consistency)."""
    out: dict = {'truncated': bool(topics.get('truncated')), 'missing_topics': [], 'not_computed': [],
                 'malformed_messages': dict(topics.get('malformed', {})), 'non_finite_messages': {}}
    topics = dict(topics)
    for key in ('state', 'measurement', 'state_estimate', 'command', 'setpoint'):
        if key in topics:
            topics[key], dropped = _finite_rows(topics[key])
            out['non_finite_messages'][key] = dropped
    # a sensor suite's measurements are its named samples; the setpoints, what the controller accepted
    also = {'measurement': 'measurement_samples', 'setpoint': 'accepted_setpoint'}
    for key in ('state', 'measurement', 'state_estimate', 'command', 'setpoint'):
        if key not in topics and also.get(key) not in topics:
            out['missing_topics'].append(key)
    missing = out['not_computed']
    out['segments'] = _segments(topics, period_s, suite, out, missing)
    out['moves'] = _moves(topics, suite, missing)
    control = _control(topics.get('command'), suite, missing)
    if control is not None:
        out['control'] = control
    estimation = _estimation(topics, suite, missing)
    if estimation is not None:
        out['estimation'] = estimation
    link = _link(topics.get('state'), suite, period_s, missing)
    if link is not None:
        out['link'] = link
    payload = learnt_payload(topics, suite)
    if payload is not None:
        out['payload'] = payload
    force = force_estimate(topics, suite)
    if force is not None:
        out['force_estimate'] = force
    diag = topics.get('diagnostics') or []
    out['loop'] = _loop(topics, diag, period_s)
    state = topics.get('state')
    t0 = float(state.log_s[0]) if state is not None and len(state.log_s) else None
    out['flight_modes'] = flight_modes(diag, t0)
    out['touchdown'] = touchdown(diag, t0)
    out['parameter_changes'] = [
        {'log_s': c.log_s, 't_s': c.log_s - t0 if t0 is not None else None, 'node': c.node, 'name': c.name,
         'value': c.value} for c in topics.get('parameter_changes') or []]
    return out


def _segments(topics: dict, period_s: float, suite, out: dict, missing: list) -> list[dict]:
    """The setpoint segments (metrics.segment_metrics, plus each input's peak), from what the controller
    accepted where the bag has it, else from the setpoint messages (and the params file's initial one)."""
    state: JointSeries | None = topics.get('state')
    cmd: CommandSeries | None = topics.get('command')
    # what the controller acted on, from the step it took effect at, whoever sent it
    sp = setpoints_in_force(topics)
    sp_t, sp_yz = (sp.log_s, sp.yz) if sp is not None else (np.empty(0), np.empty((0, 2)))
    if sp is not None and sp is not topics.get('setpoint'):
        out['segments_from'] = 'accepted_setpoint'
    if state is not None and suite is not None and (len(sp_t) == 0 or sp_t[0] > state.log_s[0]):
        # the controller flies to its initial_setpoint until the first message: a segment too
        sp_t = np.concatenate([[state.log_s[0]], sp_t])
        sp_yz = np.vstack([np.asarray(suite.controller['initial_setpoint'], dtype=float), sp_yz])
        out['initial_setpoint_from_params'] = True
    if state is None or not len(sp_t):
        missing.append('segments (need state, and setpoint messages or the params file)')
        return []
    rows = []
    start = (state.position[0, 0], state.position[0, 1])
    for seg, _, row in metrics.segment_metrics(state.log_s, state.position[:, 0], state.position[:, 1],
                                               state.position[:, 2], sp_t, sp_yz, period_s, start):
        if cmd is not None:
            u, names = command_inputs(cmd)
            cmask = (cmd.log_s >= seg.start_s) & (cmd.log_s < seg.end_s)
            for k, name in enumerate(names):
                row[f'peak_{name}'] = float(np.abs(u[cmask, k]).max()) if cmask.any() else math.nan
        rows.append(row)
    return rows


def _moves(topics: dict, suite, missing: list) -> list[dict]:
    """metrics.move_metrics of the recorded reference against the state."""
    state: JointSeries | None = topics.get('state')
    reference: JointSeries | None = topics.get('reference')
    if state is not None and reference is not None and suite is not None:
        common, i_s, i_r = np.intersect1d(np.round(state.stamp_s * 1e9).astype(np.int64),
                                          np.round(reference.stamp_s * 1e9).astype(np.int64), return_indices=True)
        if not len(common):
            return []
        # times from the first state (a live bag's log time is the wall clock)
        return metrics.move_metrics(state.log_s[i_s] - state.log_s[0], state_matrix(state)[i_s],
                                    state_matrix(reference)[i_r], suite.sim['l'], suite.controller['l'])
    if reference is None:
        missing.append('moves (no reference topic: the bag predates references, or is not the suite\'s)')
    else:
        missing.append('moves (need state and the parameters file for the link length)')
    return []


def _control(cmd: CommandSeries | None, suite, missing: list) -> dict | None:
    """metrics.control_metrics of the commands, with the lift force in either convention."""
    if cmd is None or len(cmd.stamp_s) <= 1:
        missing.append('control (needs command)')
        return None
    u, names = command_inputs(cmd, controller_hover_force_n(suite))
    saturated = saturated_mask(cmd, suite.controller) if suite is not None else None
    control = metrics.control_metrics(cmd.log_s, u, names, saturated)
    control['lift_force_n'] = control.get('lift_force_n') or metrics.signal_metrics(lift_force(cmd))
    control['inputs'] = list(names)
    control['frames'] = sorted(set(cmd.frame_id))
    if saturated is None:
        missing.append('time saturated (no parameters file with the actuator limits)')
    return control


def _estimation(topics: dict, suite, missing: list) -> dict | None:
    """The estimate's RMS error against the state, and the filter's consistency (NEES/NIS by replay)."""
    state: JointSeries | None = topics.get('state')
    est: JointSeries | None = topics.get('state_estimate')
    cmd: CommandSeries | None = topics.get('command')
    if state is None or est is None:
        missing.append('estimation (needs state and state_estimate)')
        return None
    common, i_s, i_e = np.intersect1d(np.round(state.stamp_s * 1e9).astype(np.int64),
                                      np.round(est.stamp_s * 1e9).astype(np.int64), return_indices=True)
    if not len(common):
        missing.append('estimation (no common stamps of state and estimate)')
        return None
    err = state_matrix(est)[i_e] - state_matrix(state)[i_s]
    rms = np.sqrt(np.mean(err**2, axis=0))
    estimation = {'matched_samples': int(len(common)), 'rms_error': {n: float(v) for n, v in zip(STATE_NAMES, rms)},
                  'units': dict(zip(STATE_NAMES, STATE_UNITS))}
    meas = topics.get('measurement')
    if suite is None or meas is None:
        missing.append('filter consistency, NEES and NIS (need measurement and the parameters file)')
        return estimation
    if suite.estimator['sensor_suite'] != 'paper':
        # the replay and the noise check are the paper's four channels every step
        missing.append(f"filter consistency, NEES and NIS (the paper's sensors only; this bag's suite is "
                       f"{suite.estimator['sensor_suite']})")
        return estimation
    estimation['consistency'] = _consistency(meas, est, state, suite.estimator)
    replay = filter_consistency(state, meas, est, cmd, suite.estimator) if cmd is not None else None
    if replay is not None:
        estimation['nees_nis'] = replay
    else:
        missing.append('NEES and NIS (need command and enough matching steps)')
    return estimation


def _loop(topics: dict, diag: list, period_s: float) -> dict:
    """Rates, gaps and missed steps of the step topics, the latency, and each node's last diagnostics."""
    loop: dict = {'topics': {}}
    for key in ('state', 'measurement', 'state_estimate', 'command', 'applied_command'):
        series = topics.get(key)
        if series is not None:
            loop['topics'][key] = metrics.rate_metrics(series.log_s, period_s)
            loop['topics'][key]['missed_steps'] = metrics.missed_steps(series.stamp_s, period_s)
    cmd = topics.get('command')
    if cmd is not None:
        loop['measurement_to_command_latency_ms'] = metrics.percentiles(1e3 * (cmd.log_s - cmd.stamp_s))
    latest: dict[str, dict] = {}
    worst: dict[str, int] = {}
    for rec in diag:
        latest[rec.name] = {'level': rec.level, 'message': rec.message, **rec.values}
        worst[rec.name] = max(worst.get(rec.name, 0), rec.level)
    loop['diagnostics_last'] = latest
    loop['diagnostics_worst_level'] = worst
    loop['failures'] = loop_failures(diag, topics.get('state'))
    state = topics.get('state')
    t0_s = float(state.log_s[0]) if state is not None and len(state.log_s) else 0.0
    # log times (s), and from the first state (t_s); a count already up at the node's first record: from t0
    loop['failure_windows'] = [{'failure': key, 'after_log_s': max(after, t0_s), 'by_log_s': by,
                                'after_t_s': max(after - t0_s, 0.0), 'by_t_s': by - t0_s}
                               for key, after, by in loop_failure_windows(diag, state)]
    return loop


#: The counts that say the loop broke: (key in loop_failures, node, diagnostics value).
LOOP_FAILURES = (('plant_failsafe_entries', SIM_NODE, 'failsafe_entries'),
                 ('controller_failsafe_entries', CONTROLLER_NODE, 'failsafe_entries'),
                 ('filter_restarts', ESTIMATOR_NODE, 'filter_restarts'))


def loop_failures(diag: list, state) -> dict[str, int]:
    """How often the loop failed while the plant stepped: the vehicle's failsafe entries, the controller's
    and the filter's restarts, as the rises of each node's counts in its diagnostics (loop_failure_windows)
    up to the last recorded state (when the suite is stopped the sim goes first, and the controller's
    failsafe on the estimates that then stop is not a failure of the run)."""
    windows = loop_failure_windows(diag, state)
    return {key: sum(1 for w in windows if w[0] == key) for key, _, _ in LOOP_FAILURES}


def loop_failure_windows(diag: list, state) -> list[tuple[str, float, float]]:
    """When each failure counted by loop_failures happened: (key, after_s, by_s), the log times (s) of the
    node's two diagnostics records (1 Hz) between which its count rose, one tuple per failure."""
    end_s = float(state.log_s[-1]) if state is not None and len(state.log_s) else math.inf
    windows = []
    for key, node, value in LOOP_FAILURES:
        count, since_s = 0, -math.inf
        for rec in diag:
            if rec.log_s > end_s or not rec.name.endswith(node) or value not in rec.values:
                continue
            now = int(float(rec.values[value]))
            windows += [(key, since_s, rec.log_s)] * max(0, now - count)
            count, since_s = now, rec.log_s
    return sorted(windows, key=lambda w: w[2])


def touchdown(diagnostics: list, t0_s: float | None) -> dict | None:
    """The plant's touch-down from the sim's diagnostics: {'crashed', 'body', 'speed_m_s', 't_s' (from the
    first state; the sim's own time in 'sim_time_s'), 'message'}, or None if it never touched the ground."""
    for r in diagnostics:
        if r.name.endswith(SIM_NODE) and 'touchdown_speed_m_s' in r.values:
            base = t0_s if t0_s is not None else r.log_s
            return {'crashed': r.values.get('mode') == 'crashed', 'body': r.values.get('touchdown_body', ''),
                    'speed_m_s': float(r.values['touchdown_speed_m_s']),
                    'sim_time_s': float(r.values.get('touchdown_time_s', 'nan')), 't_s': r.log_s - base,
                    'message': r.message}
    return None


def flight_modes(diagnostics: list, t0_s: float | None) -> dict:
    """The plant's modes from the sim's diagnostics (one record at each change): the changes as
    (t s from the first state, mode) and the time in each mode (s), up to the sim's last record."""
    records = [(r.log_s, r.values['mode']) for r in diagnostics if r.name.endswith(SIM_NODE) and 'mode' in r.values]
    changes = [(t, m) for k, (t, m) in enumerate(records) if k == 0 or m != records[k - 1][1]]
    ends = [t for t, _ in changes[1:]] + ([records[-1][0]] if records else [])
    time_in: dict[str, float] = {}
    for (t, mode), t_end in zip(changes, ends):
        time_in[mode] = time_in.get(mode, 0.0) + t_end - t
    base = t0_s if t0_s is not None else (records[0][0] if records else 0.0)
    return {'changes': [{'t_s': t - base, 'mode': m} for t, m in changes], 'time_in_mode_s': time_in}


def _consistency(meas: JointSeries, est: JointSeries, state: JointSeries, estimator: dict) -> dict:
    """Per measured channel: the RMS of the measurement noise actually in the bag (measurement - true)
    and of the filter's position error, both divided by the standard deviation the filter assumes.
    A consistent filter sees noise ratio about 1 and error ratio below 1."""
    sigma = np.array(estimator['measurement_noise_std'])
    ms = np.round(meas.stamp_s * 1e9).astype(np.int64)
    ss = np.round(state.stamp_s * 1e9).astype(np.int64)
    es = np.round(est.stamp_s * 1e9).astype(np.int64)
    common, i_m, i_s = np.intersect1d(ms, ss, return_indices=True)
    noise = np.sqrt(np.mean((meas.position[i_m] - state.position[i_s]) ** 2, axis=0)) / sigma
    common, i_e, i_s = np.intersect1d(es, ss, return_indices=True)
    error = np.sqrt(np.mean((est.position[i_e] - state.position[i_s]) ** 2, axis=0)) / sigma
    return {'noise_to_assumed_std': dict(zip(JOINT_NAMES, map(float, noise))),
            'error_to_assumed_std': dict(zip(JOINT_NAMES, map(float, error)))}


def analyse_bag(path: str | Path, period_s: float | None = None, topics: dict | None = None) -> dict:
    """analyse_topics() of a bag, with the parameters kept in its folder; BagReadError if it cannot
    be read at all. period_s: the sampling period (default: the params file's Ts, else 0.01 s).
    topics: read_suite_topics(path), if the caller has it already."""
    suite, why = bag_parameters(path)
    if period_s is None:
        period_s = suite.sim['Ts'] if suite is not None else 0.01
    result = analyse_topics(read_suite_topics(path) if topics is None else topics, period_s, suite)
    result['bag'] = str(path)
    result['period_s'] = period_s
    result['inputs'] = suite.sim['inputs'] if suite is not None else None
    if suite is None:
        result['not_computed'].append(f'parameter-dependent metrics: {why}')
    return result


def _f(value, scale=1.0, fmt='.2f') -> str:
    return 'n/a' if value is None or (isinstance(value, float) and math.isnan(value)) else format(value * scale, fmt)


def _link(state, suite, period_s: float, missing: list) -> dict | None:
    """The link's tension over the run (the state's effort of theta): its lowest, the time below 0.1 m g
    (where the rigid link the laws assume stops being true), and with a cable the time slack (0 tension)
    and the re-tightenings (slack to taut)."""
    if state is None or state.tension_n is None or suite is None:
        missing.append('link tension (needs the state with its effort and the parameters file)')
        return None
    tension = state.tension_n[np.isfinite(state.tension_n)]
    if not len(tension):
        return None
    p = physical_params(suite.sim)
    threshold = 0.1 * p.m * p.g
    out = {'min_tension_n': float(tension.min()), 'threshold_n': threshold,
           'time_below_threshold_s': float(np.count_nonzero(tension < threshold) * period_s), 'link': suite.sim['link']}
    if suite.sim['link'] == 'cable':
        slack = tension == 0.0
        out['time_slack_s'] = float(np.count_nonzero(slack) * period_s)
        out['retightenings'] = int(np.count_nonzero(slack[:-1] & ~slack[1:]))
    return out


def force_estimate(topics: dict, suite) -> dict | None:
    """The filter's estimate of the world force on the UAV beyond its model (uav_payload/force_estimate, N):
    its mean, standard deviation and mean over the last second for y and z, its largest magnitude, and the
    sim's steady wind (wind_force_n) where the bag's params file gives it. None without the topic."""
    series = topics.get('force_estimate')
    if series is None or not len(series.stamp_s):
        return None
    yz = series.wrench[:, :2]
    last = series.stamp_s >= series.stamp_s[-1] - 1.0
    out = {'messages': len(yz), 'largest_n': float(np.hypot(yz[:, 0], yz[:, 1]).max())}
    for i, axis in enumerate('yz'):
        out[f'mean_{axis}_n'] = float(yz[:, i].mean())
        out[f'std_{axis}_n'] = float(yz[:, i].std())
        out[f'last_second_mean_{axis}_n'] = float(yz[last, i].mean())
    if suite is not None:
        out['sim_wind_y_n'], out['sim_wind_z_n'] = (float(v) for v in suite.sim['wind_force_n'])
    return out


def learnt_payload(topics: dict, suite) -> dict | None:
    """What the estimator learnt of the payload (its payload_estimate topic) against the plant's: the last
    mass and length, the true ones where the parameters file (and a payload_mass_step_kg set at run time)
    tells them, and the share of the estimator's reports in which each was observed (its diagnostics: a
    link hanging still, or slack, leaves the length, or both, unobserved). None without the topic."""
    series = topics.get('payload_estimate')
    if series is None or not len(series.stamp_s):
        return None
    out = {'mass_kg': float(series.mass_kg[-1]), 'length_m': float(series.length_m[-1])}
    reports = [d.values for d in topics.get('diagnostics') or []
               if d.name.endswith(ESTIMATOR_NODE) and 'payload_mass_observed' in d.values]
    for key in ('payload_mass_observed', 'cable_length_observed'):
        out[key.replace('observed', 'observed_share')] = (
            sum(r[key] == 'True' for r in reports) / len(reports) if reports else math.nan)
        out[key] = reports[-1][key] == 'True' if reports else None
    if suite is not None:
        sim = suite.sim
        # the step's mass and time as the params file gave them, or as set on the running sim since
        step = {name: sim[name] for name in ('payload_mass_step_kg', 'payload_mass_step_time_s')}
        for change in topics.get('parameter_changes') or []:
            if change.node.endswith(SIM_NODE) and change.name in step:
                step[change.name] = float(change.value)
        step_kg = step['payload_mass_step_kg']
        stepped = step_kg > 0.0 and series.stamp_s[-1] >= step['payload_mass_step_time_s']
        out['true_mass_kg'] = step_kg if stepped else float(sim['m'])
        out['true_length_m'] = float(sim['l'])
        out['mass_error_share'] = out['mass_kg'] / out['true_mass_kg'] - 1.0
        out['length_error_share'] = out['length_m'] / out['true_length_m'] - 1.0
    return out


def format_tables(result: dict) -> str:
    """The per-setpoint table and the loop figures as text."""
    return '\n'.join(_segment_lines(result) + _move_lines(result) + _loop_lines(result) + _plant_lines(result)
                     + _estimation_and_note_lines(result))


def _segment_lines(result: dict) -> list[str]:
    """The setpoint segments: settling, final error, peak swing and inputs."""
    lines = []
    segs = result.get('segments', [])
    if segs:
        force_key = next((k for k in segs[0] if k.startswith('peak_') and k.endswith('_n')
                          and k != 'peak_force_y_n'), None)
        lines.append(f"{'setpoint (y, z) m':>18} {'settle s':>9} {'final err cm':>13} {'peak swing rad':>15} "
                     f"{'peak force N':>13} {'peak torque Nm':>15}")
        for s in segs:
            sp = f"({s['setpoint_y_m']:g}, {s['setpoint_z_m']:g})"
            lines.append(f"{sp:>18} {_f(s['settling_time_s']):>9} {_f(s['final_error_m'], 100):>13} "
                         f"{_f(s['peak_theta_rad'], 1, '.3f'):>15} {_f(s.get(force_key)):>13} "
                         f"{_f(s.get('peak_roll_torque_nm'), 1, '.3f'):>15}")
    return lines


def _move_lines(result: dict) -> list[str]:
    """The moves of the reference: arrival, swing, tracking."""
    lines = []
    moves = result.get('moves', [])
    if moves:
        lines.append('')
        lines.append(f"{'move from s':>12} {'to (y, z) m':>16} {'arrival s':>10} {'peak swing':>11} "
                     f"{'residual swing':>15} {'RMS UAV cm':>11} {'RMS payload cm':>15}")
        for mv in moves:
            to = f"({mv['end_yz_m'][0]:.3g}, {mv['end_yz_m'][1]:.3g})"
            lines.append(f"{mv['start_s']:12.2f} {to:>16} {_f(mv['arrival_s']):>10} {_f(mv['peak_swing_rad'], 1, '.4f'):>11} "
                         f"{_f(mv['residual_swing_rad'], 1, '.4f'):>15} {_f(mv['tracking_rms_uav_m'], 100):>11} "
                         f"{_f(mv['tracking_rms_payload_m'], 100):>15}")
    return lines


def _loop_lines(result: dict) -> list[str]:
    """The loop's topics, latency, failures and each node's diagnostics."""
    lines = []
    loop = result.get('loop', {})
    if loop.get('topics'):
        lines.append('')
        lines.append(f"{'topic':>16} {'rate Hz':>8} {'jitter p99 ms':>14} {'period max ms':>14} {'gaps':>5} "
                     f"{'missed steps':>13}")
        for name, m in loop['topics'].items():
            lines.append(f"{name:>16} {_f(m['rate_hz'], 1, '.1f'):>8} {_f(m['jitter_ms']['p99']):>14} "
                         f"{_f(m.get('period_ms', {}).get('max')):>14} {m['gaps']:>5} {m['missed_steps']:>13}")
    lat = loop.get('measurement_to_command_latency_ms')
    if lat:
        lines.append(f"measurement-to-command latency: p50 {_f(lat['p50'])} ms, p99 {_f(lat['p99'])} ms, "
                     f"max {_f(lat['max'])} ms")
    failures = loop.get('failures')
    if failures is not None:
        lines.append('loop failures: ' + ', '.join(f"{k.replace('_', ' ')} {v}" for k, v in failures.items()))
    for name, d in sorted(loop.get('diagnostics_last', {}).items()):
        keys = [k for k in ('deadline_misses', 'rejected_messages', 'riccati_failures', 'failsafe_commands',
                            'lockstep_timeouts', 'condition_violations', 'failsafe_entries',
                            'command_latency_p50_ms', 'command_latency_p99_ms') if k in d]
        lines.append(f'{name}: ' + ', '.join(f'{k} {d[k]}' for k in keys))
    return lines


def _plant_lines(result: dict) -> list[str]:
    """The plant: a touch-down, its modes, the link's tension."""
    lines = []
    down = result.get('touchdown')
    if down:
        lines.append(f"{'CRASHED' if down['crashed'] else 'LANDED'}: the {down['body']} touched the ground at "
                     f"{_f(down['speed_m_s'])} m/s, {_f(down['t_s'])} s into the run")
    modes = result.get('flight_modes', {})
    if len(modes.get('changes', [])) > 1:
        lines.append('plant modes: ' + ' -> '.join(f"{c['mode']} at {_f(c['t_s'])} s" for c in modes['changes']))
        lines.append('time in each mode: ' + ', '.join(f'{m} {_f(v)} s' for m, v in modes['time_in_mode_s'].items()))
    link = result.get('link')
    if link:
        line = (f"link ({link['link']}): tension down to {_f(link['min_tension_n'])} N, "
                f"{_f(link['time_below_threshold_s'])} s below 0.1 m g = {_f(link['threshold_n'])} N")
        if 'time_slack_s' in link:
            line += f", slack {_f(link['time_slack_s'])} s, {link['retightenings']} re-tightenings"
        lines.append(line)
    return lines


def _estimation_and_note_lines(result: dict) -> list[str]:
    """The estimation errors and consistency, parameters set at run time, what the bag lacked."""
    lines = []
    payload = result.get('payload')
    if payload:
        parts = []
        for name, unit, key in (('mass', 'kg', 'mass'), ('length', 'm', 'length')):
            flag = 'payload_mass' if key == 'mass' else 'cable_length'
            true = (f" (true {payload[f'true_{key}_' + unit]:.3f}, {100 * payload[f'{key}_error_share']:+.1f} %)"
                    if f'true_{key}_' + unit in payload else '')
            seen = payload[f'{flag}_observed_share']
            observed = ('' if math.isnan(seen) else f", observed in {100 * seen:.0f} % of the reports" +
                        ('' if payload[f'{flag}_observed'] else ', not at the end (no swing, or a slack link)'))
            parts.append(f"{name} {payload[f'{key}_' + unit]:.3f} {unit}{true}{observed}")
        lines.append('payload learnt: ' + '; '.join(parts))
    force = result.get('force_estimate')
    if force:
        wind = (f"; the sim's steady wind y {force['sim_wind_y_n']:.3f}, z {force['sim_wind_z_n']:.3f} N"
                if 'sim_wind_y_n' in force else '')
        lines.append(f"force estimate (beyond the filter's model, world): mean y {force['mean_y_n']:.3f}, "
                     f"z {force['mean_z_n']:.3f} N (std {force['std_y_n']:.3f}, {force['std_z_n']:.3f}); over the "
                     f"last second y {force['last_second_mean_y_n']:.3f}, z {force['last_second_mean_z_n']:.3f} N; "
                     f"largest {force['largest_n']:.3f} N{wind}")
    if result.get('estimation'):
        rms = result['estimation']['rms_error']
        lines.append('estimation RMS error: ' + ', '.join(
            f"{n} {_f(rms[n], 100 if u == 'm' else 1, '.2f' if u == 'm' else '.3f')} {'cm' if u == 'm' else u}"
            for n, u in zip(STATE_NAMES, STATE_UNITS)))
        replay = result['estimation'].get('nees_nis')
        if replay:
            lines.append(f"filter consistency: NEES mean {replay['nees']['mean']:.2f} (8 if consistent), NIS mean "
                         f"{replay['nis']['mean']:.2f} (4); {replay['replay_mismatch_steps']} of {replay['steps']} "
                         f"steps differ from the covariance replay")
    for change in result.get('parameter_changes', [])[:10]:
        when = f"t = {change['t_s']:.2f} s" if change['t_s'] is not None else f"log time {change['log_s']:.2f} s"
        lines.append(f"parameter set at run time: {when}, {change['node']}: {change['name']} = {change['value']}")
    if len(result.get('parameter_changes', [])) > 10:
        lines.append(f"... and {len(result['parameter_changes']) - 10} more parameter changes (metrics.json)")
    if result.get('truncated'):
        lines.append('note: the bag is truncated (recorder killed?); analysed what was written')
    if result.get('missing_topics'):
        lines.append('note: missing topics: ' + ', '.join(result['missing_topics']))
    return lines


__all__ = ['JOINT_NAMES', 'analyse_bag', 'analyse_topics', 'format_tables']
