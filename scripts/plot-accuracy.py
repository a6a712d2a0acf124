#!/usr/bin/python3
"""E (eq. 17) against seconds per frame, log-log, one panel per scene: pixel superimposing (L passes)
(stratified and independent passes) and sub-pixel processing (levels 1-7). Usage: plot-accuracy.py accuracy.csv accuracy.png"""
import csv
import sys
from collections import defaultdict

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

rows = list(csv.DictReader(open(sys.argv[1])))
by_scene = defaultdict(lambda: defaultdict(list))
for r in rows:
    by_scene[r["scene"]][r["method"]].append(r)
fig, axes = plt.subplots(1, len(by_scene), figsize=(4.2 * len(by_scene), 4), squeeze=False)
for ax, (scene, methods) in zip(axes[0], by_scene.items()):
    labels = {"superimpose": "superimposing, L stratified passes",
              "superimpose-independent": "superimposing, L independent passes", "subpixel": "sub-pixel level 1-7"}
    for method, style in (("superimpose", "o-"), ("superimpose-independent", "^:"), ("subpixel", "s--")):
        pts = methods.get(method, [])
        if not pts:
            continue
        t = [float(p["seconds"]) for p in pts]
        e = [float(p["E"]) for p in pts]
        ax.loglog(t, e, style, label=labels[method])
        for p, x, y in zip(pts, t, e):
            ax.annotate("l=" + p["level"] if method == "subpixel" else p["passes"], (x, y), fontsize=6)
    ax.set_title(scene)
    ax.set_xlabel("seconds per frame")
    ax.set_ylabel("E (eq. 17, 0-255)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
fig.tight_layout()
fig.savefig(sys.argv[2], dpi=120)
