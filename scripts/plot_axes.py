#!/usr/bin/env python3
"""Plots PC-MRL ÷ cubic (L2P) for stage-II runs that differ in one setting each (the scaling
study's axes at one step count), one panel per gap, one row of dots per run, one colour per view.

    scripts/plot_axes.py OUT.png LABEL:CPU_HOURS:VIEW=EVAL.json[,VIEW=EVAL.json…] …

The first run is the baseline (drawn as a vertical line per view). EVAL.json and $METHOD are as
in plot_scaling.py. Needs matplotlib (`pip install matplotlib`).
"""
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from plot_scaling import read_runs  # noqa: E402


def main():
    out = sys.argv[1]
    runs = [(f"{label} ({hours:.2f} CPU-h)", views)
            for label, hours, views in read_runs(sys.argv[2:])]
    names = list(runs[0][1])
    gaps = [g for g in sorted(next(iter(runs[0][1].values()))) if g > 5] or [5]
    fig, axes = plt.subplots(1, len(gaps), figsize=(4.6 * len(gaps), 0.45 * len(runs) + 1.6),
                             sharey=True)
    axes = axes if len(gaps) > 1 else [axes]
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, gap in zip(axes, gaps):
        for k, view in enumerate(names):
            c = colours[k % len(colours)]
            ys = [i for i, (_, v) in enumerate(runs) if view in v]
            xs = [v[view][gap] for _, v in runs if view in v]
            ax.plot(xs, ys, "o", color=c, label=view)
            ax.axvline(runs[0][1][view][gap], color=c, lw=0.6, ls=":")
        ax.axvline(1.0, color="grey", lw=0.8, ls="--")
        ax.set_yticks(range(len(runs)), [label for label, _ in runs], fontsize=8)
        ax.set_title(f"keys {gap} frames apart")
        ax.set_xlabel("PC-MRL ÷ cubic, L2P (lower is better)")
    axes[0].invert_yaxis()  # shared: once for all panels, the baseline on top
    axes[-1].legend(fontsize=7, loc="center")
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main()
