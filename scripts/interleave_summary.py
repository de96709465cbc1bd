#!/usr/bin/env python3
"""interleave_summary.py RUNS.tsv : medians per (task, side) of the runs
scripts/interleave.sh recorded, and the new/old ratio of each median
(< 1: new is faster). Prints a markdown table."""
import csv
import statistics
import sys
from collections import defaultdict

COLS = ["wall_s", "user_s", "sys_s", "generate_s", "kinematic_s", "search_s", "table_s", "total_s"]
rows = defaultdict(list)
for r in csv.DictReader(open(sys.argv[1]), delimiter="\t"):
    rows[(r["task"], r["side"])].append(r)
print("| task | side | runs | load (min-max) | " + " | ".join(c[:-2] for c in COLS) + " | cpu (u+s) | peak RSS MB |")
print("|" + "---|" * (len(COLS) + 6))
for t in sorted({t for t, _ in rows}):
    med = {}
    for side in ("old", "new"):
        rs = rows.get((t, side), [])
        if not rs:
            continue
        m = {c: statistics.median(float(r[c]) for r in rs) for c in COLS}
        m["cpu"] = statistics.median(float(r["user_s"]) + float(r["sys_s"]) for r in rs)
        m["rss"] = statistics.median(float(r["rss_kb"]) for r in rs) / 1024
        loads = [float(r["load1"]) for r in rs]
        med[side] = m
        print(f"| {t} | {side} | {len(rs)} | {min(loads):.1f}-{max(loads):.1f} | "
              + " | ".join(f"{m[c]:.3f}" for c in COLS) + f" | {m['cpu']:.3f} | {m['rss']:.0f} |")
    if "old" in med and "new" in med:
        o, n = med["old"], med["new"]
        ratio = lambda k: f"{n[k] / o[k]:.2f}" if o[k] > 0 else "-"
        print(f"| {t} | new/old | | | " + " | ".join(ratio(c) for c in COLS) + f" | {ratio('cpu')} | {ratio('rss')} |")
