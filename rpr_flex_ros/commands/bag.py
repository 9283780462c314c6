"""rpr-flex bag check: what a bag holds (also a killed recorder's truncated file), and its
recovery to a new complete file."""
from __future__ import annotations

import json
from pathlib import Path

from ..errors import BagError
from . import examples
from .argtypes import path as path_arg


def register(sub) -> None:
    """Add the `bag` subcommand (verb check) to the parser."""
    p = sub.add_parser("bag", help="inspect and recover MCAP bags")
    verbs = p.add_subparsers(dest="verb", required=True, metavar="VERB")
    c = verbs.add_parser("check", help="report a bag's contents and verify its CRCs; recover "
                         "a truncated or damaged one (verified chunks only)",
                         **examples("rpr-flex bag check bags/3rpr.mcap",
                                    "rpr-flex bag check bags/1rpr.mcap --format json"))
    c.add_argument("file", metavar="FILE")
    c.add_argument("--output", "-o", type=path_arg, default=None,
                   help="recovered file (default: FILE's stem + .recovered.mcap)")
    c.add_argument("--no-recover", action="store_true", help="only report")
    c.add_argument("--force", action="store_true", help="replace an existing --output")
    c.add_argument("--format", choices=("table", "json"), default="table")
    c.set_defaults(func=check)


def describe(info: dict) -> str:
    """The human-readable state of a scanned bag (bag check's text output)."""
    if info["intact"]:
        state = f"complete (summary and indexes present), {info['chunks']} chunks, CRCs verified"
    elif info["complete"] and not info["error"]:
        state = f"DAMAGED: {info['damage']}"
    else:
        state = f"TRUNCATED: {info['error'] or 'no footer'}" + \
            (f"; DAMAGED: {info['damage']}" if info["damage"] else "")
    lines = [f"{info['path']}: {info['bytes']} bytes, {state}",
             f"  profile {info['profile'] or '-'}, written by {info['library'] or '-'}; "
             f"metadata records: {', '.join(info['metadata']) or 'none'}",
             f"  {info['messages']} messages over {info['duration_s']:.3f} s (receive time)"]
    lines += [f"  {topic:<26} {t['type']:<38} {t['messages']:>8}"
              for topic, t in info["topics"].items()]
    lines += [f"  damaged: chunk at byte {f['offset']} (log time {f['start_ns']}..{f['end_ns']} "
              f"ns) {f['problem']}; its messages are not counted"
              for f in info["damaged_chunks"][1:]]
    return "\n".join(lines)


def check(args) -> int:
    """`rpr-flex bag check`: scan a bag, print its state, recover a damaged one."""
    from ..bag import recover
    path = Path(args.file)
    result = recover.scan(path)
    if not result.mcap:
        raise BagError(f"{path}: {result.error}")
    if result.header and result.foreign:
        raise BagError(f"{path}: {result.foreign}")
    info = result.as_dict()
    if not result.intact and not args.no_recover:
        if result.messages == 0:
            why = result.error or result.damage or "no messages"
            raise BagError(f"{path}: nothing to recover ({why})")
        out = Path(args.output or path.with_name(path.stem + ".recovered.mcap"))
        recover.recover(path, out, overwrite=args.force)
        info["recovered_to"] = str(out)
    if args.format == "json":
        print(json.dumps(info, indent=2))
    else:
        print(describe(info))
        if "recovered_to" in info:
            print(f"recovered {result.messages} messages to {info['recovered_to']}")
    return 0
