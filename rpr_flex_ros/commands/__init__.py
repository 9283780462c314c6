"""Subcommands of `rpr-flex` (see cli.py) and the options they share."""
from __future__ import annotations

import argparse

from .. import schema
from ..model import params


def examples(*commands: str) -> dict:
    """add_parser keywords for an 'examples:' epilog printed as written by --help (each one
    is run by test/robustness/test_examples.py, from a folder with msg_config/ and bags/)."""
    return {"epilog": "examples:\n" + "\n".join(f"  {c}" for c in commands),
            "formatter_class": argparse.RawDescriptionHelpFormatter}


def add_model_args(parser: argparse.ArgumentParser, manipulator: bool = True) -> None:
    """--manipulator, --modes, --set KEY=VALUE (dotted keys of the manipulator YAML)."""
    if manipulator:
        parser.add_argument("--manipulator", "-m", default="3rpr",
                            help="1rpr | 2rpr | 3rpr or a path to a manipulator YAML file")
    parser.add_argument("--modes", type=int, default=None, help="assumed modes per link r (0..6; 0 = rigid links)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="override a parameter, e.g. trajectory.frequency=5")


def overrides_from_args(args) -> dict:
    """The --set KEY=VALUE options as {dotted key: value}."""
    return dict(schema.parse_override(text) for text in args.overrides)


def model_from_args(args, manipulator: str | None = None) -> params.Manipulator:
    """The validated manipulator of the shared model options (-m, --set, --modes)."""
    return params.load(manipulator or args.manipulator, overrides_from_args(args), args.modes)
