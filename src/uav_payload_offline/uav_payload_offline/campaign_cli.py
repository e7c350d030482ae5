"""uav_payload_campaign: robustness campaigns, thousands of seeded closed-loop runs on Dask.

    uav_payload_campaign CAMPAIGN.yaml --out DIR [--workers N]            # run (the default): a LocalCluster here
    uav_payload_campaign run CAMPAIGN.yaml --out DIR --scheduler tcp://HOST:8786
    uav_payload_campaign run CAMPAIGN.yaml --out DIR --scheduler-file scheduler.json
    uav_payload_campaign report DIR [--factors payload_mass_ratio,wind_y_n] [--worst 3]
    uav_payload_campaign refly DIR RUN_ID --bag BAG
    uav_payload_campaign tune CAMPAIGN.yaml --law VARIANT --trials N --out DIR [--samples S]

Every sample of the campaign file is flown by every variant through every scenario: one run of the
offline closed loop each, batched where the law allows. Each finished task is written at once as a
Parquet part in DIR/runs/, and DIR/runs.parquet holds the whole table at the end. Ctrl-C, then the same
command, resumes. `report` writes the success rates, percentiles, maps and the worst runs as bags;
`refly` flies one run of the table alone. `tune` searches a variant's weights over the campaign's
distribution with Optuna (uav_payload_offline.tuning, docs/tuning.md).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from pathlib import Path

from .campaign import run_campaign
from .campaign_report import add_refly_arguments, add_report_arguments, refly_command, report_command
from .campaign_spec import CampaignError, load_campaign
from .campaign_table import RUNS_DIR, TABLE


def connect(args):
    """(client, cluster or None): an existing Dask cluster by address or scheduler file, or a
    LocalCluster of one single-threaded worker process per core (or --workers)."""
    from distributed import Client, LocalCluster

    if args.scheduler:
        return Client(args.scheduler, timeout='30s'), None
    if args.scheduler_file:
        return Client(scheduler_file=str(args.scheduler_file), timeout='30s'), None
    n = args.workers or os.cpu_count() or 1
    # one thread a process: the loop is Python and numpy on small matrices, held by the GIL
    single = {'OMP_NUM_THREADS': '1', 'OPENBLAS_NUM_THREADS': '1', 'MKL_NUM_THREADS': '1'}
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None, env=single)
    return Client(cluster), cluster


class Exit(int):
    """A command's exit code, where on_cluster did not get a result."""

    @property
    def code(self) -> int:
        return int(self)


def on_cluster(args: argparse.Namespace, work, kept: str):
    """work(client) on the cluster args name (connect), closed after; Ctrl-C interrupts it however the
    command was started (a shell starts a background job with SIGINT ignored, and Python leaves it
    ignored), and says what is kept (`kept`; the same command resumes). Returns work's result, or an
    Exit (2: no cluster or a CampaignError, 130: interrupted)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        client, cluster = connect(args)
    except (OSError, TimeoutError, ValueError) as exc:
        print(f'error: cannot reach the Dask cluster: {exc}', file=sys.stderr)
        return Exit(2)
    try:
        return work(client)
    except KeyboardInterrupt:
        print(f'\ninterrupted: {kept}; the same command resumes', file=sys.stderr)
        return Exit(130)
    except CampaignError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return Exit(2)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `uav_payload_campaign [run] CAMPAIGN.yaml --out DIR`."""
    parser.add_argument('campaign', type=Path, help='the campaign file (YAML)')
    parser.add_argument('--out', type=Path, required=True, help='results folder (resumed if it exists)')
    where = parser.add_mutually_exclusive_group()
    where.add_argument('--scheduler', default=None, help='address of a Dask scheduler, e.g. tcp://host:8786')
    where.add_argument('--scheduler-file', type=Path, default=None, help="a Dask scheduler file ('dask scheduler --scheduler-file')")
    parser.add_argument('--workers', type=int, default=None, help='worker processes of the local cluster (default: one a core)')


def run_command(args: argparse.Namespace) -> int:
    """Fly a campaign (or resume it); exit code."""
    try:
        campaign = load_campaign(args.campaign)
    except CampaignError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    n_runs = sum(v.samples for v in campaign.variants) * len(campaign.scenarios)
    print(f'campaign {args.campaign}: {campaign.samples} samples ({campaign.sampler}, seed {campaign.seed}), '
          f'{len(campaign.variants)} variants, {len(campaign.scenarios)} scenario(s): {n_runs} runs -> {args.out}',
          flush=True)
    flown = on_cluster(args, lambda client: run_campaign(campaign, args.out, client),
                       f'the runs written so far are in {args.out / RUNS_DIR}')
    if isinstance(flown, Exit):
        return flown.code
    print(f'{flown} runs flown now; table: {args.out / TABLE}')
    return 0


def add_tune_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `uav_payload_campaign tune`."""
    add_run_arguments(parser)
    parser.add_argument('--law', required=True, help="the campaign's variant to tune (its settings are the start)")
    parser.add_argument('--trials', type=int, required=True, help='finished trials the study should have')
    parser.add_argument('--samples', type=int, default=None, help="samples a trial flies (default: the campaign's)")
    parser.add_argument('--held-out-seed', type=int, default=None,
                        help="the seed of the held-out samples the best is evaluated on (default: the campaign's + 1)")
    parser.add_argument('--max-settling-s', type=float, default=6.4,
                        help='the p95 settling time above which the objective is penalised')


def tune_command(args: argparse.Namespace) -> int:
    """Tune a variant (or resume the study); exit code."""
    from .tuning import tune

    if args.trials < 1 or (args.samples is not None and args.samples < 1):
        print('error: --trials and --samples must be >= 1', file=sys.stderr)
        return 2
    summary = on_cluster(args, lambda client: tune(args.campaign, args.law, args.trials, args.out, client,
                                                   samples=args.samples, held_out_seed=args.held_out_seed,
                                                   max_settling_s=args.max_settling_s,
                                                   progress=lambda line: print(line, flush=True)),
                         f'the study is in {args.out}')
    if isinstance(summary, Exit):
        return summary.code
    held = summary['held_out']
    print(f"best: trial {summary['best_trial']} of {summary['trials']}, objective {summary['best_objective']:.3f}; "
          f"held out (seed {held['seed']}): objective {held['best']['objective']:.3f} against "
          f"{held['start']['objective']:.3f} at the start; params: {args.out / 'best_params.yaml'}")
    return 0


#: subcommand -> (help, its arguments, its command)
SUBCOMMANDS = {
    'run': ('fly a campaign, or resume it (the default)', add_run_arguments, run_command),
    'report': ('the report of a results folder', add_report_arguments, report_command),
    'refly': ('fly one run of the table alone, to a bag', add_refly_arguments, refly_command),
    'tune': ("search a variant's weights over the campaign's distribution (Optuna)", add_tune_arguments,
             tune_command),
}


def parser() -> argparse.ArgumentParser:
    """The command line, one subparser a subcommand."""
    top = argparse.ArgumentParser(prog='uav_payload_campaign', description=__doc__.split('\n\n')[0],
                                  epilog='\n\n'.join(__doc__.split('\n\n')[1:]),
                                  formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = top.add_subparsers(dest='command', required=True, metavar='{run,report,refly,tune}')
    for name, (text, add_arguments, _) in SUBCOMMANDS.items():
        add_arguments(commands.add_parser(name, help=text, description=text))
    return top


def main(argv: list[str] | None = None) -> int:
    """Command line entry point; `uav_payload_campaign CAMPAIGN.yaml ...` is `run`."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] not in SUBCOMMANDS and argv[0] not in ('-h', '--help'):
        argv.insert(0, 'run')
    args = parser().parse_args(argv)
    return SUBCOMMANDS[args.command][2](args)


if __name__ == '__main__':
    sys.exit(main())
