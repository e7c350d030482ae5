"""uav_payload_campaign: robustness campaigns, thousands of seeded closed-loop runs on Dask.

    uav_payload_campaign CAMPAIGN.yaml --out DIR [--workers N]            # run (the default): a LocalCluster here
    uav_payload_campaign run CAMPAIGN.yaml --out DIR --scheduler tcp://HOST:8786
    uav_payload_campaign run CAMPAIGN.yaml --out DIR --scheduler-file scheduler.json
    uav_payload_campaign report DIR [--factors payload_mass_ratio,wind_y_n] [--worst 3]
    uav_payload_campaign refly DIR RUN_ID --bag BAG

Every sample of the campaign file is flown by every variant through every scenario: one run of the
offline closed loop each, batched where the law allows. Each finished task is written at once as a
Parquet part in DIR/runs/, and DIR/runs.parquet holds the whole table at the end. Ctrl-C, then the same
command, resumes. `report` writes the success rates, percentiles, maps and the worst runs as bags;
`refly` flies one run of the table alone.
"""

from __future__ import annotations

import argparse
import sys

from .campaign import add_run_arguments, run_command
from .campaign_report import add_refly_arguments, add_report_arguments, refly_command, report_command

#: subcommand -> (help, its arguments, its command)
SUBCOMMANDS = {
    'run': ('fly a campaign, or resume it (the default)', add_run_arguments, run_command),
    'report': ('the report of a results folder', add_report_arguments, report_command),
    'refly': ('fly one run of the table alone, to a bag', add_refly_arguments, refly_command),
}


def parser() -> argparse.ArgumentParser:
    """The command line, one subparser a subcommand."""
    top = argparse.ArgumentParser(prog='uav_payload_campaign', description=__doc__.split('\n\n')[0],
                                  epilog='\n\n'.join(__doc__.split('\n\n')[1:]),
                                  formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = top.add_subparsers(dest='command', required=True, metavar='{run,report,refly}')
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
