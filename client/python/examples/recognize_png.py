#!/usr/bin/env python3
"""Recognises the objects in a 16-bit depth PNG and prints what each affords now.

    PYTHONPATH=build/python python3 client/python/examples/recognize_png.py \
        --server 127.0.0.1:50051 depth.png --fx 525 --fy 525 --cx 319.5 --cy 239.5
"""

import argparse
import sys

import cv2  # python3-opencv, only to read the PNG

import affordance


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("depth", help="16-bit depth PNG")
    parser.add_argument("--server", default="127.0.0.1:50051")
    parser.add_argument("--fx", type=float, required=True)
    parser.add_argument("--fy", type=float, required=True)
    parser.add_argument("--cx", type=float, required=True)
    parser.add_argument("--cy", type=float, required=True)
    parser.add_argument("--depth-scale", type=float, default=1000.0,
                        help="depth units per metre (1000: millimetres)")
    parser.add_argument("--rgb", help="colour image of the same size")
    parser.add_argument("--overlay", help="write the answer drawn over the frame here (PNG)")
    parser.add_argument("--timeout", type=float, default=30.0,
                        help="seconds to wait for the answer")
    args = parser.parse_args()

    depth = cv2.imread(args.depth, cv2.IMREAD_UNCHANGED)
    if depth is None or depth.dtype.name != "uint16":
        print(f"{args.depth}: not a 16-bit PNG", file=sys.stderr)
        return 2
    rgb = None
    if args.rgb:
        rgb = cv2.cvtColor(cv2.imread(args.rgb, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    client = affordance.connect(args.server)  # token: $AFFORD_TOKEN
    answer = client.recognize(depth, affordance.Intrinsics(args.fx, args.fy, args.cx, args.cy),
                              rgb, depth_units_per_m=args.depth_scale,
                              return_overlay=bool(args.overlay), timeout=args.timeout)
    for obj in answer.objects:
        x, y, z = obj.camera_from_object[:3, 3]
        print(f"{obj.model}: at ({x:.3f}, {y:.3f}, {z:.3f}) m, confidence {obj.confidence:.2f}, "
              f"stable pose {obj.stable_pose if obj.has_stable_pose else 'none'}")
        print(f"  available: {', '.join(obj.available()) or '-'}")
        for name in obj.hidden():
            turn = obj.affordances[name]
            print(f"  hidden: {name} (turn {turn.reorientation_angle_rad:.2f} rad into pose "
                  f"{turn.target_stable_pose})")
    for unknown in answer.unknown_objects:
        print(f"unknown object {unknown.extents_m.round(3)} m, {unknown.height_m:.3f} m high: "
              f"{unknown.reason}")
    print(f"{answer.timings_ms['total']:.0f} ms on the server")
    if args.overlay:
        with open(args.overlay, "wb") as f:
            f.write(answer.overlay_png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
