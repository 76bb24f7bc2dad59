"""``omni-vehicle urdf [--vehicle FILE] [--out FILE]``: write the vehicle's URDF."""

from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    """Write the URDF of a vehicle file (default: the shipped one) to stdout or ``--out``."""
    parser = argparse.ArgumentParser(prog="omni-vehicle urdf", description=__doc__)
    parser.add_argument("--vehicle", default="", help="vehicle YAML ('' = navy_vehicle.yaml)")
    parser.add_argument("--out", default="-", help="output file ('-' = stdout)")
    parser.add_argument("--base-frame", default="base_link", help="root link name")
    args = parser.parse_args(argv)
    from omni_vehicle.model import Vehicle, load_vehicle
    from omni_vehicle.viz.urdf import urdf_xml

    try:
        vehicle = load_vehicle(args.vehicle) if args.vehicle else Vehicle.default()
    except (OSError, ValueError) as exc:
        print(f"error: cannot load vehicle {args.vehicle!r}: {exc}", file=sys.stderr)
        return 2
    text = urdf_xml(vehicle, base_frame=args.base_frame)
    if args.out == "-":
        sys.stdout.write(text)
    else:
        try:
            with open(args.out, "w", encoding="utf-8") as f:
                f.write(text)
        except OSError as exc:
            print(f"error: cannot write {args.out}: {exc}", file=sys.stderr)
            return 2
    return 0
