"""rpr-flex replay: republish a bag with its original timing scaled (no rosbag2 needed)."""
from __future__ import annotations

import argparse
import sys

from ..bag.schema import PACKAGE
from ..errors import quote
from . import examples
from .argtypes import integer, number


def package(text: str) -> str:
    """A ROS 2 package name (lower case, digits, underscores), never a path."""
    if not PACKAGE.fullmatch(text):
        raise argparse.ArgumentTypeError(f"{quote(text)} is not a ROS 2 package name")
    return text


def register(sub) -> None:
    """Add the `replay` subcommand to the parser."""
    p = sub.add_parser("replay", help="republish a bag's messages (and its /clock) over ROS",
                       **examples("rpr-flex replay bags/3rpr.mcap --rate 2 "
                                  "--topics /rpr/platform_pose /clock"))
    p.add_argument("bag", metavar="BAG")
    p.add_argument("--rate", type=number(0.0, lo_open=True), default=1.0, help="speed factor k (2 = twice as fast)")
    p.add_argument("--topics", nargs="+", default=None, help="only these topics")
    p.add_argument("--loop", action="store_true", help="start again at the end")
    p.add_argument("--wait-for-subscribers", type=integer(0), default=0, metavar="N",
                   help="start once every topic has N subscribers (default 0: at once)")
    p.add_argument("--allow-package", nargs="+", type=package, default=[], metavar="PKG",
                   help="also replay topics of message types of these packages (default: "
                        "only the topic contract's packages are imported)")
    p.set_defaults(func=run)


def run(args) -> int:
    """Replay the bag over ROS; say how many messages went out."""
    from ..nodes.replay import replay
    sent = replay(args.bag, rate=args.rate, topics=args.topics, loop=args.loop,
                  wait_for_subscribers=args.wait_for_subscribers,
                  packages=args.allow_package)
    print(f"replayed {sent} messages from {args.bag}", file=sys.stderr)
    return 0
