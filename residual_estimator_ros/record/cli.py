"""rgf bag reindex|info BAG: repair a crashed bag for every reader; describe a bag. No rclpy."""

from __future__ import annotations

import argparse
import sys

from .reindex import BagFormatError, describe_bag, reindex_bag


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    r = sub.add_parser("reindex", help="complete the MCAP files of a killed bag (summary, footer) and "
                                       "rewrite metadata.yaml (like ros2 bag reindex)")
    r.add_argument("bag", help="bag directory")
    i = sub.add_parser("info", help="files (complete / truncated), messages per topic, duration")
    i.add_argument("bag", help="bag directory")


def run(args: argparse.Namespace) -> int:
    try:
        rep = reindex_bag(args.bag) if args.action == "reindex" else describe_bag(args.bag)
    except (BagFormatError, OSError) as exc:
        print(f"rgf bag {args.action}: {exc}", file=sys.stderr)
        return 1
    for line in rep.lines():
        print(line)
    if args.action == "reindex":
        n = sum(1 for f in rep.files if not f.complete)
        print(f"rgf bag reindex: {n} file(s) rewritten, {rep.message_count} messages readable, "
              f"metadata.yaml rewritten")
    return 0
