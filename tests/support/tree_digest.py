#!/usr/bin/env python3
"""Prints "file md5" for every file under ROOT, in a fixed order, so that two pipeline runs can
be compared with diff: JSON files are digested without what differs between any two runs of
the same work (keys ending in _ms, created_at, the summary's own folder "out" and its
"cluster" part), and the pipelines' state folders (.chunks, .slurm) and the batch report
(report: made from the rest, with its times and paths) are left out.
Usage: tree_digest.py ROOT"""
import hashlib
import json
import os
import sys

SKIPPED_KEYS = ("created_at", "out", "cluster")
SKIPPED_DIRS = (".chunks", ".slurm", "report")


def strip(j):
    if isinstance(j, dict):
        return {k: strip(v) for k, v in j.items() if not k.endswith("_ms") and k not in SKIPPED_KEYS}
    if isinstance(j, list):
        return [strip(v) for v in j]
    return j


root = sys.argv[1]
for d, dirs, files in os.walk(root):  # top-down: the pruning below takes effect
    dirs[:] = sorted(x for x in dirs if x not in SKIPPED_DIRS)
    for f in sorted(files):
        p = os.path.join(d, f)
        data = open(p, "rb").read()
        if f.endswith(".json"):
            data = json.dumps(strip(json.loads(data)), sort_keys=True).encode()
        print(os.path.relpath(p, root), hashlib.md5(data).hexdigest())
