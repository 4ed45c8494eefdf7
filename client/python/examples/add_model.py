#!/usr/bin/env python3
"""Registers a mesh, waits until it can be recognised, and prints its stable poses.

    PYTHONPATH=build/python python3 client/python/examples/add_model.py mug.obj --units cm --up +Y
"""

import argparse
import math
import sys

import affordance

UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mesh")
    parser.add_argument("--server", default="127.0.0.1:50051")
    parser.add_argument("--name")
    parser.add_argument("--category", default="")
    parser.add_argument("--units", choices=UNITS, default="m")
    parser.add_argument("--up", default="+Z")
    parser.add_argument("--replace", action="store_true")
    args = parser.parse_args()

    client = affordance.connect(args.server)  # an admin token: $AFFORD_TOKEN
    try:
        model = client.add_model(args.mesh, name=args.name, category=args.category,
                                 scale_to_m=UNITS[args.units], up_axis=args.up,
                                 replace=args.replace, wait=True)
    except affordance.AffordanceError as error:
        print(error, file=sys.stderr)
        return 1
    print(f"{model.name}: {model.summary.face_count} faces, views {model.summary.recognition_views}")
    for pose in model.stable_poses:
        available = [n for n, a in pose.affordances.items() if a.state == "available"]
        print(f"  pose {pose.index}: p={pose.probability:.2f}, tips at "
              f"{math.degrees(pose.tipping_angle_rad):.0f} deg, affords {', '.join(available) or '-'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
