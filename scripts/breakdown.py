#!/usr/bin/env python3
"""Where a learned fill gains or loses against cubic: an `inbetween eval --json` report broken
down by motion category, from the scores every window keeps.

    scripts/breakdown.py EVAL.json [METHOD]

METHOD defaults to `pcmrl~cubic=5:1,15:0.1~floor=off` (the model's own fill, the recipe's
cubic share, no floor). Per category and gap: the windows, L2P ÷ cubic's L2P on the same
windows, and how far the fill departs from the cubic fill (L2P between the two) as a share of
cubic's own error. Categories are CMU's subjects (validation's files are named `NNNN-SS_TT.bvh`
or `SS_TT.bvh`); other files are their own category. The last two rows are every window, and
every window filled by whichever of the two (the fill or cubic) is nearer the truth there: an
oracle's bound on what any choice between them per window can reach.
"""
import json
import re
import sys
from collections import defaultdict

CATEGORIES = {
    "01": "jumps", "16": "jumps",
    "05": "ballet", "06": "basketball",
    "09": "walks, runs", "10": "walks, runs",
    "13": "exercise", "14": "exercise",
    "55": "dance", "93": "dance",
}
TRIALS = {"05_06": "dance"}


def category(path):
    name = path.rsplit("/", 1)[-1]
    m = re.search(r"(\d\d)_(\d\d)\.\w+$", name)
    if not m:
        return name
    return TRIALS.get(f"{m[1]}_{m[2]}") or CATEGORIES.get(m[1], f"subject {m[1]}")


def main():
    report = json.load(open(sys.argv[1]))
    method = sys.argv[2] if len(sys.argv) > 2 else "pcmrl~cubic=5:1,15:0.1~floor=off"
    sums = defaultdict(lambda: defaultdict(float))
    counts = defaultdict(int)
    for w in report["windows"]:
        cat = category(w["file"])
        by = {(s["method"], s["gap"]): s for s in w.get("scores", [])}
        if not by:
            sys.exit("the report keeps no per-window scores: re-run `inbetween eval`")
        counts[cat] += 1
        for gap in report["gaps"]:
            s, c = by[(method, gap)], by[("cubic", gap)]
            sums[(cat, gap)]["fill"] += s["l2p"]
            sums[(cat, gap)]["cubic"] += c["l2p"]
            sums[(cat, gap)]["apart"] += s.get("from_cubic") or 0.0
            for row in ("all", "the better of the two per window"):
                sums[(row, gap)]["cubic"] += c["l2p"]
                sums[(row, gap)]["apart"] += s.get("from_cubic") or 0.0
            sums[("all", gap)]["fill"] += s["l2p"]
            sums[("the better of the two per window", gap)]["fill"] += min(s["l2p"], c["l2p"])
    gaps = report["gaps"]
    head = "".join(f" | ÷ cubic {g} | apart {g}" for g in gaps)
    print(f"| category | windows{head} |")
    print("|---|---" + "|---|---" * len(gaps) + "|")
    total = sum(counts.values())
    rows = [(cat, counts[cat]) for cat in sorted(counts, key=lambda c: -counts[c])]
    rows += [("all", total), ("the better of the two per window", total)]
    for cat, n in rows:
        cells = ""
        for g in gaps:
            s = sums[(cat, g)]
            cells += f" | {s['fill'] / s['cubic']:.3f} | {s['apart'] / s['cubic']:.2f}"
        print(f"| {cat} | {n}{cells} |")


if __name__ == "__main__":
    main()
