#!/usr/bin/env python3
"""Precision and recall of recognition on the real frames, against bench/data/real_frames_truth.json.

Reads the answers (`afford --json stream` lines, one per frame) on stdin and prints one table row
per source. A name is right when that model stands in the frame (visible or partly) in the
stable-pose class the truth gives (upright, upside_down, side: the model's +Z against the
support's normal; a list gives the classes that are the same by symmetry) and no earlier answer
took it; recall counts the visible objects named right.
Usage: score_real_frames.py TRUTH.json LABEL < answers.jsonl
"""
import json
import math
import sys


def pose_class(object_answer):
    """upright, upside_down or side: the support's normal seen in the model frame against +Z."""
    m = object_answer["camera_from_object"]
    n = object_answer["support_plane"]["normal"]
    # The rotation's transpose takes the camera frame's normal into the model frame.
    up_z = sum(m[r][2] * n[r] for r in range(3))
    angle = math.degrees(math.acos(max(-1.0, min(1.0, up_z))))
    return "upright" if angle < 30 else "upside_down" if angle > 150 else "side"


def main():
    truth = json.load(open(sys.argv[1]))["frames"]
    label = sys.argv[2] if len(sys.argv) > 2 else ""
    rows = {}
    for line in sys.stdin:
        line = line.strip()
        if not line.startswith("{"):
            continue
        answer = json.loads(line)
        key = "/".join(answer["frame"].split("/")[-2:])
        source = key.split("/")[0]
        expected = truth.get(key, {"visible": [], "partly": []})
        row = rows.setdefault(source, {"frames": 0, "named": 0, "right": 0, "visible": 0,
                                       "found": 0, "wrong": []})
        row["frames"] += 1
        row["visible"] += len(expected["visible"])
        open_truth = [dict(t, visible=True) for t in expected["visible"]]
        open_truth += [{"model": m, "pose": None, "visible": False} for m in expected["partly"]]
        for o in answer["objects"]:
            row["named"] += 1
            match = None
            for t in open_truth:
                poses = t["pose"] if isinstance(t["pose"], list) else [t["pose"]]
                if t["model"] == o["model"] and (t["pose"] is None or pose_class(o) in poses):
                    match = t
                    break
            if match is None:
                row["wrong"].append("%s: %s %s (confidence %.2f)" % (
                    key.split("/")[-1], o["model"], pose_class(o), o.get("confidence", 0)))
                continue
            open_truth.remove(match)
            row["right"] += 1
            row["found"] += 1 if match["visible"] else 0
    total = {"frames": 0, "named": 0, "right": 0, "visible": 0, "found": 0, "wrong": []}
    for r in rows.values():
        for k in ("frames", "named", "right", "visible", "found"):
            total[k] += r[k]
    rows["all"] = total
    for source, r in sorted(rows.items(), key=lambda kv: (kv[0] == "all", kv[0])):
        precision = r["right"] / r["named"] if r["named"] else float("nan")
        recall = r["found"] / r["visible"] if r["visible"] else float("nan")
        print("| %s | %s | %d | %d | %d | %.2f | %d of %d | %.2f |" % (
            label, source, r["frames"], r["named"], r["right"], precision, r["found"],
            r["visible"], recall))
        for w in r["wrong"]:
            print("%s wrong: %s" % (label, w), file=sys.stderr)


if __name__ == "__main__":
    main()
