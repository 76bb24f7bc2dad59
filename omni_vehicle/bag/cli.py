"""``omni-vehicle bag info <bag>`` and ``omni-vehicle bag recover <bag>``.

:func:`main` returns the exit status: 0 on success, 2 with a one-line ``error:`` message on
stderr when the bag is missing, truncated beyond repair, corrupt or not writable.
"""

from __future__ import annotations

import argparse
import json
import sys

from omni_vehicle.bag.errors import BagError
from omni_vehicle.bag.recover import bag_info, format_bag_info, recover_bag


def build_parser(prog: str = "omni-vehicle bag") -> argparse.ArgumentParser:
    """The argument parser of the ``bag`` command (sub-commands ``info`` and ``recover``)."""
    parser = argparse.ArgumentParser(prog=prog, description="Inspect and repair rosbag2/MCAP bags.")
    sub = parser.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="topics, types, counts, duration and compression")
    info.add_argument("bag", help="bag directory or .mcap file")
    info.add_argument("--json", action="store_true", help="print the summary as JSON")
    recover = sub.add_parser(
        "recover", help="rebuild summary, indexes and metadata.yaml of a crashed recording"
    )
    recover.add_argument("bag", help="bag directory or .mcap file")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``bag info`` or ``bag recover``; return the exit status (0 ok, 2 error)."""
    args = build_parser().parse_args(argv)
    try:
        if args.command == "info":
            info = bag_info(args.bag)
            print(json.dumps(info, indent=2) if args.json else format_bag_info(info))
        else:
            result = recover_bag(args.bag)
            for f in result["files"]:
                state = "complete, unchanged" if f["was_complete"] else (
                    f"recovered, {f['dropped_bytes']} trailing bytes dropped")
                print(f"{f['path']}: {f['message_count']} messages ({state})")
            if result["metadata_yaml"]:
                print(f"wrote {result['metadata_yaml']}")
            print(f"{result['message_count']} messages readable")
    except BagError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
