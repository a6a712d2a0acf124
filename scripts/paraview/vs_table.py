#!/usr/bin/python3
"""Table (markdown) and plot (E against seconds) of scripts/bench-vs-paraview.sh's CSV.
pbvr's E at ParaView's steady frame time and its time to ParaView's E are interpolated log-log on
the serve curve (E against steady frame seconds); outside the measured range they are marked < or >.
Usage: vs_table.py VS.csv OUT.md OUT.png"""
import csv
import math
import sys
from collections import OrderedDict

rows = list(csv.DictReader(open(sys.argv[1])))
scenes = OrderedDict()
for r in rows:
    scenes.setdefault(r["scene"], []).append(r)


def num(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return None


def interp(xs, ys, x):
    """Log-log interpolation of y at x on points sorted by x; None outside."""
    pts = sorted((a, b) for a, b in zip(xs, ys) if a and b and a > 0 and b > 0)
    for (x0, y0), (x1, y1) in zip(pts, pts[1:]):
        if x0 <= x <= x1 and x1 > x0:
            t = (math.log(x) - math.log(x0)) / (math.log(x1) - math.log(x0))
            return math.exp(math.log(y0) + t * (math.log(y1) - math.log(y0)))
    return None


lines = ["| scene | cells | ParaView ranks | ParaView steady frame (s) | ParaView read + first frame (s) | ParaView E |"
         " pbvr E at ParaView's time | pbvr time to ParaView's E (s) | speed-up at ParaView's E | pbvr one-shot render |"
         " load |", "|" + "---|" * 11]
detail = ["", "| scene | renderer | mode | ranks | passes | seconds | E | load |", "|---|---|---|---|---|---|---|---|"]
curves = {}
for name, rs in scenes.items():
    pv = [r for r in rs if r["renderer"] == "paraview" and r["mode"] != "failed"]
    failed = [r for r in rs if r["renderer"] == "paraview" and r["mode"] == "failed"]
    serve = [r for r in rs if r["renderer"] == "pbvr" and r["mode"] == "serve" and num(r["E"])]
    shot = [r for r in rs if r["renderer"] == "pbvr" and r["mode"] == "render"]
    ts, es = [num(r["seconds"]) for r in serve], [num(r["E"]) for r in serve]
    curves[name] = (ts, es, [(num(r["seconds"]), num(r["E"]), r["ranks"]) for r in pv])
    for r in rs:
        detail.append(f"| {name} | {r['renderer']} | {r['mode']} | {r['ranks']} | {r['passes']} | {r['seconds']} | {r['E']} | {r['load']} |")
    s = shot[0] if shot else None
    shot_txt = f"L={s['passes']}: {num(s['seconds']):.3f} s frame, {num(s['read_first_seconds']):.2f} s read + frame, E {num(s['E']):.2f}" if s and num(s["E"]) else "-"
    if not pv:
        why = "failed on " + failed[0]["ranks"] + " ranks" if failed else "not run"
        lines.append(f"| {name} | {rs[0]['cells']} | {why} | - | - | - | - | - | - | {shot_txt} | {rs[0]['load']} |")
        continue
    p = pv[0]
    t_pv, e_pv = num(p["seconds"]), num(p["E"])
    e_at = interp(ts, es, t_pv)
    pairs = sorted(zip(es, ts))
    t_at = interp([e for e, _ in pairs], [t for _, t in pairs], e_pv)
    if e_at is None:
        e_at_txt = (f"> {max(es):.2f}" if ts and t_pv < min(ts) else f"< {min(es):.2f}") if ts else "-"
    else:
        e_at_txt = f"{e_at:.2f}"
    if t_at is None:
        t_at_txt = (f"> {max(ts):.3f}" if es and e_pv < min(es) else f"< {min(ts):.3f}") if ts else "-"
        speed = "-"
    else:
        t_at_txt, speed = f"{t_at:.3f}", f"{t_pv / t_at:.2f}x"
    ranks = p["ranks"] + (f" (failed on {failed[0]['ranks']})" if failed else "")
    lines.append(f"| {name} | {p['cells']} | {ranks} | {t_pv:.3f} | {num(p['read_first_seconds']):.2f} | {e_pv:.2f} |"
                 f" {e_at_txt} | {t_at_txt} | {speed} | {shot_txt} | {p['load']} |")
open(sys.argv[2], "w").write("\n".join(lines + detail) + "\n")
print("\n".join(lines))

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
n = len(curves)
cols = min(3, n)
fig, axes = plt.subplots((n + cols - 1) // cols, cols, figsize=(5 * cols, 4 * ((n + cols - 1) // cols)), squeeze=False)
for ax, (name, (ts, es, pvs)) in zip(axes.ravel(), curves.items()):
    pts = sorted((t, e) for t, e in zip(ts, es) if t and e)
    if pts:
        ax.loglog([t for t, _ in pts], [e for _, e in pts], "o-", label="pbvr serve (L = 16 ... 4096)")
    for t, e, r in pvs:
        if t and e:
            ax.loglog([t], [e], "s", ms=9, label=f"ParaView projected tetra ({r} ranks)")
    ax.set_title(name)
    ax.set_xlabel("steady frame seconds")
    ax.set_ylabel("E (eq. 17, 0-255) against pbvr raycast")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
for ax in axes.ravel()[n:]:
    ax.axis("off")
fig.tight_layout()
fig.savefig(sys.argv[3], dpi=100)
