#!/usr/bin/python3
"""Plots strong-scaling.csv (from scripts/strong-scaling.sh): seconds per stage stacked against the
rank count, speed-up against the ideal, and parallel efficiency.

usage: plot-strong-scaling.py CSV PNG
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STAGES = ("read", "setup", "generate+project", "composite", "average", "gather", "write")


def load(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        sys.exit(f"{path}: no rows")
    return rows


def plot(rows, png):
    ranks = [int(r["ranks"]) for r in rows]
    labels = [str(p) for p in ranks]
    fig, (ax_t, ax_s, ax_e) = plt.subplots(1, 3, figsize=(15, 4.5))

    bottom = [0.0] * len(rows)
    for stage in STAGES:
        v = [float(r[stage]) for r in rows]
        ax_t.bar(labels, v, bottom=bottom, label=stage)
        bottom = [b + x for b, x in zip(bottom, v)]
    ax_t.plot(labels, [float(r["total"]) for r in rows], "k.--", label="total")
    ax_t.set(title="time per stage (max over ranks)", xlabel="ranks P", ylabel="seconds")
    ax_t.legend(fontsize=8)

    speedup = [float(r["speedup"]) for r in rows]
    ideal = [p / ranks[0] for p in ranks]
    ax_s.plot(ranks, speedup, "o-", label="measured")
    ax_s.plot(ranks, ideal, "k--", label="ideal")
    ax_s.set(title="speed-up", xlabel="ranks P", ylabel=f"T({ranks[0]}) / T(P)", xticks=ranks)
    ax_s.legend()

    ax_e.plot(ranks, [float(r["efficiency"]) for r in rows], "o-")
    ax_e.axhline(1.0, color="k", linestyle="--")
    ax_e.set(title="parallel efficiency", xlabel="ranks P", ylabel="speed-up x P0 / P", xticks=ranks,
             ylim=(0, max(1.1, max(float(r["efficiency"]) for r in rows) * 1.1)))

    fig.tight_layout()
    fig.savefig(png, dpi=100)


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    plot(load(sys.argv[1]), sys.argv[2])


if __name__ == "__main__":
    main()
