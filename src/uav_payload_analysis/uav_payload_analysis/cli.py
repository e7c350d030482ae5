"""uav_payload_analyze: metrics, paper-style figures, an animation and a report of recorded runs.

    uav_payload_analyze BAG [BAG ...] --out DIR
    uav_payload_analyze BAG --view OUT.mcap        # a view bag for Foxglove (with or without --out)

One bag: DIR/metrics.json, DIR/figures/*.png, DIR/animation.gif, DIR/report.md and report.html.
Several bags (e.g. two input conventions, two payload masses): the same for each in DIR/<label>/,
plus a comparison table (one column a bag), overlaid figures and a report in DIR.
Bags of the project's recorder, of its offline runner, or of `ros2 bag record` (MCAP or sqlite3);
topics are found by name (…/uav_payload/state and so on, any namespace) and type.

Metrics (units SI; times in s):
  segments     a segment starts where the setpoint changes (before the first setpoint message, the
               controller's initial_setpoint from the bag's params file). rise_time_s: 10 % to
               90 % of the step, along its direction; settling_time_s: from which the distance to the setpoint stays
               within max(2 % of the step, 1 cm); overshoot_percent: beyond the setpoint along the
               step; steady_state_error_m: mean distance over the segment's last second;
               rms_error_y_m / _z_m; peak_theta_rad and rms_theta_rad: payload angle;
               swing_decay_time_s: from which |theta| stays below 0.02 rad.
  control      per input: peak |u|, min, max, RMS, total variation (sum of |du|); control_energy:
               integral of u'u dt; time_saturated_s: time at a limit of the params file kept in the bag.
  estimation   RMS of estimate - true per state (matched by stamp); consistency: RMS of the sensor noise
               and of the estimate's error, each over the filter's assumed measurement std;
               nees_nis: the filter's covariance replayed from the recorded estimates, commands and
               the params file (first 600 s, after 100 warm-up steps): NEES = e'P^-1 e (8 dof) and
               NIS = nu'S^-1 nu (4 dof) with mean, median, p95 and the fraction inside the chi-square
               95 % interval (consistent: mean about 8 and 4, about 95 % inside); replay_max_abs_diff:
               how far the replayed posterior is from the recorded estimate (0 when the bag holds what
               the filter did), replay_mismatch_steps: steps where it is above 1e-9.
  parameters   parameter_changes: each value set on a running node (/parameter_events), with its time.
  loop         per topic: rate_hz, period and |period - Ts| (jitter) p50/p99/max in ms from receive
               times, gaps (> 1.5 Ts), missed_steps (from stamps); measurement-to-command latency
               (command receive time - its stamp, the measurement's) p50/p99/max in ms; the last
               /diagnostics values of each node.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from uav_payload_core.bagread import BagReadError, read_suite_topics

from .analysis import analyse_bag, bag_parameters, controller_hover_force_n, format_tables
from .report import Report, add_run_sections

COMPARISON_ROWS = [
    ('settling time, max over segments [s]', lambda r: _seg_max(r, 'settling_time_s')),
    ('overshoot, max [%]', lambda r: _seg_max(r, 'overshoot_percent')),
    ('steady-state error, max [m]', lambda r: _seg_max(r, 'steady_state_error_m')),
    ('peak payload swing [rad]', lambda r: _seg_max(r, 'peak_theta_rad')),
    ('control energy', lambda r: r.get('control', {}).get('control_energy')),
    ('peak lift force [N]', lambda r: r.get('control', {}).get('lift_force_n', {}).get('peak')),
    ('peak roll torque [N m]', lambda r: r.get('control', {}).get('roll_torque_nm', {}).get('peak')),
    ('time saturated [s]', lambda r: r.get('control', {}).get('time_saturated_s')),
    ('estimation RMS y [m]', lambda r: r.get('estimation', {}).get('rms_error', {}).get('y')),
    ('estimation RMS z [m]', lambda r: r.get('estimation', {}).get('rms_error', {}).get('z')),
    ('NEES mean (8 if consistent)', lambda r: r.get('estimation', {}).get('nees_nis', {}).get('nees', {}).get('mean')),
    ('NIS mean (4 if consistent)', lambda r: r.get('estimation', {}).get('nees_nis', {}).get('nis', {}).get('mean')),
    ('command rate [Hz]', lambda r: r.get('loop', {}).get('topics', {}).get('command', {}).get('rate_hz')),
    ('latency p99 [ms]', lambda r: r.get('loop', {}).get('measurement_to_command_latency_ms', {}).get('p99')),
]


def _seg_max(result: dict, key: str):
    values = [s[key] for s in result.get('segments', []) if not math.isnan(s[key])]
    if not result.get('segments'):
        return None
    return max(values) if values else math.nan


def analyse_one(bag: Path, out: Path, args) -> tuple[dict, dict]:
    """Analyse one bag into out/; returns (result, topics). BagReadError if it cannot be read."""
    from . import animation, export, figures

    topics = read_suite_topics(bag)
    result = analyse_bag(bag, args.period, topics)
    out.mkdir(parents=True, exist_ok=True)
    suite, _ = bag_parameters(bag)
    hover = controller_hover_force_n(suite)
    link = suite.sim['l'] if suite else 0.8
    fig_paths = figures.run_figures(topics, out / 'figures', result['period_s'], hover,
                                    result['segments'] if args.per_segment else None)
    anim = None
    if not args.no_animation and 'state' in topics:
        anim = animation.animate(topics, out / 'animation.gif', link_length_m=link, fps=args.fps, speed=args.speed)
        result['animation'] = anim
    if args.export or args.parquet:
        result['exported'] = [str(p) for p in export.export(topics, out / 'export', parquet=args.parquet)]
    (out / 'metrics.json').write_text(json.dumps(result, indent=2, default=_json_default))
    report = Report(f'uav-payload run: {bag.name}')
    report.text(f'Bag: {bag}. Input convention: {result.get("inputs") or "unknown"}. '
                f'Sampling period: {result["period_s"]} s.')
    add_run_sections(report, result)
    report.heading('Figures')
    for path in fig_paths:
        report.image(path, path.stem.replace('_', ' '))
    if anim:
        report.image(Path(anim['path']), f"animation, {anim['speed']:.2g}x speed, {anim['frames']} frames")
    result['report'] = [str(p) for p in report.write(out)]
    return result, topics


def write_view_of(bag: Path, out: Path) -> dict:
    """The view bag of a bag, drawn with the models of its params file (the defaults without one)."""
    from uav_payload_core.config import physical_params

    from .view import write_view

    suite, _ = bag_parameters(bag)
    if suite is None:
        return write_view(bag, out)
    return write_view(bag, out, physical_params(suite.sim), physical_params(suite.controller))


def _json_default(value):
    if isinstance(value, float) and math.isnan(value):
        return None
    return str(value)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='uav_payload_analyze', description=__doc__.split('\n\n')[0],
                                     epilog='\n\n'.join(__doc__.split('\n\n')[1:]),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bags', nargs='+', type=Path, help='bag folders (or .mcap files)')
    parser.add_argument('--out', type=Path, default=None, help='folder for metrics, figures and report')
    parser.add_argument('--view', type=Path, default=None,
                        help='write a view bag (MCAP) for Foxglove: the bag, /tf and the markers at 30 Hz (one bag)')
    parser.add_argument('--labels', default=None, help='comma-separated names of the bags (default: folder names)')
    parser.add_argument('--period', type=float, default=None,
                        help='sampling period Ts in s (default: from the params file in the bag, else 0.01)')
    parser.add_argument('--per-segment', action='store_true', help='also draw the state figures of each segment')
    parser.add_argument('--no-animation', action='store_true', help='skip the animation')
    parser.add_argument('--speed', type=float, default=None,
                        help='animation speed-up (default: real speed, faster for runs over 30 s)')
    parser.add_argument('--fps', type=int, default=10, help='animation frames per second')
    parser.add_argument('--export', action='store_true', help='write each topic as CSV (and aligned.csv)')
    parser.add_argument('--parquet', action='store_true', help='also write Parquet (needs pyarrow)')
    return parser


def main(argv: list[str] | None = None) -> int:
    """Command line entry point."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.out is None and args.view is None:
        parser.error('give --out (the analysis), --view (a view bag), or both')
    if args.view is not None:
        code = _view(args)
        if code or args.out is None:
            return code
    labels = args.labels.split(',') if args.labels else [b.name or str(b) for b in args.bags]
    if len(labels) != len(args.bags) or len(set(labels)) != len(labels):
        print('error: --labels must name every bag once, uniquely', file=sys.stderr)
        return 2
    results, runs, failed = _analyse_each(args, labels)
    if not results:
        return 2
    if len(args.bags) > 1:
        _compare(results, runs, args.out)
    return 1 if failed else 0


def _view(args: argparse.Namespace) -> int:
    """--view: the view bag of the one bag given."""
    if len(args.bags) != 1:
        print('error: --view takes one bag', file=sys.stderr)
        return 2
    try:
        view = write_view_of(args.bags[0], args.view)
    except BagReadError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    print(f"view: {Path(view['path']).resolve()} ({view['messages']} messages, {view['generated']} of them /tf and "
          f"markers)" + (f"; left out, unknown types: {', '.join(view['skipped_topics'])}" if view['skipped_topics']
                         else ''))
    return 0


def _analyse_each(args: argparse.Namespace, labels: list[str]) -> tuple[dict, list, list]:
    """Analyse every bag into --out (or --out/<label> with several): (results by label, (label, topics)
    of each, labels that failed)."""
    single = len(args.bags) == 1
    results, runs, failed = {}, [], []
    for bag, label in zip(args.bags, labels):
        out = args.out if single else args.out / label
        try:
            result, topics = analyse_one(bag, out, args)
        except BagReadError as exc:
            print(f'error: {exc}', file=sys.stderr)
            failed.append(label)
            continue
        except (OSError, ValueError, RuntimeError) as exc:
            print(f'error: {bag}: {exc}', file=sys.stderr)
            failed.append(label)
            continue
        results[label] = result
        runs.append((label, topics))
        print(f'== {label} ({bag})')
        print(format_tables(result))
        for note in result.get('not_computed', []):
            print(f'not computed: {note}')
        print(f"report: {Path(result['report'][1]).resolve()}")
    return results, runs, failed


def _compare(results: dict, runs: list, out: Path) -> None:
    """The comparison of several bags: metrics.json, a report with a table and the figure, the table printed."""
    from . import figures

    table = {name: {label: fn(r) for label, r in results.items()} for name, fn in COMPARISON_ROWS}
    (out / 'metrics.json').write_text(json.dumps({'runs': {k: str(out / k / 'metrics.json') for k in results},
                                                  'comparison': table}, indent=2, default=_json_default))
    report = Report('uav-payload comparison: ' + ', '.join(results))
    report.table(['metric'] + list(results), [[name] + [table[name][k] for k in results] for name in table])
    for path in figures.comparison_figure(runs, out):
        report.image(path, 'y, z, payload angle and lift force of each run')
    md, page = report.write(out)
    width = max(len(n) for n in table) + 2
    print('== comparison')
    print(' ' * width + ''.join(f'{k:>16}' for k in results))
    for name, row in table.items():
        print(f'{name:<{width}}' + ''.join(f'{_cell(row[k]):>16}' for k in results))
    print(f'report: {page}')


def _cell(value) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return 'n/a'
    return f'{value:.4g}'


if __name__ == '__main__':
    sys.exit(main())
