"""The run report: report.md (figures beside it) and a self-contained report.html (figures inlined)."""

from __future__ import annotations

import base64
import html
import math
from pathlib import Path


def _fmt(value, digits=3) -> str:
    if value is None:
        return 'n/a'
    if isinstance(value, float):
        return 'n/a' if math.isnan(value) else f'{value:.{digits}g}'
    return str(value)


class Report:
    """Blocks of a report, rendered as Markdown and HTML."""

    def __init__(self, title: str) -> None:
        self.title = title
        self.blocks: list[tuple] = []

    def heading(self, text: str) -> None:
        self.blocks.append(('h', text))

    def text(self, text: str) -> None:
        self.blocks.append(('p', text))

    def table(self, headers: list[str], rows: list[list]) -> None:
        self.blocks.append(('table', headers, [[_fmt(v) for v in row] for row in rows]))

    def image(self, path: Path, caption: str) -> None:
        self.blocks.append(('img', Path(path), caption))

    def markdown(self, base: Path) -> str:
        lines = [f'# {self.title}', '']
        for block in self.blocks:
            if block[0] == 'h':
                lines += [f'## {block[1]}', '']
            elif block[0] == 'p':
                lines += [block[1], '']
            elif block[0] == 'table':
                headers, rows = block[1], block[2]
                lines.append('| ' + ' | '.join(headers) + ' |')
                lines.append('|' + '---|' * len(headers))
                lines += ['| ' + ' | '.join(row) + ' |' for row in rows]
                lines.append('')
            else:
                lines += [f'![{block[2]}]({block[1].relative_to(base).as_posix()})', '']
        return '\n'.join(lines)

    def html(self) -> str:
        parts = ['<!doctype html><html><head><meta charset="utf-8">', f'<title>{html.escape(self.title)}</title>',
                 '<style>body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em}'
                 'table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #bbb;padding:2px 8px;'
                 'text-align:right}th{background:#eee}img{max-width:100%}</style></head><body>',
                 f'<h1>{html.escape(self.title)}</h1>']
        for block in self.blocks:
            if block[0] == 'h':
                parts.append(f'<h2>{html.escape(block[1])}</h2>')
            elif block[0] == 'p':
                parts.append(f'<p>{html.escape(block[1])}</p>')
            elif block[0] == 'table':
                head = ''.join(f'<th>{html.escape(h)}</th>' for h in block[1])
                body = ''.join('<tr>' + ''.join(f'<td>{html.escape(c)}</td>' for c in row) + '</tr>'
                               for row in block[2])
                parts.append(f'<table><tr>{head}</tr>{body}</table>')
            else:
                mime = 'image/gif' if block[1].suffix == '.gif' else 'image/png'
                data = base64.b64encode(block[1].read_bytes()).decode()
                parts.append(f'<figure><img src="data:{mime};base64,{data}" alt="{html.escape(block[2])}">'
                             f'<figcaption>{html.escape(block[2])}</figcaption></figure>')
        parts.append('</body></html>')
        return '\n'.join(parts)

    def write(self, out: Path) -> tuple[Path, Path]:
        md, page = out / 'report.md', out / 'report.html'
        md.write_text(self.markdown(out))
        page.write_text(self.html())
        return md, page


SEGMENT_COLUMNS = [
    ('setpoint (y, z) m', None), ('step m', 'step_m'), ('rise s', 'rise_time_s'),
    ('settling s', 'settling_time_s'), ('overshoot %', 'overshoot_percent'),
    ('steady-state error m', 'steady_state_error_m'), ('RMS error y m', 'rms_error_y_m'),
    ('RMS error z m', 'rms_error_z_m'), ('peak theta rad', 'peak_theta_rad'), ('RMS theta rad', 'rms_theta_rad'),
    ('swing decay s', 'swing_decay_time_s'),
]


def add_run_sections(report: Report, result: dict) -> None:
    """The metric tables of one analysed run, the loop's failures first."""
    for note in _run_notes(result):
        report.text(note)
    _add_segments_and_moves(report, result)
    _add_control_and_estimation(report, result)
    changes = result.get('parameter_changes')
    if changes:
        report.heading('Parameters set at run time')
        report.table(['t s (from the first state)', 'node', 'parameter', 'value'],
                     [[c['t_s'], c['node'], c['name'], str(c['value'])] for c in changes])
    _add_loop_health(report, result.get('loop', {}))


def _run_notes(result: dict) -> list[str]:
    """What the reader must know first: the loop's failures, a touch-down, what the bag lacked."""
    notes = []
    failures = result.get('loop', {}).get('failures')
    if failures is not None:
        entries = failures['plant_failsafe_entries'] + failures['controller_failsafe_entries']
        line = (f"Failsafe entries: {entries} (vehicle {failures['plant_failsafe_entries']}, controller "
                f"{failures['controller_failsafe_entries']}); filter restarts: {failures['filter_restarts']}.")
        when = [f"{w['failure'].replace('_', ' ').replace(' entries', '').replace('restarts', 'restart')} "
                f"by t = {w['by_t_s']:.1f} s" for w in result.get('loop', {}).get('failure_windows', [])]
        line += f" When (diagnostics at 1 Hz): {'; '.join(when)}." if when else ''
        notes.append(f'**The loop failed.** {line}' if entries or failures['filter_restarts'] else line)
    down = result.get('touchdown')
    if down:
        notes.append(f"**{'CRASHED' if down['crashed'] else 'LANDED'}**: the {down['body']} touched the ground at "
                     f"{down['speed_m_s']:.2f} m/s, {down['t_s']:.2f} s into the run; the plant stopped there, "
                     'so the metrics after it describe a vehicle on the ground.')
    if result.get('truncated'):
        notes.append('The bag is truncated (its recorder was killed?): what was written is analysed.')
    if result.get('missing_topics'):
        notes.append('Missing topics: ' + ', '.join(result['missing_topics']) + '.')
    if result.get('not_computed'):
        notes.append('Not computed: ' + '; '.join(result['not_computed']) + '.')
    for key, n in sorted(result.get('malformed_messages', {}).items()):
        notes.append(f'{n} malformed message(s) on {key} skipped.')
    for key, n in sorted(result.get('non_finite_messages', {}).items()):
        if n:
            notes.append(f'{n} message(s) with non-finite values on {key} left out of the metrics.')
    return notes


def _add_segments_and_moves(report: Report, result: dict) -> None:
    if result.get('segments'):
        report.heading('Setpoint segments')
        rows = []
        for s in result['segments']:
            rows.append([f"({s['setpoint_y_m']:g}, {s['setpoint_z_m']:g})"] +
                        [s.get(key) for _, key in SEGMENT_COLUMNS[1:]])
        report.table([c for c, _ in SEGMENT_COLUMNS], rows)
    if result.get('moves'):
        report.heading('Moves of the reference')
        report.text('A move lasts while the reference moves. arrival: from its start until the UAV stays within '
                    '2 cm of where it ends with the swing within 0.02 rad; swing during and after it; tracking RMS: '
                    'distance to the reference during the move (the UAV, and the payload at l along the link).')
        report.table(['start [s]', 'to (y, z) [m]', 'duration [s]', 'arrival [s]', 'peak swing [rad]',
                      'residual swing [rad]', 'RMS UAV [m]', 'RMS payload [m]'],
                     [[m['start_s'], f"({m['end_yz_m'][0]:.3g}, {m['end_yz_m'][1]:.3g})", m['duration_s'],
                       m['arrival_s'], m['peak_swing_rad'], m['residual_swing_rad'], m['tracking_rms_uav_m'],
                       m['tracking_rms_payload_m']] for m in result['moves']])


def _add_control_and_estimation(report: Report, result: dict) -> None:
    control = result.get('control')
    if control:
        report.heading('Control')
        rows = [[name, control[name]['peak'], control[name]['min'], control[name]['max'], control[name]['rms'],
                 control[name]['total_variation']] for name in dict.fromkeys(control['inputs'] + ['lift_force_n'])
                if name in control]
        report.table(['input', 'peak of abs', 'min', 'max', 'RMS', 'total variation'], rows)
        report.text(f"Control energy (integral of u'u dt): {_fmt(control['control_energy'])}; time saturated: "
                    f"{_fmt(control.get('time_saturated_s'))} s.")
    est = result.get('estimation')
    if est:
        report.heading('Estimation')
        report.table(['state', 'RMS error', 'unit'], [[n, v, est['units'][n]] for n, v in est['rms_error'].items()])
        if est.get('consistency'):
            c = est['consistency']
            report.table(['channel', 'sensor noise / assumed std', 'estimate error / assumed std'],
                         [[k, c['noise_to_assumed_std'][k], c['error_to_assumed_std'][k]]
                          for k in c['noise_to_assumed_std']])
        replay = est.get('nees_nis')
        if replay:
            report.table(['statistic', 'dof', 'mean', 'median', 'p95', '95 % interval', 'fraction inside'],
                         [[name.upper(), replay[name]['dof'], replay[name]['mean'], replay[name]['median'],
                           replay[name]['p95'], '{:.2f} to {:.2f}'.format(*replay[name]['interval_95']),
                           replay[name]['fraction_in_interval']] for name in ('nees', 'nis')])
            report.text(f"Covariance replayed over {_fmt(replay['window_s'])} s ({replay['steps']} steps); "
                        f"largest difference of the replayed posterior from the recorded estimate "
                        f"{replay['replay_max_abs_diff']:.3g} ({replay['replay_mismatch_steps']} steps above 1e-9).")


def _add_loop_health(report: Report, loop: dict) -> None:
    if loop.get('topics'):
        report.heading('Loop health')
        report.table(['topic', 'messages', 'rate Hz', 'period p50 ms', 'jitter p50 ms', 'jitter p99 ms',
                      'jitter max ms', 'gaps', 'missed steps'],
                     [[k, m['count'], m['rate_hz'], m.get('period_ms', {}).get('p50'), m['jitter_ms']['p50'],
                       m['jitter_ms']['p99'], m['jitter_ms']['max'], m['gaps'], m['missed_steps']]
                      for k, m in loop['topics'].items()])
        lat = loop.get('measurement_to_command_latency_ms')
        if lat:
            report.text(f"Measurement-to-command latency: p50 {_fmt(lat['p50'])} ms, p99 {_fmt(lat['p99'])} ms, "
                        f"max {_fmt(lat['max'])} ms.")
        diag = loop.get('diagnostics_last', {})
        if diag:
            keys = ['level', 'deadline_misses', 'rejected_messages', 'riccati_failures', 'failsafe_commands',
                    'lockstep_timeouts', 'condition_violations', 'filter_restarts']
            report.table(['node'] + keys, [[name] + [d.get(k, '') for k in keys] for name, d in sorted(diag.items())])
