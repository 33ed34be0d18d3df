#!/usr/bin/env python3
"""Prints an `inbetween eval --json` report as a Markdown table: L2P, L2Q, NPSS and foot skate per
method and gap, and each method's L2P as a ratio of LERP's.

    scripts/eval_table.py REPORT.json
"""
import json
import sys

report = json.load(open(sys.argv[1]))
rows = {(r["method"], r["gap"]): r for r in report["rows"]}
gaps = report["gaps"]
print(f"{len(report['windows'])} windows, seed {report['seed']}")
cols = " | ".join(f"{m} {g}" for m in ("L2P", "L2Q", "NPSS", "skate") for g in gaps)
print(f"| method | {cols} | L2P ÷ LERP |")
print("|---" * (2 + 4 * len(gaps)) + "|")
for method in report["methods"]:
    cells = []
    for key in ("l2p", "l2q", "npss", "foot_skate_cm"):
        for g in gaps:
            v = rows[(method, g)].get(key)
            cells.append("–" if v is None else f"{v:.4f}" if key != "foot_skate_cm" else f"{v:.3f}")
    ratio = " / ".join(f"{rows[(method, g)]['l2p'] / rows[('lerp', g)]['l2p']:.3f}" for g in gaps)
    print(f"| {method} | {' | '.join(cells)} | {ratio} |")
