#!/usr/bin/env python3
"""The accepted objects of a hard synth-scene set (bench/hard_set.sh WORK) by what makes them
hard: strong bends, low texture, partly hidden, and by kind (developable or not). Reads WORK/scene.json, WORK/gt and
WORK/evaluation.json; prints a table and writes WORK/hard_set.json. Pure Python."""
import json
import math
import os
import statistics
import sys

work = sys.argv[1]
scene = json.load(open(os.path.join(work, "scene.json")))
evaluation = json.load(open(os.path.join(work, "evaluation.json")))
objects = {o["name"]: o for o in scene["objects"]}
bend = {}  # (photo, object) -> total bend in degrees
for photo in scene["photos"]:
    for inst in photo["instances"]:
        size = objects[inst["object"]]["size_mm"]
        c = inst.get("bend", {}).get("curvature_per_mm", [0])
        bend[(photo["stem"], inst["object"])] = math.degrees(abs(c[0]) * max(size))
visible = {}
for stem in os.listdir(os.path.join(work, "gt")):
    gt = json.load(open(os.path.join(work, "gt", stem, "ground_truth.json")))
    for o in gt["objects"]:
        visible[(stem, o["name"])] = o.get("visible_fraction", 1.0)

groups = {"all": [], "developable": [], "non-developable": [], "bent > 120 deg": [],
          "low texture": [], "under 70% visible": [], "none of these": []}
for o in evaluation["objects"]:
    key = (o["image"], o["name"])
    e = o["rmse_percent"]
    hard = False
    groups["all"].append(e)
    groups[objects[o["name"]]["kind"]].append(e)
    if bend.get(key, 0) > 120:
        groups["bent > 120 deg"].append(e)
        hard = True
    if objects[o["name"]].get("texture_contrast", 1) < 1:
        groups["low texture"].append(e)
        hard = True
    if visible.get(key, 1) < 0.7:
        groups["under 70% visible"].append(e)
        hard = True
    if not hard:
        groups["none of these"].append(e)

rows = {}
print(f"{'accepted objects':20s} {'n':>4s} {'under 2%':>9s} {'median %':>9s} {'worst %':>8s}")
for name, errors in groups.items():
    if not errors:
        continue
    share = sum(e < 2 for e in errors) / len(errors)
    rows[name] = {"objects": len(errors), "share_under_2_percent": share,
                  "median_percent": statistics.median(errors), "worst_percent": max(errors)}
    print(f"{name:20s} {len(errors):4d} {share:9.3f} {statistics.median(errors):9.2f} "
          f"{max(errors):8.2f}")
d = evaluation["detection"]
print(f"detection precision {d['precision']:.3f} recall {d['recall']:.3f}")
json.dump({"groups": rows, "detection": d}, open(os.path.join(work, "hard_set.json"), "w"),
          indent=1)
