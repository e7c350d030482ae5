"""The report of a robustness campaign, and re-flying one of its runs alone.

    uav_payload_campaign report DIR [--factors payload_mass_ratio,wind_y_n] [--worst 3] [--out DIR/report]
    uav_payload_campaign refly DIR RUN_ID --bag BAG

The report (report.md, a self-contained report.html, PNG maps): the success rate of each variant
with a 95 % Wilson interval and its failures by reason; percentiles of every metric; robustness maps
(success rate and median steady error over two factors, a heat map per variant); and the k worst
runs of each variant re-flown with the offline runner to bags that uav_payload_analyze reads like
any other (each with the params file and the scenario that fly it again with uav_payload_offline).
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.stats
import yaml

from uav_payload_analysis import margins
from uav_payload_analysis.report import Report
from uav_payload_core.bag import BagWriteError
from uav_payload_core.config import merge_node_overrides
from uav_payload_core.contract import CONTROLLER_NODE, ESTIMATOR_NODE, SIM_NODE
from uav_payload_core.scenarios import scenario_document

from .campaign import CAMPAIGN_COPY, run_metrics
from .campaign_table import read_table
from .campaign_spec import Campaign, CampaignError, load_campaign
from .closed_loop import run_closed_loop, write_run_bag

#: The metrics the report summarises, with their units.
REPORTED = {
    'settling_time_s': 's', 'overshoot_percent': '%', 'steady_error_m': 'm', 'peak_swing_rad': 'rad',
    'final_swing_rad': 'rad', 'peak_lift_force_n': 'N', 'peak_roll_torque_nm': 'N m', 'final_lift_std_n': 'N',
    'final_torque_std_nm': 'N m', 'final_saturated_fraction': '', 'theta_estimate_rms_rad': 'rad', 'min_tension_n': 'N',
    'slack_fraction': '',
    'time_saturated_s': 's',
    'failed_solves': '', 'compute_ms_per_step': 'ms',
}
PERCENTILES = (5, 50, 95)


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval of a success rate (robust at 0 and at n)."""
    if n == 0:
        return math.nan, math.nan
    z = float(scipy.stats.norm.ppf(0.5 + confidence / 2))
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def columns(table) -> dict[str, np.ndarray]:
    """The table's columns as numpy arrays."""
    return {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}


def success_rates(cols: dict[str, np.ndarray]) -> list[dict]:
    """Per variant: runs, successes, rate, its 95 % interval, and the failures by reason."""
    out = []
    for variant in sorted(set(cols['variant'])):
        mine = cols['variant'] == variant
        n, k = int(mine.sum()), int(cols['success'][mine].sum())
        reasons = {}
        for reason in cols['failure_reason'][mine]:
            if reason:
                key = reason.split(':')[0] if reason.startswith('exception') else reason
                reasons[key] = reasons.get(key, 0) + 1
        lo, hi = wilson_interval(k, n)
        out.append({'variant': variant, 'runs': n, 'successes': k, 'rate': k / n if n else math.nan,
                    'ci_low': lo, 'ci_high': hi, 'failures': reasons})
    return out


def percentile_rows(cols: dict[str, np.ndarray]) -> list[dict]:
    """Per variant and metric: p5, p50, p95 and max over the runs where the metric is defined."""
    rows = []
    for variant in sorted(set(cols['variant'])):
        mine = cols['variant'] == variant
        for metric, unit in REPORTED.items():
            values = cols[metric][mine].astype(float)
            values = values[np.isfinite(values)]
            row = {'variant': variant, 'metric': f'{metric} [{unit}]' if unit else metric, 'defined': len(values)}
            for q in PERCENTILES:
                row[f'p{q}'] = float(np.percentile(values, q)) if len(values) else math.nan
            row['max'] = float(values.max()) if len(values) else math.nan
            rows.append(row)
    return rows


#: swept quantity -> the theory's margin of a law's hover loop (analysis.margins), in the quantity's unit
THEORY_MARGINS = {'command_delay_s': 'sampled_delay_margin', 'motor_time_constant_s': 'sampled_lag_margin'}
#: the share of runs that must succeed at a swept value for the law to hold there
MARGIN_RATE = 0.95


def margin_rows(cols: dict[str, np.ndarray], quantity: str, grid: tuple[float, ...]) -> list[dict]:
    """Per variant, a sweep's margin: the largest grid value up to which (every value at or below it) at
    least MARGIN_RATE of the runs succeed, with the interval the Wilson bounds give (the largest value
    up to which the lower bound, and the upper bound, stay at or above MARGIN_RATE); and the rates
    at each value."""
    out = []
    for variant in sorted(set(cols['variant'])):
        mine = cols['variant'] == variant
        rates = []
        for value in grid:
            here = mine & np.isclose(cols[quantity].astype(float), value, rtol=0, atol=1e-12)
            n, k = int(here.sum()), int(cols['success'][here].sum())
            rates.append((value, n, k, k / n if n else math.nan, *wilson_interval(k, n)))

        def held(column: int) -> float:
            last = math.nan
            for row in rates:
                if not row[column] >= MARGIN_RATE:
                    break
                last = row[0]
            return last

        out.append({'variant': variant, 'margin': held(3), 'low': held(4), 'high': held(5), 'rates': rates})
    return out


def theory_margin(campaign: Campaign, variant_name: str, quantity: str) -> float:
    """The theory's margin of a variant for a swept quantity (nan if the theory has none for it: a law
    that compensates the delay it is flown with has, in its nominal loop, no delay left)."""
    variant = next(v for v in campaign.variants if v.name == variant_name)
    if quantity not in THEORY_MARGINS or (variant.compensate_delay and quantity == 'command_delay_s'):
        return math.nan
    suite, _ = campaign.run(variant, campaign.scenarios[0], 0, {})
    if variant.design_motors and quantity == 'motor_time_constant_s':
        return margins.matched_lag_margin(suite.controller)  # the law is designed for each run's lag
    return getattr(margins, THEORY_MARGINS[quantity])(margins.hover_loop(suite.controller))


def deciding_factors(cols: dict[str, np.ndarray], quantities: list[str]) -> tuple[str, str] | None:
    """The two quantities that matter most: the largest rank correlation (Spearman, in absolute value)
    with failure or with the steady error, over all runs (None with fewer than two quantities)."""
    if len(quantities) < 2:
        return None
    failed = (~cols['success'].astype(bool)).astype(float)
    steady = cols['steady_error_m'].astype(float)

    def score(name: str) -> float:
        values = cols[name].astype(float)
        best = 0.0
        for outcome in (failed, steady):
            keep = np.isfinite(outcome) & np.isfinite(values)
            if keep.sum() > 2 and np.ptp(outcome[keep]) > 0 and np.ptp(values[keep]) > 0:
                best = max(best, abs(scipy.stats.spearmanr(values[keep], outcome[keep]).statistic))
        return best

    ranked = sorted(quantities, key=score, reverse=True)
    return ranked[0], ranked[1]


def robustness_maps(cols: dict[str, np.ndarray], factors: tuple[str, str], out: Path, bins: int) -> list[Path]:
    """A PNG per variant: success rate and median steady error over the two factors."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fx, fy = factors
    x, y = cols[fx].astype(float), cols[fy].astype(float)
    edges_x = np.linspace(x.min(), x.max(), bins + 1)
    edges_y = np.linspace(y.min(), y.max(), bins + 1)
    ix = np.clip(np.searchsorted(edges_x, x, side='right') - 1, 0, bins - 1)
    iy = np.clip(np.searchsorted(edges_y, y, side='right') - 1, 0, bins - 1)
    paths = []
    out.mkdir(parents=True, exist_ok=True)
    for variant in sorted(set(cols['variant'])):
        mine = cols['variant'] == variant
        rate = np.full((bins, bins), np.nan)
        error = np.full((bins, bins), np.nan)
        for i in range(bins):
            for j in range(bins):
                cell = mine & (ix == i) & (iy == j)
                if cell.any():
                    rate[j, i] = cols['success'][cell].mean()
                    steady = cols['steady_error_m'][cell].astype(float)
                    steady = steady[np.isfinite(steady)]
                    error[j, i] = np.median(steady) * 100 if len(steady) else np.nan
        fig, axes = plt.subplots(1, 2, figsize=(10, 4))
        extent = (edges_x[0], edges_x[-1], edges_y[0], edges_y[-1])
        for ax, data, title, cmap, vmin, vmax in ((axes[0], rate, 'success rate', 'RdYlGn', 0.0, 1.0),
                                                  (axes[1], error, 'median steady error [cm]', 'viridis', None, None)):
            image = ax.imshow(data, origin='lower', extent=extent, aspect='auto', cmap=cmap, vmin=vmin, vmax=vmax)
            ax.set_xlabel(fx)
            ax.set_ylabel(fy)
            ax.set_title(f'{variant}: {title}')
            fig.colorbar(image, ax=ax)
        fig.tight_layout()
        path = out / f'map_{"".join(c if c.isalnum() else "_" for c in variant)}.png'
        fig.savefig(path, dpi=90)
        plt.close(fig)
        paths.append(path)
    return paths


def worst_runs(cols: dict[str, np.ndarray], variant: str, k: int) -> list[str]:
    """The k worst runs of a variant: failed runs first, then the largest steady error."""
    mine = np.flatnonzero(cols['variant'] == variant)
    steady = cols['steady_error_m'][mine].astype(float)
    failed = cols['failure_reason'][mine] != ''
    key = np.where(failed, np.inf, np.where(np.isfinite(steady), steady, np.inf))
    order = mine[np.argsort(-key, kind='stable')]
    return [str(cols['run_id'][i]) for i in order[:k]]


def refly(campaign: Campaign, run: str, bag: Path) -> dict:
    """Fly one run of the campaign alone (run_id variant/scenario/sample) with the offline runner and
    write it as a bag, with the params file and the scenario that fly it again; returns its metrics."""

    try:
        variant_name, scenario_number, sample = run.rsplit('/', 2)
        variant = next(v for v in campaign.variants if v.name == variant_name)
        scenario = next(s for s in campaign.scenarios if s.number == int(scenario_number))
        sample = int(sample)
    except (ValueError, StopIteration):
        msg = f'no run {run!r} in this campaign (variant/scenario/sample)'
        raise CampaignError(msg) from None
    draws = campaign.draws()
    values = dict(zip(campaign.uncertain, map(float, draws[sample])))
    suite, sc = campaign.run(variant, scenario, sample, values)
    result = run_closed_loop(suite, sc, campaign.limits)
    write_run_bag(result, bag, reflight_params_text(campaign, suite, sc, f'run {run} of {campaign.path} ({values})'))
    (bag / 'scenario.yaml').write_text(yaml.safe_dump({'scenarios': [scenario_document(sc)]}, sort_keys=False))
    return {'run_id': run, 'bag': str(bag), **values,
            **run_metrics(result, suite, campaign.success)}


def reflight_params_text(campaign: Campaign, suite, scenario, title: str) -> str:
    """The parameters file that flies a run of the campaign again: the campaign's base file with every
    value of each node that differs from it (the sim's draws, the variant's law and filter settings),
    and the scenario's initial state."""
    base = {SIM_NODE: campaign.base.sim, ESTIMATOR_NODE: campaign.base.estimator,
            CONTROLLER_NODE: campaign.base.controller}
    own = {SIM_NODE: suite.sim, ESTIMATOR_NODE: suite.estimator, CONTROLLER_NODE: suite.controller}
    overrides = {node: {k: v for k, v in values.items() if base[node].get(k) != v} for node, values in own.items()}
    overrides[SIM_NODE]['initial_state'] = list(scenario.initial_state)
    for node in overrides.values():
        node['inputs'] = suite.sim['inputs']
    return f'# {title}\n' + yaml.safe_dump(merge_node_overrides(campaign.base_document, overrides), sort_keys=False)


def _fmt(value) -> str:
    if isinstance(value, float):
        return 'n/a' if math.isnan(value) else f'{value:.3g}'
    return str(value)


@dataclass
class CampaignFindings:
    """What a campaign's results say, computed (campaign_findings) and then only formatted (write_report):
    the success rates, the metrics' percentiles, each swept quantity's margin beside the theory's, the
    robustness maps drawn, and the worst runs re-flown to bags."""
    campaign: Campaign
    runs: int
    rates: list[dict]
    percentiles: list[dict]
    margins: list[tuple[str, list[dict]]]  # (quantity, rows with 'theory')
    factors: tuple[str, str] | None
    maps: list[Path]
    worst: int
    worst_runs: list[list]


def campaign_findings(results: Path, out: Path, factors: tuple[str, str] | None, worst: int) -> CampaignFindings:
    """Everything the report shows, from a results folder; the maps and the worst runs' bags go into out/."""
    campaign = load_campaign(results / CAMPAIGN_COPY)
    cols = columns(read_table(results))
    quantities = list(campaign.uncertain)
    if factors is None:
        factors = deciding_factors(cols, quantities)
    elif any(f not in cols for f in factors):
        msg = f'--factors must name two of the uncertain quantities {quantities}, got {list(factors)}'
        raise CampaignError(msg)
    rates = success_rates(cols)
    swept = []
    for quantity, dist in campaign.uncertain.items():
        if dist.kind == 'grid':
            rows = margin_rows(cols, quantity, dist.values)
            for row in rows:
                row['theory'] = theory_margin(campaign, row['variant'], quantity)
            swept.append((quantity, rows))
    maps = []
    if factors is not None:
        bins = int(np.clip(round(math.sqrt(campaign.samples / 8)), 3, 12))
        maps = robustness_maps(cols, factors, out / 'maps', bins)
    reflown = []
    for rate in rates if worst else []:
        for run in worst_runs(cols, rate['variant'], worst):
            bag = out / 'worst' / run.replace('/', '_')
            if bag.exists():
                shutil.rmtree(bag)  # this report's own bag of an earlier run: fly it again
            bag.parent.mkdir(parents=True, exist_ok=True)
            m = refly(campaign, run, bag)
            reflown.append([run, m['failure_reason'] or 'flown', m['steady_error_m'], m['peak_swing_rad'], str(bag)])
    return CampaignFindings(campaign, len(cols['run_id']), rates, percentile_rows(cols), swept, factors, maps,
                            worst, reflown)


def write_report(findings: CampaignFindings, out: Path) -> list[Path]:
    """The findings as out/report.md and out/report.html (returned); nothing is computed here."""
    campaign = findings.campaign
    report = Report(f'uav-payload robustness campaign: {campaign.path.name}')
    report.text(f'{findings.runs} runs: {campaign.samples} samples ({campaign.sampler}, seed {campaign.seed}) '
                f'over {", ".join(f"{n} ~ {d.describe()}" for n, d in campaign.uncertain.items())}; '
                f'scenarios {", ".join(str(s.number) for s in campaign.scenarios)}. A run succeeds when it flies to '
                f'the end, {campaign.success.describe()}.')
    report.heading('Success rate')
    report.table(['variant', 'runs', 'successes', 'rate', '95 % interval', 'failures by reason'],
                 [[r['variant'], r['runs'], r['successes'], r['rate'], f"{r['ci_low']:.3f} - {r['ci_high']:.3f}",
                   ', '.join(f'{k}: {v}' for k, v in r['failures'].items()) or 'none'] for r in findings.rates])
    report.heading('Percentiles of the metrics')
    report.table(['variant', 'metric', 'runs'] + [f'p{q}' for q in PERCENTILES] + ['max'],
                 [[r['variant'], r['metric'], r['defined']] + [r[f'p{q}'] for q in PERCENTILES] + [r['max']]
                  for r in findings.percentiles])
    for quantity, rows in findings.margins:
        unit = quantity.rsplit('_', 1)[-1]
        report.heading(f'Margin: {quantity}')
        report.text(f'The largest {quantity} up to which at least {MARGIN_RATE:.0%} of the runs succeed (over the '
                    f'other quantities), the interval of the 95 % Wilson bounds, and the margin of the hover '
                    f'linearisation (analysis.margins, sampled at Ts; nan where it has none).')
        report.table(['variant', f'margin [{unit}]', '95 % interval', f'theory [{unit}]', 'rate at each value'],
                     [[r['variant'], r['margin'], f"{_fmt(r['low'])} - {_fmt(r['high'])}", r['theory'],
                       ', '.join(f'{v:g}: {rate:.2f}' for v, _, _, rate, _, _ in r['rates'])] for r in rows])
    if findings.factors is not None:
        report.heading(f'Robustness maps: {findings.factors[0]} x {findings.factors[1]}')
        for path in findings.maps:
            report.image(path, path.stem.replace('map_', '').replace('_', ' '))
    if findings.worst:
        report.heading(f'The {findings.worst} worst runs of each variant, re-flown to bags')
        report.table(['run', 'outcome', 'steady error [m]', 'peak swing [rad]', 'bag (uav_payload_analyze BAG)'],
                     findings.worst_runs)
    return report.write(out)


def add_report_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `uav_payload_campaign report`."""
    parser.add_argument('results', type=Path, help='the results folder of a campaign (--out)')
    parser.add_argument('--out', type=Path, default=None, help='report folder (default: RESULTS/report)')
    parser.add_argument('--factors', default=None, help='two uncertain quantities for the maps, comma-separated')
    parser.add_argument('--worst', type=int, default=3, help='worst runs of each variant to re-fly to bags')


def report_command(args: argparse.Namespace) -> int:
    """Write the report of a results folder; exit code."""
    factors = tuple(args.factors.split(',')) if args.factors else None
    if factors is not None and len(factors) != 2:
        print('error: --factors takes two names, comma-separated', file=sys.stderr)
        return 2
    try:
        out = args.out or args.results / 'report'
        md, page = write_report(campaign_findings(args.results, out, factors, args.worst), out)
    except (CampaignError, BagWriteError, OSError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    print(f'report: {page}')
    return 0


def add_refly_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `uav_payload_campaign refly`."""
    parser.add_argument('results', type=Path, help='the results folder of a campaign (--out)')
    parser.add_argument('run', help='the run_id of the table: variant/scenario/sample')
    parser.add_argument('--bag', type=Path, required=True, help='bag folder to write')


def refly_command(args: argparse.Namespace) -> int:
    """Fly one run of a campaign alone and write it as a bag; exit code."""
    try:
        m = refly(load_campaign(args.results / CAMPAIGN_COPY), args.run, args.bag)
    except (CampaignError, BagWriteError, OSError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    print(' '.join(f'{k} {_fmt(v)}' for k, v in m.items() if k != 'traceback'))
    print(f'bag: {args.bag} (fly it again: uav_payload_offline --params-file {args.bag}/params.yaml '
          f'--scenarios-file {args.bag}/scenario.yaml --scenario {args.run.rsplit("/", 2)[1]})')
    return 0
