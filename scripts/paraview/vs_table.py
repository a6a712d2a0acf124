#!/usr/bin/python3
"""Table (markdown) and plot (E against seconds) of scripts/bench-vs-paraview.sh's CSV.
pbvr's E at ParaView's steady frame time and its time to ParaView's E are interpolated log-log on
the serve curve (E against steady frame seconds). Outside the measured range: E at a time below the
curve's first point is marked >; a time to an E below the curve's last point is extrapolated from
that point as E ~ t^(-1/2) (the noise of an unbiased estimator) and marked ≈. The last panel of the
plot puts the times of both renderers against the mesh's cells: ParaView's steady frame and pbvr's
time to ParaView's E, where the two curves cross.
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
         " pbvr E at ParaView's time | pbvr time to ParaView's E (s) | pbvr sooner by | pbvr serve: L s (E) | pbvr one-shot render | load |",
         "|" + "---|" * 12]
detail = ["", "E against seconds, every point:", "",
          "| scene | renderer | mode | ranks | passes | seconds | E | load |", "|---|---|---|---|---|---|---|---|"]
curves, cross = OrderedDict(), []
for name, rs in scenes.items():
    pv = [r for r in rs if r["renderer"] == "paraview" and r["mode"] != "failed"]
    failed = [r for r in rs if r["renderer"] == "paraview" and r["mode"] == "failed"]
    serve = [r for r in rs if r["renderer"] == "pbvr" and r["mode"] == "serve" and num(r["E"])]
    target = [r for r in rs if r["renderer"] == "pbvr" and r["mode"].startswith("target") and num(r["E"])]
    shot = [r for r in rs if r["renderer"] == "pbvr" and r["mode"] == "render"]
    ts, es = [num(r["seconds"]) for r in serve], [num(r["E"]) for r in serve]
    curves[name] = (ts, es, [(num(r["seconds"]), num(r["E"]), r["ranks"]) for r in pv if num(r["E"])],
                    [(num(r["seconds"]), num(r["E"]), r["mode"]) for r in target])
    for r in rs:
        detail.append(f"| {name} | {r['renderer']} | {r['mode']} | {r['ranks']} | {r['passes']} | {r['seconds']} | {r['E']} | {r['load']} |")
    s = shot[0] if shot else None
    shot_txt = (f"L={s['passes']}: {num(s['seconds']):.3f} s frame, {num(s['read_first_seconds']):.2f} s read + frame"
                + (f", E {num(s['E']):.2f}" if num(s["E"]) else "")) if s and num(s["seconds"]) else "-"
    loads = [num(r["load"]) for r in rs if num(r["load"])]
    load_txt = f"{min(loads):.0f}–{max(loads):.0f}" if loads else "-"
    cells = rs[0]["cells"]
    serve_txt = ", ".join(f"{r['passes']}: {num(r['seconds']):.2f} ({num(r['E']):.2f})" for r in serve) or "-"
    shot_txt = serve_txt + " | " + shot_txt
    if not pv:
        why = "failed on " + ", ".join(sorted({r["ranks"] for r in failed})) + " rank(s)" if failed else "not run"
        lines.append(f"| {name} | {cells} | {why} | - | - | - | - | - | - | {shot_txt} | {load_txt} |")
        continue
    p = pv[-1]
    t_pv, e_pv = num(p["seconds"]), num(p["E"])
    ranks = p["ranks"] + (f" (failed on {failed[0]['ranks']})" if failed else "")
    if e_pv is None or not ts:
        lines.append(f"| {name} | {cells} | {ranks} | {t_pv:.3f} | {num(p['read_first_seconds']):.2f} | - | - | - | - | {shot_txt} | {load_txt} |")
        continue
    e_at = interp(ts, es, t_pv)
    if e_at is None:
        e_at_txt = f"> {es[ts.index(min(ts))]:.2f}" if t_pv < min(ts) else f"< {min(es):.2f}"
    else:
        e_at_txt = f"{e_at:.2f}"
    pairs = sorted(zip(es, ts))
    t_at = interp([e for e, _ in pairs], [t for _, t in pairs], e_pv)
    approx = ""
    if t_at is None and e_pv < min(es):
        e_last, t_last = pairs[0]
        t_at, approx = t_last * (e_last / e_pv) ** 2, "≈ "
    if t_at is None:
        t_at_txt, speed = f"< {min(ts):.3f}", f"> {t_pv / min(ts):.1f}x"
    else:
        t_at_txt = f"{approx}{t_at:.3f}"
        speed = f"{approx}{t_pv / t_at:.2f}x" if t_at <= t_pv else f"{approx}ParaView {t_at / t_pv:.1f}x sooner"
        cross.append((name, num(cells), t_pv, t_at))
    lines.append(f"| {name} | {cells} | {ranks} | {t_pv:.3f} | {num(p['read_first_seconds']):.2f} | {e_pv:.2f} |"
                 f" {e_at_txt} | {t_at_txt} | {speed} | {shot_txt} | {load_txt} |")
open(sys.argv[2], "w").write("\n".join(lines + detail) + "\n")
print("\n".join(lines))

import matplotlib  # noqa: E402
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
n = len(curves) + 1
cols = min(4, n)
nrows = (n + cols - 1) // cols
fig, axes = plt.subplots(nrows, cols, figsize=(4.2 * cols, 3.4 * nrows), squeeze=False)
for ax, (name, (ts, es, pvs, tg)) in zip(axes.ravel(), curves.items()):
    pts = sorted((t, e) for t, e in zip(ts, es) if t and e)
    if pts:
        ax.loglog([t for t, _ in pts], [e for _, e in pts], "o-", ms=4, label="pbvr serve, L = 16 … 4096")
    for t, e, mode in tg:
        ax.loglog([t], [e], "^", ms=6, label=f"pbvr {mode} E = 2")
    for t, e, r in pvs:
        ax.loglog([t], [e], "s", ms=8, label=f"ParaView projected tetra, {r} rank(s)")
    ax.set_title(name, fontsize=9)
    ax.set_xlabel("steady frame (s)", fontsize=8)
    ax.set_ylabel("E (eq. 17, 0–255)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=6)
ax = axes.ravel()[len(curves)]
gen = sorted((c, tp, ta) for nm, c, tp, ta in cross if nm.startswith("box_"))
real = [(c, tp, ta) for nm, c, tp, ta in cross if not nm.startswith("box_")]
if gen:
    ax.loglog([g[0] for g in gen], [g[1] for g in gen], "s-", label="ParaView steady frame (generated boxes)")
    ax.loglog([g[0] for g in gen], [g[2] for g in gen], "o-", label="pbvr to ParaView's E (generated boxes)")
if real:
    ax.loglog([g[0] for g in real], [g[1] for g in real], "s", mfc="none", label="ParaView (scenes/)")
    ax.loglog([g[0] for g in real], [g[2] for g in real], "o", mfc="none", label="pbvr to ParaView's E (scenes/)")
ax.set_title("time at ParaView's E against cells", fontsize=9)
ax.set_xlabel("cells", fontsize=8)
ax.set_ylabel("seconds", fontsize=8)
ax.tick_params(labelsize=7)
ax.grid(True, which="both", alpha=0.3)
ax.legend(fontsize=6)
for ax in axes.ravel()[n:]:
    ax.axis("off")
fig.tight_layout()
fig.savefig(sys.argv[3], dpi=80)
