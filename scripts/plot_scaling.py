#!/usr/bin/env python3
"""Plots PC-MRL ÷ cubic (L2P) against training CPU-hours for stage-II runs, one line per view.

    scripts/plot_scaling.py OUT.png LABEL:CPU_HOURS:VIEW=EVAL.json[@METHOD][,VIEW=…] …

Each EVAL.json is `inbetween eval --json` output with `cubic` rows and the method named after
its `@` (default: $METHOD, else `pcmrl~cubic=5:1,15:0.1~floor=off`: the model with the recipe's
cubic share and no floor). Needs matplotlib (`pip install matplotlib`).
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

METHOD = os.environ.get("METHOD", "pcmrl~cubic=5:1,15:0.1~floor=off")


def ratios(spec):
    """PC-MRL ÷ cubic by gap for `EVAL.json[@METHOD]`."""
    path, _, method = spec.partition("@")
    method = method or METHOD
    rows = json.load(open(path))["rows"]
    l2p = {(r["method"], r["gap"]): r["l2p"] for r in rows}
    return {g: l2p[(method, g)] / l2p[("cubic", g)] for (m, g) in l2p if m == "cubic"}


def read_runs(specs):
    """`LABEL:CPU_HOURS:VIEW=EVAL.json[,…]` specs as (label, hours, {view: ratios by gap})."""
    runs = []
    for spec in specs:
        label, hours, views = spec.split(":", 2)
        views = dict(v.split("=", 1) for v in views.split(","))
        runs.append((label, float(hours), {v: ratios(p) for v, p in views.items()}))
    return runs


def main():
    out, runs = sys.argv[1], read_runs(sys.argv[2:])
    gaps = sorted(next(iter(runs[0][2].values())))
    fig, axes = plt.subplots(1, len(gaps), figsize=(4.2 * len(gaps), 3.6), sharey=True)
    for ax, gap in zip(axes, gaps):
        for view in runs[0][2]:
            xs = [h for _, h, v in runs if view in v]
            ys = [v[view][gap] for _, _, v in runs if view in v]
            ax.plot(xs, ys, "o-", label=view)
            for (label, h, v) in runs:
                if view in v:
                    ax.annotate(label, (h, v[view][gap]), fontsize=7, xytext=(3, 3),
                                textcoords="offset points")
        ax.axhline(1.0, color="grey", lw=0.8, ls="--")
        ax.set_title(f"keys {gap} frames apart")
        ax.set_xlabel("stage-II training, CPU-hours")
    axes[0].set_ylabel("PC-MRL ÷ cubic, L2P")
    axes[-1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main()
