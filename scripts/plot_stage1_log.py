#!/usr/bin/env python3
"""Plots the loss terms of a stage-I training log (OUT/log.csv) as a PNG.

python3 scripts/plot_stage1_log.py OUT/log.csv docs/stage1_loss.png [FONT.ttf]

No Python packages: it writes ImageMagick's vector format (MVG) and runs `convert` on it (this
machine's ImageMagick has no SVG delegate and no default font, hence the font argument; by
default egui's Hack font from the cargo registry).
"""
import glob
import subprocess
import csv
import math
import sys

TERMS = ["total", "global", "normalised", "velocity", "quat_norm", "end_effector"]
COLOURS = ["#000000", "#1f77b4", "#2ca02c", "#d62728", "#9467bd", "#ff7f0e"]


def smooth(values, window=50):
    out, acc = [], []
    for v in values:
        acc.append(v)
        if len(acc) > window:
            acc.pop(0)
        out.append(sum(acc) / len(acc))
    return out


def main():
    src, dst = sys.argv[1], sys.argv[2]
    rows = list(csv.DictReader(open(src)))
    steps = [int(r["step"]) for r in rows]
    w, h, left, right, top, bottom = 960, 500, 70, 220, 40, 50
    lo, hi = -3.0, 1.0  # log10 range of the y axis
    x_max = max(steps) if steps else 1

    def sx(s):
        return left + (w - left - right) * s / x_max

    def sy(v):
        v = math.log10(max(v, 10 ** lo))
        return top + (h - top - bottom) * (hi - v) / (hi - lo)

    fonts = sys.argv[3:] or glob.glob(
        "/root/.cargo/registry/src/*/epaint_default_fonts-*/fonts/Hack-Regular.ttf")
    font = f"font '{fonts[0]}'" if fonts else ""
    parts = [
        f"viewbox 0 0 {w} {h}",
        "fill white", f"rectangle 0,0 {w},{h}",
        font, "font-size 13", "stroke none", "fill black",
        f"text {left},24 'Stage I training: loss terms, 50-step moving average, log scale'",
    ]
    for e in range(int(lo), int(hi) + 1):
        y = sy(10 ** e)
        parts += ["stroke '#dddddd'", "fill none", f"line {left},{y:.1f} {w - right},{y:.1f}",
                  "stroke none", "fill black", f"text {left - 40},{y + 4:.1f} '1e{e}'"]
    for i in range(6):
        st = x_max * i / 5
        parts.append(f"text {sx(st) - 12:.1f},{h - bottom + 18} '{int(st)}'")
    parts.append(f"text {(left + w - right) / 2:.1f},{h - 10} 'step'")
    for k, (term, colour) in enumerate(zip(TERMS, COLOURS)):
        values = smooth([float(r[term]) for r in rows])
        pts = " ".join(f"{sx(st):.1f},{sy(v):.1f}" for st, v in zip(steps, values))
        y = top + 20 * k + 10
        last = values[-1] if values else float("nan")
        parts += [f"stroke '{colour}'", "stroke-width 1.5", "fill none", f"polyline {pts}",
                  "stroke-width 2", f"line {w - right + 10},{y} {w - right + 30},{y}",
                  "stroke none", "fill black", f"text {w - right + 35},{y + 4} '{term} {last:.4f}'"]
    mvg = dst + ".mvg"
    open(mvg, "w").write("\n".join(p for p in parts if p) + "\n")
    subprocess.run(["convert", "mvg:" + mvg, dst], check=True)
    subprocess.run(["rm", "-f", mvg], check=True)


if __name__ == "__main__":
    main()
