"""``wmr-adrc config NAME|FILE``: print a scenario as TOML, ready to copy and edit."""

from __future__ import annotations

import argparse
import sys


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("config", help="print a built-in scenario (or a checked file) as TOML")
    p.add_argument("scenario", help="built-in name (paper) or a TOML file")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from wmr_adrc.scenario import load_scenario, scenario_to_toml

    s = load_scenario(args.scenario)
    sys.stdout.write(scenario_to_toml(s))
    return 0
